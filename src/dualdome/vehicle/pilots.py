"""Pilots: autopilots that fly an aircraft through its stick, rudder and throttle.

A pilot turns the aircraft's :class:`~dualdome.vehicle.state.VehicleState` (and, for the
pursuit and formation pilots, the other aircraft's state) into :class:`Controls`, the
normalized commands of :meth:`JSBSimVehicle.set_controls`:

* ``elevator`` in [-1, 1], > 0 stick forward (nose down) -- JSBSim's sign, so a pull is < 0;
* ``aileron`` in [-1, 1], > 0 roll right; ``rudder`` in [-1, 1]; ``throttle`` in [0, 1].

The F-16's fly-by-wire system in JSBSim stays in the loop: the stick commands a pitch
rate / load factor blend and the aileron a roll rate (about 180 deg/s per unit at the
Mach numbers flown here), and the rudder channel coordinates by itself. The pilots
therefore close three outer loops (:func:`elevator_for_load_factor`,
:func:`aileron_for_roll_rate`, :func:`throttle_for_speed`) and steer by
*lift-vector steering* (:func:`lift_vector_steering`): a commanded acceleration
perpendicular to the flight path becomes a bank (roll) error and a normal load factor.

State is explicit. Every pilot has a pure ``law(state, other, memory) -> (Controls,
memory)``; ``memory`` is a frozen :class:`PilotMemory` (phase machine, integrators, references
as float64 words) that the law never mutates. :meth:`Pilot.controls` is the convenient stateful
wrapper: it keeps the latest memory on the object and records the named phases with their
start and end times in :attr:`Pilot.phases`, for plots labelled as the paper's Figs. 11-12;
:meth:`Pilot.command` is the same without the :class:`Controls` record (what the simulator calls).

Each law is compiled whole: one numba kernel a frame (``_legs_nb`` for the maneuvers, cruise
legs and sequences, ``_pursuit_step_nb``, ``_formation_step_nb``) on the states' float64 words
(:attr:`VehicleState.words`), the pilot's parameters (packed from its attributes at the first
call) and its memory words, updated in place; the Python objects name the phases and keep
their record.

Maneuvers (Section 8.4 of the paper: "split S, spiral, or loop in which the normal
acceleration did not exceed 4g at Mach 1", repeated "at twice the amplitude"):
:class:`Loop`, :class:`SplitS`, :class:`Spiral`, each with ``.scaled(amplitude)``
(amplitude 2 doubles the load factor command, the roll rate and the g onset rate), and
:class:`Sequence` to fly several back to back. For the two-aircraft modes:
:class:`Cruise` (straight and level, or a level turn), :class:`Pursuit` (pure or gun-lead
pursuit, the noncooperative mode) and :class:`Formation` (a commanded station relative to
the leader, the cooperative mode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..data_files import aircraft_file
from ..errors import DualdomeInputError, require_in_range, require_number, require_positive
from ..frames import cross3, dcm_from_quat, euler321_from_quat
from ..units import G0
from .state import W, VehicleState

# The aircraft the pilots fly: its flight-control system and the outer-loop gains tuned on
# it come from its data file (data/aircraft/f16.toml: unit and source on every number).
AIRCRAFT = aircraft_file("f16")
# Roll rate the FCS commands per unit aileron: its roll channel drives p toward
# aileron / fcs/roll-rate-norm rad/s.
ROLL_RATE_PER_AILERON = 1.0 / AIRCRAFT.fcs.roll_rate_norm_per_rad_s   # rad/s
ELEVATOR_LIMITS = (AIRCRAFT.fcs.elevator_min, AIRCRAFT.fcs.elevator_max)   # the FCS clips the stick to these


def _norm(v) -> float:
    """Euclidean norm of a 3-vector, as a Python float."""
    return math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))


# ============================================================================ records
@dataclass(frozen=True)
class Controls:
    """Normalized pilot commands (JSBSim signs).

    Attributes
    ----------
    elevator : float
        Stick, [-1, 1]; > 0 forward (nose down), < 0 pull.
    aileron : float
        Lateral stick, [-1, 1]; > 0 roll right.
    rudder : float
        Pedals, [-1, 1].
    throttle : float
        [0, 1]; the F-16's afterburner is the top of the range.
    """

    elevator: float = 0.0
    aileron: float = 0.0
    rudder: float = 0.0
    throttle: float = 1.0

    def as_kwargs(self) -> dict[str, float]:
        """Keyword arguments for ``JSBSimVehicle.set_controls``."""
        return {"elevator": self.elevator, "aileron": self.aileron,
                "rudder": self.rudder, "throttle": self.throttle}


@dataclass
class Phase:
    """A named phase of a maneuver; ``t_end`` is NaN while the phase lasts.

    Attributes
    ----------
    name : str
        Phase name (e.g. "pull-up"; a :class:`Sequence` prefixes "<label>: ").
    t_start : float
        Time the phase began, s.
    t_end : float
        Time it ended, s (NaN while it lasts).
    """

    name: str
    t_start: float
    t_end: float = math.nan


@dataclass(frozen=True)
class LoopGains:
    """Gains of the outer loops shared by all pilots; the defaults are the aircraft file's
    (:data:`AIRCRAFT`, ``data/aircraft/f16.toml``).

    Attributes
    ----------
    nz_feedforward : float
        Stick per g of load factor above 1 g, 1/g: full aft stick over the load factor it
        gives above 1 g (``full_aft_stick_load_factor_g``, about 8 g at Mach 1, 10,000 ft
        in JSBSim's F-16).
    nz_kp, nz_ki : float
        Proportional (1/g) and integral (1/(g s)) gains of the load-factor loop.
    roll_kp : float
        Roll-rate command per rad of bank error, 1/s.
    speed_kp, speed_ki : float
        Throttle per m/s of speed error, and per m of its integral.
    """

    nz_feedforward: float = 1.0 / (AIRCRAFT.fcs.full_aft_stick_load_factor_g - 1.0)
    nz_kp: float = AIRCRAFT.loops.nz_kp_per_g
    nz_ki: float = AIRCRAFT.loops.nz_ki_per_g_s
    roll_kp: float = AIRCRAFT.loops.roll_kp_per_s
    speed_kp: float = AIRCRAFT.loops.speed_kp_per_m_s
    speed_ki: float = AIRCRAFT.loops.speed_ki_per_m


@dataclass(frozen=True)
class LoopMemory:
    """Integrators of the outer loops.

    Attributes
    ----------
    nz_integral : float
        Integral term of the load-factor loop, stick (dimensionless, JSBSim's sign: a pull
        is > 0 here and enters the elevator with a minus).
    throttle_integral : float
        Integral term of the speed loop: the trim throttle, dimensionless, 0 to 1.
    t_prev : float
        Time of the last call, s (NaN at first).
    """

    nz_integral: float = 0.0
    throttle_integral: float = 0.7
    t_prev: float = math.nan


# ============================================================================ pure helpers
def attitude_angles(state: VehicleState) -> np.ndarray:
    """3-2-1 Euler angles ``(phi, theta, psi)`` of the attitude of ``state`` (body from NED), rad."""
    return euler321_from_quat(np.asarray(state.quat_body_from_ned, dtype=float))


def flight_path_angle(state: VehicleState) -> float:
    """Climb angle of the velocity of ``state`` relative to the Earth, rad (> 0 climbing)."""
    v = state.velocity_ned
    return math.atan2(-v[2], math.hypot(v[0], v[1]))


def track_angle(state: VehicleState) -> float:
    """Direction of the horizontal velocity of ``state`` from north, rad in (-pi, pi]."""
    v = state.velocity_ned
    return math.atan2(v[1], v[0])


def wrap_angle(a: float) -> float:
    """The angle ``a`` (rad) wrapped to (-pi, pi]."""
    return float(_wrap_nb(float(a)))


def elevator_for_load_factor(nz_cmd: float, state: VehicleState, memory: LoopMemory,
                             dt: float, gains: LoopGains) -> tuple[float, LoopMemory]:
    """Stick that drives the normal load factor to ``nz_cmd`` (g): feedforward plus PI.

    The integrator stops while the stick is against a limit and the error would push it
    further (conditional anti-windup), so a load factor beyond the FCS's reach leaves
    no wound-up integral behind.

    Parameters
    ----------
    nz_cmd : float
        Commanded normal load factor, g.
    state : VehicleState
        The own aircraft now (its ``load_factor_normal``, g).
    memory : LoopMemory
        The loops' integrators (not changed).
    dt : float
        Time since the last call, s.
    gains : LoopGains
        Gains of the outer loops.

    Returns
    -------
    (elevator, memory) : the stick, dimensionless in the FCS's limits (JSBSim's sign: < 0
    pulls), and the loops' memory with the new load-factor integral.
    """
    lo, hi = ELEVATOR_LIMITS
    elevator, integral = _elevator_nb(float(nz_cmd), float(state.load_factor_normal), float(memory.nz_integral),
                                      float(dt), gains.nz_feedforward, gains.nz_kp, gains.nz_ki, lo, hi)
    return float(elevator), LoopMemory(float(integral), memory.throttle_integral, memory.t_prev)


def aileron_for_roll_rate(p_cmd: float) -> float:
    """Lateral stick (dimensionless, -1 to 1) for the roll-rate command ``p_cmd`` (rad/s), through the
    FCS's roll-rate channel."""
    return float(_clip_nb(float(p_cmd) / ROLL_RATE_PER_AILERON, -1.0, 1.0))


