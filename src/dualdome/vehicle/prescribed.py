"""Prescribed-motion vehicle: body rates given as functions of time, no flight model.

The gimbal studies of the paper (Section 8.4) drove the sky-Earth gimbals with prescribed
aircraft body rates: constant p, q, r (Table 2) reached through a first-order lag, and rate
histories of typical maneuvers. :class:`PrescribedVehicle` turns such a rate profile into the
same :class:`~dualdome.vehicle.state.VehicleState` stream a JSBSim aircraft gives, with the same
``initialize / step / state`` methods, so the simulator treats both alike.

Attitude
--------
The attitude quaternion (NED -> body) is integrated from the body rates (the paper's reference 1
integrates the direction cosines through quaternions) with the fourth-order commutator-free Lie
group method of Blanes and Moan ("CF4"): over a step h from t,

    q(t + h) = q(t) (x) exp(Omega_1 / 2) (x) exp(Omega_2 / 2),
    Omega_1 = h (b1 w(t + c1 h) + b2 w(t + c2 h)),  Omega_2 = h (b2 w(t + c1 h) + b1 w(t + c2 h)),
    c1,2 = 1/2 -+ sqrt(3)/6,  b1,2 = 1/4 +- sqrt(3)/6,

(S. Blanes, P. C. Moan, "Fourth- and sixth-order commutator-free Magnus integrators for linear
and non-linear dynamical systems", Appl. Numer. Math. 56 (2006) 1519-1537, method (43)). Every
factor is a unit quaternion, so the norm stays 1 (a first-order correction each step removes the
rounding drift), and for rates about a fixed axis (every Table 2 case with its lag onset) the step is the
two-point Gauss quadrature of the rotation angle: fourth order, 1e-12 rad over 60 s at 120 Hz.

Translation
-----------
The aircraft flies at constant true airspeed with fixed angle of attack and sideslip, so its
velocity is fixed in body axes: ``v_body = V (cos a cos b, sin b, sin a cos b)``. The attitude
and the body rates are relative to the vehicle's own local NED, which moves with it over the
WGS-84 ellipsoid. The position is integrated on the ellipsoid: the geodetic latitude, longitude
and height follow the NED velocity through the meridian and prime-vertical radii
(:func:`dualdome.vehicle.earth.geodetic_rates_nb`), by the trapezoidal rule (the rates at the end
of the step from Heun's predictor: second order, like the flat rule it replaces); the ECEF
position and velocity follow from them exactly (:mod:`dualdome.vehicle.earth`), and
``position_ned`` is the flat scenario mapping of the geodetic position. The specific force is
``f_body = omega x v_body - C_body_from_ned g_ned``, which gives the load factors (+1 g in level
flight).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_number, require_positive
from ..frames import dcm_from_quat, quat_from_euler321, quat_multiply
from ..paper_tables import TABLE2_RATES as PAPER_TABLE2
from ..textio import decode_text
from ..units import G0
from .earth import (atmosphere_nb, dcm_ned_from_ecef_nb, ecef_from_geodetic_nb, geodetic_from_ned,
                    geodetic_rates_nb, ned_from_geodetic_nb)
from .state import VehicleState

# Table 2 of the paper by case number 1-4 (the paper's row order), rad/s.
TABLE2_RATES = dict(enumerate(PAPER_TABLE2.values(), start=1))
DEFAULT_LAG = 1.0       # s [assumption; Sec. 8.4 gives no value]: onset accelerations within Table 1 (p_dot <= 8 rad/s^2)

_SQRT3 = math.sqrt(3.0)
_C1 = 0.5 - _SQRT3 / 6.0
_C2 = 0.5 + _SQRT3 / 6.0
_B1 = 0.25 + _SQRT3 / 6.0
_B2 = 0.25 - _SQRT3 / 6.0

_RATE_COLUMNS = ("p_rad_s", "q_rad_s", "r_rad_s")
_RATE_DOT_COLUMNS = ("p_dot_rad_s2", "q_dot_rad_s2", "r_dot_rad_s2")


# ----------------------------------------------------------------------------
# Rate profiles
# ----------------------------------------------------------------------------


@njit(cache=True)
def lagged_rates_nb(omega_final: np.ndarray, lag: float, t: float) -> tuple:
    """First-order-lag onset ``omega_final (1 - exp(-t / lag))`` and its derivative; 0 before t = 0.

    With ``lag = 0`` the rates step to ``omega_final`` at t = 0.

    Parameters
    ----------
    omega_final : ndarray (3,)
        Final body rates (p, q, r), body axes, rad/s.
    lag : float
        Time constant of the onset, s (<= 0: a step).
    t : float
        Time since the onset, s.

    Returns
    -------
    (omega, omega_dot) : ndarray (3,) each, rad/s and rad/s^2, body axes.
    """
    if t < 0.0:
        return np.zeros(3), np.zeros(3)
    if lag <= 0.0:
        return omega_final.copy(), np.zeros(3)
    e = math.exp(-t / lag)
    return omega_final * (1.0 - e), omega_final * (e / lag)


@njit(cache=True)
def hermite_rates_nb(t_knots: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray, t: float) -> tuple:
    """Cubic Hermite interpolation of a rate history and its derivative; held flat outside it.

    Parameters
    ----------
    t_knots : ndarray (N,)
        Sample times, s, increasing.
    omega : ndarray (N, 3)
        Body rates at the samples, body axes, rad/s.
    omega_dot : ndarray (N, 3)
        Their time derivatives (the Hermite slopes), rad/s^2.
    t : float
        Time to evaluate at, s.

    Returns
    -------
    (omega, omega_dot) at ``t`` : ndarray (3,) each, rad/s and rad/s^2 (the derivative 0 outside
    the samples, except exactly at the last one).
    """
    n = t_knots.shape[0]
    if t < t_knots[0]:
        return omega[0].copy(), np.zeros(3)
    if t >= t_knots[n - 1]:
        if t == t_knots[n - 1]:
            return omega[n - 1].copy(), omega_dot[n - 1].copy()
        return omega[n - 1].copy(), np.zeros(3)
    k = np.searchsorted(t_knots, t, side="right") - 1
    h = t_knots[k + 1] - t_knots[k]
    s = (t - t_knots[k]) / h
    s2 = s * s
    s3 = s2 * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    value = h00 * omega[k] + h10 * h * omega_dot[k] + h01 * omega[k + 1] + h11 * h * omega_dot[k + 1]
    deriv = (d00 * omega[k] + d01 * omega[k + 1]) / h + d10 * omega_dot[k] + d11 * omega_dot[k + 1]
    return value, deriv


class LaggedConstantRates:
    """Constant body rates reached through a first-order lag (the paper's Table 2 test cases).

    Parameters
    ----------
    omega_final : array_like (3,)
        Final body rates (p, q, r), rad/s.
    lag : float
        Time constant of the onset, s (0: a step).
    """

    def __init__(self, omega_final, lag: float = DEFAULT_LAG):
        self.omega_final = require_finite("omega_final", omega_final).reshape(-1).copy()
        if self.omega_final.shape != (3,):
            raise DualdomeInputError(f"omega_final: must have 3 components, got {self.omega_final.shape}")
        self.lag = require_positive("lag", lag, allow_zero=True)
        self.duration = math.inf

    @classmethod
    def table2(cls, case: int, lag: float = DEFAULT_LAG) -> "LaggedConstantRates":
        """Table 2 case 1-4: (0, 3, 0), (6, 3, 0), (4, 2, 1), (8, 0, 0) rad/s.

        ``case`` is the case index (1 to 4); ``lag`` the onset's time constant, s."""
        if case not in TABLE2_RATES:
            raise DualdomeInputError(f"case: Table 2 has cases {sorted(TABLE2_RATES)}, got {case!r}")
        return cls(TABLE2_RATES[case], lag)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Body rates (rad/s) and angular accelerations (rad/s^2) at time ``t`` (s)."""
        return lagged_rates_nb(self.omega_final, self.lag, t)

    def rotation_angle(self, t: float) -> float:
        """Closed-form rotation angle (rad) about the fixed axis ``omega_final`` at time ``t`` (s)."""
        if t <= 0.0:
            return 0.0
        rate = float(np.linalg.norm(self.omega_final))
        return rate * (t - self.lag * (1.0 - math.exp(-t / self.lag))) if self.lag > 0 else rate * t

    def __repr__(self) -> str:
        return f"LaggedConstantRates(omega_final={self.omega_final.tolist()}, lag={self.lag:g})"


class RecordedRates:
    """A recorded body-rate history, interpolated by cubic Hermite polynomials.

    Parameters
    ----------
    t : array_like (N,)
        Strictly increasing sample times, s (N >= 2).
    omega_body : array_like (N, 3)
        Body rates (p, q, r), rad/s.
    omega_dot_body : array_like (N, 3), optional
        Body angular accelerations, rad/s^2. Estimated by second-order finite differences when
        left out. With them, the interpolant matches both rates and accelerations at every sample.

    Outside the recording the rates are held at the first/last sample with zero acceleration;
    ``duration`` is the recording's last time.
    """

    def __init__(self, t, omega_body, omega_dot_body=None):
        self.t = require_finite("t", t).reshape(-1).copy()
        if self.t.size < 2 or np.any(np.diff(self.t) <= 0.0):
            raise DualdomeInputError("t: needs at least 2 strictly increasing times")
        self.omega = require_finite("omega_body", omega_body).copy()
        if self.omega.shape != (self.t.size, 3):
            raise DualdomeInputError(f"omega_body: must have shape ({self.t.size}, 3), got {self.omega.shape}")
        if omega_dot_body is None:
            self.omega_dot = np.gradient(self.omega, self.t, axis=0, edge_order=2) if self.t.size > 2 \
                else np.repeat(np.diff(self.omega, axis=0) / np.diff(self.t)[:, None], 2, axis=0)
        else:
            if np.shape(omega_dot_body) != self.omega.shape:
                raise DualdomeInputError(
                    f"omega_dot_body: must have shape {self.omega.shape}, got {np.shape(omega_dot_body)}")
            self.omega_dot = require_finite("omega_dot_body", omega_dot_body).copy()
        self.duration = float(self.t[-1])

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Body rates (rad/s) and angular accelerations (rad/s^2) at time ``t`` (s)."""
        return hermite_rates_nb(self.t, self.omega, self.omega_dot, t)

    @classmethod
    def from_states(cls, states) -> "RecordedRates":
        """From ``states``, a sequence of :class:`VehicleState` (e.g. a JSBSim run; at least 2): their t,
        rates, accelerations."""
        states = list(states)
        if len(states) < 2:
            raise DualdomeInputError("states: need at least 2 states")
        t = np.array([s.t for s in states])
        return cls(t, np.array([s.omega_body for s in states]), np.array([s.omega_dot_body for s in states]))

    @classmethod
    def from_file(cls, path) -> "RecordedRates":
        """From a CSV (columns ``t_s, p_rad_s, q_rad_s, r_rad_s`` and optionally ``p_dot_rad_s2,
        q_dot_rad_s2, r_dot_rad_s2``; other columns ignored, so a tracker CSV works) or an NPZ
        (arrays ``t``, ``omega_body`` and optionally ``omega_dot_body``). ``path``: the file, by its
        suffix ``.npz`` or else CSV."""
        path = Path(path)
        try:
            return cls._from_file(path)
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"path: {path}: {exc}") from None

    @classmethod
    def _from_file(cls, path: Path) -> "RecordedRates":
        if not path.is_file():
            raise DualdomeInputError("no such file")
        if path.suffix == ".npz":
            import zipfile

            try:
                with np.load(path, allow_pickle=False) as data:
                    missing = {"t", "omega_body"} - set(data.files)
                    if missing:
                        raise DualdomeInputError(f"lacks arrays {sorted(missing)}")
                    dot = data["omega_dot_body"] if "omega_dot_body" in data.files else None
                    return cls(data["t"], data["omega_body"], dot)
            except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
                if isinstance(exc, DualdomeInputError):
                    raise
                raise DualdomeInputError(f"not a readable NPZ file ({type(exc).__name__})") from None
        text = decode_text(path.read_bytes(), "the file")
        reader = csv.DictReader(io.StringIO(text, newline=""))
        header = reader.fieldnames or []
        missing = [c for c in ("t_s", *_RATE_COLUMNS) if c not in header]
        if missing:
            raise DualdomeInputError(f"lacks columns {missing}")
        rows = list(reader)
        columns = ["t_s", *_RATE_COLUMNS]
        has_dot = all(c in header for c in _RATE_DOT_COLUMNS)
        if has_dot:
            columns += list(_RATE_DOT_COLUMNS)
        values = np.empty((len(rows), len(columns)))
        for i, row in enumerate(rows):
            for j, c in enumerate(columns):
                try:
                    values[i, j] = float(row[c])
                except (TypeError, ValueError):
                    raise DualdomeInputError(f"row {i + 2}, column {c}: not a number: "
                                             f"{str(row[c])[:30]!r}") from None
                if not math.isfinite(values[i, j]):
                    raise DualdomeInputError(f"row {i + 2}, column {c}: must be finite, got {row[c]!r}")
        return cls(values[:, 0], values[:, 1:4], values[:, 4:7] if has_dot else None)

    def to_file(self, path) -> Path:
        """Write the history to ``path`` as CSV (``from_file`` reads it back exactly) or NPZ by suffix;
        returns the path."""
        return save_rate_history(path, self.t, self.omega, self.omega_dot)


