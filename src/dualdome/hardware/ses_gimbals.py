"""The sky-Earth projector's gimbals as hardware: four rate-augmented servos on the coupled dynamics.

Per-gimbal position and rate commands go in; actual angles, rates, accelerations, drive
torques, tracking errors and limit flags come out. Each gimbal's drive (see
:mod:`dualdome.hardware.servo`) turns its torque command into torque through a first-order
lag; the torques, less friction, drive the torque-coupled four-gimbal chain of
:mod:`dualdome.gimbal.dynamics`. The whole is stepped with classical RK4 at a fixed step, at most
``STEP_MARGIN`` times RK4's stability bound over the linearised modes (:func:`step_bound`; 6.5 ms
with the default servos: a 50 Hz frame takes 4 steps; docs/dynamics.md, 5a).

Within one step the commands are those at the step's start, the position command ramping
at the commanded rate (``theta_c(t0 + s) = theta_c0 + theta_dot_c0 s``), so a frame can be
split into substeps without a staircase in the command.

Plain-array layout (numba hot loop :func:`ses_step_nb`):

* ``params`` (``PARAMS_SIZE``): ``[beta, inertias (4x3, kg m^2, row-major), 4 servo rows]``
  (servo row layout: ``servo.P_*``), built by :meth:`SesGimbalParams.to_array`.
* ``state`` (``STATE_SIZE``): ``[angles 4 (rad), rates 4 (rad/s), drive torques 4 (N m),``
  ``accelerations 4 (rad/s^2), limit flags 4, tracking errors 4 (rad)]``; the first 12 are
  the integrated state, the rest outputs of the last step (accelerations: a step's mean,
  (rate change)/dt, from :func:`ses_step_nb`, the derivative at the frame's end from the frame
  kernels; flags OR-ed over the RK4 stages: 1 stall torque, 2 slew curve; errors = command at
  the step's end minus angle).
* ``commands`` (8): ``[position commands 4 (rad), rate commands 4 (rad/s)]``.

A simulator frame of ``frame_dt = substeps * dt`` is one :func:`ses_frame_nb` call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_in_range, require_positive
from ..gimbal.dynamics import (
    GIMBAL_NAMES,
    check_inertias,
    mass_matrix_bias_cs_into_nb,
    mass_matrix_bias_nb,
    solve_spd4_into_nb,
)
from ..paper_tables import OFFSET_BETA
from ..units import FOOT, FOOT_POUND, INCH, POUND_MASS, SLUG
from ..data_files import read_inertia_file, read_servo_file
from .servo import (
    drives_from_file,
    P_COULOMB,
    P_EXPONENT,
    P_KP,
    P_KV,
    P_LAG,
    P_SLEW,
    P_SMOOTH,
    P_STALL,
    P_VISCOUS,
    SERVO_ROW,
    DriveParams,
    check_servo_row,
    design_rate_augmented_gains,
    friction_torque_nb,
    servo_row,
    servo_torque_command_nb,
)

SLUG_FT2 = SLUG * FOOT * FOOT   # kg m^2
FT_LB = FOOT_POUND              # N m

N_X = 12
I_ANGLES, I_RATES, I_TORQUES, I_ACCELS, I_FLAGS, I_ERRORS = 0, 4, 8, 12, 16, 20
STATE_SIZE = 24
I_BETA = 0
I_INERTIAS = 1
I_SERVOS = 13
PARAMS_SIZE = I_SERVOS + 4 * SERVO_ROW

# A step is refused beyond this fraction of RK4's stability bound over the linearised modes
# (:func:`step_bound`): the bound comes from a grid of gimbal angles and from the stiffest
# slopes of the limits and friction, and a margin covers the angles between the grid points.
STEP_MARGIN = 0.8


# ----------------------------------------------------------------------------
# Data: default inertias (from geometry) and drives
# ----------------------------------------------------------------------------


def _data_path(name: str) -> Path:
    return Path(str(resources.files("dualdome") / "data" / name))


def _annulus(density: float, mean_radius: float, radial_width: float, axial_height: float):
    """``(I_normal, I_diameter, mass)`` of a flat annulus of rectangular cross-section (SI).

    Radii ``r -+ w/2``, height ``h``: ``m = rho 2 pi r w h``, ``I_normal = m (r^2 + w^2/4)``,
    ``I_diameter = m (r^2/2 + w^2/8 + h^2/12)``, so ``2 I_diameter - I_normal = m h^2/6 > 0``:
    a real ring is strictly inside the triangle inequality (the thin-ring limit ``h -> 0``
    sits on it, and four-figure rounding can step past it).
    """
    m = density * 2.0 * math.pi * mean_radius * radial_width * axial_height
    normal = m * (mean_radius ** 2 + 0.25 * radial_width ** 2)
    diameter = m * (0.5 * mean_radius ** 2 + radial_width ** 2 / 8.0 + axial_height ** 2 / 12.0)
    return normal, diameter, m


def inertias_from_geometry(geom: dict) -> np.ndarray:
    """Principal moments (4, 3), kg m^2, from ``geom``, the ``ses_inertias.toml`` geometry tables
    (a dict of tables, dimensions in in, densities in kg/m^3, hub masses in lb).

    See the file's header for the model (thin shells and rings, point-mass hubs).
    """
    rho_al = geom["materials"]["aluminium_density_kg_m3"]
    rho_ac = geom["materials"]["acrylic_density_kg_m3"]
    y = geom["yaw_gimbal"]
    wall = y["hemisphere_wall_in"] * INCH
    r_shell = 0.5 * y["hemisphere_outer_diameter_in"] * INCH - 0.5 * wall
    s = 0.5 * y["hemisphere_separation_in"] * INCH
    m_shell = rho_ac * 2.0 * math.pi * r_shell ** 2 * wall
    r_fl = y["flange_mean_radius_in"] * INCH
    fl_normal, fl_diam, m_fl = _annulus(rho_al, r_fl, y["flange_radial_width_in"] * INCH,
                                        y["flange_axial_height_in"] * INCH)
    yaw_axis = 2 * (2.0 / 3.0 * m_shell * r_shell ** 2) + 2 * fl_normal
    yaw_diam = (2 * (2.0 / 3.0 * m_shell * r_shell ** 2 + m_shell * (s * s + s * r_shell))
                + 2 * (fl_diam + m_fl * s * s))

    def ring(table):
        r = table["ring_mean_radius_in"] * INCH
        normal, diam, _ = _annulus(rho_al, r, table["ring_radial_width_in"] * INCH,
                                   table["ring_axial_height_in"] * INCH)
        return normal, diam, 2.0 * table["hub_mass_lb"] * POUND_MASS * r * r

    # pitch: ring normal x, yaw hubs at +-z; roll: ring normal z, pitch hubs at +-y;
    # alpha: ring normal y, fourth-axis hubs at +-x.
    n, d, h = ring(geom["pitch_gimbal"])
    pitch = (n + h, d + h, d)
    n, d, h = ring(geom["roll_gimbal"])
    roll = (d + h, d, n + h)
    n, d, h = ring(geom["alpha_gimbal"])
    alpha = (d, n + h, d + h)
    return np.array([alpha, roll, pitch, (yaw_diam, yaw_diam, yaw_axis)])


def load_default_inertias(path: str | Path | None = None) -> np.ndarray:
    """Principal moments (4, 3), kg m^2, of the inertia file at ``path`` (default: ``data/ses_inertias.toml``).

    Read and checked by :func:`dualdome.data_files.read_inertia_file` (every
    body's moments obey the triangle inequality).
    """
    return check_inertias(read_inertia_file(path).principal_moments(), "ses_inertias")


def load_default_drives(path: str | Path | None = None) -> tuple[list[DriveParams], dict]:
    """The four drives (SI) of the servo file at ``path`` (default: ``data/ses_servos.toml``), and its ``[loop]``
    table (``natural_frequency_rad_s``, ``damping_ratio``); read and checked by
    :func:`dualdome.data_files.read_servo_file`."""
    servo = read_servo_file(path)
    return drives_from_file(servo), servo.loop.model_dump()


# ----------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class SesGimbalParams:
    """Everything the coupled hardware model needs: inertias, beta, drives and gains.

    Attributes
    ----------
    inertias : ndarray
        Principal moments of the four gimbals (alpha, phi, theta, psi) about their body axes,
        kg m^2, shape (4, 3).
    beta : float
        Offset of the roll axis from the fourth axis, rad, in (0, pi/2].
    drives : tuple
        The four :class:`~dualdome.hardware.servo.DriveParams` (SI), in gimbal order.
    gains : tuple
        The four servos' :class:`~dualdome.hardware.servo.ServoGains` (SI), in gimbal order.
    """

    inertias: np.ndarray                 # (4, 3) kg m^2
    beta: float                          # rad
    drives: tuple                        # 4 DriveParams
    gains: tuple                         # 4 ServoGains

    @classmethod
    def design(cls, inertias=None, beta: float = OFFSET_BETA, drives=None,
               wn: float | None = None, zeta: float | None = None,
               design_angles=(0.0, 0.0, 0.0, 0.0), *, servo_file: str | Path | None = None,
               inertia_file: str | Path | None = None) -> "SesGimbalParams":
        """Tune the four servos to ``wn``, ``zeta`` on the inertias seen at ``design_angles``.

        Defaults come from the data files, read in full by :mod:`dualdome.data_files`:
        ``drives``, ``wn`` and ``zeta`` (its ``[loop]`` table) from ``servo_file`` (default
        ``data/ses_servos.toml``: 25 rad/s, 0.7), ``inertias`` from ``inertia_file`` (default
        ``data/ses_inertias.toml``). An explicit argument wins over the file. The design
        inertia of each axis is the diagonal element ``M_ii`` of the mass matrix at
        ``design_angles`` (rad).

        Parameters
        ----------
        inertias : array_like, optional
            Principal moments (4, 3), kg m^2; else read from ``inertia_file``.
        beta : float
            Offset of the roll axis from the fourth axis, rad (default the paper's).
        drives : sequence of DriveParams, optional
            The four drives (SI); else read from ``servo_file``.
        wn : float, optional
            Closed-loop natural frequency of each servo, rad/s.
        zeta : float, optional
            Closed-loop damping ratio, dimensionless.
        design_angles : array_like
            Gimbal angles (alpha, phi, theta, psi) of the design point, rad, shape (4,).
        servo_file, inertia_file : str or Path, optional
            Data files to read instead of the packaged ones.
        """
        if inertias is not None and inertia_file is not None:
            raise DualdomeInputError("inertias: give either inertias or inertia_file, not both")
        inertias = load_default_inertias(inertia_file) if inertias is None else check_inertias(inertias)
        beta = require_in_range("beta", beta, 0.0, 0.5 * math.pi, lo_open=True)
        if drives is None or wn is None or zeta is None:
            servo = read_servo_file(servo_file)
            drives = drives_from_file(servo) if drives is None else drives
            wn = servo.natural_frequency if wn is None else wn
            zeta = servo.damping_ratio if zeta is None else zeta
        drives = tuple(drives)
        if len(drives) != 4 or not all(isinstance(d, DriveParams) for d in drives):
            raise DualdomeInputError("drives: must be four DriveParams (alpha, phi, theta, psi)")
        q = require_finite("design_angles", design_angles).reshape(4)
        mass, _ = mass_matrix_bias_nb(q, np.zeros(4), inertias, beta)
        gains = tuple(design_rate_augmented_gains(mass[i, i], drives[i], wn, zeta) for i in range(4))
        return cls(inertias, beta, drives, gains)

    def to_array(self) -> np.ndarray:
        """The plain ``params`` array of :func:`ses_step_nb`."""
        out = np.empty(PARAMS_SIZE)
        out[I_BETA] = self.beta
        out[I_INERTIAS:I_SERVOS] = self.inertias.reshape(-1)
        for i in range(4):
            out[I_SERVOS + SERVO_ROW * i:I_SERVOS + SERVO_ROW * (i + 1)] = servo_row(self.drives[i], self.gains[i])
        return out


def check_params_array(params) -> np.ndarray:
    """Validate a plain ``params`` array; raise naming the first bad parameter."""
    arr = require_finite("params", params).reshape(-1)
    if arr.size != PARAMS_SIZE:
        raise DualdomeInputError(f"params: must hold {PARAMS_SIZE} values, got {arr.size}")
    require_in_range("beta", arr[I_BETA], 0.0, 0.5 * math.pi, lo_open=True)
    check_inertias(arr[I_INERTIAS:I_SERVOS].reshape(4, 3))
    for i, g in enumerate(GIMBAL_NAMES):
        check_servo_row(arr[I_SERVOS + SERVO_ROW * i:I_SERVOS + SERVO_ROW * (i + 1)], f"servo[{g}]")
    return np.ascontiguousarray(arr)


def linearised_system(params: np.ndarray, angles, regime: int) -> np.ndarray:
    """The (12, 12) Jacobian (1/s and its products) of the integrated state's derivative, linearised where the model is stiffest.

    Friction at its steepest, at rest: ``b + T_c / omega_s`` (N m s/rad); the velocity products
    (quadratic in the rates) vanish at rest. State order: angles, rates, drive torques (module docstring).

    Parameters
    ----------
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI), shape
        (``PARAMS_SIZE``,).
    angles : array_like
        The gimbal angles (alpha, phi, theta, psi) of the mass matrix ``M``, rad, shape (4,).
    regime : int
        The drives' torque law, an index of ``REGIME_NAMES``: 0 the servo loop closed
        (``dT_cmd = -Kp dtheta - Kv domega``), 1 clipped at the stall torque (``dT_cmd = 0``), 2 on the
        slew curve at its steepest (``dT_cmd = -n T_stall / omega_slew domega``).
    """
    inertias = params[I_INERTIAS:I_SERVOS].reshape(4, 3)
    mass, _ = mass_matrix_bias_nb(np.asarray(angles, float), np.zeros(4), inertias, params[I_BETA])
    mass_inv = np.linalg.inv(mass)
    a = np.zeros((N_X, N_X))
    a[0:4, 4:8] = np.eye(4)
    a[4:8, 8:12] = mass_inv
    for i in range(4):
        row = params[I_SERVOS + SERVO_ROW * i:I_SERVOS + SERVO_ROW * (i + 1)]
        a[4:8, 4 + i] = -mass_inv[:, i] * (row[P_VISCOUS] + row[P_COULOMB] / row[P_SMOOTH])
        lag = row[P_LAG]
        a[8 + i, 8 + i] = -1.0 / lag
        if regime == 0:
            a[8 + i, i] = -row[P_KP] / lag
            a[8 + i, 4 + i] = -row[P_KV] / lag
        elif regime == 2:
            a[8 + i, 4 + i] = -row[P_EXPONENT] * row[P_STALL] / (row[P_SLEW] * lag)
    return a


def rk4_stable_step(lam) -> np.ndarray:
    """Per eigenvalue ``lam`` (1/s, complex, negative real part), the largest step h (s) with
    ``|R(h lam)| <= 1`` along its ray, ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (RK4's stability
    function; on the negative real axis the bound is ``2.785 / |lam|``). Bisection, to 1e-12 relative."""
    lam = np.asarray(lam, complex).reshape(-1)
    lo = np.zeros(lam.size)
    hi = 3.0 / np.abs(lam)          # |R| > 1 there for every direction in the left half-plane
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        z = mid * lam
        stable = np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) <= 1.0
        lo = np.where(stable, mid, lo)
        hi = np.where(stable, hi, mid)
    return lo


# The mass matrix depends on phi, theta, psi (not alpha); its grid for the step bound, rad.
_BOUND_GRID = np.linspace(-math.pi, math.pi, 7)[:-1] + 0.25
REGIME_NAMES = ("servo loop closed", "stall-clipped", "on the slew curve")


def step_bound(params: np.ndarray) -> tuple[float, complex, int]:
    """``(h_max, lam, regime)``: the largest RK4 step (s) stable for every linearised mode of
    :func:`linearised_system` over a grid of gimbal angles, the eigenvalue (1/s) that sets it and its
    regime (an index of ``REGIME_NAMES``).

    With the default servos the bound is set by the stall-clipped psi torque lag (250 1/s) with the
    friction's slope at rest: about -343 1/s, 8.1 ms. Cached per parameter set (90 ms to compute).

    Parameters
    ----------
    params : ndarray
        A checked plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI).
    """
    return _step_bound_cached(np.ascontiguousarray(params, float).tobytes())


@lru_cache(maxsize=64)
def _step_bound_cached(key: bytes) -> tuple[float, complex, int]:
    params = np.frombuffer(key)
    grid = [(0.0, phi, theta, psi) for phi in _BOUND_GRID for theta in _BOUND_GRID for psi in _BOUND_GRID]
    systems = np.array([linearised_system(params, q, regime) for q in grid for regime in range(3)])
    lam = np.linalg.eigvals(systems)                      # (points x regimes, 12)
    regime = np.broadcast_to(np.arange(systems.shape[0])[:, None] % 3, lam.shape)
    stiff = lam.real < -1e-9 * np.abs(lam).max()
    lam, regime = lam[stiff], regime[stiff]
    h = rk4_stable_step(lam)
    k = int(np.argmin(h))
    return float(h[k]), complex(lam[k]), int(regime[k])


def max_step(params) -> float:
    """The largest accepted step, s: ``STEP_MARGIN`` times RK4's stability bound (:func:`step_bound`)
    for ``params``, a plain ``params`` array (SI)."""
    h, _, _ = step_bound(check_params_array(params))
    return STEP_MARGIN * h


def check_step(dt, params) -> float:
    """Return ``dt`` (s) or raise if it is non-positive, non-finite or too large for the servos of
    ``params``, a checked plain ``params`` array (SI)."""
    dt = require_positive("dt", dt)
    h, lam, regime = step_bound(params)
    bound = STEP_MARGIN * h
    if dt > bound:
        raise DualdomeInputError(
            f"dt: {dt:g} s is too large for the servo bandwidth; must be <= {bound:.4g} s "
            f"({STEP_MARGIN:g} x RK4's stability bound {h:.4g} s, set by the linearised mode "
            f"{lam.real:.4g}{lam.imag:+.4g}j 1/s, drives {REGIME_NAMES[regime]})")
    return dt


# ----------------------------------------------------------------------------
# Hot loop
# ----------------------------------------------------------------------------


# One step's scratch, a flat float64 array (:func:`new_work`): offsets of its pieces.
_W_MASS, _W_LOW, _W_R, _W_U, _W_IT = 0, 16, 32, 68, 80
_W_BIAS, _W_ACC, _W_POS, _W_FLAGS, _W_XS = 89, 93, 97, 101, 105
_W_K = 117                                # k1..k4, N_X each
_W_CMD, _W_FRAME_FLAGS = _W_K + 4 * N_X, _W_K + 4 * N_X + 8
WORK_SIZE = _W_FRAME_FLAGS + 4


@njit(cache=True)
def new_work() -> np.ndarray:
    """Scratch for :func:`ses_step_into_nb` and :func:`ses_frame_into_nb`: ``WORK_SIZE`` float64 words
    (no units; overwritten by every step). One per caller, reused for every step."""
    return np.empty(WORK_SIZE)


@njit(cache=True)
def _derivative_into(x, pos_cmd, rate_cmd, params, inertias, cb, sb, flags, dx, mass, bias, r, u, it, low, acc):
    """``dx/dt`` of the 12-element integrated state into ``dx``; ORs limit flags into ``flags``.

    ``inertias``: the (4, 3) view of ``params``' moments; ``cb``, ``sb``: cos and sin of its beta; the
    rest is the step's scratch (views of :func:`new_work`, made once a step by :func:`_scratch`)."""
    for i in range(4):
        row = params[I_SERVOS + SERVO_ROW * i:I_SERVOS + SERVO_ROW * (i + 1)]
        t_cmd, flag = servo_torque_command_nb(pos_cmd[i], rate_cmd[i], x[i], x[4 + i], row)
        flags[i] = _or_flags(flags[i], flag)
        acc[i] = x[8 + i] - friction_torque_nb(x[4 + i], row)      # net joint torque, for now
        dx[8 + i] = (t_cmd - x[8 + i]) / row[P_LAG]
        dx[i] = x[4 + i]
    mass_matrix_bias_cs_into_nb(x[0:4], x[4:8], inertias, cb, sb, mass, bias, r, u, it)
    for i in range(4):
        bias[i] = acc[i] - bias[i]
    solve_spd4_into_nb(mass, bias, low, acc)
    for i in range(4):
        dx[4 + i] = acc[i]


