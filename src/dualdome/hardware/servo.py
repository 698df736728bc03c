"""Servos of the facility: the ideal second-order drive and the rate-augmented gimbal servo.

Section 8.2 of the paper: "The target mirror and lamp drive servos were simulated by ideal
second-order transfer functions with 25 rad/sec natural frequency and damping ratio of 0.7
critical"; the sky-Earth gimbals have "four rate-augmented position servos"; and Section 7
matches every servo "to the same second-order response, one which has nearly linear phase
shift". This module holds

* :class:`IdealSecondOrderServo` -- ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, stepped exactly
  (matrix exponential) for an input that ramps at the commanded rate within the step;
* the rate-augmented position servo of one sky-Earth gimbal: a drive (hydraulic rotary
  actuator or d.c. torque motor) with a first-order torque lag, stall-torque and slew
  limits, Coulomb and viscous friction, under the law::

      T_cmd = Kp (theta_c - theta) + Kv (k_r theta_dot_c - theta_dot)

  The gains come from :func:`design_rate_augmented_gains`: with the drive's torque lag tau
  the linear loop is third order, ``J tau s^3 + (J + b tau) s^2 + (b + Kv) s + Kp``; it is
  placed at ``(s^2 + 2 zeta wn s + wn^2)(s + p)`` and the commanded-rate gain ``k_r`` is the
  one whose zero ``Kp + k_r Kv s`` cancels the real pole ``-p``. The small-signal response
  from the command is then *exactly* the 25 rad/s, 0.7 reference: the rate augmentation
  is what buys back the lag of the drive.

Limits: the stall torque bounds |T_cmd|; the slew limit is the drive's torque-speed curve,
``T_avail = T_stall (1 - (omega / omega_slew)^n)`` in the direction of motion (n = 1 for a
d.c. motor's back-EMF line, n = 2 for a hydraulic valve's orifice law), which falls to zero
at the slew rate and brakes beyond it; braking against the motion is allowed the full
stall torque. Coulomb friction is smoothed, ``T_c tanh(omega / omega_s)``, so that RK4
sees a Lipschitz right-hand side.

Units: SI (rad, rad/s, N m, kg m^2, s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.linalg import expm

from ..errors import DualdomeInputError, require_in_range, require_number, require_positive

REFERENCE_WN = 25.0      # rad/s, paper Section 8.2
REFERENCE_ZETA = 0.7     # paper Section 8.2

DRIVE_KINDS = ("hydraulic", "torque_motor")

# Layout of one gimbal servo's parameter row (plain float array for numba)
P_KP = 0          # N m/rad
P_KV = 1          # N m s/rad
P_KR = 2          # commanded-rate gain, -
P_STALL = 3       # N m
P_SLEW = 4        # rad/s
P_EXPONENT = 5    # torque-speed curve exponent, -
P_LAG = 6         # torque lag time constant, s
P_COULOMB = 7     # N m
P_VISCOUS = 8     # N m s/rad
P_SMOOTH = 9      # friction smoothing rate, rad/s
P_DESIGN_J = 10   # design inertia, kg m^2
SERVO_ROW = 11

FLAG_STALL = 1.0  # the stall torque clipped the command
FLAG_SLEW = 2.0   # the torque-speed (slew) curve clipped the command


# ----------------------------------------------------------------------------
# Ideal second-order servo
# ----------------------------------------------------------------------------


def ideal_discretization(wn: float, zeta: float, dt: float):
    """Exact discrete matrices of ``x'' = wn^2 (u - x) - 2 zeta wn x'`` over one step ``dt``.

    The input ramps within the step, ``u(t0 + s) = u0 + u_dot0 s``; the state is
    ``(x, x_dot)``. Returns ``(ad, b0, b1)`` with ``x_next = ad x + b0 u0 + b1 u_dot0``.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s (paper: 25).
    zeta : float
        Damping ratio, dimensionless (paper: 0.7).
    dt : float
        The step, s.

    Returns
    -------
    ad : ndarray
        State transition over the step, shape (2, 2).
    b0, b1 : ndarray
        Input vectors of ``u0`` and ``u_dot0``, shape (2,) each.
    """
    a = np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]])
    b = np.array([0.0, wn * wn])
    # Augmented exponential: d/dt (x, u, u_dot) with u' = u_dot, u_dot' = 0.
    big = np.zeros((4, 4))
    big[:2, :2] = a
    big[:2, 2] = b
    big[2, 3] = 1.0
    e = expm(big * dt)
    return e[:2, :2].copy(), e[:2, 2].copy(), e[:2, 3].copy()


@njit(cache=True)
def ideal_servo_step_nb(state: np.ndarray, pos_cmd: np.ndarray, rate_cmd: np.ndarray,
                        ad: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Step n ideal servos: ``state`` (n, 2) = (position, rate); returns the new (n, 2).

    Parameters
    ----------
    state : ndarray
        (position, rate) of each servo, shape (n, 2): position in the command's units (rad for
        an angle drive), rate in those units per s.
    pos_cmd : ndarray
        Position command of each servo at the step's start, same units, shape (n,).
    rate_cmd : ndarray
        Slope of each position command within the step, units of the position per s, shape (n,).
    ad, b0, b1 : ndarray
        The exact discrete matrices of :func:`ideal_discretization`, shapes (2, 2), (2,), (2,);
        their entries carry powers of s (``ad[0, 1]`` and ``b1[0]`` in s, ``ad[1, 0]`` in 1/s).
    """
    out = np.empty_like(state)
    for i in range(state.shape[0]):
        x0, x1 = state[i, 0], state[i, 1]
        out[i, 0] = ad[0, 0] * x0 + ad[0, 1] * x1 + b0[0] * pos_cmd[i] + b1[0] * rate_cmd[i]
        out[i, 1] = ad[1, 0] * x0 + ad[1, 1] * x1 + b0[1] * pos_cmd[i] + b1[1] * rate_cmd[i]
    return out