def save_rate_history(path, t, omega_body, omega_dot_body=None) -> Path:
    """Write a body-rate history as CSV or NPZ (by the suffix of ``path``) for :class:`RecordedRates`.

    Parameters
    ----------
    path : str or Path
        File to write (returned).
    t : array_like (N,)
        Sample times, s.
    omega_body : array_like (N, 3)
        Body rates (p, q, r), body axes, rad/s.
    omega_dot_body : array_like (N, 3), optional
        Their derivatives, rad/s^2 (None: not written; :class:`RecordedRates` then derives them).
    """
    path = Path(path)
    t = np.asarray(t, dtype=float)
    omega = np.asarray(omega_body, dtype=float).reshape(-1, 3)
    if path.suffix == ".npz":
        arrays = {"t": t, "omega_body": omega}
        if omega_dot_body is not None:
            arrays["omega_dot_body"] = np.asarray(omega_dot_body, dtype=float).reshape(-1, 3)
        np.savez(path, **arrays)
        return path
    cols = [t[:, None], omega]
    header = ["t_s", *_RATE_COLUMNS]
    if omega_dot_body is not None:
        cols.append(np.asarray(omega_dot_body, dtype=float).reshape(-1, 3))
        header += list(_RATE_DOT_COLUMNS)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(np.hstack(cols).tolist())      # repr of floats: an exact round trip
    return path