@njit(cache=True)
def _scratch(work):
    """The mass-matrix pieces of ``work`` (:func:`new_work`) as arrays: mass, bias, r, u, it, low, acc."""
    return (work[_W_MASS:_W_MASS + 16].reshape(4, 4), work[_W_BIAS:_W_BIAS + 4],
            work[_W_R:_W_R + 36].reshape(4, 3, 3), work[_W_U:_W_U + 12].reshape(4, 3),
            work[_W_IT:_W_IT + 9].reshape(3, 3), work[_W_LOW:_W_LOW + 16].reshape(4, 4),
            work[_W_ACC:_W_ACC + 4])


@njit(cache=True)
def ses_derivative_nb(x: np.ndarray, pos_cmd: np.ndarray, rate_cmd: np.ndarray,
                      params: np.ndarray) -> np.ndarray:
    """``f(x, u, params)``: ``dx/dt`` of the 12-element integrated state (elements 4:8 are
    the gimbal accelerations, rad/s^2) for position and rate commands (4,) each.

    Parameters
    ----------
    x : ndarray
        Integrated state: angles (rad), rates (rad/s), drive torques (N m), 4 each; shape (12,).
    pos_cmd : ndarray
        Position commands, rad, shape (4,).
    rate_cmd : ndarray
        Rate commands, rad/s, shape (4,).
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI),
        shape (``PARAMS_SIZE``,).
    """
    dx = np.empty(N_X)
    mass, bias, r, u, it, low, acc = _scratch(new_work())
    _derivative_into(x, pos_cmd, rate_cmd, params, params[I_INERTIAS:I_SERVOS].reshape(4, 3),
                     math.cos(params[I_BETA]), math.sin(params[I_BETA]), np.zeros(4), dx, mass, bias, r, u, it,
                     low, acc)
    return dx


