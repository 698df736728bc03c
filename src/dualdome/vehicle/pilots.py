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
memory)``; ``memory`` is a frozen dataclass (phase machine, integrators, references) that
the law never mutates. :meth:`Pilot.controls` is the convenient stateful wrapper: it keeps
the latest memory on the object and records the named phases with their start and end
times in :attr:`Pilot.phases`, for plots labelled as the paper's Figs. 11-12.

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
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from ..data_files import aircraft_file
from ..errors import DualdomeInputError, require_in_range, require_number, require_positive
from ..frames import cross3, dcm_from_quat, euler321_from_quat
from ..units import G0
from .state import VehicleState

# The aircraft the pilots fly: its flight-control system and the outer-loop gains tuned on
# it come from its data file (data/aircraft/f16.toml: unit and source on every number).
AIRCRAFT = aircraft_file("f16")
# Roll rate the FCS commands per unit aileron: its roll channel drives p toward
# aileron / fcs/roll-rate-norm rad/s.
ROLL_RATE_PER_AILERON = 1.0 / AIRCRAFT.fcs.roll_rate_norm_per_rad_s   # rad/s
ELEVATOR_LIMITS = (AIRCRAFT.fcs.elevator_min, AIRCRAFT.fcs.elevator_max)   # the FCS clips the stick to these


# Small helpers: the pilots run once per 1/120 s step beside JSBSim (about 10 us a step),
# where numpy's general clip and cross cost several microseconds each.
def _clip(x: float, lo: float, hi: float) -> float:
    """``x`` limited to [lo, hi], as a Python float."""
    return float(lo if x < lo else hi if x > hi else x)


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
    return math.atan2(math.sin(a), math.cos(a))


def _step_dt(memory: LoopMemory, t: float) -> float:
    """Time since the last call (0 at the first), s."""
    return 0.0 if math.isnan(memory.t_prev) else max(t - memory.t_prev, 0.0)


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
    error = nz_cmd - state.load_factor_normal
    pull = gains.nz_feedforward * (nz_cmd - 1.0) + gains.nz_kp * error + memory.nz_integral
    lo, hi = ELEVATOR_LIMITS
    elevator = -pull
    saturated = (elevator <= lo and error > 0.0) or (elevator >= hi and error < 0.0)
    integral = memory.nz_integral if saturated else memory.nz_integral + gains.nz_ki * error * dt
    return _clip(elevator, lo, hi), LoopMemory(integral, memory.throttle_integral, memory.t_prev)


def aileron_for_roll_rate(p_cmd: float) -> float:
    """Lateral stick (dimensionless, -1 to 1) for the roll-rate command ``p_cmd`` (rad/s), through the
    FCS's roll-rate channel."""
    return _clip(p_cmd / ROLL_RATE_PER_AILERON, -1.0, 1.0)


def roll_rate_for_bank(phi_cmd: float, phi: float, p_max: float, gains: LoopGains) -> float:
    """Roll rate (rad/s) toward the bank ``phi_cmd`` (rad) from the present bank ``phi`` (rad) along the
    shorter way, limited to ``p_max`` (rad/s); ``gains`` gives the bank-error gain ``roll_kp``."""
    return _clip(gains.roll_kp * wrap_angle(phi_cmd - phi), -p_max, p_max)


def throttle_for_speed(v_cmd: float, v: float, memory: LoopMemory, dt: float,
                       gains: LoopGains) -> tuple[float, LoopMemory]:
    """Throttle that drives the speed ``v`` to ``v_cmd`` (same unit, m/s or Mach scaled to m/s).

    PI with the integrator clamped to the throttle range (it is the trim throttle).
    ``memory`` holds the integrator (not changed: the new one is returned with the throttle,
    dimensionless, 0 to 1); ``dt`` is the time since the last call, s; ``gains`` the outer
    loops' gains.
    """
    error = v_cmd - v
    integral = _clip(memory.throttle_integral + gains.speed_ki * error * dt, 0.0, 1.0)
    throttle = _clip(integral + gains.speed_kp * error, 0.0, 1.0)
    return throttle, LoopMemory(memory.nz_integral, integral, memory.t_prev)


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