def roll_rate_for_bank(phi_cmd: float, phi: float, p_max: float, gains: LoopGains) -> float:
    """Roll rate (rad/s) toward the bank ``phi_cmd`` (rad) from the present bank ``phi`` (rad) along the
    shorter way, limited to ``p_max`` (rad/s); ``gains`` gives the bank-error gain ``roll_kp``."""
    return float(_roll_rate_for_bank_nb(float(phi_cmd), float(phi), float(p_max), float(gains.roll_kp)))


def throttle_for_speed(v_cmd: float, v: float, memory: LoopMemory, dt: float,
                       gains: LoopGains) -> tuple[float, LoopMemory]:
    """Throttle that drives the speed ``v`` to ``v_cmd`` (same unit, m/s or Mach scaled to m/s).

    PI with the integrator clamped to the throttle range (it is the trim throttle).
    ``memory`` holds the integrator (not changed: the new one is returned with the throttle,
    dimensionless, 0 to 1); ``dt`` is the time since the last call, s; ``gains`` the outer
    loops' gains.
    """
    throttle, integral = _throttle_nb(float(v_cmd), float(v), float(memory.throttle_integral), float(dt),
                                      gains.speed_kp, gains.speed_ki)
    return float(throttle), LoopMemory(memory.nz_integral, float(integral), memory.t_prev)


def lift_vector_steering(accel_cmd_ned: np.ndarray, state: VehicleState, nz_max: float,
                         p_max: float, gains: LoopGains) -> tuple[float, float]:
    """Load factor (g) and roll rate (rad/s) that give a commanded acceleration.

    The aircraft can only pull along its lift vector (body -z): the specific force it
    needs, ``f = a_cmd - g``, in body y-z components, sets the bank error
    ``atan2(f_y, -f_z)`` (roll until the lift points along f) and the load factor
    ``-f_z / g0`` (the part of f along the lift now; never negative, at most ``nz_max``).

    Parameters
    ----------
    accel_cmd_ned : ndarray (3,)
        Commanded acceleration relative to the Earth, NED, m/s^2. Its part along the
        flight path is the throttle's business and is ignored here.
    state : VehicleState
        The own aircraft (its attitude, body from NED).
    nz_max : float
        Largest load factor commanded, g.
    p_max : float
        Largest roll rate commanded, rad/s.
    gains : LoopGains
        Outer-loop gains (``roll_kp``: roll rate per rad of bank error, 1/s).
    """
    nz_cmd, p_cmd = _steer_nb(np.asarray(accel_cmd_ned, dtype=float),
                              np.asarray(state.quat_body_from_ned, dtype=float),
                              float(nz_max), float(p_max), float(gains.roll_kp))
    return float(nz_cmd), float(p_cmd)


@njit(cache=True)
def _steer_nb(accel_cmd_ned, quat, nz_max, p_max, roll_kp):
    """Kernel of :func:`lift_vector_steering`."""
    c = dcm_from_quat(quat)
    f = accel_cmd_ned.copy()
    f[2] -= G0
    f_y = c[1, 0] * f[0] + c[1, 1] * f[1] + c[1, 2] * f[2]
    f_z = c[2, 0] * f[0] + c[2, 1] * f[1] + c[2, 2] * f[2]
    bank_error = math.atan2(f_y, -f_z)
    nz_cmd = min(max(-f_z / G0, 0.0), nz_max)
    p_cmd = min(max(roll_kp * bank_error, -p_max), p_max)
    return nz_cmd, p_cmd


def level_flight_accel(state: VehicleState, gamma_cmd: float = 0.0, bandwidth: float = 0.5,
                       lateral: float = 0.0) -> np.ndarray:
    """Acceleration (NED, m/s^2) that steers the flight-path angle of ``state`` to ``gamma_cmd`` (rad).

    Vertical: ``V * bandwidth * (gamma_cmd - gamma)`` upward (a first-order return of
    gamma at ``bandwidth`` rad/s); horizontal: ``lateral`` m/s^2 to the right of the track.
    """
    return _level_accel_nb(np.asarray(state.velocity_ned, dtype=float), float(gamma_cmd),
                           float(bandwidth), float(lateral))


@njit(cache=True)
def _level_accel_nb(v, gamma_cmd, bandwidth, lateral):
    """Kernel of :func:`level_flight_accel`."""
    horizontal = math.hypot(v[0], v[1])
    gamma = math.atan2(-v[2], horizontal)
    chi = math.atan2(v[1], v[0])
    speed = math.sqrt(horizontal * horizontal + v[2] * v[2])
    out = np.empty(3)
    out[0] = -lateral * math.sin(chi)
    out[1] = lateral * math.cos(chi)
    out[2] = -speed * bandwidth * (gamma_cmd - gamma)
    return out


def roll_angle_in_plane(state: VehicleState, plane_normal: np.ndarray) -> float:
    """Roll of the wings out of a maneuver plane, rad.

    The plane is the one the flight path turns in (a loop's vertical plane), given by
    its normal ``plane_normal`` (NED unit vector, the pitch axis when the wings lie in
    the plane). Zero when body y is along the normal; > 0 rolled right of it. Unlike the
    Euler roll angle it stays defined with the nose vertical. ``state``: the own aircraft (its
    attitude, body from NED).
    """
    return float(_roll_in_plane_nb(np.asarray(state.quat_body_from_ned, dtype=float),
                                   np.asarray(plane_normal, dtype=float)))


@njit(cache=True)
def _roll_in_plane_nb(quat, n):
    c = dcm_from_quat(quat)
    y_n = c[1, 0] * n[0] + c[1, 1] * n[1] + c[1, 2] * n[2]
    z_n = c[2, 0] * n[0] + c[2, 1] * n[1] + c[2, 2] * n[2]
    return math.atan2(-z_n, y_n)


def angle_in_plane(velocity_ned: np.ndarray, e1: np.ndarray, plane_normal: np.ndarray) -> float:
    """Angle (rad, (-pi, pi]) of the velocity ``velocity_ned`` (NED, any units) turned from ``e1`` about
    ``plane_normal`` (both NED unit vectors, ``plane_normal`` perpendicular to ``e1``)."""
    return float(_angle_in_plane_nb(np.asarray(velocity_ned, dtype=float), np.asarray(e1, dtype=float),
                                    np.asarray(plane_normal, dtype=float)))


@njit(cache=True)
def _angle_in_plane_nb(v, e1, n):
    e2 = cross3(n, e1)
    return math.atan2(v[0] * e2[0] + v[1] * e2[1] + v[2] * e2[2],
                      v[0] * e1[0] + v[1] * e1[1] + v[2] * e1[2])


@njit(cache=True)
def _pointing_accel_nb(quat, velocity_ned, aim_ned, aim_rate_ned, gain):
    """Kernel of :func:`_pointing_accel`."""
    nose = dcm_from_quat(quat)[0]
    speed = math.sqrt(velocity_ned @ velocity_ned)
    d = aim_ned / math.sqrt(aim_ned @ aim_ned)
    along = d @ nose
    off_nose = d - along * nose
    if along < 0.0:
        # Target behind the wing line: turn as hard as allowed toward it.
        off_nose = off_nose / max(math.sqrt(off_nose @ off_nose), 1e-9)
    return cross3(aim_rate_ned, velocity_ned) + gain * speed * off_nose


# ============================================================================ compiled laws
# Every pilot's per-frame law is one numba kernel on flat float64 arrays: the own state's words
# (VehicleState.words, layout VEHICLE), the other aircraft's, the pilot's parameters and its
# memory (updated in place), the controls written to ``out`` (elevator, aileron, rudder,
# throttle). The kernel returns the phase code (an index into PHASE_NAMES, a Sequence's leg
# times _LEG_CODE plus that; -1 once done), also kept in memory word 0. The Python classes only
# pack the parameters, name the phases and keep the record of them.

PHASE_NAMES = ("level entry", "pull-up", "over the top", "pull-out", "level exit", "half roll",
               "pull-through", "roll-in", "spiral", "roll-out", "done", "cruise", "level turn",
               "closing", "tracking", "joining", "station")
(_LEVEL_ENTRY, _PULL_UP, _OVER_TOP, _PULL_OUT, _LEVEL_EXIT, _HALF_ROLL, _PULL_THROUGH, _ROLL_IN,
 _SPIRAL, _ROLL_OUT, _DONE, _CRUISE, _LEVEL_TURN, _CLOSING, _TRACKING, _JOINING, _STATION) = range(17)
_DONE_CODE = -1          # the code a finished pilot reports (phase Pilot.DONE)
_LEG_CODE = 32           # a Sequence's code: leg index * _LEG_CODE + the leg's phase

# State words (dualdome.vehicle.state.VEHICLE).
_S_T, _S_POS, _S_ALT, _S_VNED, _S_QUAT = W["t"], W["position_ned"], W["altitude"], W["velocity_ned"], W["quat_body_from_ned"]
_S_OMEGA, _S_NZ, _S_MACH, _S_TAS, _S_EYE = (W["omega_body"], W["load_factor_normal"], W["mach"], W["true_airspeed"],
                                           W["eye_body"])

# Leg kinds (a maneuver or a cruise leg; a single maneuver is a Sequence of one leg).
_K_LOOP, _K_SPLIT_S, _K_SPIRAL, _K_CRUISE = 1.0, 2.0, 3.0, 4.0
# Leg parameters (one row per leg): kind; load factor (g; a cruise: its nz_max); roll rate
# (rad/s; a cruise: p_max); onset (g/s); entry and exit durations (s); trim throttle; the gains
# (LoopGains' fields in order); response lag (s); level bandwidth (rad/s) and tolerance (rad);
# five kind-specific values (_P_A.._P_E, see the classes' _leg_params); the FCS's stick limits
# and its roll rate per unit aileron (rad/s).
(_P_KIND, _P_NZ, _P_P, _P_ONSET, _P_ENTRY, _P_EXIT, _P_TRIM, _P_FF, _P_NZKP, _P_NZKI, _P_ROLLKP, _P_SPKP,
 _P_SPKI, _P_LAG, _P_LEVEL_BW, _P_LEVEL_TOL, _P_A, _P_B, _P_C, _P_D, _P_E, _P_ELO, _P_EHI, _P_RRA) = range(24)
