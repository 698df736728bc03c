"""Relative geometry of the two aircraft, and the paper's Table 1 envelope check.

For each station (the pilot of one aircraft, "own") the central computer needs where the other
aircraft ("target") appears and how it is oriented: the line of sight (LOS) from the pilot's
eye to the target's centre of gravity, its range and range rate, how fast it turns, the
classical air-combat angles, and the target's attitude relative to the LOS — what the target
model in front of the TV camera must show.

Frames and definitions
----------------------
Positions and velocities are the aircraft's ECEF states (WGS-84, :mod:`dualdome.vehicle.earth`):
``p`` the CG's ECEF position, ``v`` its velocity relative to the Earth in ECEF components.
"NED" below is the *own* aircraft's local NED at its geodetic position (the paper's flat-Earth
"inertial" frame is this local-level frame; it turns relative to the Earth at the transport
rate). ``C = dcm_body_from_ned`` of each aircraft relative to its own local NED, and
``L = dcm_ned_from_ecef`` at each aircraft's geodetic latitude and longitude (recovered from its
ECEF position). Nothing here uses the flat scenario mapping ``position_ned``.

* ``r = L_own (p_target - p_own - L_own^T C_own^T eye_body)``: target CG minus own eye, own NED
  components, m; ``range = |r|``; ``los_ned = r / range``, ``los_body = C_own los_ned``.
* Eye velocity ``v_eye = v_own + L_own^T (C_own^T (omega_own x eye_body) + omega_ne x eye_ned)``
  (``omega_own`` is relative to the own NED, which turns at the transport rate ``omega_ne``
  relative to the Earth, :func:`dualdome.vehicle.earth.transport_rate_ned_nb`); relative velocity
  ``v_rel = L_own (v_target - v_eye)`` (own NED components of the velocity relative to the
  Earth); ``range_rate = los . v_rel`` (m/s, negative when closing): exactly d(range)/dt (the
  Earth's rotation does not change distances).
* ``los_rate_ned``: angular velocity of the LOS direction relative to the own local NED, NED
  components, rad/s: ``r x v_rel / range^2`` (the rate relative to the Earth) less the part of
  ``omega_ne`` normal to the LOS. ``los_rate_body``: angular velocity of the LOS direction relative to the own
  body, body components (what a body-mounted target mirror must follow); ``u x du/dt`` with
  ``u = los_body``, the own body rates taken relative to the local NED.
* ``azimuth = atan2(l_y, l_x)``, ``elevation = atan2(-l_z, hypot(l_x, l_y))`` of ``los_body``
  (elevation positive above the body x-y plane), and their time derivatives.
* Antenna train angle ATA: angle between the own body x axis and the LOS, [0, pi].
  Aspect angle AA: angle between the target's body x axis and the LOS from own to target
  (both in own NED components),
  [0, pi]: 0 when own is dead astern of the target (looking at its tail), pi head-on.
  (Body axes, not velocity vectors: the display shows the airframe.)
* LOS frame: from the own body axes, rotate by ``azimuth`` about z, then by ``elevation``
  about the new y: ``dcm_los_from_body = dcm_y(elevation) @ dcm_z(azimuth)``. Its x axis is
  the LOS, its y axis lies in the own body x-y plane (to the right of the LOS), its z axis
  completes the triad (towards the own "floor"). A camera looking along the LOS with its
  "down" in the own body's plane of symmetry sees the target with attitude
  ``dcm_target_from_los = C_target L_target L_own^T C_own^T dcm_los_from_body^T``
  (``quat_target_from_los``): the target's local NED is turned from the own one by the angle
  the separation subtends at the Earth's centre.
  Straight above or below (``hypot(l_x, l_y) < 1e-12 range``) the azimuth is set to 0.

Table 1 envelope
----------------
:class:`EnvelopeMonitor` checks every frame the quantities of the paper's Table 1 ("Maximum
vehicle performance") and records each exceedance as an interval with its worst value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .errors import DualdomeInputError
from .frames import (cross3, dcm_from_quat, dcm_y, dcm_z, mat_mul3, mat_mul_t3, mat_t_vec3, mat_vec3,
                     quat_from_dcm)
from .paper_tables import TABLE1_LIMITS
from .records import Field, Record
from .vehicle.earth import dcm_ned_from_sincos_nb, geodetic_sincos_from_ecef_nb, transport_rate_ned_nb

XYZ = ("x", "y", "z")

# What relative_geometry_nb fills: the relative geometry of one station's frame (module docstring).
# Logged fields keep the station's channel paths under "geometry/".
GEOMETRY = Record("relative_geometry", [
    Field("los_body", (3,), "1", "body", "unit line of sight from the eye to the other aircraft", XYZ,
          path="geometry/los_body", logged=True),
    Field("los_ned", (3,), "1", "NED", "unit line of sight, own local NED", XYZ, path="geometry/los_ned"),
    Field("range", (), "m", "", "range from the eye to the other aircraft's CG", path="geometry/range",
          logged=True),
    Field("range_rate", (), "m/s", "", "range rate (negative closing)", path="geometry/range_rate",
          logged=True),
    Field("los_rate_ned", (3,), "rad/s", "NED", "LOS angular velocity relative to the own local NED", XYZ,
          path="geometry/los_rate_ned"),
    Field("los_rate_body", (3,), "rad/s", "body", "LOS angular velocity relative to the own body", XYZ,
          path="geometry/los_rate_body"),
    Field("azimuth", (), "rad", "body", "LOS azimuth in own body axes (right positive)", path="geometry/azimuth"),
    Field("elevation", (), "rad", "body", "LOS elevation in own body axes (up positive)",
          path="geometry/elevation"),
    Field("azimuth_rate", (), "rad/s", "body", "d(azimuth)/dt", path="geometry/azimuth_rate"),
    Field("elevation_rate", (), "rad/s", "body", "d(elevation)/dt", path="geometry/elevation_rate"),
    Field("aspect_ata", (2,), "rad", "", "aspect and antenna train angles", ("aspect", "antenna_train"),
          path="geometry/aspect_ata", logged=True),
    Field("quat_target_from_los", (4,), "1", "LOS->target", "target attitude relative to the LOS frame "
          "(passive, scalar first)", ("w", "x", "y", "z"), path="geometry/quat_target_from_los"),
    Field("relative_position_ned", (3,), "m", "NED", "target CG minus own eye, own local NED", XYZ,
          path="geometry/relative_position_ned"),
    Field("relative_velocity_ned", (3,), "m/s", "NED", "target velocity relative to the own eye, own local NED",
          XYZ, path="geometry/relative_velocity_ned"),
])


@njit(cache=True)
def _los_dcm(az: float, el: float) -> np.ndarray:
    """dcm_los_from_body = dcm_y(el) @ dcm_z(az), written out."""
    ca, sa, ce, se = math.cos(az), math.sin(az), math.cos(el), math.sin(el)
    out = np.empty((3, 3))
    out[0, 0] = ce * ca
    out[0, 1] = ce * sa
    out[0, 2] = -se
    out[1, 0] = -sa
    out[1, 1] = ca
    out[1, 2] = 0.0
    out[2, 0] = se * ca
    out[2, 1] = se * sa
    out[2, 2] = ce
    return out


@njit(cache=True)
def _finite3(v: np.ndarray) -> bool:
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


@njit(cache=True)
def relative_geometry_nb(own_pos: np.ndarray, own_vel: np.ndarray, own_q: np.ndarray,
                         own_omega: np.ndarray, own_eye: np.ndarray, tgt_pos: np.ndarray,
                         tgt_vel: np.ndarray, tgt_q: np.ndarray, geometry) -> bool:
    """Relative geometry of a target seen from the own pilot's eye, into the record ``geometry[0]``.

    Parameters
    ----------
    own_pos, tgt_pos : ndarray
        ECEF position of the own and of the target CG (WGS-84), m, shape (3,).
    own_vel, tgt_vel : ndarray
        Velocity of each CG relative to the Earth, ECEF components, m/s, shape (3,).
    own_q, tgt_q : ndarray
        Attitude of each aircraft, the scalar-first quaternion of ``dcm_body_from_ned`` (passive,
        each relative to its own local NED), shape (4,).
    own_omega : ndarray
        Own body rates relative to the own local NED, body components, rad/s, shape (3,).
    own_eye : ndarray
        Own pilot's eye point from the own CG, body components, m, shape (3,).
    geometry : ndarray
        A one-element :data:`GEOMETRY` record array, or of any record holding its fields (the
        station's frame does); every field is written (SI, frames as the record's fields say).

    Returns
    -------
    bool
        True if every value is finite and the range is not 0 (there is a line of sight).
    """
    c_own = dcm_from_quat(own_q)
    sl, cl, so, co, h_o = geodetic_sincos_from_ecef_nb(own_pos)
    l_own = dcm_ned_from_sincos_nb(sl, cl, so, co)
    st, ct, sot, cot, _ = geodetic_sincos_from_ecef_nb(tgt_pos)
    # Target attitude relative to the own NED: C_target L_target L_own^T.
    c_tgt = mat_mul_t3(mat_mul3(dcm_from_quat(tgt_q), dcm_ned_from_sincos_nb(st, ct, sot, cot)), l_own)
    w_ne = transport_rate_ned_nb(math.atan2(sl, cl), h_o, mat_vec3(l_own, own_vel))
    eye_ned = mat_t_vec3(c_own, own_eye)
    # Eye velocity relative to the Earth: the body turns at omega (relative to NED) plus w_ne.
    eye_vel = mat_t_vec3(c_own, cross3(own_omega, own_eye)) + cross3(w_ne, eye_ned)
    # Differences in ECEF (the large coordinates cancel there), then into the own NED.
    r_e = np.empty(3)
    v_e = np.empty(3)
    for i in range(3):
        r_e[i] = tgt_pos[i] - own_pos[i]
        v_e[i] = tgt_vel[i] - own_vel[i]
    r = mat_vec3(l_own, r_e) - eye_ned
    v_rel = mat_vec3(l_own, v_e) - eye_vel
    rng = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    u_n = r / rng
    u_b = mat_vec3(c_own, u_n)
    rdot = u_n[0] * v_rel[0] + u_n[1] * v_rel[1] + u_n[2] * v_rel[2]
    # d(los_ned)/dt relative to the own NED: relative to the Earth less omega_ne x u.
    du_n = (v_rel - rdot * u_n) / rng - cross3(w_ne, u_n)
    w_n = cross3(u_n, du_n)
    du_b = mat_vec3(c_own, du_n) - cross3(own_omega, u_b)
    w_b = cross3(u_b, du_b)
    # Azimuth / elevation of the LOS in own body axes, and their rates.
    x, y, z = u_b[0], u_b[1], u_b[2]
    rho = math.hypot(x, y)
    if rho > 1e-12:
        az = math.atan2(y, x)
        az_rate = (x * du_b[1] - y * du_b[0]) / (rho * rho)
        el_rate = (-rho * rho * du_b[2] + z * (x * du_b[0] + y * du_b[1])) / rho
    else:
        az = 0.0
        az_rate = 0.0
        el_rate = math.hypot(du_b[0], du_b[1])
    el = math.atan2(-z, rho)
    x_tgt = c_tgt[0, :]                      # target body x axis, NED components
    cos_aa = x_tgt[0] * u_n[0] + x_tgt[1] * u_n[1] + x_tgt[2] * u_n[2]
    sin_aa = np.linalg.norm(cross3(x_tgt, u_n))
    aspect = math.atan2(sin_aa, cos_aa)
    ata = math.atan2(math.hypot(u_b[1], u_b[2]), u_b[0])
    # dcm_target_from_los = C_tgt C_own^T C_los_from_body^T = C_tgt (C_los_from_body C_own)^T,
    # C_tgt the target attitude relative to the own NED (above).
    c_los_from_ned = np.empty((3, 3))
    c_lb = _los_dcm(az, el)
    for i in range(3):
        for j in range(3):
            c_los_from_ned[i, j] = c_lb[i, 0] * c_own[0, j] + c_lb[i, 1] * c_own[1, j] + c_lb[i, 2] * c_own[2, j]
    q = quat_from_dcm(mat_mul_t3(c_tgt, c_los_from_ned))
    g = geometry[0]
    for i in range(3):
        g.los_body[i] = u_b[i]
        g.los_ned[i] = u_n[i]
        g.los_rate_ned[i] = w_n[i]
        g.los_rate_body[i] = w_b[i]
        g.relative_position_ned[i] = r[i]
        g.relative_velocity_ned[i] = v_rel[i]
    for i in range(4):
        g.quat_target_from_los[i] = q[i]
    g.range = rng
    g.range_rate = rdot
    g.azimuth = az
    g.elevation = el
    g.azimuth_rate = az_rate
    g.elevation_rate = el_rate
    g.aspect_ata[0] = aspect
    g.aspect_ata[1] = ata
    return (rng > 0.0 and _finite3(u_b) and _finite3(u_n) and math.isfinite(rng) and math.isfinite(rdot)
            and _finite3(w_n) and _finite3(w_b) and math.isfinite(az) and math.isfinite(el)
            and math.isfinite(az_rate) and math.isfinite(el_rate) and math.isfinite(aspect)
            and math.isfinite(ata) and math.isfinite(q[0]) and _finite3(q[1:]) and _finite3(r)
            and _finite3(v_rel))


@njit(cache=True)
def dcm_target_from_own_body_nb(geometry) -> np.ndarray:
    """Passive DCM own body -> target body from ``geometry``, a one-element :data:`GEOMETRY` record array.

    ``dcm_target_from_los @ dcm_los_from_body``: the target's attitude relative to the own body,
    each relative to its own local NED (what the target model must show).
    """
    g = geometry[0]
    return mat_mul3(dcm_from_quat(g.quat_target_from_los), _los_dcm(g.azimuth, g.elevation))


@njit(cache=True)
def los_dot_body_nb(geometry) -> np.ndarray:
    """d(los_body)/dt relative to the own body, body axes (1/s), from ``geometry``, a one-element
    :data:`GEOMETRY` record array.

    ``los_rate_body x los_body``: the unit LOS turns at its angular velocity (what the
    target mirror's rate commands follow).
    """
    g = geometry[0]
    w, u = g.los_rate_body, g.los_body
    out = np.empty(3)
    out[0] = w[1] * u[2] - w[2] * u[1]
    out[1] = w[2] * u[0] - w[0] * u[2]
    out[2] = w[0] * u[1] - w[1] * u[0]
    return out


@dataclass
class RelativeGeometry:
    """What one station sees of the other aircraft at time ``t`` (SI, rad; see the module docstring).

    Attributes
    ----------
    t : float
        Time, s.
    own, target : str
        Names of the viewing and the viewed aircraft.
    los_body, los_ned : ndarray (3,)
        The LOS from the own eye to the target CG, a unit vector, own body / own local NED components.
    range : float
        Distance eye -> target CG, m.
    range_rate : float
        d(range)/dt, m/s (negative closing).
    los_rate_ned : ndarray (3,)
        LOS angular velocity relative to the own local NED, NED components, rad/s.
    los_rate_body : ndarray (3,)
        LOS angular velocity relative to the own body, own body components, rad/s.
    azimuth, elevation : float
        LOS direction in own body axes, rad (azimuth right positive, elevation up positive).
    azimuth_rate, elevation_rate : float
        Their time derivatives, rad/s.
    aspect : float
        Aspect angle, rad in [0, pi] (0: own astern of the target).
    antenna_train : float
        Antenna train angle, rad in [0, pi] (0: target dead ahead).
    quat_target_from_los : ndarray (4,)
        Target attitude relative to the LOS frame: scalar-first unit quaternion, passive, LOS -> target body.
    relative_position_ned, relative_velocity_ned : ndarray (3,)
        ``r`` and ``v_rel`` (own local NED components, m and m/s; from the ECEF states).
    """

    t: float
    own: str
    target: str
    los_body: np.ndarray
    los_ned: np.ndarray
    range: float
    range_rate: float
    los_rate_ned: np.ndarray
    los_rate_body: np.ndarray
    azimuth: float
    elevation: float
    azimuth_rate: float
    elevation_rate: float
    aspect: float
    antenna_train: float
    quat_target_from_los: np.ndarray
    relative_position_ned: np.ndarray
    relative_velocity_ned: np.ndarray

    @property
    def dcm_target_from_los(self) -> np.ndarray:
        """Passive DCM LOS frame -> target body."""
        return dcm_from_quat(self.quat_target_from_los)

    @property
    def dcm_los_from_body(self) -> np.ndarray:
        """Passive DCM own body -> LOS frame."""
        return dcm_y(self.elevation) @ dcm_z(self.azimuth)


def relative_geometry_record(own, target) -> np.ndarray:
    """The :data:`GEOMETRY` record (one-element array) of ``target`` seen from the pilot of ``own``.

    What the run computes, checked: raises :class:`DualdomeInputError` if the two states are at
    different times or the target sits on the own pilot's eye (range 0: no line of sight).
    """
    if own.t != target.t and abs(own.t - target.t) > 1e-9 * max(1.0, abs(own.t)):
        raise DualdomeInputError(f"target: state at t = {target.t!r} s, own at t = {own.t!r} s; "
                                 "step both vehicles together")
    buf = GEOMETRY.empty()
    ok = relative_geometry_nb(own.position_ecef, own.velocity_ecef, own.quat_body_from_ned, own.omega_body,
                              own.eye_body, target.position_ecef, target.velocity_ecef,
                              target.quat_body_from_ned, buf)
    if not ok:
        if buf[0]["range"] == 0.0:
            raise DualdomeInputError(f"target: no line of sight from {own.name!r} to {target.name!r} "
                                     "(range 0 m)")
        raise DualdomeInputError(f"target: non-finite geometry from {own.name!r} to {target.name!r} "
                                 f"at t = {own.t!r} s: a state holds NaN or inf")
    return buf


def relative_geometry(own, target) -> RelativeGeometry:
    """Relative geometry of ``target`` seen from the pilot of ``own`` (two :class:`VehicleState`).

    Raises :class:`DualdomeInputError` if the two states are at different times or the target
    sits on the own pilot's eye (range 0: no line of sight).
    """
    g = relative_geometry_record(own, target)[0]
    return RelativeGeometry(own.t, own.name, target.name, g["los_body"], g["los_ned"], float(g["range"]),
                            float(g["range_rate"]), g["los_rate_ned"], g["los_rate_body"], float(g["azimuth"]),
                            float(g["elevation"]), float(g["azimuth_rate"]), float(g["elevation_rate"]),
                            float(g["aspect_ata"][0]), float(g["aspect_ata"][1]), g["quat_target_from_los"],
                            g["relative_position_ned"], g["relative_velocity_ned"])


def geometry_pair(a, b) -> tuple[RelativeGeometry, RelativeGeometry]:
    """Both stations' geometry: (what A's pilot sees of B, what B's pilot sees of A).

    ``a`` and ``b`` are the two aircraft's :class:`VehicleState` at the same time.
    """
    return relative_geometry(a, b), relative_geometry(b, a)


# ----------------------------------------------------------------------------
# Table 1 envelope
# ----------------------------------------------------------------------------

_VEHICLE_QUANTITIES = ("p", "q", "r", "p_dot", "q_dot", "r_dot", "load_factor_normal",
                       "load_factor_lateral", "rate_of_climb")


@dataclass
class Exceedance:
    """One interval during which a Table 1 quantity was outside its limits.

    Attributes
    ----------
    quantity : str
        Name of the Table 1 quantity (a key of :data:`TABLE1_LIMITS`: ``"p"``, ``"range"``...).
    vehicle : str
        The aircraft's name, or "A-B" for the pair quantities (range, range rate, relative rate
        of climb).
    t_start : float
        Simulation time of the first frame outside, s.
    t_end : float or None
        Simulation time of the first frame back inside, s; None while the exceedance goes on.
    worst : float
        The value farthest outside, in the quantity's unit (SI: rad/s, rad/s^2, m, m/s; load
        factors in g).
    limit : float
        The bound it crossed, same units as ``worst``.
    frames : int
        Number of frames outside so far (a count).
    """

    quantity: str
    vehicle: str
    t_start: float
    t_end: float | None
    worst: float
    limit: float
    frames: int = 1


@dataclass
class EnvelopeMonitor:
    """Checks the Table 1 envelope every frame and records the exceedances.

    Parameters
    ----------
    limits : dict, optional
        Quantity -> (lower, upper) bounds, SI; :data:`TABLE1_LIMITS` by default.
    frames_checked : int
        Number of frames :meth:`check` has seen (a count; 0 at the start).

    Call :meth:`check` once a frame with both states (and, optionally, the geometry already
    computed for station A, to avoid computing the range twice).
    """

    limits: dict = field(default_factory=lambda: dict(TABLE1_LIMITS))
    frames_checked: int = 0
    _open: dict = field(default_factory=dict, repr=False)
    _closed: list = field(default_factory=list, repr=False)
    _slot_cache: tuple | None = field(default=None, repr=False)

    def __post_init__(self):
        unknown = set(self.limits) - set(TABLE1_LIMITS)
        if unknown:
            raise DualdomeInputError(f"limits: unknown quantities {sorted(unknown)}; known: {sorted(TABLE1_LIMITS)}")
        for k, (lo, hi) in self.limits.items():
            if not (lo < hi):
                raise DualdomeInputError(f"limits: {k} needs lower < upper, got ({lo!r}, {hi!r})")

    def _slots(self, name_a: str, name_b: str) -> tuple:
        """(quantity, vehicle) and (lower, upper) for the 21 values of a frame, cached per name pair."""
        key = (name_a, name_b)
        if self._slot_cache is None or self._slot_cache[0] != key:
            pair = f"{name_a}-{name_b}"
            names = [(q, v) for v in (name_a, name_b) for q in _VEHICLE_QUANTITIES]
            names += [("range", pair), ("range_rate", pair), ("relative_rate_of_climb", pair)]
            bounds = tuple(self.limits.get(q, (-math.inf, math.inf)) for q, _ in names)
            self._slot_cache = (key, tuple(names), bounds)
        return self._slot_cache[1], self._slot_cache[2]

    def check(self, a, b, geometry_ab: RelativeGeometry | None = None) -> list[str]:
        """Check one frame; return the names of the quantities outside their limits now.

        Parameters
        ----------
        a, b : VehicleState
            The two aircraft's states at this frame (same time; ``a.t`` stamps the exceedances).
        geometry_ab : RelativeGeometry, optional
            What A's pilot sees of B at this frame, if already computed (its range, m, and range
            rate, m/s, are checked); computed from ``a`` and ``b`` otherwise.
        """
        g = geometry_ab if geometry_ab is not None else relative_geometry(a, b)
        # Order of _VEHICLE_QUANTITIES: p, q, r, p_dot, q_dot, r_dot, n_z, n_y, rate of climb.
        values = (*a.omega_body.tolist(), *a.omega_dot_body.tolist(), a.load_factor_normal,
                  a.load_factor_lateral, a.rate_of_climb,
                  *b.omega_body.tolist(), *b.omega_dot_body.tolist(), b.load_factor_normal,
                  b.load_factor_lateral, b.rate_of_climb,
                  g.range, g.range_rate, a.rate_of_climb - b.rate_of_climb)
        names, bounds = self._slots(a.name, b.name)
        self.frames_checked += 1
        if not self._open:
            # Fast path, the usual frame: everything inside and nothing to close.
            for v, (lo, hi) in zip(values, bounds):
                if not (lo <= v <= hi):
                    break
            else:
                return []
        t = a.t
        out = []
        for key, v, (lo, hi) in zip(names, values, bounds):
            if lo <= v <= hi:
                if key in self._open:
                    ex = self._open.pop(key)
                    ex.t_end = t
                    self._closed.append(ex)
                continue
            quantity, vehicle = key
            if not math.isfinite(v):
                raise DualdomeInputError(f"{quantity}: non-finite value for {vehicle} at t = {t!r} s")
            limit = hi if v > hi else lo
            out.append(quantity)
            ex = self._open.get(key)
            if ex is None:
                self._open[key] = Exceedance(quantity, vehicle, t, None, float(v), limit)
            else:
                ex.frames += 1
                if abs(v - limit) > abs(ex.worst - ex.limit):
                    ex.worst, ex.limit = float(v), limit
        return out

    @property
    def exceedances(self) -> list[Exceedance]:
        """Every exceedance so far, closed ones first, in time order."""
        return sorted(self._closed, key=lambda e: e.t_start) + sorted(self._open.values(), key=lambda e: e.t_start)

    @property
    def within_envelope(self) -> bool:
        """True while no exceedance has been recorded."""
        return not self._closed and not self._open

    def summary(self) -> str:
        """One line per exceedance, for reports."""
        if self.within_envelope:
            return f"Table 1 envelope: respected over {self.frames_checked} frames"
        lines = [f"Table 1 envelope: {len(self.exceedances)} exceedance(s) over {self.frames_checked} frames"]
        for e in self.exceedances:
            end = "on" if e.t_end is None else f"{e.t_end:.3f} s"
            lines.append(f"  {e.vehicle} {e.quantity}: {e.t_start:.3f} s - {end}, worst {e.worst:.4g} "
                         f"(limit {e.limit:.4g}), {e.frames} frame(s)")
        return "\n".join(lines)