# ============================================================================ pilot base
class Pilot:
    """A pilot: a pure law, an explicit memory, and a record of phases.

    Subclasses implement :meth:`initial_memory` and :meth:`law`; their memory is a frozen
    dataclass with at least ``phase`` (str) and ``done`` (bool) fields.

    Parameters
    ----------
    gains : LoopGains, optional
        Gains of the outer loops (None: :class:`LoopGains`' defaults, the aircraft file's).
    """

    #: Phase name reported once the pilot has finished (it keeps flying level).
    DONE = "done"

    def __init__(self, gains: LoopGains | None = None):
        self.gains = gains or LoopGains()
        self.memory = None
        self.phases: list[Phase] = []

    # -- to implement
    def initial_memory(self, state: VehicleState, other: VehicleState | None):
        """The memory at the first call, from the own ``state`` and the reference aircraft's ``other``
        (None for a pilot that needs none)."""
        raise NotImplementedError

    def law(self, state: VehicleState, other: VehicleState | None, memory):
        """Pure: ``(Controls, new memory)`` for the own ``state`` and the reference aircraft's ``other``
        (at the start of the frame; None for a pilot that needs none); ``memory`` is not changed."""
        raise NotImplementedError

    # -- stateful wrapper
    def controls(self, state: VehicleState, other_state: VehicleState | None = None) -> Controls:
        """Commands for the own ``state`` and the reference aircraft's ``other_state`` (None for a pilot
        that needs none); keeps the new memory and records phase changes."""
        memory = self.memory if self.memory is not None else self.initial_memory(state, other_state)
        ctrl, new_memory = self.law(state, other_state, memory)
        self._record_phase(new_memory.phase, state.t)
        self.memory = new_memory
        return ctrl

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
        self.memory = None
        self.phases = []

    @property
    def phase(self) -> str | None:
        """The current phase name (None before the first call)."""
        return None if self.memory is None else self.memory.phase

    @property
    def done(self) -> bool:
        """True once the maneuver has flown all its phases."""
        return self.memory is not None and self.memory.done


def _check_maneuver_args(load_factor, roll_rate, onset, entry_duration, exit_duration):
    require_in_range("load_factor", load_factor, 1.0, 9.0, lo_open=True, unit=" g")
    require_in_range("roll_rate", roll_rate, 0.0, 2 * math.pi, lo_open=True, unit=" rad/s")
    require_positive("onset", onset)
    require_positive("entry_duration", entry_duration, allow_zero=True)
    require_positive("exit_duration", exit_duration, allow_zero=True)


# ============================================================================ maneuvers
@dataclass(frozen=True)
class ManeuverMemory:
    """Explicit state of a maneuver pilot.

    Attributes
    ----------
    phase : str
        Current phase name.
    t_phase : float
        Start time of the current phase, s.
    loops : LoopMemory
        Integrators of the outer loops.
    e1, plane_normal : ndarray (3,)
        NED unit vectors: initial direction of flight and normal of the maneuver plane
        (loop, split S pull-through); zero when unused.
    plane_angle : float
        Unwrapped angle the flight path has turned in that plane, rad.
    turned : float
        Unwrapped change of the track angle (spiral), rad.
    last_angle : float
        Last wrapped angle used to unwrap ``plane_angle`` or ``turned``, rad.
    mach_ref : float
        Entry Mach number, held by the throttle.
    nz_cmd : float
        Last load-factor command, g (commands change at most at the onset rate).
    done : bool
        All phases flown.
    """

    phase: str
    t_phase: float
    loops: LoopMemory
    e1: np.ndarray = field(default_factory=lambda: np.zeros(3))
    plane_normal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    plane_angle: float = 0.0
    turned: float = 0.0
    last_angle: float = 0.0
    mach_ref: float = 1.0
    nz_cmd: float = 1.0
    done: bool = False


