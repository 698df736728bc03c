"""A human pilot at the controls: stick, pedals and throttle from the console, attitude hold when they go quiet.

:class:`HumanPilot` has the interface the JSBSim adapter flies every pilot through
(:class:`dualdome.vehicle.adapters.PilotedJSBSim`): ``command(state, other)`` returns the four
commands (elevator, aileron, rudder, throttle) in JSBSim's signs and ranges, ``phase`` names
what flies the aircraft ("pilot" or "attitude hold"). The console hands it the raw axes with
:meth:`HumanPilot.set_input` between frames.

Sign conventions of the raw axes (what the browser console sends, as in every flight sim):

* ``pitch`` in [-1, 1]: > 0 is **stick aft** (a pull: nose up; ArrowDown / "S" on the keyboard);
  the elevator command is its negative (JSBSim's elevator > 0 is stick forward). With
  ``invert_pitch`` the axis is flipped first (pitch > 0 pushes).
* ``roll`` in [-1, 1]: > 0 is stick right (right wing down, p > 0); the aileron command is it.
* ``yaw`` in [-1, 1]: > 0 is right pedal (nose right, r > 0); the rudder command is its
  negative (JSBSim's rudder > 0 is left pedal, nose left).
* ``throttle`` in [0, 1]: 0 idle, 1 full afterburner (the top of the F-16's range); no shaping.

The three stick axes are shaped as an RC transmitter shapes them: a dead zone ``d`` (fraction of
full deflection), the rest rescaled to [0, 1] (``u = (|x| - d) / (1 - d)``, sign kept), then the
expo curve ``y = (1 - e) u + e u^3``: full stick is still full, small inputs are softer.

Stale input: when no :meth:`~HumanPilot.set_input` has come for more than ``hold_after_s`` of
simulated time (or none ever came), the aircraft holds the bank and pitch attitude it had at the
first frame it went stale, and the true airspeed it had then, with the pilots' outer loops
(:func:`~dualdome.vehicle.pilots.roll_rate_for_bank`, its bank command trimmed by the integral of
the bank error,
:func:`~dualdome.vehicle.pilots.aileron_for_roll_rate`,
:func:`~dualdome.vehicle.pilots.elevator_for_load_factor`,
:func:`~dualdome.vehicle.pilots.throttle_for_speed`); rudder centred. The next input takes the
controls back at once.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DualdomeInputError, require_in_range, require_positive
from ..units import G0
from .pilots import (LoopGains, LoopMemory, Pilot, aileron_for_roll_rate, attitude_angles,
                     elevator_for_load_factor, roll_rate_for_bank, throttle_for_speed, wrap_angle)
from .state import VehicleState

PILOT_PHASE = "pilot"
HOLD_PHASE = "attitude hold"
# Attitude hold: pitch-attitude error to pitch-rate command, 1/s (a 1.25 s return; slower than the
# F-16's short period, about 0.5 s at Mach 0.9); largest roll rate commanded toward the held bank, rad/s.
HOLD_PITCH_GAIN_PER_S = 0.8
HOLD_MAX_ROLL_RATE_RAD_S = math.radians(60.0)
# The roll-rate loop is proportional; in a turn the F-16 needs some steady aileron against its
# overbanking tendency (about 0.035 at 30 deg of bank, Mach 0.8), which would leave a steady bank
# error of a few degrees: the hold integrates the bank error into its bank command (1/s), within
# +-HOLD_BANK_TRIM_LIMIT_RAD.
HOLD_BANK_KI_PER_S = 0.5
HOLD_BANK_TRIM_LIMIT_RAD = math.radians(15.0)
# Least |cos(bank)| the hold divides the load factor by (past 76 deg of bank a level hold would ask
# for more g than the hold's limit anyway); least load factor it commands, g.
_MIN_COS_BANK = 0.25
_MIN_HOLD_LOAD_FACTOR_G = -2.0


def shape_axis(x: float, dead_zone: float, expo: float) -> float:
    """One stick axis ``x`` (fraction of full deflection, [-1, 1]) through the dead zone ``dead_zone``
    (fraction, [0, 1)) and the expo curve of weight ``expo`` ([0, 1]): dimensionless, [-1, 1], odd in
    ``x``, 0 within the dead zone, 1 at full stick."""
    a = abs(x)
    if a <= dead_zone:
        return 0.0
    u = min((a - dead_zone) / (1.0 - dead_zone), 1.0)
    y = (1.0 - expo) * u + expo * u * u * u
    return y if x > 0.0 else -y


class HumanPilot(Pilot):
    """A person at the stick (through the console), with attitude hold when the input goes stale.

    Parameters
    ----------
    hold_after_s : float
        Simulated time without input after which the aircraft holds its attitude, s (> 0).
    dead_zone : float
        Dead zone of the stick axes, fraction of full deflection, [0, 0.5).
    expo : float
        Expo weight of the stick axes, [0, 1] (0: linear; 1: cubic).
    invert_pitch : bool
        Flip the pitch axis (pitch > 0 pushes the stick forward).
    hold_max_load_factor_g : float
        Largest normal load factor the attitude hold commands, g (> 1, <= 9).
    throttle_trim : float
        The trimmed throttle, dimensionless, [0, 1]: what the hold's speed loop starts from when no
        input ever came.
    gains : LoopGains, optional
        Gains of the outer loops (None: the aircraft file's).

    Attributes
    ----------
    phases : list of Phase
        "pilot" and "attitude hold" spans with their start and end times (s).
    """

    def __init__(self, hold_after_s: float = 1.0, dead_zone: float = 0.05, expo: float = 0.3,
                 invert_pitch: bool = False, hold_max_load_factor_g: float = 4.0, throttle_trim: float = 0.7,
                 gains: LoopGains | None = None):
        super().__init__(gains)
        self.hold_after_s = require_positive("hold_after_s", hold_after_s)
        self.dead_zone = require_in_range("dead_zone", dead_zone, 0.0, 0.5, hi_open=True)
        self.expo = require_in_range("expo", expo, 0.0, 1.0)
        if not isinstance(invert_pitch, bool):
            raise DualdomeInputError(f"invert_pitch: must be true or false, got {invert_pitch!r}")
        self.invert_pitch = invert_pitch
        self.hold_max_load_factor_g = require_in_range("hold_max_load_factor_g", hold_max_load_factor_g,
                                                       1.0, 9.0, lo_open=True, unit=" g")
        self.throttle_trim = require_in_range("throttle_trim", throttle_trim, 0.0, 1.0)
        self._input = np.zeros(4)         # elevator, aileron, rudder, throttle of the last input (JSBSim's)
        self._t_input = -math.inf         # simulated time of the last input, s (none yet)
        self._phase: str | None = None
        self._hold = None                 # (bank rad, pitch rad, true airspeed m/s) held
        self._bank_trim = 0.0             # integral of the bank error added to the bank command, rad
        self._loops = LoopMemory(throttle_integral=self.throttle_trim)
        self._last_throttle = self.throttle_trim

    # -- the console's side
    def set_input(self, pitch: float, roll: float, yaw: float, throttle: float, t_s: float) -> None:
        """Take the raw axes received at simulated time ``t_s`` (s); a value out of range or not
        finite is refused, naming it (nothing is changed).

        Parameters
        ----------
        pitch : float
            Stick fore and aft, dimensionless, [-1, 1]: > 0 aft (nose up).
        roll : float
            Stick sideways, dimensionless, [-1, 1]: > 0 right.
        yaw : float
            Pedals, dimensionless, [-1, 1]: > 0 right pedal (nose right).
        throttle : float
            Throttle, dimensionless, [0, 1].
        t_s : float
            Simulated time the input was received, s.
        """
        for key, value, lo in (("pitch", pitch, -1.0), ("roll", roll, -1.0), ("yaw", yaw, -1.0),
                               ("throttle", throttle, 0.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                    or not (lo <= value <= 1.0):
                raise DualdomeInputError(f"{key}: must be a number in [{lo:g}, 1], got {value!r}")
        if isinstance(t_s, bool) or not isinstance(t_s, (int, float, np.floating, np.integer)) \
                or not math.isfinite(t_s):
            raise DualdomeInputError(f"t_s: must be a finite time in s, got {t_s!r}")
        d, e = self.dead_zone, self.expo
        stick_aft = -pitch if self.invert_pitch else pitch
        self._input[0] = -shape_axis(float(stick_aft), d, e)      # JSBSim: elevator > 0 is stick forward
        self._input[1] = shape_axis(float(roll), d, e)
        self._input[2] = -shape_axis(float(yaw), d, e)            # JSBSim: rudder > 0 is left pedal
        self._input[3] = float(throttle)
        self._t_input = float(t_s)

    def stale(self, t: float) -> bool:
        """True when no input came in the last ``hold_after_s`` before time ``t`` (s), or none ever."""
        return t - self._t_input > self.hold_after_s

    # -- the simulator's side
    def command(self, state: VehicleState, other_state: VehicleState | None = None) -> np.ndarray:
        """The commands for this frame (elevator, aileron, rudder, throttle; dimensionless, JSBSim's
        signs), from the last input, or from the attitude hold when the input is stale; ``state``
        is the own aircraft at the frame's start (``other_state`` is not used). Overwritten by the
        next call (copy it to keep it)."""
        t = state.t
        dt = 0.0 if math.isnan(self._loops.t_prev) else max(t - self._loops.t_prev, 0.0)
        if not self.stale(t):
            self._hold = None
            self._out[:] = self._input
            self._set_phase(PILOT_PHASE, t)
        else:
            if self._hold is None:
                phi, theta, _ = attitude_angles(state)
                self._hold = (float(phi), float(theta), float(state.true_airspeed))
                # The speed loop starts from the throttle the aircraft had: no step.
                self._loops = LoopMemory(0.0, self._last_throttle, self._loops.t_prev)
                self._bank_trim = 0.0
            self._attitude_hold(state, dt)
            self._set_phase(HOLD_PHASE, t)
        self._loops = LoopMemory(self._loops.nz_integral, self._loops.throttle_integral, t)
        self._last_throttle = float(self._out[3])
        return self._out

    def _attitude_hold(self, state: VehicleState, dt: float) -> None:
        """The hold's commands into ``_out``: bank through the roll-rate loop, pitch attitude through
        the load-factor loop, speed through the throttle."""
        phi_ref, theta_ref, v_ref = self._hold
        g = self.gains
        phi, theta, _ = attitude_angles(state)
        p_cmd = roll_rate_for_bank(phi_ref + self._bank_trim, phi, HOLD_MAX_ROLL_RATE_RAD_S, g)
        trim = self._bank_trim + HOLD_BANK_KI_PER_S * wrap_angle(phi_ref - phi) * dt
        self._bank_trim = min(max(trim, -HOLD_BANK_TRIM_LIMIT_RAD), HOLD_BANK_TRIM_LIMIT_RAD)
        # theta_dot = q cos(phi) - r sin(phi); in a coordinated turn the load factor that keeps the
        # pitch attitude is cos(theta) / cos(phi), plus V q / g0 for the pitch-rate command.
        q_cmd = HOLD_PITCH_GAIN_PER_S * (theta_ref - theta)
        c = math.cos(phi)
        c = math.copysign(max(abs(c), _MIN_COS_BANK), c)
        nz_cmd = (math.cos(theta) + state.true_airspeed * q_cmd / G0) / c
        nz_cmd = min(max(nz_cmd, _MIN_HOLD_LOAD_FACTOR_G), self.hold_max_load_factor_g)
        elevator, loops = elevator_for_load_factor(nz_cmd, state, self._loops, dt, g)
        throttle, loops = throttle_for_speed(v_ref, state.true_airspeed, loops, dt, g)
        self._loops = loops
        self._out[0] = elevator
        self._out[1] = aileron_for_roll_rate(p_cmd)
        self._out[2] = 0.0
        self._out[3] = throttle

    def _set_phase(self, name: str, t: float) -> None:
        if name != self._phase:
            self._phase = name
            self._record_phase(name, t)

    # -- the Pilot interface that has no meaning here
    def initial_memory(self, state, other=None):
        """Not available for any ``state`` and ``other`` (VehicleStates): a human pilot's next
        commands depend on inputs that are not in its memory."""
        raise NotImplementedError("HumanPilot has no pure law: its inputs come from the console")

    def law(self, state, other, memory):
        """Not available for any ``state``, ``other`` (VehicleStates) and ``memory`` (see
        :meth:`initial_memory`)."""
        raise NotImplementedError("HumanPilot has no pure law: its inputs come from the console")

    @property
    def memory(self):
        """None: the human pilot's state is its last input and its hold (see :attr:`hold`)."""
        return None

    @property
    def hold(self) -> tuple[float, float, float] | None:
        """The attitude held (bank rad, pitch rad, true airspeed m/s), None while the pilot flies."""
        return self._hold

    def reset(self) -> None:
        """Forget the inputs, the hold and the phase record (a new flight)."""
        super().reset()
        self._input[:] = 0.0
        self._t_input = -math.inf
        self._phase = None
        self._hold = None
        self._bank_trim = 0.0
        self._loops = LoopMemory(throttle_integral=self.throttle_trim)
        self._last_throttle = self.throttle_trim

    @property
    def phase(self) -> str | None:
        """"pilot" or "attitude hold" (None before the first :meth:`command`)."""
        return self._phase

    @property
    def done(self) -> bool:
        """Never: a human pilot flies until the run ends."""
        return False