class IdealSecondOrderServo:
    """``wn^2 / (s^2 + 2 zeta wn s + wn^2)``: the target-mirror and lamp drives (paper Section 8.2).

    Parameters
    ----------
    dt : float
        Step, s (the discretization is exact for any step).
    wn : float
        Natural frequency, rad/s (paper: 25).
    zeta : float
        Damping ratio (paper: 0.7).
    """

    def __init__(self, dt: float, wn: float = REFERENCE_WN, zeta: float = REFERENCE_ZETA):
        self.dt = require_positive("dt", dt)
        self.wn = require_positive("wn", wn)
        self.zeta = require_positive("zeta", zeta)
        self.ad, self.b0, self.b1 = ideal_discretization(self.wn, self.zeta, self.dt)

    def step(self, state, pos_cmd, rate_cmd=None) -> np.ndarray:
        """New ``(n, 2)`` state (position, rate) after one step; commands at the step's start.

        ``rate_cmd`` (optional) is the slope of the position command within the step; it
        shapes the input only (the transfer function stays ``wn^2/(s^2 + ...)``).

        Parameters
        ----------
        state : array_like
            (position, rate) of each servo, shape (n, 2): position in the command's units, rate in
            those units per s.
        pos_cmd : array_like
            Position command of each servo at the step's start, same units, shape (n,).
        rate_cmd : array_like or None
            Slope of each position command within the step, units of the position per s; None: 0.
        """
        state = np.atleast_2d(np.asarray(state, float))
        pos = np.atleast_1d(np.asarray(pos_cmd, float))
        rate = np.zeros_like(pos) if rate_cmd is None else np.atleast_1d(np.asarray(rate_cmd, float))
        if state.shape != (pos.size, 2) or rate.shape != pos.shape:
            raise DualdomeInputError(f"state: must have shape ({pos.size}, 2) matching pos_cmd, got {state.shape}")
        if not (np.all(np.isfinite(state)) and np.all(np.isfinite(pos)) and np.all(np.isfinite(rate))):
            raise DualdomeInputError("pos_cmd: state and commands must be finite")
        return ideal_servo_step_nb(state, pos, rate, self.ad, self.b0, self.b1)

    def acceleration(self, state, pos_cmd) -> np.ndarray:
        """Acceleration (rad/s^2 or units/s^2) of each servo at ``state`` under ``pos_cmd``."""
        state = np.atleast_2d(np.asarray(state, float))
        return self.wn ** 2 * (np.asarray(pos_cmd, float) - state[:, 0]) - 2 * self.zeta * self.wn * state[:, 1]

    def run(self, pos_cmd, rate_cmd=None, x0=None):
        """Responses to command histories (N,) or (N, n): ``(position, rate, acceleration)``.

        Row i is the state at the start of step i (row 0 = ``x0``, zeros by default), before
        command i acts; the acceleration is the one command i gives at that instant.

        Parameters
        ----------
        pos_cmd : array_like
            Position command histories, one row a step, shape (N,) or (N, n), any units (rad for an
            angle drive).
        rate_cmd : array_like or None
            Slopes of the commands within each step, units of the position per s, same shape; None: 0.
        x0 : array_like or None
            Initial (position, rate) of each servo, shape (n, 2); None: zeros.
        """
        pos = np.asarray(pos_cmd, float)
        pos2 = pos.reshape(pos.shape[0], -1)
        rate2 = np.zeros_like(pos2) if rate_cmd is None else np.asarray(rate_cmd, float).reshape(pos2.shape)
        n = pos2.shape[1]
        x = np.zeros((n, 2)) if x0 is None else np.asarray(x0, float).reshape(n, 2)
        p = np.empty_like(pos2)
        v = np.empty_like(pos2)
        acc = np.empty_like(pos2)
        for i in range(pos2.shape[0]):
            p[i], v[i] = x[:, 0], x[:, 1]
            acc[i] = self.acceleration(x, pos2[i])
            x = self.step(x, pos2[i], rate2[i])
        return p.reshape(pos.shape), v.reshape(pos.shape), acc.reshape(pos.shape)