class Maneuver(Pilot):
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
    # The paper's amplitude (Section 8.4: 4 g at Mach 1); :meth:`scaled` multiplies all three.
    BASE_LOAD_FACTOR = 4.0              # g
    BASE_ROLL_RATE = math.radians(60.0)  # rad/s
    BASE_ONSET = 2.0                    # g/s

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

    def initial_memory(self, state, other=None) -> ManeuverMemory:
        """Memory at the first call: ``level entry`` from the own ``state`` (its Mach number is the
        one held; ``other`` is not used)."""
        return ManeuverMemory(phase="level entry", t_phase=state.t,
                              loops=LoopMemory(throttle_integral=self.throttle_trim),
                              mach_ref=state.mach, nz_cmd=state.load_factor_normal)

    # -- pieces shared by the phases
    def _exit_margin(self, state) -> float:
        """Flight-path angle (rad) turned while the load factor winds down from
        ``load_factor`` to 1 g at the onset rate, plus what the aircraft turns in its
        response lag (``RESPONSE_LAG``): the exit starts that much early."""
        speed = max(_norm(state.velocity_ned), 50.0)
        excess = self.load_factor - 1.0
        turn_rate = excess * G0 / speed
        return max(math.radians(3.0),
                   turn_rate * (0.5 * excess / self.onset + self.RESPONSE_LAG))

    def _fly(self, state, memory: ManeuverMemory, nz_target: float, p_cmd: float, dt: float,
             throttle: float | None = None, **changes) -> tuple[Controls, ManeuverMemory]:
        """Controls for a load-factor target and a roll-rate command; ``changes`` are
        other memory fields to set (one ``replace`` per step: it is not cheap)."""
        # The load factor command follows its target at the onset rate (g/s), both ways:
        # no step in g between phases. The throttle (unless given) holds the entry Mach
        # number, the speed of sound taken from the state's own Mach and airspeed.
        step = self.onset * dt
        nz_cmd = memory.nz_cmd + _clip(nz_target - memory.nz_cmd, -step, step)
        elevator, loops = elevator_for_load_factor(nz_cmd, state, memory.loops, dt, self.gains)
        if throttle is None:
            a_sound = state.true_airspeed / max(state.mach, 1e-6)
            throttle, loops = throttle_for_speed(memory.mach_ref * a_sound, state.true_airspeed,
                                                 loops, dt, self.gains)
        loops = LoopMemory(loops.nz_integral, loops.throttle_integral, state.t)
        return (Controls(elevator, aileron_for_roll_rate(p_cmd), 0.0, throttle),
                replace(memory, loops=loops, nz_cmd=nz_cmd, **changes))

    LEVEL_BANDWIDTH = 0.25   # rad/s, flight-path return in the entry and exit
    RESPONSE_LAG = AIRCRAFT.loops.response_lag_s   # s, load factor behind its command (FCS, pitch dynamics)
    LEVEL_TOLERANCE = math.radians(1.0)   # flight-path angle that ends the level exit

    def _level(self, state, memory, dt, gamma_cmd: float = 0.0, **changes):
        accel = level_flight_accel(state, gamma_cmd, bandwidth=self.LEVEL_BANDWIDTH)
        nz_cmd, p_cmd = lift_vector_steering(accel, state,
                                             nz_max=self.load_factor, p_max=self.roll_rate,
                                             gains=self.gains)
        return self._fly(state, memory, nz_cmd, p_cmd, dt, **changes)

    @staticmethod
    def _next(memory: ManeuverMemory, phase: str, t: float, **changes) -> ManeuverMemory:
        return replace(memory, phase=phase, t_phase=t, **changes)

    @staticmethod
    def _start_plane(state) -> tuple[np.ndarray, np.ndarray]:
        """Initial flight direction (horizontal) and plane normal (body y made horizontal)."""
        chi = track_angle(state)
        e1 = np.array([math.cos(chi), math.sin(chi), 0.0])
        y_body = dcm_from_quat(np.asarray(state.quat_body_from_ned, dtype=float))[1]
        n = y_body - (y_body @ e1) * e1
        n[2] = 0.0
        return e1, n / np.linalg.norm(n)

    @staticmethod
    def _advance_plane_angle(state, memory: ManeuverMemory) -> tuple[float, float]:
        """Unwrapped and wrapped angle (rad) the flight path has turned in the plane."""
        a = angle_in_plane(state.velocity_ned, memory.e1, memory.plane_normal)
        return memory.plane_angle + wrap_angle(a - memory.last_angle), a

    def _pull_in_plane(self, state, memory, dt, angle, last_angle, phase, throttle=None):
        """Hold ``load_factor`` with the wings in the maneuver plane."""
        p_cmd = -self.gains.roll_kp * roll_angle_in_plane(state, memory.plane_normal)
        p_cmd = _clip(p_cmd, -self.roll_rate, self.roll_rate)
        return self._fly(state, memory, self.load_factor, p_cmd, dt, throttle,
                         plane_angle=angle, last_angle=last_angle, phase=phase)

    def _entry_or_exit(self, state, memory, dt):
        """Level flight of the entry and exit phases; None outside them."""
        t = state.t
        if memory.phase == "level entry":
            if t - memory.t_phase >= self.entry_duration:
                return None
            return self._level(state, memory, dt)
        if memory.phase == "level exit":
            # At least exit_duration, and until the flight path is back within
            # LEVEL_TOLERANCE of level (at most three times exit_duration).
            held = t - memory.t_phase
            level = abs(flight_path_angle(state)) < self.LEVEL_TOLERANCE
            if (held >= self.exit_duration and level) or held >= 3.0 * self.exit_duration:
                memory = replace(memory, phase=self.DONE, done=True, t_phase=t)
            return self._level(state, memory, dt)
        if memory.phase == self.DONE:
            return self._level(state, memory, dt)
        return None