_LEG_PARAMS = 24
# Leg memory (after the Sequence's code and leg index): phase; start of the phase (a cruise:
# of the leg), s; load-factor and speed integrals; time of the last call (s, NaN at first);
# maneuver plane e1 and normal (NED); plane angle, turned track, last wrapped angle (rad); entry
# Mach; last load factor command (g); done flag; a cruise's held altitude (m), track (rad) and
# speed (m/s).
(_M_PHASE, _M_T_PHASE, _M_NZI, _M_THRI, _M_TPREV, _M_E1, _M_N, _M_PLANE, _M_TURNED, _M_LAST, _M_MACH,
 _M_NZCMD, _M_DONE, _M_REF) = (0, 1, 2, 3, 4, 5, 8, 11, 12, 13, 14, 15, 16, 17)
_LEG_WORDS = 20
_SEQ_HEAD = 2            # a Sequence's memory: code, leg index, then the leg's memory

# Angles the laws use, computed here once (math.radians in Python: the values the readable
# laws had).
_THREE_DEG = math.radians(3.0)
_BANK_LIMIT = math.radians(88.0)
_NAN = math.nan


@njit(cache=True)
def _two_square_nb(x):
    """``x * x`` and its rounding error, exactly (Veltkamp's split: ``x`` = hi + lo, 26 bits each)."""
    p = x * x
    c = 134217729.0 * x
    hi = c - (c - x)
    lo = x - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


@njit(cache=True)
def _hypot_nb(a, b):
    """``sqrt(a**2 + b**2)`` (any unit) as Python's ``math.hypot`` makes it, bit for bit: CPython's
    correctly rounded ``vector_norm`` (scaled, compensated sum, one differential correction).
    numba's own hypot (the C library's) differs in the last bit for about 0.2 % of arguments."""
    a = abs(a)
    b = abs(b)
    if math.isinf(a) or math.isinf(b):
        return math.inf
    if math.isnan(a) or math.isnan(b):
        return math.nan
    mx = a if a > b else b
    if mx == 0.0:
        return mx
    e = math.frexp(mx)[1]
    if e < -1021:                     # subnormal: no aircraft flies that slowly
        return math.hypot(a, b)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        sq, err = _two_square_nb(x)
        total = csum + sq
        frac2 += (csum - total) + sq
        csum = total
        frac1 += err
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    sq, err = _two_square_nb(h)
    total = csum - sq
    frac2 += (csum - total) - sq
    csum = total
    frac1 -= err
    x = csum - 1.0 + (frac1 + frac2)
    h += x / (2.0 * h)
    return h / scale


@njit(cache=True)
def _clip_nb(x, lo, hi):
    """``x`` limited to [lo, hi] (any unit)."""
    return lo if x < lo else hi if x > hi else x