def reference_transfer_function(wn: float = REFERENCE_WN, zeta: float = REFERENCE_ZETA):
    """``(num, den)`` of the reference ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s (paper: 25).
    zeta : float
        Damping ratio, dimensionless (paper: 0.7).
    """
    return np.array([wn * wn]), np.array([1.0, 2.0 * zeta * wn, wn * wn])


# ----------------------------------------------------------------------------
# Rate-augmented gimbal servo
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class DriveParams:
    """One gimbal drive, SI units. See the module docstring for the limit and friction laws.

    Attributes
    ----------
    kind : str
        The drive's kind, a name of ``DRIVE_KINDS``: "hydraulic" (rotary actuator) or
        "torque_motor" (d.c.).
    stall_torque : float
        Stall torque: the bound on |T_cmd|, N m.
    slew_rate : float
        Slew rate, where the available torque falls to zero, rad/s.
    torque_speed_exponent : float
        Exponent n of the torque-speed curve, dimensionless: 1 (motor back-EMF line) or 2
        (hydraulic orifice law).
    torque_lag : float
        Time constant tau of the first-order lag from torque command to torque, s.
    coulomb_friction : float
        Coulomb friction torque T_c, N m.
    viscous_friction : float
        Viscous friction coefficient b, N m s/rad.
    friction_smoothing_rate : float
        Width omega_s of the tanh Coulomb model, rad/s.
    """

    kind: str                       # "hydraulic" (rotary actuator) or "torque_motor" (d.c.)
    stall_torque: float             # N m
    slew_rate: float                # rad/s, where the available torque falls to zero
    torque_speed_exponent: float    # 1 (motor back-EMF line) or 2 (hydraulic orifice law)
    torque_lag: float               # s, first-order lag from torque command to torque
    coulomb_friction: float         # N m
    viscous_friction: float         # N m s/rad
    friction_smoothing_rate: float  # rad/s, width of the tanh Coulomb model

    def __post_init__(self):
        if self.kind not in DRIVE_KINDS:
            raise DualdomeInputError(f"kind: must be one of {DRIVE_KINDS}, got {self.kind!r}")
        for name in ("stall_torque", "slew_rate", "torque_speed_exponent", "torque_lag",
                     "friction_smoothing_rate"):
            require_positive(name, getattr(self, name))
        require_positive("coulomb_friction", self.coulomb_friction, allow_zero=True)
        require_positive("viscous_friction", self.viscous_friction, allow_zero=True)


def drives_from_file(servo_file) -> list["DriveParams"]:
    """The four drives (alpha, phi, theta, psi) of a read servo file
    (:func:`dualdome.data_files.read_servo_file`), SI.

    Parameters
    ----------
    servo_file : ServoFile
        A read servo file (:func:`dualdome.data_files.read_servo_file`).
    """
    return [DriveParams(**d) for d in servo_file.drives_si()]