class Loop(Maneuver):
    """Inside loop in the vertical plane of the entry track.

    Phases: ``level entry``, ``pull-up`` (flight path 0-90 deg), ``over the top``
    (90-270 deg, inverted at 180), ``pull-out`` (270 deg to a few deg short of 360:
    the load factor winds down to 1 g at the onset rate over the last few degrees),
    ``level exit``. The load factor is held at ``load_factor`` from the pull-up to the
    pull-out, and the wings are held in the loop plane (the Euler roll angle is
    undefined with the nose vertical).
    """

    PHASES = ("level entry", "pull-up", "over the top", "pull-out", "level exit")

    def law(self, state, other, memory: ManeuverMemory):
        """Pure law of the loop: ``(Controls, new memory)`` for the own ``state`` and the maneuver's
        ``memory`` (not changed); ``other`` is not used."""
        dt = _step_dt(memory.loops, state.t)
        flown = self._entry_or_exit(state, memory, dt)
        if flown is not None:
            return flown
        t = state.t
        if memory.phase == "level entry":
            e1, n = self._start_plane(state)
            memory = self._next(memory, "pull-up", t, e1=e1, plane_normal=n, plane_angle=0.0,
                                last_angle=angle_in_plane(state.velocity_ned, e1, n))
        angle, last = self._advance_plane_angle(state, memory)
        phase = memory.phase
        if phase == "pull-up" and angle >= 0.5 * math.pi:
            phase = "over the top"
        if phase == "over the top" and angle >= 1.5 * math.pi:
            phase = "pull-out"
        if phase == "pull-out" and angle >= 2.0 * math.pi - self._exit_margin(state):
            return self._level(state, self._next(memory, "level exit", t, plane_angle=angle,
                                                 last_angle=last), dt)
        return self._pull_in_plane(state, memory, dt, angle, last, phase)