@njit(cache=True)
def _wrap_nb(a):
    """The angle ``a`` (rad) wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True)
def _step_dt_nb(t_prev, t):
    """Time since the last call at ``t_prev`` (NaN: none, 0), s."""
    return 0.0 if math.isnan(t_prev) else max(t - t_prev, 0.0)


@njit(cache=True)
def _elevator_nb(nz_cmd, nz, integral, dt, feedforward, kp, ki, lo, hi):
    """Kernel of :func:`elevator_for_load_factor`: (stick, new integral)."""
    error = nz_cmd - nz
    pull = feedforward * (nz_cmd - 1.0) + kp * error + integral
    elevator = -pull
    saturated = (elevator <= lo and error > 0.0) or (elevator >= hi and error < 0.0)
    if not saturated:
        integral = integral + ki * error * dt
    return _clip_nb(elevator, lo, hi), integral


@njit(cache=True)
def _throttle_nb(v_cmd, v, integral, dt, kp, ki):
    """Kernel of :func:`throttle_for_speed`: (throttle, new integral)."""
    error = v_cmd - v
    integral = _clip_nb(integral + ki * error * dt, 0.0, 1.0)
    return _clip_nb(integral + kp * error, 0.0, 1.0), integral


@njit(cache=True)
def _roll_rate_for_bank_nb(phi_cmd, phi, p_max, roll_kp):
    """Kernel of :func:`roll_rate_for_bank`, rad/s."""
    return _clip_nb(roll_kp * _wrap_nb(phi_cmd - phi), -p_max, p_max)


@njit(cache=True)
def _spiral_bank_nb(gamma, p):
    """Kernel of :meth:`Spiral.spiral_bank` (``p``: the spiral's leg parameters), rad."""
    level = math.acos(min(math.cos(p[_P_B]) / p[_P_NZ], 1.0))
    bank = level + p[_P_E] * (gamma - p[_P_B])
    return _clip_nb(bank, 0.0, _BANK_LIMIT)


@njit(cache=True)
def _fly_nb(s, m, p, nz_target, p_cmd, dt, throttle, out):
    """Controls for a load-factor target (g) and a roll-rate command (rad/s); the throttle holds the
    entry Mach number unless given (NaN: not given). Updates the loops' memory."""
    # The load factor command follows its target at the onset rate (g/s), both ways: no step
    # in g between phases. The speed of sound comes from the state's own Mach and airspeed.
    step = p[_P_ONSET] * dt
    nz_cmd = m[_M_NZCMD] + _clip_nb(nz_target - m[_M_NZCMD], -step, step)
    elevator, nzi = _elevator_nb(nz_cmd, s[_S_NZ], m[_M_NZI], dt, p[_P_FF], p[_P_NZKP], p[_P_NZKI],
                                 p[_P_ELO], p[_P_EHI])
    thri = m[_M_THRI]
    if math.isnan(throttle):
        a_sound = s[_S_TAS] / max(s[_S_MACH], 1e-6)
        throttle, thri = _throttle_nb(m[_M_MACH] * a_sound, s[_S_TAS], thri, dt, p[_P_SPKP], p[_P_SPKI])
    m[_M_NZI] = nzi
    m[_M_THRI] = thri
    m[_M_TPREV] = s[_S_T]
    m[_M_NZCMD] = nz_cmd
    out[0] = elevator
    out[1] = _clip_nb(p_cmd / p[_P_RRA], -1.0, 1.0)
    out[2] = 0.0
    out[3] = throttle


@njit(cache=True)
def _level_nb(s, m, p, dt, out):
    """Level flight (the entry and exit): the flight path returned to level at the level bandwidth."""
    accel = _level_accel_nb(s[_S_VNED:_S_VNED + 3], 0.0, p[_P_LEVEL_BW], 0.0)
    nz_cmd, p_cmd = _steer_nb(accel, s[_S_QUAT:_S_QUAT + 4], p[_P_NZ], p[_P_P], p[_P_ROLLKP])
    _fly_nb(s, m, p, nz_cmd, p_cmd, dt, _NAN, out)


@njit(cache=True)
def _next_nb(m, phase, t):
    """Start phase ``phase`` at ``t`` (s)."""
    m[_M_PHASE] = phase
    m[_M_T_PHASE] = t


@njit(cache=True)
def _start_plane_nb(s, m):
    """Maneuver plane: the initial flight direction (horizontal) and the plane normal (body y made
    horizontal), NED unit vectors; the plane angle starts at 0."""
    v = s[_S_VNED:_S_VNED + 3]
    chi = math.atan2(v[1], v[0])
    e1 = np.array([math.cos(chi), math.sin(chi), 0.0])
    y = dcm_from_quat(s[_S_QUAT:_S_QUAT + 4])[1]
    d = y[0] * e1[0] + y[1] * e1[1] + y[2] * e1[2]
    n = y - d * e1
    n[2] = 0.0
    n = n / math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
    m[_M_E1:_M_E1 + 3] = e1
    m[_M_N:_M_N + 3] = n
    m[_M_PLANE] = 0.0
    m[_M_LAST] = _angle_in_plane_nb(v, e1, n)


@njit(cache=True)
def _advance_plane_nb(s, m):
    """Unwrapped and wrapped angle (rad) the flight path has turned in the maneuver plane."""
    a = _angle_in_plane_nb(s[_S_VNED:_S_VNED + 3], m[_M_E1:_M_E1 + 3], m[_M_N:_M_N + 3])
    return m[_M_PLANE] + _wrap_nb(a - m[_M_LAST]), a


@njit(cache=True)
def _exit_margin_nb(s, p):
    """Flight-path angle (rad) turned while the load factor winds down from the maneuver's to 1 g
    at the onset rate, plus what the aircraft turns in its response lag: the exit starts that
    much early."""
    v = s[_S_VNED:_S_VNED + 3]
    speed = max(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 50.0)
    excess = p[_P_NZ] - 1.0
    turn_rate = excess * G0 / speed
    return max(_THREE_DEG, turn_rate * (0.5 * excess / p[_P_ONSET] + p[_P_LAG]))


@njit(cache=True)
def _pull_in_plane_nb(s, m, p, dt, angle, last, phase, throttle, out):
    """Hold the maneuver's load factor with the wings in the maneuver plane."""
    p_cmd = -p[_P_ROLLKP] * _roll_in_plane_nb(s[_S_QUAT:_S_QUAT + 4], m[_M_N:_M_N + 3])
    p_cmd = _clip_nb(p_cmd, -p[_P_P], p[_P_P])
    _fly_nb(s, m, p, p[_P_NZ], p_cmd, dt, throttle, out)
    m[_M_PLANE] = angle
    m[_M_LAST] = last
    m[_M_PHASE] = phase


@njit(cache=True)
def _entry_or_exit_nb(s, m, p, dt, gamma, out):
    """Level flight of the entry and exit phases (True: flown); False outside them."""
    t = s[_S_T]
    phase = m[_M_PHASE]
    if phase == _LEVEL_ENTRY:
        if t - m[_M_T_PHASE] >= p[_P_ENTRY]:
            return False
        _level_nb(s, m, p, dt, out)
        return True
    if phase == _LEVEL_EXIT:
        # At least the exit duration, and until the flight path is back within the level
        # tolerance (at most three times the exit duration).
        held = t - m[_M_T_PHASE]
        level = abs(gamma) < p[_P_LEVEL_TOL]
        if (held >= p[_P_EXIT] and level) or held >= 3.0 * p[_P_EXIT]:
            _next_nb(m, _DONE, t)
            m[_M_DONE] = 1.0
        _level_nb(s, m, p, dt, out)
        return True
    if phase == _DONE:
        _level_nb(s, m, p, dt, out)
        return True
    return False


@njit(cache=True)
def _loop_nb(s, m, p, dt, gamma, out):
    """One frame of :class:`Loop`."""
    if _entry_or_exit_nb(s, m, p, dt, gamma, out):
        return
    t = s[_S_T]
    if m[_M_PHASE] == _LEVEL_ENTRY:
        _next_nb(m, _PULL_UP, t)
        _start_plane_nb(s, m)
    angle, last = _advance_plane_nb(s, m)
    phase = m[_M_PHASE]
    if phase == _PULL_UP and angle >= 0.5 * math.pi:
        phase = _OVER_TOP
    if phase == _OVER_TOP and angle >= 1.5 * math.pi:
        phase = _PULL_OUT
    if phase == _PULL_OUT and angle >= 2.0 * math.pi - _exit_margin_nb(s, p):
        _next_nb(m, _LEVEL_EXIT, t)
        m[_M_PLANE] = angle
        m[_M_LAST] = last
        _level_nb(s, m, p, dt, out)
        return
    _pull_in_plane_nb(s, m, p, dt, angle, last, phase, _NAN, out)


@njit(cache=True)
def _split_s_nb(s, m, p, dt, gamma, out):
    """One frame of :class:`SplitS` (``_P_A``: the bank that ends the half roll, rad; ``_P_B``: the
    pull-through's throttle)."""
    if _entry_or_exit_nb(s, m, p, dt, gamma, out):
        return
    t = s[_S_T]
    if m[_M_PHASE] == _LEVEL_ENTRY:
        _next_nb(m, _HALF_ROLL, t)
    if m[_M_PHASE] == _HALF_ROLL:
        phi = euler321_from_quat(s[_S_QUAT:_S_QUAT + 4])[0]
        if abs(phi) < p[_P_A]:
            _fly_nb(s, m, p, 1.0, p[_P_P], dt, _NAN, out)
            return
        _next_nb(m, _PULL_THROUGH, t)
        _start_plane_nb(s, m)
    angle, last = _advance_plane_nb(s, m)
    if angle >= math.pi - _exit_margin_nb(s, p):
        _next_nb(m, _LEVEL_EXIT, t)
        m[_M_PLANE] = angle
        m[_M_LAST] = last
        _level_nb(s, m, p, dt, out)
        return
    _pull_in_plane_nb(s, m, p, dt, angle, last, m[_M_PHASE], p[_P_B], out)


@njit(cache=True)
def _spiral_nb(s, m, p, dt, gamma, out):
    """One frame of :class:`Spiral` (``_P_A`` turn angle, ``_P_B`` descent angle, rad; ``_P_C``
    direction; ``_P_D`` bank tolerance, rad; ``_P_E`` bank per flight-path error)."""
    if _entry_or_exit_nb(s, m, p, dt, gamma, out):
        return
    t = s[_S_T]
    phi = euler321_from_quat(s[_S_QUAT:_S_QUAT + 4])[0]
    chi = math.atan2(s[_S_VNED + 1], s[_S_VNED])
    if m[_M_PHASE] == _LEVEL_ENTRY:
        _next_nb(m, _ROLL_IN, t)
        m[_M_LAST] = chi
        m[_M_TURNED] = 0.0
    # Heading turned so far, unwrapped; written back with the frame's other changes.
    direction = p[_P_C]
    turned = m[_M_TURNED] + direction * _wrap_nb(chi - m[_M_LAST])
    bank_cmd = direction * _spiral_bank_nb(gamma, p)
    if m[_M_PHASE] == _ROLL_IN:
        if abs(_wrap_nb(bank_cmd - phi)) < p[_P_D]:
            _next_nb(m, _SPIRAL, t)
        else:
            # Load factor of a level turn at the present bank: no climb or sink while rolling in.
            nz = min(math.cos(gamma) / max(math.cos(phi), 0.2), p[_P_NZ])
            _fly_nb(s, m, p, nz, _roll_rate_for_bank_nb(bank_cmd, phi, p[_P_P], p[_P_ROLLKP]), dt, _NAN, out)
            m[_M_TURNED] = turned
            m[_M_LAST] = chi
            return
    if m[_M_PHASE] == _SPIRAL:
        if turned < p[_P_A]:
            _fly_nb(s, m, p, p[_P_NZ], _roll_rate_for_bank_nb(bank_cmd, phi, p[_P_P], p[_P_ROLLKP]), dt,
                    _NAN, out)
            m[_M_TURNED] = turned
            m[_M_LAST] = chi
            return
        _next_nb(m, _ROLL_OUT, t)
    # Roll-out: unload toward 1 g first and roll as the load comes off (a rolling pull at full
    # g couples into a load factor spike), then the level exit pulls out.
    if abs(phi) < p[_P_D]:
        _next_nb(m, _LEVEL_EXIT, t)
        _level_nb(s, m, p, dt, out)
    else:
        unloaded = (p[_P_NZ] - m[_M_NZCMD]) / (0.5 * (p[_P_NZ] - 1.0))
        p_max = p[_P_P] * _clip_nb(unloaded, 0.0, 1.0)
        _fly_nb(s, m, p, 1.0, _roll_rate_for_bank_nb(0.0, phi, p_max, p[_P_ROLLKP]), dt, _NAN, out)
    m[_M_TURNED] = turned
    m[_M_LAST] = chi


@njit(cache=True)
def _cruise_nb(s, m, p, dt, out):
    """One frame of :class:`Cruise` (``_P_A`` duration, s, inf for none; ``_P_B`` bank, rad)."""
    t = s[_S_T]
    v = s[_S_VNED:_S_VNED + 3]
    # Altitude hold: a climb angle proportional to the error (about 30 s time constant).
    speed = max(s[_S_TAS], 1.0)
    gamma_cmd = _clip_nb((m[_M_REF] - s[_S_ALT]) / (30.0 * speed), -0.1, 0.1)
    if p[_P_B] == 0.0:
        lateral = speed * 0.3 * _wrap_nb(m[_M_REF + 1] - math.atan2(v[1], v[0]))
        lateral = _clip_nb(lateral, -2 * G0, 2 * G0)
    else:
        lateral = G0 * math.tan(p[_P_B])
    accel = _level_accel_nb(v, gamma_cmd, 0.5, lateral)
    nz_cmd, p_cmd = _steer_nb(accel, s[_S_QUAT:_S_QUAT + 4], p[_P_NZ], p[_P_P], p[_P_ROLLKP])
    elevator, nzi = _elevator_nb(nz_cmd, s[_S_NZ], m[_M_NZI], dt, p[_P_FF], p[_P_NZKP], p[_P_NZKI],
                                 p[_P_ELO], p[_P_EHI])
    throttle, thri = _throttle_nb(m[_M_REF + 2], s[_S_TAS], m[_M_THRI], dt, p[_P_SPKP], p[_P_SPKI])
    m[_M_NZI] = nzi
    m[_M_THRI] = thri
    m[_M_TPREV] = t
    if t - m[_M_T_PHASE] >= p[_P_A]:
        m[_M_PHASE] = _DONE
        m[_M_DONE] = 1.0
    else:
        m[_M_DONE] = 0.0
    out[0] = elevator
    out[1] = _clip_nb(p_cmd / p[_P_RRA], -1.0, 1.0)
    out[2] = 0.0
    out[3] = throttle


@njit(cache=True)
def _leg_initial_nb(s, p, m):
    """A leg's memory at its first frame, from the own state words ``s`` and its parameters ``p``."""
    m[:] = 0.0
    m[_M_T_PHASE] = s[_S_T]
    m[_M_THRI] = p[_P_TRIM]
    m[_M_TPREV] = _NAN
    if p[_P_KIND] == _K_CRUISE:
        # The held values are part of the memory: the pilot object itself never changes.
        m[_M_PHASE] = _CRUISE if p[_P_B] == 0.0 else _LEVEL_TURN
        m[_M_REF] = s[_S_ALT] if math.isnan(p[_P_C]) else p[_P_C]
        m[_M_REF + 1] = math.atan2(s[_S_VNED + 1], s[_S_VNED]) if math.isnan(p[_P_D]) else p[_P_D]
        m[_M_REF + 2] = s[_S_TAS] if math.isnan(p[_P_E]) else p[_P_E]
    else:
        m[_M_PHASE] = _LEVEL_ENTRY
        m[_M_MACH] = s[_S_MACH]
        m[_M_NZCMD] = s[_S_NZ]


@njit(cache=True)
def _legs_initial_nb(s, par):
    """A Sequence's memory (legs ``par``, one row each) at its first frame, from the own state words."""
    mem = np.zeros(_SEQ_HEAD + _LEG_WORDS)
    m = mem[_SEQ_HEAD:]
    _leg_initial_nb(s, par[0], m)
    mem[0] = m[_M_PHASE]
    return mem


@njit(cache=True)
def _legs_nb(s, par, mem, out):
    """One frame of a :class:`Sequence` of legs ``par`` (a single maneuver: one leg): the present
    leg's law, moving to the next leg once it is done. Returns the phase code (kept in ``mem[0]``)."""
    # The flight-path angle as flight_path_angle() has it.
    gamma = math.atan2(-s[_S_VNED + 2], _hypot_nb(s[_S_VNED], s[_S_VNED + 1]))
    n = par.shape[0]
    index = int(mem[1])
    m = mem[_SEQ_HEAD:]
    if m[_M_DONE] != 0.0 and index + 1 < n:
        index += 1
        # Carry the throttle integrator (and the clock) across, so the next entry starts from
        # the present trim.
        throttle_integral, t_prev = m[_M_THRI], m[_M_TPREV]
        _leg_initial_nb(s, par[index], m)
        m[_M_THRI] = throttle_integral
        m[_M_TPREV] = t_prev
        mem[1] = index
    p = par[index]
    dt = _step_dt_nb(m[_M_TPREV], s[_S_T])
    kind = p[_P_KIND]
    if kind == _K_LOOP:
        _loop_nb(s, m, p, dt, gamma, out)
    elif kind == _K_SPLIT_S:
        _split_s_nb(s, m, p, dt, gamma, out)
    elif kind == _K_SPIRAL:
        _spiral_nb(s, m, p, dt, gamma, out)
    else:
        _cruise_nb(s, m, p, dt, out)
    if m[_M_DONE] == 0.0:
        code = index * _LEG_CODE + int(m[_M_PHASE])
    elif index == n - 1:
        code = _DONE_CODE
    else:
        # This frame ends the leg; the next one starts the next leg.
        nxt = par[index + 1]
        first = (_LEVEL_ENTRY if nxt[_P_KIND] != _K_CRUISE else _CRUISE if nxt[_P_B] == 0.0 else _LEVEL_TURN)
        code = (index + 1) * _LEG_CODE + first
    mem[0] = code
    return code


# Pursuit parameters: lead flag, projectile speed (m/s), pointing gain (1/s), nz_max (g), p_max
# (rad/s), roll_kp (1/s), closing gain (1/s), tracking range (m), max closing speed (m/s), then
# the loops (feedforward, nz kp, nz ki, speed kp, speed ki), stick limits, roll rate per aileron.
# Memory: code, load-factor and speed integrals, time of the last call (s).
_PURSUIT_WORDS = 4


@njit(cache=True)
def _pursuit_step_nb(s, o, p, m, out):
    """One frame of :class:`Pursuit`: own state words ``s``, the target's ``o``. Returns the phase code."""
    t = s[_S_T]
    dt = _step_dt_nb(m[3], t)
    nz_cmd, p_cmd, rng, target_speed_los, own_speed = _pursuit_nb(
        s[_S_QUAT:_S_QUAT + 4], s[_S_POS:_S_POS + 3], s[_S_VNED:_S_VNED + 3], s[_S_EYE:_S_EYE + 3],
        o[_S_POS:_S_POS + 3], o[_S_VNED:_S_VNED + 3], p[0] != 0.0, p[1], p[2], p[3], p[4], p[5])
    elevator, nzi = _elevator_nb(nz_cmd, s[_S_NZ], m[1], dt, p[9], p[10], p[11], p[14], p[15])
    # Speed: the target's speed along the line of sight (what the chaser must match to hold
    # the range when pointing at it) plus a closing speed proportional to the range error.
    closing = _clip_nb(p[6] * (rng - p[7]), -p[8], p[8])
    v_cmd = max(target_speed_los + closing, 0.0)
    throttle, thri = _throttle_nb(v_cmd, own_speed, m[2], dt, p[12], p[13])
    m[1] = nzi
    m[2] = thri
    m[3] = t
    if m[0] == _CLOSING and rng < 1.2 * p[7]:
        m[0] = _TRACKING
    out[0] = elevator
    out[1] = _clip_nb(p_cmd / p[16], -1.0, 1.0)
    out[2] = 0.0
    out[3] = throttle
    return int(m[0])


# Formation parameters: offset (3, m), bandwidth (rad/s), damping, integral gain, integral
# limit (m/s^2), along-track gain (1/s), nz_max (g), p_max (rad/s), roll_kp (1/s), join radius
# (m), then the loops as the pursuit's. Memory: code, integrals, last time (s), position integral (3, m s).
_FORMATION_WORDS = 7


@njit(cache=True)
def _formation_step_nb(s, o, p, m, out):
    """One frame of :class:`Formation`: own state words ``s``, the leader's ``o``. Returns the phase code."""
    t = s[_S_T]
    dt = _step_dt_nb(m[3], t)
    nz_cmd, p_cmd, v_cmd, own_speed, distance, integral = _formation_nb(
        s[_S_QUAT:_S_QUAT + 4], s[_S_POS:_S_POS + 3], s[_S_VNED:_S_VNED + 3], o[_S_QUAT:_S_QUAT + 4],
        o[_S_POS:_S_POS + 3], o[_S_VNED:_S_VNED + 3], o[_S_OMEGA:_S_OMEGA + 3], p[0:3], m[4:7], dt,
        m[0] == _STATION, p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10])
    elevator, nzi = _elevator_nb(nz_cmd, s[_S_NZ], m[1], dt, p[12], p[13], p[14], p[17], p[18])
    throttle, thri = _throttle_nb(v_cmd, own_speed, m[2], dt, p[15], p[16])
    m[1] = nzi
    m[2] = thri
    m[3] = t
    m[4:7] = integral
    if m[0] == _JOINING and distance < p[11]:
        m[0] = _STATION
    out[0] = elevator
    out[1] = _clip_nb(p_cmd / p[19], -1.0, 1.0)
    out[2] = 0.0
    out[3] = throttle
    return int(m[0])


