"""Cockpit drives (the paper's Sec. 4.3): flight instruments, attitude indicator, buffet, g suit.

"Computations are carried out for all of the flight instruments including the three gimbal
axes of the attitude indicator. Buffet severity is determined in order to modulate the buffet
servo and normal acceleration is used to drive the "g" suit servo."

Everything here is interface computing: vehicle state in, commands out (SI; load factors in g).

* :func:`flight_instruments` -- calibrated airspeed (from Mach and the standard-atmosphere static
  pressure, through the isentropic / Rayleigh pitot relations), true airspeed, Mach, altitude,
  rate of climb, heading, g meter and angle of attack.
* :class:`AttitudeIndicator` -- the three gimbal angles of the attitude indicator's ball: outer
  roll gimbal on the case, middle pitch gimbal, inner ball turning in azimuth. Since
  ``dcm_body_from_ned = dcm_x(roll) dcm_y(pitch) dcm_z(azimuth)``, they are the 3-2-1 Euler
  angles; the indicator picks, of the two Euler solutions, the one continuous with the last
  frame and unwraps the angles, so the servos never see a 180 deg jump (a loop takes the pitch
  gimbal through 90 deg instead of flipping roll and heading).
* :class:`BuffetModel` -- severity from angle of attack and Mach against a buffet-onset boundary
  (``data/buffet.toml``), turned into a narrow-band random acceleration command within the
  buffet servo's +-1 g and 20 Hz.
* :class:`GSuitValve` -- suit pressure command from normal load factor, the standard single-stage
  anti-g valve schedule (``data/gsuit.toml``).
* :class:`ControlLoader` -- the programmable three-axis control loading system (Sec. 2.2): the
  force the loader must produce on the pitch stick, roll stick and pedals,
  ``F = breakout sign(x) + gradient(q) x travel`` for the deflection ``x`` (the frame's commands,
  :attr:`VehicleState.controls <dualdome.vehicle.state.VehicleState.controls>`, fractions of full
  travel) and a feel schedule against the dynamic pressure ``q = 0.7 p M^2`` (Mach number and the
  standard-atmosphere static pressure), ``data/control_loading.toml``.
* :class:`CockpitDrives` -- all of them for one cockpit, one call a frame.

Each formula is written once, in a small njit kernel (:func:`airspeed_indicator_nb`,
:func:`heading_indicator_nb`, :func:`g_meter_nb`, :func:`attitude_indicator_nb`,
:func:`buffet_severity_nb`, :func:`buffet_sample_nb`, :func:`gsuit_pressure_nb`,
:func:`dynamic_pressure_nb`, :func:`feel_gradient_nb`, :func:`stick_force_nb`): the frame
kernel :func:`cockpit_frame_nb` (the run's path) calls them all, and each class is a checked
wrapper over its own. Readable second versions are the tests' oracles
(tests/oracles/cockpit_oracles.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..data_files import buffet_file, control_loading_file, gsuit_file
from ..errors import DualdomeInputError, require_positive
from ..frames import dcm_from_quat, euler321_from_dcm
from ..records import Field, Record
from ..units import DEG, FOOT, G0, INCH, POUND_FORCE, PSI
from ..vehicle.earth import A0, GAMMA_AIR, P0, atmosphere_nb

TWO_PI = 2.0 * math.pi


# ----------------------------------------------------------------------------
# Flight instruments
# ----------------------------------------------------------------------------


@njit(cache=True)
def impact_pressure_nb(mach: float, static_pressure: float) -> float:
    """Pitot impact pressure q_c (Pa): isentropic below Mach 1, Rayleigh pitot formula above.

    ``mach``: flight Mach number (dimensionless); ``static_pressure``: ambient static pressure, Pa.
    """
    if mach <= 1.0:
        return static_pressure * ((1.0 + 0.2 * mach * mach) ** 3.5 - 1.0)
    m2 = mach * mach
    return static_pressure * (166.92158 * m2 ** 3.5 / (7.0 * m2 - 1.0) ** 2.5 - 1.0)


_QC_SONIC_P0 = P0 * (1.2 ** 3.5 - 1.0)     # Pa, sea-level impact pressure at Mach 1


@njit(cache=True)
def calibrated_airspeed_nb(mach: float, altitude: float) -> float:
    """Calibrated airspeed (m/s): the sea-level speed whose pitot impact pressure equals this one.

    ``mach``: flight Mach number (dimensionless); ``altitude``: height above mean sea level, m
    (standard atmosphere).
    """
    static = atmosphere_nb(altitude)[1]
    qc = impact_pressure_nb(mach, static)
    if qc <= _QC_SONIC_P0:
        # Subsonic at sea level: the isentropic relation inverts in closed form
        # (q_c / p0 + 1 = (1 + 0.2 M^2)^3.5); it agrees with the bisection below to ~1e-15.
        return math.sqrt(5.0 * ((qc / P0 + 1.0) ** (1.0 / 3.5) - 1.0)) * A0
    # Supersonic: Mach-equivalent at p0 by bisection on the monotonic q_c(M) (Rayleigh pitot).
    lo, hi = 0.0, 10.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if impact_pressure_nb(mid, P0) < qc:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi) * A0


# The altimeter's range of the standard atmosphere the airspeed indicator reads (m): outside it
# the static pressure is that of the nearest bound, so the indicator stays finite.
_ALTITUDE_MIN, _ALTITUDE_MAX = -1000.0, 32000.0


@njit(cache=True)
def airspeed_indicator_nb(mach: float, altitude: float) -> float:
    """Airspeed indicator: calibrated airspeed, m/s.

    ``mach``: flight Mach number (dimensionless); ``altitude``: height above mean sea level, m,
    clamped to [-1000, 32000] m before the standard atmosphere gives the static pressure.
    """
    return calibrated_airspeed_nb(mach, min(max(altitude, _ALTITUDE_MIN), _ALTITUDE_MAX))


@njit(cache=True)
def heading_indicator_nb(q: np.ndarray) -> float:
    """Heading indicator: true heading, rad in [0, 2 pi), the 3-2-1 azimuth of the attitude.

    ``q``: the attitude quaternion (body from NED, scalar first, unit), a float64 (4,) array.
    """
    return euler321_from_dcm(dcm_from_quat(q))[2] % TWO_PI


@dataclass
class FlightInstruments:
    """Readings of the cockpit's flight instruments (SI; the g meter in g).

    Attributes
    ----------
    calibrated_airspeed, true_airspeed : float
        m/s (the airspeed indicator shows calibrated airspeed; standard atmosphere, no
        position error).
    mach : float
        Machmeter, Mach number (dimensionless).
    altitude : float
        Altimeter, m (standard atmosphere: pressure altitude = geometric altitude).
    rate_of_climb : float
        Vertical speed indicator, m/s, positive up.
    heading : float
        True heading, rad in [0, 2 pi).
    load_factor : float
        g meter: normal load factor, g (+1 in level flight).
    angle_of_attack : float
        rad.
    """

    calibrated_airspeed: float
    true_airspeed: float
    mach: float
    altitude: float
    rate_of_climb: float
    heading: float
    load_factor: float
    angle_of_attack: float


def flight_instruments(state) -> FlightInstruments:
    """Instrument readings for one aircraft state.

    Parameters
    ----------
    state : VehicleState
        The aircraft (:class:`~dualdome.vehicle.state.VehicleState`: SI, attitude as
        quaternion_body_from_ned); airspeed and heading through the frame kernel's own
        :func:`airspeed_indicator_nb` and :func:`heading_indicator_nb`.
    """
    q = np.ascontiguousarray(state.quat_body_from_ned, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise DualdomeInputError(f"quat_body_from_ned: must be 4 finite numbers, got {state.quat_body_from_ned!r}")
    return FlightInstruments(
        calibrated_airspeed=float(airspeed_indicator_nb(state.mach, state.altitude)),
        true_airspeed=state.true_airspeed, mach=state.mach, altitude=state.altitude,
        rate_of_climb=state.rate_of_climb, heading=float(heading_indicator_nb(q)),
        load_factor=state.load_factor_normal, angle_of_attack=state.angle_of_attack)


@njit(cache=True)
def g_meter_nb(load_factor: float, g_min: float, g_max: float, out: np.ndarray) -> None:
    """The g meter's reading and memory pointers into ``out[0:3]`` (reading, minimum, maximum), g.

    Parameters
    ----------
    load_factor : float
        Normal load factor, g (+1 in level flight).
    g_min, g_max : float
        The memory pointers before this frame, g.
    out : ndarray
        (3,) float64, g: written (reading, minimum, maximum).
    """
    out[0] = load_factor
    out[1] = min(g_min, load_factor)
    out[2] = max(g_max, load_factor)


@dataclass
class GMeter:
    """Accelerometer (g meter) with the maximum and minimum memory pointers a pilot resets.

    Attributes
    ----------
    maximum, minimum : float
        Memory pointers, g: the largest and smallest reading since the last :meth:`reset`.
    reading : float
        The present reading, g (normal load factor, +1 in level flight).
    """

    maximum: float = 1.0
    minimum: float = 1.0
    reading: float = 1.0

    def update(self, load_factor: float) -> float:
        """Show ``load_factor`` (normal load factor, g) and move the memory pointers; return the reading, g.

        Through :func:`g_meter_nb`, the frame kernel's g meter.
        """
        out = np.empty(3)
        g_meter_nb(float(load_factor), self.minimum, self.maximum, out)
        self.reading, self.minimum, self.maximum = float(out[0]), float(out[1]), float(out[2])
        return self.reading

    def reset(self) -> None:
        """Return the memory pointers to the present reading."""
        self.maximum = self.minimum = self.reading


# ----------------------------------------------------------------------------
# Attitude indicator
# ----------------------------------------------------------------------------


@njit(cache=True)
def _nearest_turn_nb(angle: float, reference: float) -> float:
    """``angle`` plus the multiple of 2 pi that brings it nearest ``reference``."""
    return angle + TWO_PI * round((reference - angle) / TWO_PI)


@njit(cache=True)
def attitude_indicator_nb(q: np.ndarray, prev: np.ndarray, has_prev: bool, out: np.ndarray) -> None:
    """Write the indicator's gimbal angles (roll, pitch, azimuth), rad, into ``out[0:3]``.

    The arithmetic of :meth:`AttitudeIndicator.update` and of the frame kernel.

    Parameters
    ----------
    q : ndarray
        (4,) float64 attitude quaternion, body from NED, scalar first (dimensionless, finite;
        normalized here).
    prev : ndarray
        (3,) float64, rad: last frame's gimbal angles (roll, pitch, azimuth), unwrapped.
    has_prev : bool
        Whether ``prev`` holds a last frame; if not, the principal 3-2-1 solution is written.
    out : ndarray
        (3,) float64, rad: written (roll, pitch, azimuth).
    """
    n = math.sqrt(np.dot(q, q))     # as np.linalg.norm (BLAS dot), so the angles match it bit for bit
    e = euler321_from_dcm(dcm_from_quat(q / n))
    roll, pitch, azimuth = e[0], e[1], e[2]
    if not has_prev:
        out[0] = roll
        out[1] = pitch
        out[2] = azimuth
        return
    if math.cos(pitch) < 1e-9:
        # Vertical: only azimuth - roll (pitch up) or azimuth + roll (down) is defined.
        sign = 1.0 if pitch > 0 else -1.0
        c0 = (prev[0], pitch, azimuth + sign * prev[0])
        c1 = (prev[0], math.pi - pitch, azimuth + sign * prev[0] + math.pi)
    else:
        c0 = (roll, pitch, azimuth)
        c1 = (roll + math.pi, math.pi - pitch, azimuth + math.pi)
    best_cost = math.inf
    for cand in (c0, c1):
        u0 = _nearest_turn_nb(cand[0], prev[0])
        u1 = _nearest_turn_nb(cand[1], prev[1])
        u2 = _nearest_turn_nb(cand[2], prev[2])
        d0, d1, d2 = u0 - prev[0], u1 - prev[1], u2 - prev[2]
        cost = d0 * d0 + d1 * d1 + d2 * d2
        if cost < best_cost:
            best_cost = cost
            out[0] = u0
            out[1] = u1
            out[2] = u2


class AttitudeIndicator:
    """Three gimbal angles (roll, pitch, azimuth) of the attitude indicator, continuous in time.

    ``dcm_body_from_ned == dcm_x(roll) @ dcm_y(pitch) @ dcm_z(azimuth)`` for the returned angles
    (rad); they are unwrapped (not reduced to +-pi), and of the two solutions
    (roll, pitch, azimuth) and (roll + pi, pi - pitch, azimuth + pi) the one nearest the last
    frame's is taken. Through the exact vertical, where only azimuth -+ roll is defined, the
    roll gimbal holds still.
    """

    def __init__(self):
        self.angles: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the last frame: the next attitude gives the principal solution."""
        self.angles = None

    def update(self, quat_body_from_ned) -> np.ndarray:
        """Gimbal angles (roll, pitch, azimuth), rad, for the attitude ``quat_body_from_ned``
        (a quaternion, scalar first, 4 finite numbers), through :func:`attitude_indicator_nb`."""
        q = np.ascontiguousarray(quat_body_from_ned, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            raise DualdomeInputError(f"quat_body_from_ned: must be 4 finite numbers, got {quat_body_from_ned!r}")
        out = np.empty(3)
        prev = self.angles
        attitude_indicator_nb(q, _NO_PREV if prev is None else prev, prev is not None, out)
        self.angles = out
        return out.copy()


_NO_PREV = np.zeros(3)


# ----------------------------------------------------------------------------
# Buffet
# ----------------------------------------------------------------------------


@njit(cache=True)
def _cascade_nb(b: np.ndarray, a: np.ndarray, z: np.ndarray, x: float) -> float:
    """One sample through biquad sections in series (transposed direct form II, a[:, 0] = 1).

    ``b``, ``a``: (n, 3) coefficients (dimensionless); ``z``: (n, 2) states, updated, in the
    units of ``x``, the input sample.
    """
    y = x
    for i in range(b.shape[0]):
        u = y
        y = b[i, 0] * u + z[i, 0]
        z[i, 0] = b[i, 1] * u - a[i, 1] * y + z[i, 1]
        z[i, 1] = b[i, 2] * u - a[i, 2] * y
    return y


@njit(cache=True)
def buffet_severity_nb(angle_of_attack: float, mach: float, boundary_mach: np.ndarray,
                       boundary_alpha: np.ndarray, heavy_delta: float) -> float:
    """Buffet severity (dimensionless, 0..1): 0 below the onset boundary, rising linearly to 1 at
    ``heavy_delta`` beyond it.

    ``angle_of_attack``: rad (its magnitude counts); ``mach``: Mach number, clamped to the table;
    ``boundary_mach`` (Mach numbers, increasing) and ``boundary_alpha`` (onset angle of attack,
    rad): the onset table, interpolated linearly; ``heavy_delta``: heavy-buffet margin, rad.
    """
    # np.interp's arithmetic for one point (numpy's arr_interp, as numba copies it), written out:
    # numba's np.interp compiles its array machinery, about 3 s of a first run, for a table lookup.
    n = boundary_mach.shape[0]
    if n == 1 or mach < boundary_mach[0]:
        onset = boundary_alpha[0]
    elif mach != mach:
        onset = mach                                   # NaN in, NaN out
    elif mach >= boundary_mach[n - 1]:
        onset = boundary_alpha[n - 1]
    else:
        j = 0                                          # boundary_mach[j] <= mach < boundary_mach[j + 1]
        while boundary_mach[j + 1] <= mach:
            j += 1
        if boundary_mach[j] == mach:
            onset = boundary_alpha[j]
        else:
            slope = (boundary_alpha[j + 1] - boundary_alpha[j]) / (boundary_mach[j + 1] - boundary_mach[j])
            onset = slope * (mach - boundary_mach[j]) + boundary_alpha[j]
    s = (abs(angle_of_attack) - onset) / heavy_delta
    return 0.0 if s <= 0.0 else (1.0 if s >= 1.0 else s)


@njit(cache=True)
def buffet_sample_nb(noise: float, severity: float, limit: float, peak_factor: float, filter_gain: float,
                     b: np.ndarray, a: np.ndarray, z: np.ndarray) -> float:
    """One buffet acceleration command, m/s^2, within +-``limit``; the filter state ``z`` is advanced.

    ``noise``: this frame's unit white-noise sample (dimensionless); ``severity``: 0..1
    (dimensionless); ``limit``: the servo's acceleration limit, m/s^2, also the full-severity
    peak; ``peak_factor``: peak / RMS ratio of the full-severity command; ``filter_gain``: the
    dimensionless gain giving the filter unit RMS for unit noise; ``b``, ``a``, ``z``: the
    filter's (n, 3) biquad coefficients (dimensionless, for the frame time) and (n, 2) states.
    """
    amplitude = severity * limit / peak_factor * filter_gain
    return min(max(amplitude * _cascade_nb(b, a, z, noise), -limit), limit)


def _bilinear_second_order(num: tuple, w0: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin (prewarped at w0) of (n2 s^2 + n1 s + n0) / (s^2 + 2 zeta w0 s + w0^2)."""
    k = w0 / math.tan(w0 * dt / 2.0)
    n2, n1, n0 = num
    a0 = k * k + 2 * zeta * w0 * k + w0 * w0
    b = np.array([n2 * k * k + n1 * k + n0, 2 * (n0 - n2 * k * k), n2 * k * k - n1 * k + n0]) / a0
    a = np.array([a0, 2 * (w0 * w0 - k * k), k * k - 2 * zeta * w0 * k + w0 * w0]) / a0
    return b, a


def _buffet_filter(f0: float, zeta: float, f_max: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Band-pass resonator at f0 then a 4th-order Butterworth low-pass at f_max, as biquad sections."""
    w0, wc = 2 * math.pi * f0, 2 * math.pi * f_max
    sections = [_bilinear_second_order((0.0, 2 * zeta * w0, 0.0), w0, zeta, dt)]
    # 4th-order Butterworth: two sections with damping cos(pi/8) and cos(3 pi/8).
    for damping in (math.cos(math.pi / 8), math.cos(3 * math.pi / 8)):
        sections.append(_bilinear_second_order((0.0, 0.0, wc * wc), wc, damping, dt))
    return np.array([s[0] for s in sections]), np.array([s[1] for s in sections])


def _unit_noise_gain(b: np.ndarray, a: np.ndarray, n: int = 4000) -> float:
    """RMS output of the filter for unit-variance white noise (root sum of squared impulse response)."""
    z = np.zeros((b.shape[0], 2))
    total = _cascade_nb(b, a, z, 1.0) ** 2
    for _ in range(n):
        total += _cascade_nb(b, a, z, 0.0) ** 2
    return math.sqrt(total)


@dataclass
class BuffetBoundary:
    """Buffet-onset boundary: onset angle of attack against Mach, and the heavy-buffet margin.

    Attributes
    ----------
    mach : ndarray
        Mach numbers of the table (dimensionless, increasing).
    onset_alpha : ndarray
        Buffet-onset angle of attack at each of them, rad.
    heavy_delta : float
        Heavy-buffet margin: angle of attack beyond onset where severity reaches 1, rad.
    """

    mach: np.ndarray
    onset_alpha: np.ndarray
    heavy_delta: float

    def severity(self, angle_of_attack: float, mach: float) -> float:
        """Buffet severity, dimensionless 0..1 (:func:`buffet_severity_nb`, the frame kernel's).

        ``angle_of_attack``: rad (its magnitude counts); ``mach``: Mach number, clamped to the table.
        """
        return float(buffet_severity_nb(float(angle_of_attack), float(mach), self.mach, self.onset_alpha,
                                        self.heavy_delta))


class BuffetModel:
    """Buffet servo command: narrow-band random acceleration scaled by the buffet severity.

    A white-noise sequence (seeded, so runs repeat) through a band-pass resonator at the
    airframe's buffet frequency and a fourth-order 20 Hz Butterworth low-pass (the servo's
    bandwidth; under 3 % of the power is left above 20 Hz, 0.5 % above 25 Hz) is scaled
    so that full severity has RMS ``max_accel / peak_factor``, then clipped to +-``max_accel``:
    the command never leaves +-1 g and carries nothing the servo cannot follow.

    Parameters
    ----------
    dt : float
        Frame time, s (at most 1/40 s, so 20 Hz is below the Nyquist frequency).
    seed : int
        Seed of the noise (dimensionless).
    config : dict, optional
        Contents of ``data/buffet.toml`` (that file by default).
    """

    def __init__(self, dt: float, seed: int = 0, config: dict | None = None):
        cfg = config if config is not None else buffet_file().model_dump()
        try:
            servo, bnd, spec = cfg["servo"], cfg["boundary"], cfg["spectrum"]
            self.max_accel = float(servo["max_accel_g"]) * G0
            self.max_frequency = float(servo["max_frequency_hz"])
            self.boundary = BuffetBoundary(np.asarray(bnd["mach"], float),
                                           np.asarray(bnd["onset_alpha_deg"], float) * DEG,
                                           float(bnd["heavy_delta_deg"]) * DEG)
            f0, zeta, self.peak_factor = (float(spec["centre_frequency_hz"]), float(spec["damping_ratio"]),
                                          float(spec["peak_factor"]))
        except KeyError as exc:
            raise DualdomeInputError(f"config: buffet configuration lacks {exc}") from None
        self.dt = require_positive("dt", dt)
        if 1.0 / (2.0 * self.dt) <= self.max_frequency:
            raise DualdomeInputError(f"dt: must be < {1 / (2 * self.max_frequency):g} s so that "
                                     f"{self.max_frequency:g} Hz is below Nyquist, got {dt:g}")
        if np.any(np.diff(self.boundary.mach) <= 0) or self.boundary.mach.shape != self.boundary.onset_alpha.shape:
            raise DualdomeInputError("config: boundary mach must increase and match onset_alpha_deg")
        self.centre_frequency = require_positive("centre_frequency_hz", f0)
        if self.centre_frequency >= self.max_frequency:
            raise DualdomeInputError("centre_frequency_hz: must be below the servo's max_frequency_hz")
        # The filter as biquad sections in series (public: the cockpit's frame kernel runs it):
        # coefficients (n, 3) and states (n, 2), and the gain giving unit RMS for unit noise.
        self.filter_b, self.filter_a = _buffet_filter(self.centre_frequency,
                                                      require_positive("damping_ratio", zeta),
                                                      self.max_frequency, self.dt)
        self.filter_gain = 1.0 / _unit_noise_gain(self.filter_b, self.filter_a)
        self._rng = np.random.default_rng(seed)
        self.filter_state = np.zeros((self.filter_b.shape[0], 2))
        self._noise: list[float] = []
        self._noise_next = 0
        self.severity = 0.0

    def step(self, angle_of_attack: float, mach: float) -> float:
        """Advance one frame; return the buffet acceleration command (m/s^2, within +-max_accel).

        ``angle_of_attack``: rad; ``mach``: Mach number. Through :func:`buffet_severity_nb` and
        :func:`buffet_sample_nb`, the frame kernel's.
        """
        self.severity = self.boundary.severity(angle_of_attack, mach)
        return float(buffet_sample_nb(self.next_noise(), self.severity, self.max_accel, self.peak_factor,
                                      self.filter_gain, self.filter_b, self.filter_a, self.filter_state))

    def next_noise(self) -> float:
        """The next unit white-noise sample of the seeded sequence.

        Drawn from the generator in blocks (one numpy call per block instead of per frame);
        a block gives the same numbers, in the same order, as one draw after another.
        """
        i = self._noise_next
        if i == len(self._noise):
            self._noise = self._rng.standard_normal(_NOISE_BLOCK).tolist()
            i = 0
        self._noise_next = i + 1
        return self._noise[i]

    def unread_noise(self) -> None:
        """Put back the sample :meth:`next_noise` gave last (a frame that was refused)."""
        self._noise_next -= 1


_NOISE_BLOCK = 256     # noise samples drawn at a time


# ----------------------------------------------------------------------------
# g suit
# ----------------------------------------------------------------------------


@njit(cache=True)
def gsuit_pressure_nb(load_factor: float, onset_g: float, slope_pa_per_g: float, max_pa: float) -> float:
    """Suit pressure command, Pa (gauge): ``clip(slope_pa_per_g (load_factor - onset_g), 0, max_pa)``.

    ``load_factor``: normal load factor, g; ``onset_g``: the valve's onset, g; ``slope_pa_per_g``:
    Pa per g beyond onset; ``max_pa``: the relief pressure, Pa.
    """
    p = slope_pa_per_g * (load_factor - onset_g)
    return 0.0 if p <= 0.0 else min(p, max_pa)


@dataclass
class GSuitValve:
    """Anti-g valve schedule: suit pressure (Pa, gauge) from normal load factor (g).

    ``p = clip(slope (n - onset), 0, p_max)``; defaults from ``data/gsuit.toml`` (1.5 g onset,
    1.5 psi/g, 10 psi maximum, NAVEDTRA 14020).

    Attributes
    ----------
    onset_g : float
        Load factor where the valve opens, g.
    slope_pa_per_g : float
        Pressure per g beyond onset, Pa/g.
    max_pa : float
        Relief pressure, Pa (gauge).
    """

    onset_g: float
    slope_pa_per_g: float
    max_pa: float

    @classmethod
    def from_toml(cls, config: dict | None = None) -> "GSuitValve":
        """The valve of ``config``, the contents of ``data/gsuit.toml`` (that file by default;
        psi there, Pa here)."""
        cfg = config if config is not None else gsuit_file().model_dump()
        try:
            s = cfg["schedule"]
            return cls(float(s["onset_g"]), float(s["slope_psi_per_g"]) * PSI, float(s["max_psi"]) * PSI)
        except KeyError as exc:
            raise DualdomeInputError(f"config: g-suit schedule lacks {exc}") from None

    def pressure(self, load_factor_normal: float) -> float:
        """Suit pressure command, Pa (gauge), for ``load_factor_normal`` (normal load factor, g).

        Through :func:`gsuit_pressure_nb`, the frame kernel's.
        """
        if not math.isfinite(load_factor_normal):
            raise DualdomeInputError(f"load_factor_normal: must be finite, got {load_factor_normal!r}")
        return float(gsuit_pressure_nb(float(load_factor_normal), self.onset_g, self.slope_pa_per_g, self.max_pa))


# ----------------------------------------------------------------------------
# Control loading
# ----------------------------------------------------------------------------

AXES = ("pitch", "roll", "yaw")        # the loaded controls: stick fore-aft, stick sideways, pedals
PSF = POUND_FORCE / FOOT ** 2          # Pa per lbf/ft^2


@njit(cache=True)
def dynamic_pressure_nb(mach: float, altitude: float) -> float:
    """Dynamic pressure ``0.5 gamma p M^2``, Pa, from the Mach number ``mach`` (dimensionless) and the
    standard-atmosphere static pressure at ``altitude`` (m above mean sea level, clamped to
    [-1000, 32000] m as the airspeed indicator's)."""
    static = atmosphere_nb(min(max(altitude, _ALTITUDE_MIN), _ALTITUDE_MAX))[1]
    return 0.5 * GAMMA_AIR * static * mach * mach


@njit(cache=True)
def feel_gradient_nb(dynamic_pressure: float, feel: np.ndarray, axis: int) -> float:
    """Force gradient, N/m, of one control at the dynamic pressure ``dynamic_pressure`` (Pa) in the
    schedule ``feel`` ((n, 4): q Pa increasing, then the pitch, roll and yaw gradients, N/m): linear
    between rows, the end rows held beyond. ``axis``: the control's index, 0 pitch, 1 roll, 2 yaw."""
    n = feel.shape[0]
    j = 0
    while j < n - 2 and dynamic_pressure > feel[j + 1, 0]:
        j += 1
    w = (dynamic_pressure - feel[j, 0]) / (feel[j + 1, 0] - feel[j, 0])
    w = 0.0 if w < 0.0 else 1.0 if w > 1.0 else w
    return feel[j, 1 + axis] + w * (feel[j + 1, 1 + axis] - feel[j, 1 + axis])


@njit(cache=True)
def stick_force_nb(deflection: np.ndarray, dynamic_pressure: float, feel: np.ndarray, breakout: np.ndarray,
                   travel: np.ndarray, out: np.ndarray) -> None:
    """Control-loader forces into ``out`` (3,), N: ``breakout sign(x) + gradient(q) x travel`` per axis.

    ``deflection``: (3,) pitch, roll, yaw deflections, dimensionless fractions of full travel (JSBSim's signs);
    ``dynamic_pressure``: q, Pa; ``feel``: (n, 4) schedule rows (q Pa, then the pitch, roll and yaw
    gradients, N/m), q increasing, linear between rows and held beyond the ends; ``breakout``: (3,) N;
    ``travel``: (3,) full travel, m.
    """
    for i in range(3):
        x = deflection[i]
        gradient = feel_gradient_nb(dynamic_pressure, feel, i)
        side = 1.0 if x > 0.0 else -1.0 if x < 0.0 else 0.0
        out[i] = breakout[i] * side + gradient * x * travel[i]


@dataclass
class ControlLoader:
    """The cockpit's programmable three-axis control loading system (paper Sec. 2.2).

    Per axis (pitch stick, roll stick, pedals) the force the pilot must apply to hold a deflection
    ``x`` (fraction of full travel, positive as the vehicle's ``controls``: stick forward, stick right,
    left pedal), N: ``F = breakout sign(x) + gradient(q) x travel``; the loader pushes back with ``-F``.

    Attributes
    ----------
    feel : ndarray (n, 4)
        Feel schedule: dynamic pressure (Pa, increasing), then the pitch, roll and yaw force
        gradients there, N/m; linear between rows, the end rows held beyond.
    breakout : ndarray (3,)
        Breakout forces, N.
    travel : ndarray (3,)
        Full travel of each control from neutral, m.
    """

    feel: np.ndarray
    breakout: np.ndarray
    travel: np.ndarray

    def __post_init__(self):
        self.feel = np.ascontiguousarray(self.feel, dtype=float)
        self.breakout = np.ascontiguousarray(self.breakout, dtype=float)
        self.travel = np.ascontiguousarray(self.travel, dtype=float)
        if self.feel.ndim != 2 or self.feel.shape[1] != 4 or self.feel.shape[0] < 2:
            raise DualdomeInputError(f"feel: must be rows of (dynamic pressure, 3 gradients), at least 2, "
                                     f"got shape {self.feel.shape}")
        if not np.all(np.isfinite(self.feel)) or np.any(self.feel < 0.0) or np.any(np.diff(self.feel[:, 0]) <= 0.0):
            raise DualdomeInputError("feel: dynamic pressures must increase from >= 0 and gradients be >= 0, finite")
        for name in ("breakout", "travel"):
            v = getattr(self, name)
            if v.shape != (3,) or not np.all(np.isfinite(v)) or np.any(v < 0.0):
                raise DualdomeInputError(f"{name}: must be 3 finite values >= 0, got {v!r}")

    @classmethod
    def from_file(cls, config=None) -> "ControlLoader":
        """The loader of ``config``, a :class:`~dualdome.data_files.ControlLoadingFile` (the packaged
        ``data/control_loading.toml`` by default; lbf, in and lbf/ft^2 there, SI here)."""
        cfg = config if config is not None else control_loading_file()
        g = cfg.gradient
        feel = np.column_stack([np.asarray(g.dynamic_pressure_psf) * PSF] +
                               [np.asarray(getattr(g, f"{a}_lbf_per_in")) * (POUND_FORCE / INCH) for a in AXES])
        breakout = np.array([getattr(cfg.breakout, f"{a}_lbf") for a in AXES]) * POUND_FORCE
        travel = np.array([getattr(cfg.travel, f"{a}_in") for a in AXES]) * INCH
        return cls(feel, breakout, travel)

    def gradient(self, dynamic_pressure: float) -> np.ndarray:
        """Force gradients (pitch, roll, yaw), N/m, at the dynamic pressure ``dynamic_pressure`` (Pa, >= 0)."""
        q = self._q(dynamic_pressure)
        return np.array([feel_gradient_nb(q, self.feel, i) for i in range(3)])

    def force(self, deflection, dynamic_pressure: float) -> np.ndarray:
        """Forces (pitch, roll, yaw), N, for ``deflection`` (3 fractions of full travel in [-1, 1]) at
        the dynamic pressure ``dynamic_pressure`` (Pa, >= 0): through :func:`stick_force_nb`, the frame
        kernel's."""
        x = np.ascontiguousarray(deflection, dtype=float)
        if x.shape != (3,) or not np.all(np.isfinite(x)) or np.any(np.abs(x) > 1.0):
            raise DualdomeInputError(f"deflection: must be 3 finite fractions of full travel in [-1, 1], got {deflection!r}")
        out = np.empty(3)
        stick_force_nb(x, self._q(dynamic_pressure), self.feel, self.breakout, self.travel, out)
        return out

    @staticmethod
    def _q(dynamic_pressure) -> float:
        q = float(dynamic_pressure)
        if not (math.isfinite(q) and q >= 0.0):
            raise DualdomeInputError(f"dynamic_pressure: must be finite and >= 0 Pa, got {dynamic_pressure!r}")
        return q


# ----------------------------------------------------------------------------
# One cockpit
# ----------------------------------------------------------------------------


@dataclass
class CockpitCommands:
    """What one frame sends to a cockpit: instrument readings and servo commands.

    Attributes
    ----------
    t : float
        Simulation time of the frame, s.
    instruments : FlightInstruments
        The flight instruments' readings.
    attitude_indicator : ndarray
        (3,) gimbal angles (roll, pitch, azimuth), rad, continuous.
    g_meter_max, g_meter_min : float
        The g meter's memory pointers, g.
    buffet_severity : float
        0..1 (dimensionless).
    buffet_accel : float
        Buffet servo acceleration command, m/s^2, within +-1 g.
    gsuit_pressure : float
        g-suit pressure command, Pa (gauge).
    stick_force : ndarray
        (3,) control-loader forces (pitch, roll, yaw), N (:class:`ControlLoader`).
    """

    t: float
    instruments: FlightInstruments
    attitude_indicator: np.ndarray
    g_meter_max: float
    g_meter_min: float
    buffet_severity: float
    buffet_accel: float
    gsuit_pressure: float
    stick_force: np.ndarray = field(default_factory=lambda: np.zeros(3))


# What cockpit_frame_nb fills: one frame of every cockpit drive. The paths are the station's
# log channels.
COCKPIT = Record("cockpit_commands", [
    Field("attitude_indicator", (3,), "rad", "gimbal", "attitude-indicator gimbal angles (continuous)",
          ("roll", "pitch", "azimuth"), path="cockpit/attitude_indicator", logged=True),
    Field("calibrated_airspeed", (), "m/s", "", "airspeed indicator: calibrated airspeed",
          path="cockpit/calibrated_airspeed", logged=True),
    Field("heading", (), "rad", "NED", "heading indicator, [0, 2 pi)", path="cockpit/heading", logged=True),
    Field("g_meter", (3,), "g", "", "g meter: reading, minimum, maximum so far", ("reading", "min", "max"),
          path="cockpit/g_meter", logged=True),
    Field("buffet", (2,), "1", "", "buffet severity (0..1) and buffet servo acceleration command (m/s^2, "
          "within +-1 g)", ("severity", "accel_m_s2"), path="cockpit/buffet", logged=True),
    Field("gsuit_pressure", (), "Pa", "", "g-suit pressure command (gauge)", path="cockpit/gsuit_pressure",
          logged=True),
    Field("stick_force", (3,), "N", "", "control loader: force to hold the stick and pedals where the pilot "
          "has them, + toward + vehicle/controls (stick forward, right, left pedal)", AXES,
          path="cockpit/stick_force", logged=True),
    # A float (0.0, 1.0, 2.0): Python reads it as a word, the cheapest read.
    Field("status", (), "1", "", "0 ok, 1 non-finite quaternion, 2 non-finite load factor"),
])

_AI = COCKPIT.words_of("attitude_indicator")
# Single words as ints (an int index is the cheapest read from Python).
_G_MIN, _G_MAX = COCKPIT.words_of("g_meter").start + 1, COCKPIT.words_of("g_meter").start + 2
_SEVERITY = COCKPIT.words_of("buffet").start
_STATUS = COCKPIT.words_of("status").start

# What cockpit_frame_nb reads of the aircraft and of the drives' memory, each frame.
COCKPIT_INPUTS = Record("cockpit_inputs", [
    Field("mach", (), "1", "", "Mach number"),
    Field("altitude", (), "m", "MSL", "height above mean sea level"),
    Field("load_factor", (), "g", "body", "normal load factor"),
    Field("angle_of_attack", (), "rad", "body", "angle of attack"),
    Field("noise", (), "1", "", "this frame's unit white-noise sample of the buffet"),
    Field("g_min", (), "g", "", "g-meter minimum before this frame"),
    Field("g_max", (), "g", "", "g-meter maximum before this frame"),
    Field("controls", (3,), "1", "", "stick and pedal deflections (elevator, aileron, rudder), fractions of "
          "full travel", ("elevator", "aileron", "rudder")),
])

# The buffet and g-suit constants of cockpit_frame_nb.
COCKPIT_PARAMS = Record("cockpit_params", [
    Field("heavy_delta", (), "rad", "", "heavy-buffet margin beyond onset"),
    Field("filter_gain", (), "1", "", "unit-noise gain of the buffet filter"),
    Field("buffet_limit", (), "m/s^2", "", "buffet acceleration limit"),
    Field("gsuit_onset", (), "g", "", "g-suit onset"),
    Field("gsuit_slope", (), "Pa/g", "", "g-suit pressure slope"),
    Field("gsuit_max", (), "Pa", "", "g-suit maximum pressure"),
    Field("peak_factor", (), "1", "", "buffet peak / RMS"),
    Field("breakout", (3,), "N", "", "control loader breakout forces (pitch, roll, yaw)"),
    Field("travel", (3,), "m", "", "full travel of the stick and pedals (pitch, roll, yaw)"),
])


# Globals, for the kernel.
COCKPIT_DTYPE, COCKPIT_INPUTS_DTYPE, COCKPIT_PARAMS_DTYPE = COCKPIT.dtype, COCKPIT_INPUTS.dtype, COCKPIT_PARAMS.dtype


@njit(cache=True)
def cockpit_frame_nb(q: np.ndarray, cockpit_inputs, ai_prev: np.ndarray, has_ai_prev: bool,
                     boundary_mach: np.ndarray, boundary_alpha: np.ndarray, buffet_b: np.ndarray,
                     buffet_a: np.ndarray, buffet_z: np.ndarray, feel: np.ndarray, cockpit_params, words) -> None:
    """One frame of every cockpit drive into ``words``, the float64 words of a :data:`COCKPIT`
    record (viewed as it here); ``buffet_z`` is advanced.

    Each drive through the kernel its class calls (:func:`airspeed_indicator_nb`,
    :func:`heading_indicator_nb`, :func:`g_meter_nb`, :func:`attitude_indicator_nb`,
    :func:`buffet_severity_nb`, :func:`buffet_sample_nb`, :func:`gsuit_pressure_nb`,
    :func:`dynamic_pressure_nb`, :func:`stick_force_nb`), so each formula is written once. On a
    non-finite quaternion or load factor it sets ``status`` and stops (state untouched).

    Parameters
    ----------
    q : ndarray
        (4,) float64 attitude quaternion, body from NED, scalar first (dimensionless).
    cockpit_inputs, cockpit_params : ndarray
        The float64 words of a :data:`COCKPIT_INPUTS` and a :data:`COCKPIT_PARAMS` record (their
        units are the records' fields'; plain arrays cost numba's dispatch least).
    ai_prev : ndarray
        (3,) float64, rad: the attitude indicator's last gimbal angles.
    has_ai_prev : bool
        Whether ``ai_prev`` holds a last frame.
    boundary_mach, boundary_alpha : ndarray
        The buffet-onset table: Mach numbers (dimensionless, increasing) and onset angles of
        attack, rad.
    buffet_b, buffet_a : ndarray
        (n, 3) biquad coefficients of the buffet filter (dimensionless).
    buffet_z : ndarray
        (n, 2) buffet filter states, in units of the unit noise (dimensionless); advanced.
    feel : ndarray
        (n, 4) control-loader feel schedule: dynamic pressure (Pa), pitch, roll, yaw gradients (N/m).
    words : ndarray
        The float64 words of a :data:`COCKPIT` record (units its fields'), written.
    """
    inputs = cockpit_inputs.view(COCKPIT_INPUTS_DTYPE)[0]
    params = cockpit_params.view(COCKPIT_PARAMS_DTYPE)[0]
    out = words.view(COCKPIT_DTYPE)[0]
    n_z = inputs.load_factor
    for i in range(4):
        if not math.isfinite(q[i]):
            out.status = 1.0
            return
    if not math.isfinite(n_z):
        out.status = 2.0
        return
    out.status = 0.0
    # Each drive through the kernel its class calls.
    out.calibrated_airspeed = airspeed_indicator_nb(inputs.mach, inputs.altitude)
    out.heading = heading_indicator_nb(q)
    g_meter_nb(n_z, inputs.g_min, inputs.g_max, out.g_meter)
    attitude_indicator_nb(q, ai_prev, has_ai_prev, out.attitude_indicator)
    sev = buffet_severity_nb(inputs.angle_of_attack, inputs.mach, boundary_mach, boundary_alpha,
                             params.heavy_delta)
    out.buffet[0] = sev
    out.buffet[1] = buffet_sample_nb(inputs.noise, sev, params.buffet_limit, params.peak_factor,
                                     params.filter_gain, buffet_b, buffet_a, buffet_z)
    out.gsuit_pressure = gsuit_pressure_nb(n_z, params.gsuit_onset, params.gsuit_slope, params.gsuit_max)
    stick_force_nb(inputs.controls, dynamic_pressure_nb(inputs.mach, inputs.altitude), feel, params.breakout,
                   params.travel, out.stick_force)


@dataclass
class CockpitDrives:
    """All cockpit drives of one station, stepped once a frame with the aircraft's state.

    Attributes
    ----------
    dt : float
        Frame time, s.
    seed : int
        Seed of the buffet noise (dimensionless; used when ``buffet`` is not given).
    buffet : BuffetModel, optional
        The buffet model (``BuffetModel(dt, seed)`` by default).
    gsuit : GSuitValve, optional
        The anti-g valve (``GSuitValve.from_toml()`` by default).
    control_loader : ControlLoader, optional
        The stick and pedal feel (``ControlLoader.from_file()`` by default).
    attitude_indicator : AttitudeIndicator
        The attitude indicator and its last gimbal angles.
    g_meter : GMeter
        The g meter and its memory pointers.
    """

    dt: float
    seed: int = 0
    buffet: BuffetModel | None = None
    gsuit: GSuitValve | None = None
    control_loader: ControlLoader | None = None
    attitude_indicator: AttitudeIndicator = field(default_factory=AttitudeIndicator)
    g_meter: GMeter = field(default_factory=GMeter)

    def __post_init__(self):
        if self.buffet is None:
            self.buffet = BuffetModel(self.dt, self.seed)
        if self.gsuit is None:
            self.gsuit = GSuitValve.from_toml()
        if self.control_loader is None:
            self.control_loader = ControlLoader.from_file()
        self._inputs = COCKPIT_INPUTS.empty()
        self._input_words = self._inputs.view(np.float64)   # the record's fields, one word each, in order
        self._consts_of = None

    def step(self, state) -> CockpitCommands:
        """Commands for the aircraft ``state`` (a VehicleState, SI) at this frame."""
        out = self.step_array(state)[0]
        inst = FlightInstruments(
            calibrated_airspeed=float(out["calibrated_airspeed"]), true_airspeed=state.true_airspeed,
            mach=state.mach, altitude=state.altitude, rate_of_climb=state.rate_of_climb,
            heading=float(out["heading"]), load_factor=state.load_factor_normal,
            angle_of_attack=state.angle_of_attack)
        return CockpitCommands(
            t=state.t, instruments=inst, attitude_indicator=out["attitude_indicator"].copy(),
            g_meter_max=self.g_meter.maximum, g_meter_min=self.g_meter.minimum,
            buffet_accel=float(out["buffet"][1]), buffet_severity=float(out["buffet"][0]),
            gsuit_pressure=float(out["gsuit_pressure"]), stick_force=out["stick_force"].copy())

    def step_array(self, state) -> np.ndarray:
        """As :meth:`step`, for the aircraft ``state`` (a VehicleState, SI), as a :data:`COCKPIT`
        record array (one element).

        Moves the same state as :meth:`step` (attitude indicator, g meter, buffet filter and noise).
        """
        return self.step_words(state).view(COCKPIT.dtype)

    def step_words(self, state) -> np.ndarray:
        """As :meth:`step_array`, for the aircraft ``state`` (a VehicleState, SI), as the record's
        float64 words: the simulator's per-frame path."""
        buffet, gm, ai = self.buffet, self.g_meter, self.attitude_indicator
        q = state.quat_body_from_ned
        if not isinstance(q, np.ndarray) or q.dtype != np.float64 or not q.flags.c_contiguous:
            q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (4,):
            raise DualdomeInputError(f"quat_body_from_ned: must be 4 finite numbers, got {q!r}")
        # One float64 word per input, in COCKPIT_INPUTS' order (a plain array write is the
        # cheapest from Python).
        words = self._input_words
        words[0] = state.mach
        words[1] = state.altitude
        words[2] = state.load_factor_normal
        words[3] = state.angle_of_attack
        words[4] = buffet.next_noise()
        words[5] = gm.minimum
        words[6] = gm.maximum
        controls = state.controls
        words[7] = controls[0]
        words[8] = controls[1]
        words[9] = controls[2]
        prev = ai.angles
        words = np.empty(COCKPIT.words)
        cockpit_frame_nb(q, self._input_words, _NO_PREV if prev is None else prev, prev is not None,
                         buffet.boundary.mach, buffet.boundary.onset_alpha, buffet.filter_b, buffet.filter_a,
                         buffet.filter_state, self.control_loader.feel, self._consts(), words)
        status = words[_STATUS]
        if status != 0.0:
            buffet.unread_noise()
            if status == 1.0:
                raise DualdomeInputError(f"quat_body_from_ned: must be 4 finite numbers, got {q!r}")
            raise DualdomeInputError(f"load_factor_normal: must be finite, got {state.load_factor_normal!r}")
        # The drives' memory, from the record's words (cheaper than its fields from Python).
        ai.angles = words[_AI].copy()
        gm.reading = float(state.load_factor_normal)
        gm.minimum = float(words[_G_MIN])
        gm.maximum = float(words[_G_MAX])
        buffet.severity = float(words[_SEVERITY])
        return words

    def _consts(self) -> np.ndarray:
        """Buffet and g-suit constants of ``cockpit_frame_nb`` (the words of a :data:`COCKPIT_PARAMS` record).

        Rebuilt when ``buffet``, ``gsuit`` or ``control_loader`` is replaced by another object; built
        from the values they hold then (their data are set at construction).
        """
        b, g, c = self.buffet, self.gsuit, self.control_loader
        of = self._consts_of
        if of is None or of[0] is not b or of[1] is not g or of[2] is not c:
            self._consts_of = (b, g, c)
            record = COCKPIT_PARAMS.new()
            for name, value in (("heavy_delta", b.boundary.heavy_delta), ("filter_gain", b.filter_gain),
                                ("buffet_limit", b.max_accel), ("gsuit_onset", g.onset_g),
                                ("gsuit_slope", g.slope_pa_per_g), ("gsuit_max", g.max_pa),
                                ("peak_factor", b.peak_factor), ("breakout", c.breakout),
                                ("travel", c.travel)):
                record[0][name] = value
            self._consts_words = record.view(np.float64)
        return self._consts_words


__all__ = ["AttitudeIndicator", "BuffetBoundary", "BuffetModel", "CockpitCommands", "CockpitDrives",
           "COCKPIT", "COCKPIT_INPUTS", "COCKPIT_PARAMS", "ControlLoader", "dynamic_pressure_nb", "feel_gradient_nb", "stick_force_nb",
           "FlightInstruments", "GMeter", "GSuitValve", "airspeed_indicator_nb", "attitude_indicator_nb",
           "buffet_sample_nb", "buffet_severity_nb", "calibrated_airspeed_nb", "cockpit_frame_nb",
           "flight_instruments", "g_meter_nb", "gsuit_pressure_nb", "heading_indicator_nb", "impact_pressure_nb"]