class SplitS(Maneuver):
    """Split S: half roll to inverted, pull through the vertical to level flight the other way.

    Phases: ``level entry``, ``half roll`` (at ``roll_rate``, holding 1 g, until the
    bank is within 10 deg of 180), ``pull-through`` (``load_factor`` until the flight
    path has turned nearly 180 deg in the vertical plane, less the wind-down margin;
    wings held in the plane; throttle at idle, as a pilot would to limit the speed
    gained in the dive), ``level exit``.
    """

    PHASES = ("level entry", "half roll", "pull-through", "level exit")
    ROLL_DONE = math.radians(170.0)
    PULL_THROTTLE = 0.0

    def law(self, state, other, memory: ManeuverMemory):
        """Pure law of the split S: ``(Controls, new memory)`` for the own ``state`` and the maneuver's
        ``memory`` (not changed); ``other`` is not used."""
        dt = _step_dt(memory.loops, state.t)
        flown = self._entry_or_exit(state, memory, dt)
        if flown is not None:
            return flown
        t = state.t
        if memory.phase == "level entry":
            memory = self._next(memory, "half roll", t)
        if memory.phase == "half roll":
            phi = attitude_angles(state)[0]
            if abs(phi) < self.ROLL_DONE:
                return self._fly(state, memory, 1.0, self.roll_rate, dt)
            e1, n = self._start_plane(state)
            memory = self._next(memory, "pull-through", t, e1=e1, plane_normal=n, plane_angle=0.0,
                                last_angle=angle_in_plane(state.velocity_ned, e1, n))
        angle, last = self._advance_plane_angle(state, memory)
        if angle >= math.pi - self._exit_margin(state):
            return self._level(state, self._next(memory, "level exit", t, plane_angle=angle,
                                                 last_angle=last), dt)
        return self._pull_in_plane(state, memory, dt, angle, last, memory.phase,
                                   throttle=self.PULL_THROTTLE)