# ----------------------------------------------------------------------------
# Attitude integration
# ----------------------------------------------------------------------------


@njit(cache=True)
def quat_exp_nb(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation vector ``rotation`` (rad): (cos |v|/2, sin(|v|/2) v/|v|)."""
    angle = math.sqrt(rotation[0] ** 2 + rotation[1] ** 2 + rotation[2] ** 2)
    half = 0.5 * angle
    out = np.empty(4)
    out[0] = math.cos(half)
    # sin(half)/angle, with its series where the division would lose digits.
    k = math.sin(half) / angle if angle > 1e-8 else 0.5 - angle * angle / 48.0
    out[1] = k * rotation[0]
    out[2] = k * rotation[1]
    out[3] = k * rotation[2]
    return out


@njit(cache=True)
def cf4_step_nb(q: np.ndarray, omega_1: np.ndarray, omega_2: np.ndarray, h: float) -> np.ndarray:
    """One CF4 step of ``q_body_from_ned`` given body rates at the Gauss nodes t + c1 h, t + c2 h.

    Parameters
    ----------
    q : ndarray (4,)
        The attitude quaternion ``q_body_from_ned`` at t (scalar first).
    omega_1, omega_2 : ndarray (3,)
        Body rates at t + c1 h and t + c2 h, body axes, rad/s.
    h : float
        Step, s.

    Returns
    -------
    ndarray (4,) : the quaternion at t + h, renormalised.
    """
    rot_a = h * (_B1 * omega_1 + _B2 * omega_2)
    rot_b = h * (_B2 * omega_1 + _B1 * omega_2)
    out = quat_multiply(quat_multiply(q, quat_exp_nb(rot_a)), quat_exp_nb(rot_b))
    # Each factor is unit to rounding, but rounding of cos/sin drifts the norm by ~1e-16 a step
    # (3e-13 in 60 s at 120 Hz); one Newton step towards |q| = 1 removes it without a sqrt.
    n2 = out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3]
    return out * (1.5 - 0.5 * n2)


# ----------------------------------------------------------------------------
# The vehicle
# ----------------------------------------------------------------------------


class PrescribedVehicle:
    """A vehicle whose body rates are prescribed: same ``initialize / step / state`` as JSBSimVehicle.

    Parameters
    ----------
    rates : LaggedConstantRates | RecordedRates | callable
        ``rates(t) -> (omega_body (3,), omega_dot_body (3,))`` in rad/s, rad/s^2; t from 0 at
        :meth:`initialize`.
    name : str
        Label carried by every state.
    dt : float
        Step, s.
    origin_lat, origin_lon : float
        Scenario origin (rad), for the geodetic position.
    eye_body : array_like (3,), optional
        Pilot's eye relative to the CG, body axes, m (0 by default).
    angle_of_attack, sideslip : float
        Fixed aerodynamic angles, rad: they fix the velocity direction in body axes.
    """

    def __init__(self, rates, name: str = "A", dt: float = 1 / 120, *,
                 origin_lat: float = math.radians(37.1), origin_lon: float = math.radians(-76.4),
                 eye_body=None, angle_of_attack: float = 0.0, sideslip: float = 0.0):
        if not callable(rates):
            raise DualdomeInputError(f"rates: must be a rate profile (callable t -> (omega, omega_dot)), got {rates!r}")
        self.rates = rates
        self.name = str(name)
        self._dt = require_positive("dt", dt)
        self.origin_lat = require_number("origin_lat", origin_lat)
        if abs(self.origin_lat) >= 0.5 * math.pi:
            raise DualdomeInputError(f"origin_lat: must be in (-pi/2, pi/2) rad, got {self.origin_lat:g}")
        self.origin_lon = require_number("origin_lon", origin_lon)
        self.eye_body = np.zeros(3) if eye_body is None else require_finite("eye_body", eye_body).reshape(-1)
        if self.eye_body.shape != (3,):
            raise DualdomeInputError(f"eye_body: must have 3 components, got {self.eye_body.shape}")
        self.angle_of_attack = require_number("angle_of_attack", angle_of_attack)
        self.sideslip = require_number("sideslip", sideslip)
        self._state: VehicleState | None = None
        self._q = None
        self._geodetic = None      # (lat rad, lon rad, height m above the ellipsoid)
        self._step_index = 0
        self._speed = 0.0

    @property
    def dt(self) -> float:
        """Step, s."""
        return self._dt

    def initialize(self, *, altitude: float, mach: float | None = None, speed: float | None = None,
                   heading: float = 0.0, position_ned=(0.0, 0.0, 0.0), pitch: float | None = None,
                   roll: float = 0.0, trim: bool = True) -> VehicleState:
        """Set the start (t = 0) and return its state. Arguments as :meth:`JSBSimVehicle.initialize`;
        ``trim`` is accepted for the same call shape and has no effect (the motion is prescribed).

        Parameters
        ----------
        altitude : float
            Start altitude, m (0 to 30000).
        mach, speed : float or None
            Start Mach number (dimensionless) or true airspeed, m/s: exactly one of them.
        heading : float
            Start heading (yaw psi), rad.
        position_ned : array_like (2,) or (3,)
            Start north and east (and down: 0 or -``altitude``) from the origin, NED, m.
        pitch : float or None
            Start pitch theta, rad (None: 0, level).
        roll : float
            Start roll phi, rad.
        """
        alt = require_positive("altitude", altitude, allow_zero=True)
        if alt > 30000.0:
            raise DualdomeInputError(f"altitude: must be <= 30000 m (standard atmosphere), got {alt:g}")
        if (mach is None) == (speed is None):
            raise DualdomeInputError("mach: give exactly one of mach and speed")
        sound = atmosphere_nb(alt)[3]
        self._speed = require_positive("mach", mach) * sound if mach is not None \
            else require_positive("speed", speed)
        psi = require_number("heading", heading)
        theta = 0.0 if pitch is None else require_number("pitch", pitch)
        phi = require_number("roll", roll)
        pos = require_finite("position_ned", position_ned).reshape(-1)
        if pos.shape not in ((2,), (3,)):
            raise DualdomeInputError(f"position_ned: must have 2 or 3 components, got {pos.shape}")
        if pos.shape == (3,) and pos[2] != 0.0 and abs(pos[2] + alt) > 1e-6 * max(1.0, alt):
            raise DualdomeInputError(
                f"position_ned: down component {pos[2]:g} m contradicts altitude={alt:g} m (give 0 or -altitude)")
        self._q = quat_from_euler321(phi, theta, psi)
        self._geodetic = np.array(geodetic_from_ned((pos[0], pos[1], -alt), self.origin_lat, self.origin_lon))
        a, b = self.angle_of_attack, self.sideslip
        self._velocity_body = self._speed * np.array(
            [math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)])
        self._step_index = 0
        self._state = self._make_state(0.0)
        return self._state

    def step(self) -> VehicleState:
        """Advance one ``dt`` and return the new state."""
        if self._state is None:
            raise DualdomeInputError("initialize: call initialize() before step()")
        h = self._dt
        t0 = self._step_index * h
        # asarray: a user's callable may hand back lists or tuples.
        omega_1 = np.asarray(self.rates(t0 + _C1 * h)[0], dtype=float)
        omega_2 = np.asarray(self.rates(t0 + _C2 * h)[0], dtype=float)
        v_ned_old = self._state.velocity_ned
        self._q = cf4_step_nb(self._q, omega_1, omega_2, h)
        self._step_index += 1
        # Trapezoidal update of (lat, lon, height) with the new attitude's NED velocity; the
        # rates at the end of the step are taken at Heun's predicted position.
        v_ned_new = dcm_from_quat(self._q).T @ self._velocity_body
        g0 = self._geodetic
        rate_old = np.array(geodetic_rates_nb(g0[0], g0[2], v_ned_old))
        predicted = g0 + h * rate_old
        rate_new = np.array(geodetic_rates_nb(predicted[0], predicted[2], v_ned_new))
        self._geodetic = g0 + 0.5 * h * (rate_old + rate_new)
        self._state = self._make_state(self._step_index * h)
        return self._state

    def state(self) -> VehicleState:
        """The state after the last :meth:`initialize` or :meth:`step`."""
        if self._state is None:
            raise DualdomeInputError("initialize: call initialize() before state()")
        return self._state

    def _make_state(self, t: float) -> VehicleState:
        omega, omega_dot = self.rates(t)
        omega = np.asarray(omega, dtype=float)
        c = dcm_from_quat(self._q)
        v_body = self._velocity_body
        v_ned = c.T @ v_body
        lat, lon, altitude = (float(x) for x in self._geodetic)
        # Specific force (what an accelerometer feels): the acceleration of a body-fixed
        # velocity, omega x v, minus gravity.
        f_body = np.cross(omega, v_body) - c @ np.array([0.0, 0.0, G0])
        position_ned = ned_from_geodetic_nb(lat, lon, altitude, self.origin_lat, self.origin_lon)
        sound = atmosphere_nb(min(max(altitude, -1000.0), 32000.0))[3]
        return VehicleState(
            t=t, position_ned=position_ned, latitude=lat, longitude=lon, altitude=altitude,
            velocity_ned=v_ned, velocity_body=v_body.copy(), quat_body_from_ned=self._q.copy(),
            omega_body=omega.copy(), omega_dot_body=np.asarray(omega_dot, dtype=float).copy(),
            load_factor_normal=float(-f_body[2] / G0), load_factor_lateral=float(f_body[1] / G0),
            mach=self._speed / sound, true_airspeed=self._speed, angle_of_attack=self.angle_of_attack,
            sideslip=self.sideslip, rate_of_climb=float(-v_ned[2]), eye_body=self.eye_body.copy(),
            name=self.name, position_ecef=ecef_from_geodetic_nb(lat, lon, altitude),
            velocity_ecef=dcm_ned_from_ecef_nb(lat, lon).T @ v_ned,
            controls=np.zeros(4))      # no stick, pedals or throttle: nothing for the control loader

    def __repr__(self) -> str:
        return f"PrescribedVehicle(rates={self.rates!r}, name={self.name!r}, dt={self._dt:g})"