@dataclass(frozen=True)
class ServoGains:
    """Gains of one rate-augmented servo and the design point they came from.

    Attributes
    ----------
    kp : float
        Position gain Kp, N m/rad.
    kv : float
        Rate gain Kv, N m s/rad.
    rate_command_gain : float
        Commanded-rate gain k_r, dimensionless.
    design_inertia : float
        The inertia J the gains were designed for, kg m^2.
    third_pole : float
        The real pole p of the design, rad/s, cancelled by the rate-command zero.
    wn : float
        The design's natural frequency, rad/s.
    zeta : float
        The design's damping ratio, dimensionless.
    """

    kp: float                # N m/rad
    kv: float                # N m s/rad
    rate_command_gain: float  # k_r, -
    design_inertia: float    # kg m^2
    third_pole: float        # p, rad/s, cancelled by the rate-command zero
    wn: float                # rad/s
    zeta: float


def design_rate_augmented_gains(design_inertia: float, drive: DriveParams,
                                wn: float = REFERENCE_WN, zeta: float = REFERENCE_ZETA) -> ServoGains:
    """Gains placing the linear loop at ``(s^2 + 2 zeta wn s + wn^2)(s + p)`` with the zero at ``-p``.

    Linear loop (Coulomb friction and limits left out): plant ``J s^2 + b s`` behind the
    torque lag ``1/(tau s + 1)``. Matching coefficients of
    ``J tau s^3 + (J + b tau) s^2 + (b + Kv) s + Kp = J tau (s^2 + 2 zeta wn s + wn^2)(s + p)``::

        p   = 1/tau + b/J - 2 zeta wn
        Kv  = J tau (wn^2 + 2 zeta wn p) - b
        Kp  = J tau wn^2 p
        k_r = Kp / (p Kv)              (numerator Kp + k_r Kv s = Kp (1 + s/p))

    Raises if the drive is too slow for the bandwidth (p <= 0 or Kv <= 0).

    Parameters
    ----------
    design_inertia : float
        The inertia J the servo drives, kg m^2.
    drive : DriveParams
        The gimbal drive (its torque lag tau and viscous friction b enter).
    wn : float
        Natural frequency, rad/s (paper: 25).
    zeta : float
        Damping ratio, dimensionless (paper: 0.7).
    """
    j = require_positive("design_inertia", design_inertia)
    wn = require_positive("wn", wn)
    zeta = require_positive("zeta", zeta)
    tau, b = drive.torque_lag, drive.viscous_friction
    p = 1.0 / tau + b / j - 2.0 * zeta * wn
    if p <= 0.0:
        raise DualdomeInputError(f"torque_lag: {tau:g} s is too slow for wn = {wn:g} rad/s, zeta = {zeta:g} "
                                 f"(needs 1/tau + b/J > 2 zeta wn = {2 * zeta * wn:g} 1/s)")
    kv = j * tau * (wn * wn + 2.0 * zeta * wn * p) - b
    if kv <= 0.0:
        raise DualdomeInputError(f"viscous_friction: {b:g} N m s/rad already over-damps the loop "
                                 f"(Kv would be {kv:g})")
    kp = j * tau * wn * wn * p
    return ServoGains(kp, kv, kp / (p * kv), j, p, wn, zeta)


def servo_row(drive: DriveParams, gains: ServoGains) -> np.ndarray:
    """The plain parameter row (length ``SERVO_ROW``) the numba functions read.

    Parameters
    ----------
    drive : DriveParams
        The gimbal drive.
    gains : ServoGains
        The servo's gains (:func:`design_rate_augmented_gains`).
    """
    row = np.empty(SERVO_ROW)
    row[P_KP] = gains.kp
    row[P_KV] = gains.kv
    row[P_KR] = gains.rate_command_gain
    row[P_STALL] = drive.stall_torque
    row[P_SLEW] = drive.slew_rate
    row[P_EXPONENT] = drive.torque_speed_exponent
    row[P_LAG] = drive.torque_lag
    row[P_COULOMB] = drive.coulomb_friction
    row[P_VISCOUS] = drive.viscous_friction
    row[P_SMOOTH] = drive.friction_smoothing_rate
    row[P_DESIGN_J] = gains.design_inertia
    return row