class Spiral(Maneuver):
    """Descending spiral: a steady banked turn at ``load_factor`` with the nose held low.

    Phases: ``level entry``, ``roll-in`` (to the spiral bank at ``roll_rate``),
    ``spiral`` (``load_factor`` held; the bank set so the flight path angle holds
    ``descent_angle``; until the track has turned ``turn_angle``), ``roll-out`` (wings
    level at ``roll_rate``), ``level exit`` (pull out of the descent to level flight).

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

    def spiral_bank(self, gamma: float) -> float:
        """Bank (rad, > 0) that holds ``descent_angle`` at ``load_factor``, with feedback on the present
        flight-path angle ``gamma`` (rad)."""
        level = math.acos(min(math.cos(self.descent_angle) / self.load_factor, 1.0))
        bank = level + self.GAMMA_TO_BANK * (gamma - self.descent_angle)
        return _clip(bank, 0.0, math.radians(88.0))

    def law(self, state, other, memory: ManeuverMemory):
        """Pure law of the spiral: ``(Controls, new memory)`` for the own ``state`` and the maneuver's
        ``memory`` (not changed); ``other`` is not used."""
        dt = _step_dt(memory.loops, state.t)
        flown = self._entry_or_exit(state, memory, dt)
        if flown is not None:
            return flown
        t = state.t
        phi = attitude_angles(state)[0]
        gamma = flight_path_angle(state)
        chi = track_angle(state)
        if memory.phase == "level entry":
            memory = self._next(memory, "roll-in", t, last_angle=chi, turned=0.0)
        # Heading turned so far, unwrapped; written back with the step's other changes.
        turned = memory.turned + self.direction * wrap_angle(chi - memory.last_angle)
        track = {"turned": turned, "last_angle": chi}
        bank_cmd = self.direction * self.spiral_bank(gamma)
        if memory.phase == "roll-in":
            if abs(wrap_angle(bank_cmd - phi)) < self.BANK_TOLERANCE:
                memory = self._next(memory, "spiral", t)
            else:
                # Load factor of a level turn at the present bank: no climb or sink while rolling in.
                nz = min(math.cos(gamma) / max(math.cos(phi), 0.2), self.load_factor)
                p = roll_rate_for_bank(bank_cmd, phi, self.roll_rate, self.gains)
                return self._fly(state, memory, nz, p, dt, **track)
        if memory.phase == "spiral":
            if turned < self.turn_angle:
                p = roll_rate_for_bank(bank_cmd, phi, self.roll_rate, self.gains)
                return self._fly(state, memory, self.load_factor, p, dt, **track)
            memory = self._next(memory, "roll-out", t)
        # Roll-out: unload toward 1 g first and roll as the load comes off (a rolling pull
        # at full g couples into a load factor spike), then the level exit pulls out.
        if abs(phi) < self.BANK_TOLERANCE:
            return self._level(state, self._next(memory, "level exit", t), dt, **track)
        unloaded = (self.load_factor - memory.nz_cmd) / (0.5 * (self.load_factor - 1.0))
        p_max = self.roll_rate * _clip(unloaded, 0.0, 1.0)
        return self._fly(state, memory, 1.0, roll_rate_for_bank(0.0, phi, p_max, self.gains), dt,
                         **track)


# ============================================================================ sequence
@dataclass(frozen=True)
class SequenceMemory:
    """Index of the maneuver being flown and its memory.

    Attributes
    ----------
    index : int
        The index of the maneuver being flown in :attr:`Sequence.maneuvers`.
    child : object
        That maneuver's own memory (e.g. :class:`ManeuverMemory`).
    phase : str
        Phase name, ``"<label>: <child phase>"`` (or ``Pilot.DONE``).
    done : bool
        The last maneuver has flown all its phases.
    """

    index: int
    child: object
    phase: str
    done: bool = False


class Sequence(Pilot):
    """Several maneuvers flown back to back; phase names are prefixed ``"<label>: "``.

    The simulator's default scenario: aircraft A flies loop, split S and spiral in turn,
    while B pursues. Each maneuver starts from where the last one's level exit left
    the aircraft.

    Parameters
    ----------
    maneuvers : sequence of Pilot
        The maneuvers (each with its own memory; they are not used elsewhere).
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
        self.labels = list(labels) if labels is not None else [
            type(m).__name__.lower() for m in self.maneuvers]
        if len(self.labels) != len(self.maneuvers):
            raise DualdomeInputError(
                f"labels: {len(self.labels)} labels for {len(self.maneuvers)} maneuvers")

    @classmethod
    def default(cls, amplitude: float = 1.0, throttle_trim: float = 0.7) -> "Sequence":
        """Loop, split S and spiral at ``amplitude`` (a ratio) times the paper's 4 g case, each starting
        from the throttle ``throttle_trim`` (dimensionless, 0 to 1)."""
        return cls([Loop.scaled(amplitude, throttle_trim=throttle_trim),
                    SplitS.scaled(amplitude, throttle_trim=throttle_trim),
                    Spiral.scaled(amplitude, throttle_trim=throttle_trim)],
                   labels=["loop", "split S", "spiral"])

    def _label(self, index: int, child_phase: str) -> str:
        return f"{self.labels[index]}: {child_phase}"

    def initial_memory(self, state, other=None) -> SequenceMemory:
        """Memory at the first call: the first maneuver's, from the own ``state`` and ``other``."""
        child = self.maneuvers[0].initial_memory(state, other)
        return SequenceMemory(0, child, self._label(0, child.phase))

    def law(self, state, other, memory: SequenceMemory):
        """Pure law of the sequence: the present maneuver's law for the own ``state`` and ``other``,
        moving to the next maneuver once it is done; ``memory`` is not changed."""
        index, child = memory.index, memory.child
        if child.done and index + 1 < len(self.maneuvers):
            index += 1
            # Carry the throttle integrator across, so the next entry starts from the present trim.
            child = replace(self.maneuvers[index].initial_memory(state, other),
                            loops=replace(child.loops, nz_integral=0.0))
        ctrl, child = self.maneuvers[index].law(state, other, child)
        last = index == len(self.maneuvers) - 1
        done = last and child.done
        if done:
            phase = self.DONE
        elif child.done:
            # This step ends the leg; the next call starts the next one.
            phase = self._label(index + 1, self.maneuvers[index + 1].initial_memory(state, other).phase)
        else:
            phase = self._label(index, child.phase)
        return ctrl, SequenceMemory(index, child, phase, done)