# ============================================================================ pilot base
@dataclass(frozen=True)
class PilotMemory:
    """Explicit state of a pilot: what its compiled law reads and writes.

    Attributes
    ----------
    phase : str
        Current phase name (``Pilot.DONE`` once done).
    words : ndarray
        The law's memory as float64 words (the kernel's layout, in the pilot's class: phase
        code, integrators, the time of the last call in s, references such as the maneuver
        plane, the entry Mach number or the held altitude).
    done : bool
        All phases flown.
    """

    phase: str
    words: np.ndarray
    done: bool = False


class Pilot:
    """A pilot: a pure compiled law, an explicit memory, and a record of phases.

    Subclasses implement :meth:`_pack` (the law's parameters as a float64 array, from the
    pilot's attributes as they are at the first call), :meth:`_initial_words`, :meth:`_run`
    (the kernel call) and :meth:`_phase_name`.

    Parameters
    ----------
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    #: Phase name reported once the pilot has finished (it keeps flying level).
    DONE = "done"

    def __init__(self, gains: LoopGains | None = None):
        self.gains = gains or LoopGains()
        self.phases: list[Phase] = []
        self._words = None          # memory of the flight under way (None before the first call)
        self._params = None         # parameters packed at its first call
        self._code = None           # phase code of the last call
        self._out = np.zeros(4)     # controls of the last call

    # -- to implement
    def _pack(self) -> np.ndarray:
        raise NotImplementedError

    def _initial_words(self, state: VehicleState, other: VehicleState | None, params: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _run(self, state, other, params, words, out) -> int:
        raise NotImplementedError

    def _phase_name(self, code: int) -> str:
        return self.DONE if code == _DONE_CODE else PHASE_NAMES[code]

    # -- the pure interface
    def initial_memory(self, state: VehicleState, other: VehicleState | None = None) -> PilotMemory:
        """The memory at the first call, from the own ``state`` and the reference aircraft's ``other``
        (None for a pilot that needs none)."""
        words = self._initial_words(state, other, self._pack())
        code = int(words[0])
        return PilotMemory(self._phase_name(code), words, code == _DONE_CODE)

    def law(self, state: VehicleState, other: VehicleState | None, memory: PilotMemory):
        """Pure: ``(Controls, new memory)`` for the own ``state`` and the reference aircraft's ``other``
        (at the start of the frame; None for a pilot that needs none); ``memory`` is not changed."""
        words = memory.words.copy()
        out = np.empty(4)
        code = self._run(state, other, self._pack(), words, out)
        return Controls(*out.tolist()), PilotMemory(self._phase_name(code), words, code == _DONE_CODE)

    # -- stateful wrapper
    def controls(self, state: VehicleState, other_state: VehicleState | None = None) -> Controls:
        """Commands for the own ``state`` and the reference aircraft's ``other_state`` (None for a pilot
        that needs none); keeps the new memory and records phase changes."""
        return Controls(*self.command(state, other_state).tolist())

    def command(self, state: VehicleState, other_state: VehicleState | None = None) -> np.ndarray:
        """What :meth:`controls` does for the own ``state`` and the reference aircraft's ``other_state``,
        without making a :class:`Controls`: the commands as an array (elevator, aileron, rudder,
        throttle; dimensionless, JSBSim's signs), overwritten by the next call (copy it to keep
        it). What the simulator calls every frame."""
        if self._words is None:
            self._params = self._pack()
            self._words = self._initial_words(state, other_state, self._params)
        code = self._run(state, other_state, self._params, self._words, self._out)
        if code != self._code:
            self._code = code
            self._record_phase(self._phase_name(code), state.t)
        return self._out

    @property
    def memory(self) -> PilotMemory | None:
        """The memory after the last :meth:`controls` (a copy), None before the first."""
        if self._words is None:
            return None
        return PilotMemory(self._phase_name(self._code), self._words.copy(), self._code == _DONE_CODE)

    def _record_phase(self, name: str, t: float) -> None:
        current = self.phases[-1] if self.phases else None
        if current is not None and current.name == name and math.isnan(current.t_end):
            return
        if current is not None and math.isnan(current.t_end):
            current.t_end = t
        if name != self.DONE:
            self.phases.append(Phase(name, t))

    def finish(self, t: float) -> None:
        """Close the phase still open at time ``t`` (s), e.g. at the end of a run."""
        if self.phases and math.isnan(self.phases[-1].t_end):
            self.phases[-1].t_end = t

    def reset(self) -> None:
        """Forget the memory and the phase record."""
        self._words = self._params = self._code = None
        self.phases = []

    @property
    def phase(self) -> str | None:
        """The current phase name (None before the first call)."""
        return None if self._words is None else self._phase_name(self._code)

    @property
    def done(self) -> bool:
        """True once the maneuver has flown all its phases."""
        return self._code == _DONE_CODE

    def _loop_params(self) -> list:
        """The outer loops' gains and the FCS's limits, in the kernels' order."""
        g = self.gains
        return [g.nz_feedforward, g.nz_kp, g.nz_ki, g.speed_kp, g.speed_ki, ELEVATOR_LIMITS[0],
                ELEVATOR_LIMITS[1], ROLL_RATE_PER_AILERON]