@njit(cache=True)
def ses_step_into_nb(state: np.ndarray, commands: np.ndarray, params: np.ndarray, dt: float,
                     work: np.ndarray, out: np.ndarray) -> None:
    """One RK4 step of ``dt`` s from ``state`` into ``out``, allocating nothing: the one RK4 step
    (:func:`ses_step_nb` and the frame kernels call it).

    The accelerations written are the step's mean, (rate change)/dt (RK4's weighted average of its
    stages: no extra evaluation); flags are OR-ed over the stages.

    Parameters
    ----------
    state : ndarray
        The ``STATE_SIZE`` state (module docstring; SI, rad).
    commands : ndarray
        Position (rad) and rate (rad/s) commands at the step's start, the position ramping at the
        rate within the step, shape (8,).
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI), shape
        (``PARAMS_SIZE``,).
    dt : float
        The step, s; must respect :func:`max_step`.
    work : ndarray
        Scratch (any units, overwritten): :func:`new_work`.
    out : ndarray
        Output: the new ``STATE_SIZE`` state (SI, rad); may be ``state``.
    """
    pos = work[_W_POS:_W_POS + 4]
    flags = work[_W_FLAGS:_W_FLAGS + 4]
    xs = work[_W_XS:_W_XS + N_X]
    k1 = work[_W_K:_W_K + N_X]
    k2 = work[_W_K + N_X:_W_K + 2 * N_X]
    k3 = work[_W_K + 2 * N_X:_W_K + 3 * N_X]
    k4 = work[_W_K + 3 * N_X:_W_K + 4 * N_X]
    rate = commands[4:8]
    half = 0.5 * dt
    inertias = params[I_INERTIAS:I_SERVOS].reshape(4, 3)
    cb, sb = math.cos(params[I_BETA]), math.sin(params[I_BETA])
    mass, bias, r, u, it, low, acc = _scratch(work)
    for i in range(4):
        pos[i] = commands[i]
        flags[i] = 0.0
    _derivative_into(state, pos, rate, params, inertias, cb, sb, flags, k1, mass, bias, r, u, it, low, acc)
    for i in range(4):
        pos[i] = commands[i] + half * rate[i]
    for i in range(N_X):
        xs[i] = state[i] + half * k1[i]
    _derivative_into(xs, pos, rate, params, inertias, cb, sb, flags, k2, mass, bias, r, u, it, low, acc)
    for i in range(N_X):
        xs[i] = state[i] + half * k2[i]
    _derivative_into(xs, pos, rate, params, inertias, cb, sb, flags, k3, mass, bias, r, u, it, low, acc)
    for i in range(4):
        pos[i] = commands[i] + dt * rate[i]
    for i in range(N_X):
        xs[i] = state[i] + dt * k3[i]
    _derivative_into(xs, pos, rate, params, inertias, cb, sb, flags, k4, mass, bias, r, u, it, low, acc)
    for i in range(N_X):
        out[i] = state[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(4):
        out[I_ACCELS + i] = (k1[4 + i] + 2.0 * k2[4 + i] + 2.0 * k3[4 + i] + k4[4 + i]) / 6.0
        out[I_FLAGS + i] = flags[i]
        out[I_ERRORS + i] = pos[i] - out[i]


@njit(cache=True)
def ses_step_nb(state: np.ndarray, commands: np.ndarray, params: np.ndarray, dt: float) -> np.ndarray:
    """One RK4 step of ``dt`` s of the sky-Earth gimbals from ``state``; returns the new ``STATE_SIZE`` state.

    ``state``: the ``STATE_SIZE`` state (module docstring; SI, rad); ``params``: the plain
    ``params`` array (SI). ``commands`` = (position 4 rad, rate 4 rad/s) at the step's start; the position
    command ramps at the rate command within the step. The accelerations returned are
    the step's mean, (rate change)/dt -- RK4's weighted average of its four stages -- so
    they cost no extra evaluation. No input checks here (see :class:`SesGimbals`); ``dt``
    must respect :func:`max_step`. :func:`ses_step_into_nb` into a new array.
    """
    out = np.empty(STATE_SIZE)
    ses_step_into_nb(state, commands, params, dt, new_work(), out)
    return out


@njit(cache=True)
def ses_frame_into_nb(state: np.ndarray, commands: np.ndarray, params: np.ndarray, dt: float,
                      substeps: int, work: np.ndarray, out: np.ndarray) -> None:
    """One simulator frame, ``substeps`` RK4 steps of ``dt`` s, from ``state`` into ``out``, allocating nothing.

    Flags are OR-ed over the substeps. The accelerations are those at the frame's end, the model's
    derivative there under the command at the frame's end (one more evaluation per frame): a step's
    mean acceleration changes its peaks by percent with the step (at 50 Hz frames, 3 % from 8 to 16
    substeps), the acceleration at an instant does not.

    Parameters
    ----------
    state : ndarray
        The ``STATE_SIZE`` state at the frame's start (module docstring; SI, rad).
    commands : ndarray
        The frame's position (rad) and rate (rad/s) commands at its start, the position ramping at
        the rate across the frame, shape (8,).
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI), shape
        (``PARAMS_SIZE``,).
    dt : float
        The RK4 step, s; must respect :func:`max_step`.
    substeps : int
        Number of steps in the frame (a count).
    work : ndarray
        Scratch (any units, overwritten): :func:`new_work`.
    out : ndarray
        Output: the ``STATE_SIZE`` state at the frame's end (SI, rad); may be ``state``.
    """
    cmd = work[_W_CMD:_W_CMD + 8]
    frame_flags = work[_W_FRAME_FLAGS:_W_FRAME_FLAGS + 4]
    for i in range(STATE_SIZE):
        out[i] = state[i]
    for k in range(4):
        frame_flags[k] = 0.0
        cmd[4 + k] = commands[4 + k]
    for j in range(substeps):
        for k in range(4):
            cmd[k] = commands[k] + j * dt * commands[4 + k]
        ses_step_into_nb(out, cmd, params, dt, work, out)
        for k in range(4):
            frame_flags[k] = _or_flags(frame_flags[k], out[I_FLAGS + k])
    for k in range(4):
        out[I_FLAGS + k] = frame_flags[k]
        cmd[k] = commands[k] + substeps * dt * commands[4 + k]
    dx = work[_W_K:_W_K + N_X]
    mass, bias, r, u, it, low, acc = _scratch(work)
    _derivative_into(out, cmd[0:4], cmd[4:8], params, params[I_INERTIAS:I_SERVOS].reshape(4, 3),
                     math.cos(params[I_BETA]), math.sin(params[I_BETA]), work[_W_FLAGS:_W_FLAGS + 4], dx, mass,
                     bias, r, u, it, low, acc)
    for k in range(4):
        out[I_ACCELS + k] = dx[4 + k]


@njit(cache=True)
def ses_run_nb(state0: np.ndarray, commands: np.ndarray, params: np.ndarray, dt: float,
               substeps: int) -> np.ndarray:
    """Run over (N, 8) frame commands, ``substeps`` RK4 steps of ``dt`` per frame (:func:`ses_frame_into_nb`).

    Returns (N + 1, STATE_SIZE): the state at each frame boundary (row 0 = ``state0``).
    Flags are OR-ed over a frame's substeps; accelerations are those at the frame's end.

    Parameters
    ----------
    state0 : ndarray
        The initial ``STATE_SIZE`` state (module docstring; SI, rad).
    commands : ndarray
        Each frame's commands at its start, shape (N, 8): position 4, rad, and rate 4, rad/s;
        the position command ramps at the rate command across the frame.
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI).
    dt : float
        The RK4 step, s; must respect :func:`max_step`.
    substeps : int
        Number of steps per frame (a count).
    """
    n = commands.shape[0]
    out = np.empty((n + 1, STATE_SIZE))
    out[0] = state0
    work = new_work()
    for i in range(n):
        ses_frame_into_nb(out[i], commands[i], params, dt, substeps, work, out[i + 1])
    return out


@njit(cache=True)
def ses_frame_nb(state: np.ndarray, commands: np.ndarray, params: np.ndarray, dt: float,
                 substeps: int) -> np.ndarray:
    """One simulator frame: ``substeps`` RK4 steps of ``dt`` under the frame's commands (8,).

    The position command ramps at the rate command across the whole frame; flags are
    OR-ed over the substeps; accelerations are those at the frame's end. Returns the new
    ``STATE_SIZE`` state (:func:`ses_frame_into_nb` into a new array).

    Parameters
    ----------
    state : ndarray
        The ``STATE_SIZE`` state at the frame's start (module docstring; SI, rad).
    commands : ndarray
        The frame's commands at its start: position 4, rad, and rate 4, rad/s; shape (8,).
    params : ndarray
        The plain ``params`` array (module docstring: beta in rad, inertias in kg m^2, servo rows SI).
    dt : float
        The RK4 step, s; must respect :func:`max_step`.
    substeps : int
        Number of steps in the frame (a count).
    """
    out = np.empty(STATE_SIZE)
    ses_frame_into_nb(state, commands, params, dt, substeps, new_work(), out)
    return out


@njit(cache=True)
def slew_limited_rates_nb(rates: np.ndarray, params: np.ndarray) -> np.ndarray:
    """The four gimbal ``rates`` (rad/s) clipped to each drive's slew (no-load) rate, read from
    ``params``, the plain ``params`` array (SI).

    What the servos are fed: a rate command beyond the slew rate cannot be followed (the
    torque-speed curve gives no torque there), and near gimbal lock the regularised
    inverse can ask for 100 times the body rate. A NaN stays NaN (min/max would hide it).
    """
    out = np.empty(4)
    for i in range(4):
        slew = params[I_SERVOS + SERVO_ROW * i + P_SLEW]
        r = rates[i]
        out[i] = slew if r > slew else (-slew if r < -slew else r)
    return out


@njit(cache=True)
def _or_flags(a: float, b: float) -> float:
    ia = int(a)
    ib = int(b)
    return float(ia | ib)


# ----------------------------------------------------------------------------
# Checked wrapper
# ----------------------------------------------------------------------------


@dataclass
class SesRun:
    """Histories of a hardware run at the frame boundaries (row 0 = the initial state).

    Attributes
    ----------
    t : ndarray
        Time of each frame boundary, s, shape (N+1,).
    angles : ndarray
        Gimbal angles (alpha, phi, theta, psi), rad, shape (N+1, 4).
    rates : ndarray
        Gimbal rates, rad/s, shape (N+1, 4).
    accels : ndarray
        Gimbal accelerations at each frame's end (the model's derivative there), rad/s^2, shape (N+1, 4).
    torques : ndarray
        Drive torques (before friction), N m, shape (N+1, 4).
    errors : ndarray
        Tracking errors: command at the frame's end minus angle, rad, shape (N+1, 4).
    flags : ndarray
        Limit flags over the frame: 1 stall, 2 slew, 3 both (a code), int, shape (N+1, 4).
    """

    t: np.ndarray            # (N+1,) s
    angles: np.ndarray       # (N+1, 4) rad
    rates: np.ndarray        # (N+1, 4) rad/s
    accels: np.ndarray       # (N+1, 4) rad/s^2
    torques: np.ndarray      # (N+1, 4) N m, drive torques (before friction)
    errors: np.ndarray       # (N+1, 4) rad, command minus angle
    flags: np.ndarray        # (N+1, 4) int, 1 stall, 2 slew, 3 both, over the frame

    def maxima(self) -> dict[str, np.ndarray]:
        """Peak |torque| (N m), |rate|, |acceleration|, |tracking error| per gimbal, and flag counts."""
        return {
            "torque": np.max(np.abs(self.torques), axis=0),
            "rate": np.max(np.abs(self.rates), axis=0),
            "accel": np.max(np.abs(self.accels), axis=0),
            "error": np.max(np.abs(self.errors), axis=0),
            "stall_frames": np.sum((self.flags & 1) > 0, axis=0),
            "slew_frames": np.sum((self.flags & 2) > 0, axis=0),
        }


class SesGimbals:
    """The coupled sky-Earth gimbal hardware, stepped with RK4 at a fixed step.

    Parameters
    ----------
    params : SesGimbalParams, optional
        Defaults to :meth:`SesGimbalParams.design` (data files, 25 rad/s, 0.7).
    dt : float
        RK4 step, s; refused above :func:`max_step` (the bound is in the message).
    """

    def __init__(self, params: SesGimbalParams | None = None, dt: float = 0.002):
        self.params = SesGimbalParams.design() if params is None else params
        self.params_array = check_params_array(self.params.to_array())
        self.dt = check_step(dt, self.params_array)

    @property
    def max_step(self) -> float:
        """The largest accepted step, s."""
        return max_step(self.params_array)

    def initial_state(self, angles, rates=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """A ``STATE_SIZE`` state at the given ``angles`` (rad) and ``rates`` (rad/s), (4,) each, drive torques zero."""
        state = np.zeros(STATE_SIZE)
        state[I_ANGLES:I_ANGLES + 4] = _vec4("angles", angles)
        state[I_RATES:I_RATES + 4] = _vec4("rates", rates)
        return state

    def step(self, state, pos_cmd, rate_cmd, substeps: int = 1) -> np.ndarray:
        """Advance ``substeps`` steps of ``dt``; commands (rad, rad/s) at the start.

        Parameters
        ----------
        state : array_like
            The ``STATE_SIZE`` state (module docstring; SI, rad).
        pos_cmd : array_like
            Position commands, rad, shape (4,); ramps at ``rate_cmd`` over the substeps.
        rate_cmd : array_like
            Rate commands, rad/s, shape (4,).
        substeps : int
            Number of RK4 steps (a count, >= 1).
        """
        s = require_finite("state", state).reshape(-1)
        if s.size != STATE_SIZE:
            raise DualdomeInputError(f"state: must hold {STATE_SIZE} values, got {s.size}")
        cmd = np.concatenate([_vec4("pos_cmd", pos_cmd), _vec4("rate_cmd", rate_cmd)])
        substeps = _substeps(substeps)
        out = ses_run_nb(np.ascontiguousarray(s), cmd.reshape(1, 8), self.params_array, self.dt, substeps)
        return out[1]

    def run(self, pos_cmd, rate_cmd, frame_dt: float | None = None, state0=None) -> SesRun:
        """Follow (N, 4) command histories sampled every ``frame_dt`` s (default: ``dt``).

        Parameters
        ----------
        pos_cmd : array_like
            Position commands at each frame's start, rad, shape (N, 4).
        rate_cmd : array_like
            Rate commands, rad/s, shape (N, 4).
        frame_dt : float, optional
            Frame time, s, a whole multiple of ``dt``.
        state0 : array_like, optional
            Initial ``STATE_SIZE`` state (SI, rad); default at rest at ``pos_cmd[0]``.
        """
        pos = _hist("pos_cmd", pos_cmd)
        rate = _hist("rate_cmd", rate_cmd)
        if rate.shape != pos.shape:
            raise DualdomeInputError(f"rate_cmd: must match pos_cmd's shape {pos.shape}, got {rate.shape}")
        frame_dt = self.dt if frame_dt is None else require_positive("frame_dt", frame_dt)
        substeps = int(round(frame_dt / self.dt))
        if substeps < 1 or abs(substeps * self.dt - frame_dt) > 1e-9 * frame_dt:
            raise DualdomeInputError(f"frame_dt: must be a whole multiple of dt = {self.dt:g} s, got {frame_dt:g} s")
        s0 = self.initial_state(pos[0]) if state0 is None else require_finite("state0", state0).reshape(STATE_SIZE)
        out = ses_run_nb(np.ascontiguousarray(s0, dtype=float), np.ascontiguousarray(np.hstack([pos, rate])),
                         self.params_array, self.dt, substeps)
        t = np.arange(out.shape[0]) * frame_dt
        cmd_end = np.vstack([pos[:1], pos + frame_dt * rate])
        return SesRun(t=t, angles=out[:, 0:4], rates=out[:, 4:8], accels=out[:, I_ACCELS:I_ACCELS + 4],
                      torques=out[:, 8:12], errors=cmd_end - out[:, 0:4],
                      flags=out[:, I_FLAGS:I_FLAGS + 4].astype(int))


def _vec4(name: str, v) -> np.ndarray:
    arr = require_finite(name, v).reshape(-1)
    if arr.size != 4:
        raise DualdomeInputError(f"{name}: must hold 4 values (alpha, phi, theta, psi), got {arr.size}")
    return arr


def _hist(name: str, v) -> np.ndarray:
    arr = require_finite(name, v)
    if arr.ndim != 2 or arr.shape[1] != 4 or arr.shape[0] < 1:
        raise DualdomeInputError(f"{name}: must have shape (N, 4), got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=float)


def _substeps(n) -> int:
    if int(n) != n or n < 1:
        raise DualdomeInputError(f"substeps: must be a positive whole number, got {n!r}")
    return int(n)