# ============================================================================ two-aircraft pilots
@dataclass(frozen=True)
class TrackingMemory:
    """Explicit state of the cruise, pursuit and formation pilots.

    Attributes
    ----------
    phase : str
        Current phase name.
    loops : LoopMemory
        Integrators of the outer loops.
    done : bool
        The pilot has finished (a cruise leg of given duration).
    position_integral : ndarray (3,)
        The formation's position-error integral, leader's heading frame, m s.
    t_start : float
        Start time, s.
    reference : tuple
        The cruise's held (altitude m, track rad, speed m/s); empty for the others.
    """

    phase: str
    loops: LoopMemory
    done: bool = False
    position_integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    t_start: float = 0.0
    reference: tuple = ()


class Cruise(Pilot):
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

    Phases: ``cruise`` (or ``level turn``).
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

    def initial_memory(self, state, other=None) -> TrackingMemory:
        """Memory at the first call: the held altitude, track and speed, from the own ``state`` where
        not given (``other`` is not used)."""
        # The held values are part of the memory: the pilot object itself never changes.
        reference = (state.altitude if self.altitude is None else self.altitude,
                     track_angle(state) if self.track is None else self.track,
                     state.true_airspeed if self.speed is None else self.speed)
        return TrackingMemory("cruise" if self.bank == 0 else "level turn",
                              LoopMemory(throttle_integral=self.throttle_trim), t_start=state.t,
                              reference=reference)

    def law(self, state, other, memory: TrackingMemory):
        """Pure law of the cruise: ``(Controls, new memory)`` for the own ``state`` and ``memory`` (not
        changed); ``other`` is not used."""
        dt = _step_dt(memory.loops, state.t)
        altitude_ref, track_ref, speed_ref = memory.reference
        # Altitude hold: a climb angle proportional to the error (about 30 s time constant).
        speed = max(state.true_airspeed, 1.0)
        gamma_cmd = _clip((altitude_ref - state.altitude) / (30.0 * speed), -0.1, 0.1)
        if self.bank == 0.0:
            lateral = speed * 0.3 * wrap_angle(track_ref - track_angle(state))
            lateral = _clip(lateral, -2 * G0, 2 * G0)
        else:
            lateral = G0 * math.tan(self.bank)
        accel = level_flight_accel(state, gamma_cmd, bandwidth=0.5, lateral=lateral)
        nz_cmd, p_cmd = lift_vector_steering(accel, state, self.nz_max, self.p_max, self.gains)
        elevator, loops = elevator_for_load_factor(nz_cmd, state, memory.loops, dt, self.gains)
        throttle, loops = throttle_for_speed(speed_ref, state.true_airspeed, loops, dt, self.gains)
        loops = LoopMemory(loops.nz_integral, loops.throttle_integral, state.t)
        done = self.duration is not None and state.t - memory.t_start >= self.duration
        return (Controls(elevator, aileron_for_roll_rate(p_cmd), 0.0, throttle),
                TrackingMemory(self.DONE if done else memory.phase, loops, done,
                               memory.position_integral, memory.t_start, memory.reference))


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