def check_servo_row(row, name: str = "servo") -> np.ndarray:
    """Return a servo parameter row as floats, or raise naming the first bad field.

    Parameters
    ----------
    row : array_like
        The servo's parameter row, SI (:func:`servo_row`), SERVO_ROW values.
    name : str
        The name the error messages give the row.
    """
    arr = np.asarray(row, dtype=float).reshape(-1)
    if arr.size != SERVO_ROW:
        raise DualdomeInputError(f"{name}: must hold {SERVO_ROW} parameters, got {arr.size}")
    names = ("kp", "kv", "rate_command_gain", "stall_torque", "slew_rate", "torque_speed_exponent",
             "torque_lag", "coulomb_friction", "viscous_friction", "friction_smoothing_rate",
             "design_inertia")
    for i, field in enumerate(names):
        allow_zero = field in ("rate_command_gain", "coulomb_friction", "viscous_friction")
        require_positive(f"{name}.{field}", arr[i], allow_zero=allow_zero)
    return arr


@njit(cache=True)
def friction_torque_nb(rate: float, row: np.ndarray) -> float:
    """Friction torque opposing the motion, N m: ``T_c tanh(omega/omega_s) + b omega``.

    Parameters
    ----------
    rate : float
        The gimbal's rate, rad/s.
    row : ndarray
        The servo's parameter row (:func:`servo_row`), shape (SERVO_ROW,): each entry in the
        units of the ``P_*`` index that names it (SI).
    """
    return row[P_COULOMB] * math.tanh(rate / row[P_SMOOTH]) + row[P_VISCOUS] * rate


@njit(cache=True)
def drive_torque_limits_nb(rate: float, row: np.ndarray):
    """``(lower, upper)`` torque the drive can give at ``rate`` (rad/s), N m.

    Parameters
    ----------
    rate : float
        The gimbal's rate, rad/s.
    row : ndarray
        The servo's parameter row (:func:`servo_row`), shape (SERVO_ROW,): each entry in the
        units of the ``P_*`` index that names it (SI).
    """
    stall = row[P_STALL]
    u = rate / row[P_SLEW]
    n = row[P_EXPONENT]
    if n == 1.0:
        shaped = u
    elif n == 2.0:
        shaped = u * abs(u)
    else:
        shaped = math.copysign(abs(u) ** n, u)
    upper = min(stall, max(-stall, stall * (1.0 - shaped)))
    lower = max(-stall, min(stall, -stall * (1.0 + shaped)))
    return lower, upper


@njit(cache=True)
def servo_torque_command_nb(pos_cmd: float, rate_cmd: float, angle: float, rate: float,
                            row: np.ndarray):
    """Limited torque command (N m) of the rate-augmented law, and its limit flag (0, 1 or 2).

    Parameters
    ----------
    pos_cmd : float
        Commanded angle, rad.
    rate_cmd : float
        Commanded rate, rad/s.
    angle : float
        The gimbal's angle, rad.
    rate : float
        The gimbal's rate, rad/s.
    row : ndarray
        The servo's parameter row (:func:`servo_row`), shape (SERVO_ROW,): each entry in the
        units of the ``P_*`` index that names it (SI).
    """
    raw = row[P_KP] * (pos_cmd - angle) + row[P_KV] * (row[P_KR] * rate_cmd - rate)
    lower, upper = drive_torque_limits_nb(rate, row)
    stall = row[P_STALL]
    if raw > upper:
        return upper, (FLAG_STALL if upper >= stall else FLAG_SLEW)
    if raw < lower:
        return lower, (FLAG_STALL if lower <= -stall else FLAG_SLEW)
    return raw, 0.0


@njit(cache=True)
def single_axis_derivative_nb(x: np.ndarray, pos_cmd: float, rate_cmd: float, inertia: float,
                              row: np.ndarray) -> np.ndarray:
    """``d/dt (angle, rate, torque)`` of one servo on a rigid inertia (kg m^2).

    Parameters
    ----------
    x : ndarray
        The state (angle rad, rate rad/s, torque N m), shape (3,).
    pos_cmd : float
        Commanded angle, rad.
    rate_cmd : float
        Commanded rate, rad/s.
    inertia : float
        The rigid inertia driven, kg m^2.
    row : ndarray
        The servo's parameter row (:func:`servo_row`), shape (SERVO_ROW,): each entry in the
        units of the ``P_*`` index that names it (SI).
    """
    t_cmd, _ = servo_torque_command_nb(pos_cmd, rate_cmd, x[0], x[1], row)
    out = np.empty(3)
    out[0] = x[1]
    out[1] = (x[2] - friction_torque_nb(x[1], row)) / inertia
    out[2] = (t_cmd - x[2]) / row[P_LAG]
    return out