def _check_maneuver_args(load_factor, roll_rate, onset, entry_duration, exit_duration):
    require_in_range("load_factor", load_factor, 1.0, 9.0, lo_open=True, unit=" g")
    require_in_range("roll_rate", roll_rate, 0.0, 2 * math.pi, lo_open=True, unit=" rad/s")
    require_positive("onset", onset)
    require_positive("entry_duration", entry_duration, allow_zero=True)
    require_positive("exit_duration", exit_duration, allow_zero=True)


class _Legs(Pilot):
    """A pilot flown by the legs kernel (:func:`_legs_nb`): a maneuver or cruise (one leg) or a
    :class:`Sequence` of them. Its memory words: phase code, leg index, the leg's memory."""

    def _legs(self) -> list:
        return [self]

    def _pack(self) -> np.ndarray:
        return np.array([leg._leg_params() for leg in self._legs()], dtype=np.float64)

    def _leg_row(self, kind: float, nz: float, p: float, onset: float, entry: float, exit_: float,
                 extra: tuple) -> list:
        g = self.gains
        return [kind, nz, p, onset, entry, exit_, self.throttle_trim, g.nz_feedforward, g.nz_kp, g.nz_ki,
                g.roll_kp, g.speed_kp, g.speed_ki, getattr(self, "RESPONSE_LAG", 0.0),
                getattr(self, "LEVEL_BANDWIDTH", 0.0), getattr(self, "LEVEL_TOLERANCE", 0.0), *extra,
                ELEVATOR_LIMITS[0], ELEVATOR_LIMITS[1], ROLL_RATE_PER_AILERON]

    def _initial_words(self, state, other, params) -> np.ndarray:
        return _legs_initial_nb(state.words, params)

    def _run(self, state, other, params, words, out) -> int:
        return _legs_nb(state.words, params, words, out)


# ============================================================================ maneuvers
class Maneuver(_Legs):
    """Common machinery of the loop, split S and spiral pilots.

    Parameters
    ----------
    load_factor : float
        Normal load factor held in the maneuver, g (4 for the paper's cases).
    roll_rate : float
        Roll rate of the rolling phases, rad/s.
    onset : float
        Rate at which the load factor command moves (up to ``load_factor`` and back), g/s.
    entry_duration, exit_duration : float
        Straight and level flight before and after, s (the exit also lasts until the
        flight path is within ``LEVEL_TOLERANCE`` of level, at most three times as long).
    throttle_trim : float
        Throttle to start from (the trimmed one), dimensionless, 0 to 1; the throttle then
        holds the entry Mach number, saturating at idle or full afterburner.
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    PHASES: tuple[str, ...] = ()
    KIND = 0.0
    # The paper's amplitude (Section 8.4: 4 g at Mach 1); :meth:`scaled` multiplies all three.
    BASE_LOAD_FACTOR = 4.0              # g
    BASE_ROLL_RATE = math.radians(60.0)  # rad/s
    BASE_ONSET = 2.0                    # g/s
    LEVEL_BANDWIDTH = 0.25   # rad/s, flight-path return in the entry and exit
    RESPONSE_LAG = AIRCRAFT.loops.response_lag_s   # s, load factor behind its command (FCS, pitch dynamics)
    LEVEL_TOLERANCE = math.radians(1.0)   # flight-path angle that ends the level exit

    def __init__(self, load_factor: float = BASE_LOAD_FACTOR, roll_rate: float = BASE_ROLL_RATE,
                 onset: float = BASE_ONSET, entry_duration: float = 2.0, exit_duration: float = 6.0,
                 throttle_trim: float = 0.7, gains: LoopGains | None = None):
        super().__init__(gains)
        _check_maneuver_args(load_factor, roll_rate, onset, entry_duration, exit_duration)
        self.load_factor = float(load_factor)
        self.roll_rate = float(roll_rate)
        self.onset = float(onset)
        self.entry_duration = float(entry_duration)
        self.exit_duration = float(exit_duration)
        self.throttle_trim = float(require_in_range("throttle_trim", throttle_trim, 0.0, 1.0))

    @classmethod
    def scaled(cls, amplitude: float, **kwargs):
        """The maneuver at ``amplitude`` times the paper's: ``amplitude * 4`` g, and the
        roll rate and g onset multiplied by ``amplitude`` (2 gives 8 g, 120 deg/s)."""
        amplitude = require_positive("amplitude", amplitude)
        return cls(load_factor=cls.BASE_LOAD_FACTOR * amplitude,
                   roll_rate=cls.BASE_ROLL_RATE * amplitude,
                   onset=cls.BASE_ONSET * amplitude, **kwargs)

    def _extra(self) -> tuple:
        """The kind-specific parameters ``_P_A`` .. ``_P_E`` of the leg kernel."""
        return (0.0, 0.0, 0.0, 0.0, 0.0)

    def _leg_params(self) -> list:
        return self._leg_row(self.KIND, self.load_factor, self.roll_rate, self.onset, self.entry_duration,
                             self.exit_duration, self._extra())


class Loop(Maneuver):
    """Inside loop in the vertical plane of the entry track.

    Phases: ``level entry``, ``pull-up`` (flight path 0-90 deg), ``over the top``
    (90-270 deg, inverted at 180), ``pull-out`` (270 deg to a few deg short of 360:
    the load factor winds down to 1 g at the onset rate over the last few degrees),
    ``level exit``. The load factor is held at ``load_factor`` from the pull-up to the
    pull-out, and the wings are held in the loop plane (the Euler roll angle is
    undefined with the nose vertical). The law: :func:`_loop_nb`.
    """

    PHASES = ("level entry", "pull-up", "over the top", "pull-out", "level exit")
    KIND = _K_LOOP


class SplitS(Maneuver):
    """Split S: half roll to inverted, pull through the vertical to level flight the other way.

    Phases: ``level entry``, ``half roll`` (at ``roll_rate``, holding 1 g, until the
    bank is within 10 deg of 180), ``pull-through`` (``load_factor`` until the flight
    path has turned nearly 180 deg in the vertical plane, less the wind-down margin;
    wings held in the plane; throttle at idle, as a pilot would to limit the speed
    gained in the dive), ``level exit``. The law: :func:`_split_s_nb`.
    """

    PHASES = ("level entry", "half roll", "pull-through", "level exit")
    KIND = _K_SPLIT_S
    ROLL_DONE = math.radians(170.0)
    PULL_THROTTLE = 0.0

    def _extra(self) -> tuple:
        return (self.ROLL_DONE, self.PULL_THROTTLE, 0.0, 0.0, 0.0)


class Spiral(Maneuver):
    """Descending spiral: a steady banked turn at ``load_factor`` with the nose held low.

    Phases: ``level entry``, ``roll-in`` (to the spiral bank at ``roll_rate``),
    ``spiral`` (``load_factor`` held; the bank set so the flight path angle holds
    ``descent_angle``; until the track has turned ``turn_angle``), ``roll-out`` (wings
    level at ``roll_rate``), ``level exit`` (pull out of the descent to level flight).
    The law: :func:`_spiral_nb`.

    Parameters
    ----------
    load_factor : float
        Normal load factor held in the spiral, g.
    roll_rate : float
        Roll rate of the roll-in and roll-out, rad/s.
    onset : float
        Rate at which the load factor command moves, g/s.
    turn_angle : float
        Heading change of the spiral, rad (one full turn by default).
    descent_angle : float
        Flight-path angle held in the spiral, rad (< 0, descending).
    direction : int
        Turn direction, a sign (dimensionless): +1 turns right, -1 left.

    The other keywords are :class:`Maneuver`'s.
    """

    PHASES = ("level entry", "roll-in", "spiral", "roll-out", "level exit")
    KIND = _K_SPIRAL
    BANK_TOLERANCE = math.radians(5.0)
    GAMMA_TO_BANK = 1.0   # rad of extra bank per rad of flight-path angle above the target

    def __init__(self, load_factor: float = Maneuver.BASE_LOAD_FACTOR,
                 roll_rate: float = Maneuver.BASE_ROLL_RATE, onset: float = Maneuver.BASE_ONSET,
                 *, turn_angle: float = 2 * math.pi, descent_angle: float = math.radians(-15.0),
                 direction: int = 1, **kwargs):
        super().__init__(load_factor, roll_rate, onset, **kwargs)
        self.turn_angle = require_positive("turn_angle", turn_angle)
        self.descent_angle = require_in_range("descent_angle", descent_angle, -math.pi / 3, 0.0,
                                              unit=" rad")
        if direction not in (1, -1):
            raise DualdomeInputError(f"direction: must be +1 (right) or -1 (left), got {direction!r}")
        self.direction = direction

    def _extra(self) -> tuple:
        return (self.turn_angle, self.descent_angle, float(self.direction), self.BANK_TOLERANCE,
                self.GAMMA_TO_BANK)

    def spiral_bank(self, gamma: float) -> float:
        """Bank (rad, > 0) that holds ``descent_angle`` at ``load_factor``, with feedback on the present
        flight-path angle ``gamma`` (rad)."""
        return float(_spiral_bank_nb(float(gamma), np.array(self._leg_params())))


# ============================================================================ sequence
class Sequence(_Legs):
    """Several maneuvers flown back to back; phase names are prefixed ``"<label>: "``.

    The simulator's default scenario: aircraft A flies loop, split S and spiral in turn,
    while B pursues. Each maneuver starts from where the last one's level exit left
    the aircraft, with the throttle integrator carried across. The legs are flown by one
    kernel (:func:`_legs_nb`), each with its own parameters (read at the first call).

    Parameters
    ----------
    maneuvers : sequence of Pilot
        The maneuvers (:class:`Loop`, :class:`SplitS`, :class:`Spiral` or :class:`Cruise`; each
        with its own parameters; they are not used elsewhere).
    labels : sequence of str, optional
        Names for the phase prefixes (class names, lower case, by default).
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    def __init__(self, maneuvers, labels=None, gains: LoopGains | None = None):
        super().__init__(gains)
        self.maneuvers = list(maneuvers)
        if not self.maneuvers:
            raise DualdomeInputError("maneuvers: need at least one maneuver")
        bad = [m for m in self.maneuvers if not hasattr(m, "_leg_params")]
        if bad:
            raise DualdomeInputError(f"maneuvers: a sequence flies Loop, SplitS, Spiral and Cruise legs, "
                                     f"got {type(bad[0]).__name__}")
        self.labels = list(labels) if labels is not None else [
            type(m).__name__.lower() for m in self.maneuvers]
        if len(self.labels) != len(self.maneuvers):
            raise DualdomeInputError(
                f"labels: {len(self.labels)} labels for {len(self.maneuvers)} maneuvers")
        self._names: dict[int, str] = {}

    @classmethod
    def default(cls, amplitude: float = 1.0, throttle_trim: float = 0.7) -> "Sequence":
        """Loop, split S and spiral at ``amplitude`` (a ratio) times the paper's 4 g case, each starting
        from the throttle ``throttle_trim`` (dimensionless, 0 to 1)."""
        return cls([Loop.scaled(amplitude, throttle_trim=throttle_trim),
                    SplitS.scaled(amplitude, throttle_trim=throttle_trim),
                    Spiral.scaled(amplitude, throttle_trim=throttle_trim)],
                   labels=["loop", "split S", "spiral"])

    def _legs(self) -> list:
        self._names = {}              # the labels as they are now (packed at a flight's first call)
        return self.maneuvers

    def _phase_name(self, code: int) -> str:
        name = self._names.get(code)
        if name is None:
            name = self.DONE if code == _DONE_CODE else \
                f"{self.labels[code // _LEG_CODE]}: {PHASE_NAMES[code % _LEG_CODE]}"
            self._names[code] = name
        return name