class Pursuit(Pilot):
    """Pursuit of the other aircraft (the noncooperative mode).

    ``mode="pure"`` points the nose at the target; ``mode="lead"`` points it at the gun
    lead point, where a projectile fired now at ``projectile_speed`` relative to the
    chaser would meet the target if it kept its velocity: aim ``r + (v_t - v_c) tau``,
    ``tau = R / projectile_speed``. The throttle closes the range to
    ``tracking_range`` and holds it.

    Phases: ``closing`` until the range is within 20 % of the tracking range, then
    ``tracking``.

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

    def initial_memory(self, state, other=None) -> TrackingMemory:
        """Memory at the first call: ``closing``, the throttle integrator at the trim (the own ``state``
        and the target's ``other`` are not used)."""
        return TrackingMemory("closing", LoopMemory(throttle_integral=self.throttle_trim))

    def aim_vector(self, state: VehicleState, target: VehicleState) -> np.ndarray:
        """Aim direction (NED, not normalized, m) from the own ``state``'s eye: the ``target``'s position
        (pure) or the lead point."""
        r = target.position_ned - state.eye_position_ned
        return self._aim(r, target.velocity_ned - state.velocity_ned)

    def _aim(self, r: np.ndarray, rel_v: np.ndarray) -> np.ndarray:
        if self.mode == "pure":
            return r
        return r + rel_v * (_norm(r) / self.projectile_speed)

    def law(self, state, other, memory: TrackingMemory):
        """Pure law of the pursuit: ``(Controls, new memory)`` for the own ``state`` and the target's
        ``other`` (required); ``memory`` is not changed."""
        if other is None:
            raise DualdomeInputError("other_state: the pursuit pilot needs the target's state")
        dt = _step_dt(memory.loops, state.t)
        nz_cmd, p_cmd, rng, target_speed_los, own_speed = _pursuit_nb(
            np.asarray(state.quat_body_from_ned, dtype=float), state.position_ned, state.velocity_ned,
            np.asarray(state.eye_body, dtype=float), other.position_ned, other.velocity_ned,
            self.mode == "lead", self.projectile_speed, self.pointing_gain, self.nz_max, self.p_max,
            self.gains.roll_kp)
        elevator, loops = elevator_for_load_factor(nz_cmd, state, memory.loops, dt, self.gains)
        # Speed: the target's speed along the line of sight (what the chaser must match to
        # hold the range when pointing at it) plus a closing speed proportional to the
        # range error.
        closing = _clip(self.closing_gain * (rng - self.tracking_range),
                        -self.max_closing_speed, self.max_closing_speed)
        v_cmd = max(target_speed_los + closing, 0.0)
        throttle, loops = throttle_for_speed(v_cmd, own_speed, loops, dt, self.gains)
        loops = LoopMemory(loops.nz_integral, loops.throttle_integral, state.t)
        phase = memory.phase
        if phase == "closing" and rng < 1.2 * self.tracking_range:
            phase = "tracking"
        return (Controls(elevator, aileron_for_roll_rate(p_cmd), 0.0, throttle),
                TrackingMemory(phase, loops))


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

    Phases: ``joining`` until within 30 m of the station, then ``station``.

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

    def initial_memory(self, state, other=None) -> TrackingMemory:
        """Memory at the first call: ``joining``, the throttle integrator at the trim (the own ``state``
        and the leader's ``other`` are not used)."""
        return TrackingMemory("joining", LoopMemory(throttle_integral=self.throttle_trim))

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

    def law(self, state, other, memory: TrackingMemory):
        """Pure law of the formation: ``(Controls, new memory)`` for the own ``state`` and the leader's
        ``other`` (required); ``memory`` is not changed."""
        if other is None:
            raise DualdomeInputError("other_state: the formation pilot needs the leader's state")
        dt = _step_dt(memory.loops, state.t)
        nz_cmd, p_cmd, v_cmd, own_speed, distance, integral = _formation_nb(
            np.asarray(state.quat_body_from_ned, dtype=float), state.position_ned, state.velocity_ned,
            np.asarray(other.quat_body_from_ned, dtype=float), other.position_ned, other.velocity_ned,
            np.asarray(other.omega_body, dtype=float), self.offset, memory.position_integral,
            dt, memory.phase == "station", self.bandwidth, self.damping, self.integral_gain,
            self.INTEGRAL_LIMIT, self.ALONG_TRACK_GAIN, self.nz_max, self.p_max, self.gains.roll_kp)
        elevator, loops = elevator_for_load_factor(nz_cmd, state, memory.loops, dt, self.gains)
        throttle, loops = throttle_for_speed(v_cmd, own_speed, loops, dt, self.gains)
        loops = LoopMemory(loops.nz_integral, loops.throttle_integral, state.t)
        phase = memory.phase
        if phase == "joining" and distance < self.join_radius:
            phase = "station"
        return (Controls(elevator, aileron_for_roll_rate(p_cmd), 0.0, throttle),
                TrackingMemory(phase, loops, position_integral=integral))