@njit(cache=True)
def single_axis_run_nb(x0: np.ndarray, pos_cmd: np.ndarray, rate_cmd: np.ndarray, inertia: float,
                       row: np.ndarray, dt: float) -> np.ndarray:
    """RK4 run of one servo on a rigid inertia; commands (N,) held per step, position ramped at
    the commanded rate within the step. Returns (N + 1, 4): angle, rate, torque, acceleration.

    Parameters
    ----------
    x0 : ndarray
        Initial state (angle rad, rate rad/s, torque N m), shape (3,).
    pos_cmd : ndarray
        Commanded angle of each step, rad, shape (N,).
    rate_cmd : ndarray
        Commanded rate of each step, rad/s, shape (N,).
    inertia : float
        The rigid inertia driven, kg m^2.
    row : ndarray
        The servo's parameter row (:func:`servo_row`), shape (SERVO_ROW,): each entry in the
        units of the ``P_*`` index that names it (SI).
    dt : float
        The step, s.
    """
    n = pos_cmd.shape[0]
    out = np.empty((n + 1, 4))
    x = x0.copy()
    for i in range(n):
        d1 = single_axis_derivative_nb(x, pos_cmd[i], rate_cmd[i], inertia, row)
        out[i, :3] = x
        out[i, 3] = d1[1]
        pm = pos_cmd[i] + 0.5 * dt * rate_cmd[i]
        d2 = single_axis_derivative_nb(x + 0.5 * dt * d1, pm, rate_cmd[i], inertia, row)
        d3 = single_axis_derivative_nb(x + 0.5 * dt * d2, pm, rate_cmd[i], inertia, row)
        d4 = single_axis_derivative_nb(x + dt * d3, pos_cmd[i] + dt * rate_cmd[i], rate_cmd[i], inertia, row)
        x = x + dt / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
    out[n, :3] = x
    last = pos_cmd[n - 1] + dt * rate_cmd[n - 1]
    out[n, 3] = single_axis_derivative_nb(x, last, rate_cmd[n - 1], inertia, row)[1]
    return out


def closed_loop_transfer_function(drive: DriveParams, gains: ServoGains, inertia: float | None = None,
                                  rate_command_gain: float | None = None):
    """``(num, den)`` of the linear servo from position command (rate command = s x position).

    ``inertia`` defaults to the design inertia (pass another to see the effect of the
    gimbals' changing inertia); ``rate_command_gain`` defaults to the designed k_r.

    Parameters
    ----------
    drive : DriveParams
        The gimbal drive.
    gains : ServoGains
        The servo's gains (:func:`design_rate_augmented_gains`).
    inertia : float or None
        The inertia driven, kg m^2; None: the design inertia.
    rate_command_gain : float or None
        The commanded-rate gain k_r, dimensionless; None: the designed one.

    Returns
    -------
    num, den : ndarray
        Polynomial coefficients in s, highest power first (s in rad/s).
    """
    j = gains.design_inertia if inertia is None else require_positive("inertia", inertia)
    kr = gains.rate_command_gain if rate_command_gain is None else require_number("rate_command_gain",
                                                                                  rate_command_gain)
    tau, b = drive.torque_lag, drive.viscous_friction
    num = np.array([kr * gains.kv, gains.kp]) if kr != 0.0 else np.array([gains.kp])
    den = np.array([j * tau, j + b * tau, b + gains.kv, gains.kp])
    return num, den