# ============================================================================ two-aircraft pilots
class Cruise(_Legs):
    """Straight and level flight, or a level turn: holds altitude, track and speed.

    Parameters
    ----------
    altitude, track, speed : float or None
        Altitude (m), track angle from north (rad) and true airspeed (m/s) to hold;
        None holds the values at the first call.
    bank : float
        0 for straight flight; otherwise a level turn at this bank (rad, > 0 right)
        and ``track`` is ignored.
    throttle_trim : float
        Throttle to start from (the trimmed one), dimensionless, 0 to 1.
    duration : float or None
        With a duration (s) the pilot is ``done`` after it (a leg of a :class:`Sequence`);
        None flies on for ever.
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).

    Phases: ``cruise`` (or ``level turn``). The law: :func:`_cruise_nb`.
    """

    def __init__(self, altitude=None, track=None, speed=None, bank: float = 0.0,
                 throttle_trim: float = 0.7, duration: float | None = None,
                 gains: LoopGains | None = None):
        super().__init__(gains)
        self.duration = None if duration is None else require_positive("duration", duration)
        self.altitude = None if altitude is None else require_number("altitude", altitude)
        self.track = None if track is None else require_number("track", track)
        self.speed = None if speed is None else require_positive("speed", speed)
        self.bank = require_in_range("bank", bank, -math.radians(80), math.radians(80), unit=" rad")
        self.throttle_trim = require_in_range("throttle_trim", throttle_trim, 0.0, 1.0)
        self.nz_max = 6.0
        self.p_max = math.radians(90.0)

    def _leg_params(self) -> list:
        def held(x):
            return math.nan if x is None else x
        return self._leg_row(_K_CRUISE, self.nz_max, self.p_max, 0.0, 0.0, 0.0,
                             (math.inf if self.duration is None else self.duration, self.bank,
                              held(self.altitude), held(self.track), held(self.speed)))


def _pointing_accel(state: VehicleState, aim_ned: np.ndarray, aim_rate_ned: np.ndarray,
                    gain: float) -> np.ndarray:
    """Acceleration (NED) that turns the nose onto the direction ``aim_ned``.

    Feedforward: the centripetal acceleration ``omega x v`` that keeps the flight path
    turning with the aim direction (``aim_rate_ned``, rad/s); feedback: ``gain * V`` times
    the part of the aim direction perpendicular to the nose.
    """
    return _pointing_accel_nb(np.asarray(state.quat_body_from_ned, dtype=float),
                              np.asarray(state.velocity_ned, dtype=float),
                              np.asarray(aim_ned, dtype=float), np.asarray(aim_rate_ned, dtype=float),
                              float(gain))


class Pursuit(Pilot):
    """Pursuit of the other aircraft (the noncooperative mode).

    ``mode="pure"`` points the nose at the target; ``mode="lead"`` points it at the gun
    lead point, where a projectile fired now at ``projectile_speed`` relative to the
    chaser would meet the target if it kept its velocity: aim ``r + (v_t - v_c) tau``,
    ``tau = R / projectile_speed``. The throttle closes the range to
    ``tracking_range`` and holds it.

    Phases: ``closing`` until the range is within 20 % of the tracking range, then
    ``tracking``. The law: :func:`_pursuit_step_nb`.

    Parameters
    ----------
    mode : {"pure", "lead"}
    tracking_range : float
        Range held behind the target, m (1,500 ft by default).
    projectile_speed : float
        For lead pursuit, m/s (about the M61 cannon's muzzle speed).
    pointing_gain : float
        Rate at which the nose is turned onto the aim direction, 1/s.
    closing_gain : float
        Closing speed per m of range error, 1/s.
    max_closing_speed : float
        Largest closing speed commanded, m/s.
    nz_max : float
        Load factor the chaser may pull, g.
    throttle_trim : float
        Throttle to start from (the trimmed one), dimensionless, 0 to 1.
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    def __init__(self, mode: str = "pure", tracking_range: float = 457.2,
                 projectile_speed: float = 1000.0, pointing_gain: float = 0.6,
                 closing_gain: float = 0.08, max_closing_speed: float = 80.0,
                 nz_max: float = 6.0, throttle_trim: float = 0.7, gains: LoopGains | None = None):
        super().__init__(gains)
        if mode not in ("pure", "lead"):
            raise DualdomeInputError(f"mode: must be 'pure' or 'lead', got {mode!r}")
        self.mode = mode
        self.tracking_range = require_positive("tracking_range", tracking_range)
        self.projectile_speed = require_positive("projectile_speed", projectile_speed)
        self.pointing_gain = require_positive("pointing_gain", pointing_gain)
        self.closing_gain = require_positive("closing_gain", closing_gain)
        self.max_closing_speed = require_positive("max_closing_speed", max_closing_speed)
        self.nz_max = require_in_range("nz_max", nz_max, 1.0, 9.0, unit=" g")
        self.throttle_trim = require_in_range("throttle_trim", throttle_trim, 0.0, 1.0)
        self.p_max = math.radians(150.0)

    def _pack(self) -> np.ndarray:
        return np.array([1.0 if self.mode == "lead" else 0.0, self.projectile_speed, self.pointing_gain,
                         self.nz_max, self.p_max, self.gains.roll_kp, self.closing_gain, self.tracking_range,
                         self.max_closing_speed, *self._loop_params()], dtype=np.float64)

    def _initial_words(self, state, other, params) -> np.ndarray:
        """``closing``, the throttle integrator at the trim (the states are not used)."""
        return np.array([_CLOSING, 0.0, self.throttle_trim, math.nan])

    def _run(self, state, other, params, words, out) -> int:
        if other is None:
            raise DualdomeInputError("other_state: the pursuit pilot needs the target's state")
        return _pursuit_step_nb(state.words, other.words, params, words, out)

    def aim_vector(self, state: VehicleState, target: VehicleState) -> np.ndarray:
        """Aim direction (NED, not normalized, m) from the own ``state``'s eye: the ``target``'s position
        (pure) or the lead point."""
        r = target.position_ned - state.eye_position_ned
        return self._aim(r, target.velocity_ned - state.velocity_ned)

    def _aim(self, r: np.ndarray, rel_v: np.ndarray) -> np.ndarray:
        if self.mode == "pure":
            return r
        return r + rel_v * (_norm(r) / self.projectile_speed)


@njit(cache=True)
def _pursuit_nb(quat, position, velocity, eye_body, target_position, target_velocity, lead,
                projectile_speed, pointing_gain, nz_max, p_max, roll_kp):
    """Kernel of :meth:`Pursuit.law`: (nz_cmd g, p_cmd rad/s, range m, target speed along
    the line of sight m/s, own speed m/s). Same steps as ``aim_vector``,
    ``_pointing_accel`` and ``lift_vector_steering``."""
    c = dcm_from_quat(quat)
    r = target_position - (position + c.T @ eye_body)
    rel_v = target_velocity - velocity
    rng = math.sqrt(r @ r)
    los_rate = cross3(r, rel_v) / max(rng * rng, 1.0)
    aim = r + rel_v * (rng / projectile_speed) if lead else r
    accel = _pointing_accel_nb(quat, velocity, aim, los_rate, pointing_gain)
    nz_cmd, p_cmd = _steer_nb(accel, quat, nz_max, p_max, roll_kp)
    return nz_cmd, p_cmd, rng, (target_velocity @ r) / max(rng, 1.0), math.sqrt(velocity @ velocity)


def heading_frame_offset(leader: VehicleState, offset: np.ndarray) -> np.ndarray:
    """The ``offset`` (m) given in the heading frame of ``leader`` (x along its horizontal track,
    y to the right, z down), in NED components, m."""
    chi = track_angle(leader)
    c, s = math.cos(chi), math.sin(chi)
    x, y, z = offset
    return np.array([c * x - s * y, s * x + c * y, z])


def _ned_to_heading(v_ned: np.ndarray, chi: float) -> np.ndarray:
    """NED components to the heading frame of track angle ``chi`` (inverse of
    :func:`heading_frame_offset`)."""
    c, s = math.cos(chi), math.sin(chi)
    return np.array([c * v_ned[0] + s * v_ned[1], -s * v_ned[0] + c * v_ned[1], v_ned[2]])


def track_rate(state: VehicleState) -> float:
    """Rate of change of the track angle of ``state``, rad/s, from the body rates via the Euler rates."""
    phi, theta, _ = attitude_angles(state)
    p, q, r = state.omega_body
    return (q * math.sin(phi) + r * math.cos(phi)) / max(math.cos(theta), 1e-3)


@njit(cache=True)
def _heading_offset_nb(chi, x):
    c, s = math.cos(chi), math.sin(chi)
    out = np.empty(3)
    out[0] = c * x[0] - s * x[1]
    out[1] = s * x[0] + c * x[1]
    out[2] = x[2]
    return out


@njit(cache=True)
def _formation_nb(quat, position, velocity, lead_quat, lead_position, lead_velocity, lead_omega,
                  offset, integral, dt, on_station, wn, zeta, ki, integral_limit, along_gain,
                  nz_max, p_max, roll_kp):
    """Kernel of :meth:`Formation.law` (the same steps as :meth:`Formation.station`,
    :func:`heading_frame_offset`, :func:`track_rate` and :func:`lift_vector_steering`).

    Returns (nz_cmd g, p_cmd rad/s, speed command m/s, own speed m/s, distance to the
    station m, new position integral in the leader's heading frame m s)."""
    chi = math.atan2(lead_velocity[1], lead_velocity[0])
    rel = _heading_offset_nb(chi, offset)
    euler = euler321_from_quat(lead_quat)
    phi, theta = euler[0], euler[1]
    chi_dot = (lead_omega[1] * math.sin(phi) + lead_omega[2] * math.cos(phi)) / max(math.cos(theta), 1e-3)
    omega = np.array([0.0, 0.0, chi_dot])
    v_st = lead_velocity + cross3(omega, rel)
    a_st = cross3(omega, v_st)                 # the station turns with the leader
    e = lead_position + rel - position
    ev = v_st - velocity
    # The integral is kept in the leader's heading frame: in a steady turn the offset it
    # cancels turns with the leader.
    new_integral = integral.copy()
    if on_station:
        c, s = math.cos(chi), math.sin(chi)
        new_integral[0] += (c * e[0] + s * e[1]) * dt
        new_integral[1] += (-s * e[0] + c * e[1]) * dt
        new_integral[2] += e[2] * dt
        limit = integral_limit / max(ki, 1e-12)
        norm = math.sqrt(new_integral @ new_integral)
        if norm > limit:
            new_integral = new_integral * (limit / norm)
    accel = a_st + wn * wn * e + 2.0 * zeta * wn * ev + ki * _heading_offset_nb(chi, new_integral)
    nz_cmd, p_cmd = _steer_nb(accel, quat, nz_max, p_max, roll_kp)
    speed = math.sqrt(velocity @ velocity)
    u = velocity / max(speed, 1.0)
    # Along the track: the station's speed plus a closure on the along-track error.
    v_cmd = v_st @ u + min(max(along_gain * (e @ u), -30.0), 30.0)
    return nz_cmd, p_cmd, v_cmd, speed, math.sqrt(e @ e), new_integral


class Formation(Pilot):
    """Formation keeping: hold a station relative to the leader (the cooperative mode).

    The station is ``offset`` (m) in the leader's heading frame (x along its track,
    y right, z down): (-150, 150, 0) is 150 m back and 150 m to the right at the same
    altitude. Position and velocity errors give a commanded acceleration (a
    second-order return at ``bandwidth`` rad/s, damping ``damping``) plus the leader's
    turn; its part across the flight path is flown by lift-vector steering, its part
    along it by the throttle through a speed command. On station an integral of the
    position error (gain ``integral_ratio * bandwidth**3``, limited to 0.2 g) removes the
    steady offset left by what the steering does not model (lift is not exactly along
    body -z, thrust and drag components).

    Phases: ``joining`` until within 30 m of the station, then ``station``. The law:
    :func:`_formation_step_nb`.

    Parameters
    ----------
    offset : array_like (3,)
        The station, leader's heading frame, m.
    bandwidth : float
        Natural frequency of the return to station, rad/s.
    damping : float
        Its damping ratio.
    integral_ratio : float
        Ratio setting the integral gain, ``integral_ratio * bandwidth**3`` (dimensionless).
    nz_max : float
        Load factor the wingman may pull, g.
    throttle_trim : float
        Throttle to start from (the trimmed one), dimensionless, 0 to 1.
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    INTEGRAL_LIMIT = 0.2 * G0   # m/s^2, most the integral term may command
    ALONG_TRACK_GAIN = 0.1      # 1/s, closing speed per m of along-track error (speed
                                # responds slowly to throttle: a low gain avoids overshoot)

    def __init__(self, offset=(-150.0, 150.0, 0.0), bandwidth: float = 0.35, damping: float = 0.9,
                 integral_ratio: float = 0.15, nz_max: float = 5.0, throttle_trim: float = 0.7,
                 gains: LoopGains | None = None):
        super().__init__(gains)
        self.offset = np.asarray(offset, dtype=float).reshape(-1)
        if self.offset.shape != (3,) or not np.all(np.isfinite(self.offset)):
            raise DualdomeInputError(f"offset: must be 3 finite numbers (m), got {offset!r}")
        self.bandwidth = require_positive("bandwidth", bandwidth)
        self.damping = require_positive("damping", damping)
        self.integral_gain = require_positive("integral_ratio", integral_ratio, allow_zero=True) * bandwidth ** 3
        self.nz_max = require_in_range("nz_max", nz_max, 1.0, 9.0, unit=" g")
        self.throttle_trim = require_in_range("throttle_trim", throttle_trim, 0.0, 1.0)
        self.p_max = math.radians(90.0)
        self.join_radius = 30.0

    def _pack(self) -> np.ndarray:
        return np.array([*self.offset, self.bandwidth, self.damping, self.integral_gain, self.INTEGRAL_LIMIT,
                         self.ALONG_TRACK_GAIN, self.nz_max, self.p_max, self.gains.roll_kp, self.join_radius,
                         *self._loop_params()], dtype=np.float64)

    def _initial_words(self, state, other, params) -> np.ndarray:
        """``joining``, the throttle integrator at the trim, no position integral (the states are not used)."""
        return np.array([_JOINING, 0.0, self.throttle_trim, math.nan, 0.0, 0.0, 0.0])

    def _run(self, state, other, params, words, out) -> int:
        if other is None:
            raise DualdomeInputError("other_state: the formation pilot needs the leader's state")
        return _formation_step_nb(state.words, other.words, params, words, out)

    def station(self, leader: VehicleState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Station position (m), velocity (m/s) and acceleration (m/s^2), NED, for the ``leader``'s state."""
        rel = heading_frame_offset(leader, self.offset)
        omega = np.array([0.0, 0.0, track_rate(leader)])
        velocity = leader.velocity_ned + cross3(omega, rel)
        accel = cross3(omega, velocity)   # the station turns with the leader
        return leader.position_ned + rel, velocity, accel

    def station_error(self, state: VehicleState, leader: VehicleState) -> np.ndarray:
        """Station (for the ``leader``'s state) minus the own CG position of ``state``, NED, m."""
        return self.station(leader)[0] - state.position_ned