def response_metrics(num, den, t_end: float = 1.0, n: int = 20001, freqs_hz=(1.0, 2.0, 3.0, 4.0)):
    """Step and frequency-response figures of a linear transfer function ``num/den``.

    Returns a dict: ``rise_time`` (10-90 %, s), ``overshoot`` (fraction), ``settling_time``
    (2 %, s), ``phase_deg`` at ``freqs_hz`` (by default 1, 2, 3, 4 Hz), ``gain`` at those
    frequencies, and ``equivalent_delay`` (s): the least-squares slope of -phase(omega) over 0-4 Hz.

    Parameters
    ----------
    num, den : array_like
        Numerator and denominator coefficients in s (rad/s), highest power first.
    t_end : float
        Length of the step response, s.
    n : int
        The number of samples of the step response.
    freqs_hz : sequence of float
        The frequencies of ``gain`` and ``phase_deg``, Hz.
    """
    from scipy import signal

    system = signal.lti(num, den)
    t = np.linspace(0.0, t_end, n)
    _, y = signal.step(system, T=t)
    final = float(np.polyval(num, 0.0) / np.polyval(den, 0.0))
    y = y / final
    t10 = t[np.argmax(y >= 0.1)]
    t90 = t[np.argmax(y >= 0.9)]
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    settling = t[outside[-1] + 1] if outside.size and outside[-1] + 1 < n else 0.0
    freqs_hz = np.asarray(freqs_hz, dtype=float).reshape(-1)
    w = 2 * np.pi * freqs_hz
    _, h = signal.freqresp(system, w)
    w_fit = np.linspace(1e-3, 2 * np.pi * 4.0, 400)
    _, h_fit = signal.freqresp(system, w_fit)
    phase_fit = np.unwrap(np.angle(h_fit))
    delay = float(-(w_fit @ phase_fit) / (w_fit @ w_fit))
    return {
        "rise_time": float(t90 - t10),
        "overshoot": float(max(0.0, y.max() - 1.0)),
        "settling_time": float(settling),
        "freqs_hz": freqs_hz,
        "phase_deg": np.degrees(np.unwrap(np.angle(h))),
        "gain": np.abs(h),
        "equivalent_delay": delay,
    }


def check_wn_zeta(wn: float, zeta: float):
    """Validate a (wn, zeta) design target.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s (paper: 25).
    zeta : float
        Damping ratio, dimensionless, in (0, 2].
    """
    return require_positive("wn", wn), require_in_range("zeta", zeta, 0.0, 2.0, lo_open=True)


def plot_servo_match(drives, gains, path, names=("alpha", "phi", "theta", "psi")):
    """Step and frequency responses of each rate-augmented servo beside the reference, to a PNG.

    Solid: the servo on its design inertia (consistent rate command); dashed: the same
    without the rate command (k_r = 0); black: the 25 rad/s, 0.7 reference.

    Parameters
    ----------
    drives : sequence of DriveParams
        The gimbals' drives.
    gains : sequence of ServoGains
        Their gains, same order.
    path : str or Path
        The PNG file to write.
    names : sequence of str
        The gimbals' names, same order, for the legend.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import signal

    t = np.linspace(0.0, 0.4, 2001)
    w = np.linspace(0.05, 2 * np.pi * 6.0, 600)
    fig, (ax_s, ax_g, ax_p) = plt.subplots(3, 1, figsize=(8, 10))
    ref = signal.lti(*reference_transfer_function())
    for (num, den), style, label in [((ref.num, ref.den), "k-", "reference 25 rad/s, 0.7")]:
        system = signal.lti(num, den)
        _, y = signal.step(system, T=t)
        _, h = signal.freqresp(system, w)
        ax_s.plot(t, y, style, lw=3, alpha=0.4, label=label)
        ax_g.plot(w / (2 * np.pi), 20 * np.log10(np.abs(h)), style, lw=3, alpha=0.4)
        ax_p.plot(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(h))), style, lw=3, alpha=0.4)
    for name, drive, gain in zip(names, drives, gains):
        for kr, style in ((None, "-"), (0.0, "--")):
            system = signal.lti(*closed_loop_transfer_function(drive, gain, rate_command_gain=kr))
            _, y = signal.step(system, T=t)
            _, h = signal.freqresp(system, w)
            label = f"{name} ({drive.kind})" + (" k_r = 0" if kr == 0.0 else "")
            line, = ax_s.plot(t, y, style, lw=1, label=label)
            ax_g.plot(w / (2 * np.pi), 20 * np.log10(np.abs(h)), style, lw=1, color=line.get_color())
            ax_p.plot(w / (2 * np.pi), np.degrees(np.unwrap(np.angle(h))), style, lw=1, color=line.get_color())
    ax_s.set_xlabel("time, s")
    ax_s.set_ylabel("step response (with rate command)")
    ax_s.legend(fontsize=7, ncol=2)
    ax_g.set_ylabel("gain, dB")
    ax_p.set_ylabel("phase, deg")
    ax_p.set_xlabel("frequency, Hz")
    for ax in (ax_s, ax_g, ax_p):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
