"""Torque-coupled dynamics of the offset four-gimbal chain (paper Section 8.2, Eqs. 5-8).

The chain, outer to inner, is the one of :mod:`dualdome.gimbal.kinematics`::

    mount --alpha (x)--> alpha gimbal --fixed beta (y)--> --phi (x)--> roll gimbal
          --theta (y)--> pitch gimbal --psi (z)--> yaw gimbal = transparency

The mount is inertial (the simulator is fixed-base). Each gimbal is a rigid body whose
centre of mass is at the common gimbal centre, with a diagonal inertia in its own frame:

* alpha gimbal: frame ``A = [alpha]_x mount`` (x = fourth axis); all three moments are
  kept because the reaction on the mount needs them.
* roll gimbal: frame ``[phi]_x [beta]_y A`` (x = roll axis).
* pitch gimbal: frame ``[theta]_y roll`` (y = pitch axis).
* yaw gimbal: frame ``[psi]_z pitch`` = transparency (z = yaw axis).

Inertias are passed as a ``(4, 3)`` array, rows (alpha, phi, theta, psi), columns the
principal moments about the gimbal's own (x, y, z), kg m^2. Gravity and the lamp-drive
torques are neglected, as in the paper.

Formulation (the paper's Euler method brought to explicit form): the drive torque of
joint i acts between gimbal i-1 and gimbal i, so the moment equation of the sub-chain
outboard of joint i, projected on the joint axis ``u_i`` (the constraint torque of the
bearing has no component along it), reads::

    u_i . sum_{k >= i} dH_k/dt = T_i,     dH_k/dt = I_k omega_dot_k + omega_k x I_k omega_k

With ``omega_k = sum_{j <= k} qdot_j u_j`` and ``omega_dot_k = sum_{j <= k} qddot_j u_j + c_k``,
``c_k = sum_{j <= k} qdot_j (omega_{j-1} x u_j)`` (u_j is fixed in gimbal j-1), this is
``M(q) qddot + h(q, qdot) = T`` with the symmetric positive-definite mass matrix
``M_ij = sum_{k >= max(i,j)} u_i . I_k u_j``. Every vector is resolved in transparency
axes, where :func:`~dualdome.gimbal.kinematics.joint_axes_nb` gives the joint axes.

The torques transmitted between gimbals (the nomenclature's L, M, N terms) are the
momentum rates of the sub-chains: gimbal k receives from gimbal k-1 the torque
``sum_{m >= k} dH_m/dt``, whose component along joint k is the drive torque and whose
other two components, in gimbal k's own axes, are the coupled torques. Resolved in the
paper's names::

    yaw   from pitch: (L_psi_theta, M_psi_theta, T_psi)    yaw-gimbal axes
    pitch from roll : (L_theta_phi, T_theta, N_theta_phi)  pitch-gimbal axes
    roll  from alpha: (T_phi, M_phi_alpha, N_phi_alpha)    roll-gimbal axes
    alpha from mount: (T_alpha, M, N)                      alpha-gimbal axes

and the reaction on the mount is minus the last, in mount axes.

Units: SI (rad, rad/s, rad/s^2, N m, kg m^2). All ``*_nb`` functions are numba-compiled
and take plain float arrays; :class:`FourGimbalDynamics` wraps them with input checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_in_range, require_positive
from ..frames import cross3, dcm_x, dcm_y, dcm_z
from ..paper_tables import OFFSET_BETA
from .kinematics import four_gimbal_dcm_nb, joint_axes_nb

GIMBAL_NAMES = ("alpha", "phi", "theta", "psi")


# ----------------------------------------------------------------------------
# Building blocks on plain arrays
# ----------------------------------------------------------------------------


@njit(cache=True)
def gimbal_frames_nb(angles: np.ndarray, beta: float) -> np.ndarray:
    """``R[k] = dcm_transparency_from_gimbal_k`` for k = alpha, phi, theta, psi: shape (4, 3, 3).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    phi, theta, psi = angles[1], angles[2], angles[3]
    out = np.empty((4, 3, 3))
    out[3] = np.eye(3)
    out[2] = dcm_z(psi)
    out[1] = out[2] @ dcm_y(theta)
    out[0] = out[1] @ dcm_x(phi) @ dcm_y(beta)
    return out


@njit(cache=True)
def body_kinematics_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, beta: float):
    """Joint axes, gimbal angular velocities, velocity-product accelerations and inertias.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    axes : (4, 3)      unit joint axes u_k, transparency axes
    omega : (4, 3)     inertial angular velocity of gimbal k, transparency axes, rad/s
    bias_acc : (4, 3)  c_k, the part of gimbal k's angular acceleration from the rates alone, rad/s^2
    inertia_t : (4, 3, 3)  inertia of gimbal k about the centre, transparency axes, kg m^2
    """
    axes = joint_axes_nb(angles, beta)
    frames = gimbal_frames_nb(angles, beta)
    omega = np.zeros((4, 3))
    bias_acc = np.zeros((4, 3))
    inertia_t = np.empty((4, 3, 3))
    w_prev = np.zeros(3)   # the mount is inertial
    c_prev = np.zeros(3)
    for k in range(4):
        u = axes[k]
        omega[k] = w_prev + rates[k] * u
        bias_acc[k] = c_prev + rates[k] * cross3(w_prev, u)
        r = frames[k]
        for i in range(3):
            for j in range(3):
                s = 0.0
                for m in range(3):
                    s += r[i, m] * inertias[k, m] * r[j, m]
                inertia_t[k, i, j] = s
        w_prev = omega[k]
        c_prev = bias_acc[k]
    return axes, omega, bias_acc, inertia_t


@njit(cache=True)
def mass_matrix_bias_into_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, beta: float,
                             mass: np.ndarray, bias: np.ndarray, r: np.ndarray, u: np.ndarray,
                             it: np.ndarray) -> None:
    """``M(q)`` (4, 4) kg m^2 and ``h(q, qdot)`` (4,) N m of ``M qddot + h = T``, written into
    ``mass`` and ``bias``: the one implementation of the mass matrix (the hot loops call it).

    Scalar loops into caller-owned scratch arrays ``r`` (4, 3, 3), ``u`` (4, 3), ``it``
    (3, 3): numba sends ``@`` to BLAS, whose call overhead dominates at 3x3, and small
    allocations cost as much as the arithmetic. ``M_ij = sum_{k >= max(i,j)} u_i . I_k u_j``
    and ``h_i = sum_{k >= i} u_i . (I_k c_k + omega_k x I_k omega_k)`` (module docstring);
    tested against a readable version built from :func:`body_kinematics_nb`
    (tests/gimbal/dynamics_oracles.py) and against the sympy Lagrange derivation.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    mass : ndarray
        Output: the mass matrix M, kg m^2, shape (4, 4).
    bias : ndarray
        Output: the bias torques h (velocity products), N m, shape (4,).
    r : ndarray
        Scratch: the DCMs transparency from gimbal k, shape (4, 3, 3).
    u : ndarray
        Scratch: the unit vectors of the joint axes, transparency axes, shape (4, 3).
    it : ndarray
        Scratch: one gimbal's inertia in transparency axes, kg m^2, shape (3, 3).
    """
    mass_matrix_bias_cs_into_nb(angles, rates, inertias, math.cos(beta), math.sin(beta), mass, bias, r, u, it)


@njit(cache=True)
def mass_matrix_bias_cs_into_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, cos_beta: float,
                                sin_beta: float, mass: np.ndarray, bias: np.ndarray, r: np.ndarray, u: np.ndarray,
                                it: np.ndarray) -> None:
    """:func:`mass_matrix_bias_into_nb` with beta's cosine and sine given, so that a hot loop takes them
    once, not once an evaluation.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the four gimbals about their own (x, y, z) axes, kg m^2, shape (4, 3).
    cos_beta, sin_beta : float
        Cosine and sine of the roll axis' offset beta from the fourth axis (dimensionless).
    mass : ndarray
        Output: the mass matrix M, kg m^2, shape (4, 4).
    bias : ndarray
        Output: the bias torques h (velocity products), N m, shape (4,).
    r : ndarray
        Scratch: the DCMs transparency from gimbal k, shape (4, 3, 3).
    u : ndarray
        Scratch: the unit vectors of the joint axes, transparency axes, shape (4, 3).
    it : ndarray
        Scratch: one gimbal's inertia in transparency axes, kg m^2, shape (3, 3).
    """
    phi, theta, psi = angles[1], angles[2], angles[3]
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    cb, sb = cos_beta, sin_beta
    # r[k] = dcm_transparency_from_gimbal_k
    for i in range(3):
        for j in range(3):
            r[3, i, j] = 1.0 if i == j else 0.0
    # pitch: dcm_z(psi) = [[cp, sp, 0], [-sp, cp, 0], [0, 0, 1]]
    r[2, 0, 0] = cp
    r[2, 0, 1] = sp
    r[2, 0, 2] = 0.0
    r[2, 1, 0] = -sp
    r[2, 1, 1] = cp
    r[2, 1, 2] = 0.0
    r[2, 2, 0] = 0.0
    r[2, 2, 1] = 0.0
    r[2, 2, 2] = 1.0
    # roll: r2 @ dcm_y(theta), dcm_y = [[ct, 0, -st], [0, 1, 0], [st, 0, ct]]
    for i in range(3):
        a0, a1, a2 = r[2, i, 0], r[2, i, 1], r[2, i, 2]
        r[1, i, 0] = a0 * ct + a2 * st
        r[1, i, 1] = a1
        r[1, i, 2] = -a0 * st + a2 * ct
    # alpha: r1 @ dcm_x(phi) @ dcm_y(beta), dcm_x = [[1, 0, 0], [0, cf, sf], [0, -sf, cf]]
    for i in range(3):
        a0, a1, a2 = r[1, i, 0], r[1, i, 1], r[1, i, 2]
        b1 = a1 * cf - a2 * sf
        b2 = a1 * sf + a2 * cf
        r[0, i, 0] = a0 * cb + b2 * sb
        r[0, i, 1] = b1
        r[0, i, 2] = -a0 * sb + b2 * cb
    # joint axes in transparency axes: alpha = A x, phi = roll x, theta = pitch y, psi = z
    for i in range(3):
        u[0, i] = r[0, i, 0]
        u[1, i] = r[1, i, 0]
        u[2, i] = r[2, i, 1]
        u[3, i] = r[3, i, 2]
    for i in range(4):
        bias[i] = 0.0
        for j in range(4):
            mass[i, j] = 0.0
    w0 = w1 = w2 = 0.0    # angular velocity of gimbal k (the mount is inertial)
    c0 = c1 = c2 = 0.0    # its velocity-product acceleration c_k
    for k in range(4):
        qd = rates[k]
        uk0, uk1, uk2 = u[k, 0], u[k, 1], u[k, 2]
        # c_k = c_{k-1} + qd_k (w_{k-1} x u_k), then w_k = w_{k-1} + qd_k u_k
        c0 += qd * (w1 * uk2 - w2 * uk1)
        c1 += qd * (w2 * uk0 - w0 * uk2)
        c2 += qd * (w0 * uk1 - w1 * uk0)
        w0 += qd * uk0
        w1 += qd * uk1
        w2 += qd * uk2
        i0, i1, i2 = inertias[k, 0], inertias[k, 1], inertias[k, 2]
        for i in range(3):
            for j in range(i, 3):
                v = r[k, i, 0] * i0 * r[k, j, 0] + r[k, i, 1] * i1 * r[k, j, 1] + r[k, i, 2] * i2 * r[k, j, 2]
                it[i, j] = v
                it[j, i] = v
        iw0 = it[0, 0] * w0 + it[0, 1] * w1 + it[0, 2] * w2
        iw1 = it[1, 0] * w0 + it[1, 1] * w1 + it[1, 2] * w2
        iw2 = it[2, 0] * w0 + it[2, 1] * w1 + it[2, 2] * w2
        hb0 = it[0, 0] * c0 + it[0, 1] * c1 + it[0, 2] * c2 + (w1 * iw2 - w2 * iw1)
        hb1 = it[1, 0] * c0 + it[1, 1] * c1 + it[1, 2] * c2 + (w2 * iw0 - w0 * iw2)
        hb2 = it[2, 0] * c0 + it[2, 1] * c1 + it[2, 2] * c2 + (w0 * iw1 - w1 * iw0)
        for j in range(k + 1):
            iu0 = it[0, 0] * u[j, 0] + it[0, 1] * u[j, 1] + it[0, 2] * u[j, 2]
            iu1 = it[1, 0] * u[j, 0] + it[1, 1] * u[j, 1] + it[1, 2] * u[j, 2]
            iu2 = it[2, 0] * u[j, 0] + it[2, 1] * u[j, 1] + it[2, 2] * u[j, 2]
            for i in range(j + 1):
                mass[i, j] += u[i, 0] * iu0 + u[i, 1] * iu1 + u[i, 2] * iu2
        for i in range(k + 1):
            bias[i] += u[i, 0] * hb0 + u[i, 1] * hb1 + u[i, 2] * hb2
    for j in range(4):
        for i in range(j):
            mass[j, i] = mass[i, j]


@njit(cache=True)
def mass_matrix_bias_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, beta: float):
    """``(M, h)`` of ``M(q) qddot + h(q, qdot) = T``: (4, 4) kg m^2 and (4,) N m, in new arrays
    (:func:`mass_matrix_bias_into_nb` with its own scratch).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    mass = np.empty((4, 4))
    bias = np.empty(4)
    mass_matrix_bias_into_nb(angles, rates, inertias, beta, mass, bias,
                             np.empty((4, 3, 3)), np.empty((4, 3)), np.empty((3, 3)))
    return mass, bias


@njit(cache=True)
def solve_spd4_into_nb(a: np.ndarray, b: np.ndarray, low: np.ndarray, x: np.ndarray) -> None:
    """Solve ``a x = b`` for a symmetric positive-definite 4x4 ``a`` by Cholesky (no LAPACK call),
    writing the solution into ``x`` (4,), with ``low`` (4, 4) as scratch (its lower triangle:
    the Cholesky factor). The one SPD solver; ``x`` may be ``b`` itself.

    Parameters
    ----------
    a : ndarray
        The symmetric positive-definite matrix, shape (4, 4), any units (M, kg m^2, here).
    b : ndarray
        The right-hand side, shape (4,), any units.
    low : ndarray
        Scratch, shape (4, 4), same units as ``a`` to the power 1/2: its lower triangle receives
        the Cholesky factor.
    x : ndarray
        Output: the solution, shape (4,), units of ``b`` over those of ``a``.
    """
    for i in range(4):
        for j in range(i + 1):
            s = a[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            if i == j:
                low[i, i] = math.sqrt(s)
            else:
                low[i, j] = s / low[j, j]
    for i in range(4):
        s = b[i]
        for k in range(i):
            s -= low[i, k] * x[k]
        x[i] = s / low[i, i]
    for i in range(3, -1, -1):
        s = x[i]
        for k in range(i + 1, 4):
            s -= low[k, i] * x[k]
        x[i] = s / low[i, i]


@njit(cache=True)
def solve_spd4_nb(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``a x = b`` for a symmetric positive-definite 4x4 ``a``: :func:`solve_spd4_into_nb`
    into a new array.

    Parameters
    ----------
    a : ndarray
        The symmetric positive-definite matrix, shape (4, 4), any units.
    b : ndarray
        The right-hand side, shape (4,), any units.
    """
    x = np.empty(4)
    solve_spd4_into_nb(a, b, np.zeros((4, 4)), x)
    return x


@njit(cache=True)
def forward_dynamics_nb(angles: np.ndarray, rates: np.ndarray, torques: np.ndarray,
                        inertias: np.ndarray, beta: float) -> np.ndarray:
    """Gimbal accelerations (rad/s^2) from angles, rates and the four drive torques (N m).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    torques : ndarray
        Drive torques of the four joints, same order, N m, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    mass, bias = mass_matrix_bias_nb(angles, rates, inertias, beta)
    for i in range(4):
        bias[i] = torques[i] - bias[i]
    out = np.empty(4)
    solve_spd4_into_nb(mass, bias, np.zeros((4, 4)), out)
    return out


@njit(cache=True)
def inverse_dynamics_nb(angles: np.ndarray, rates: np.ndarray, accels: np.ndarray,
                        inertias: np.ndarray, beta: float) -> np.ndarray:
    """Drive torques (N m) that give the gimbal accelerations ``accels`` (rad/s^2).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    accels : ndarray
        Gimbal accelerations, same order, rad/s^2, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    mass, bias = mass_matrix_bias_nb(angles, rates, inertias, beta)
    return mass @ accels + bias


@njit(cache=True)
def momentum_rates_nb(angles: np.ndarray, rates: np.ndarray, accels: np.ndarray,
                      inertias: np.ndarray, beta: float) -> np.ndarray:
    """``dH_k/dt`` of each gimbal about the centre (N m, transparency axes), shape (4, 3).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    accels : ndarray
        Gimbal accelerations, same order, rad/s^2, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    axes, omega, bias_acc, inertia_t = body_kinematics_nb(angles, rates, inertias, beta)
    out = np.empty((4, 3))
    joint_part = np.zeros(3)   # sum_{j <= k} qddot_j u_j
    for k in range(4):
        joint_part = joint_part + accels[k] * axes[k]
        ik = inertia_t[k]
        omega_dot = joint_part + bias_acc[k]
        out[k] = ik @ omega_dot + cross3(omega[k], ik @ omega[k])
    return out


@njit(cache=True)
def coupled_torques_nb(angles: np.ndarray, rates: np.ndarray, accels: np.ndarray,
                       inertias: np.ndarray, beta: float) -> np.ndarray:
    """Torques transmitted between gimbals, shape (5, 3), N m.

    Row k (k = alpha, phi, theta, psi): torque applied to gimbal k by its outer
    neighbour (the mount for alpha), in gimbal k's own axes; its component along the
    joint axis is the drive torque T_k, the other two are the paper's L/M/N terms:
    row 3 = (L_psi_theta, M_psi_theta, T_psi), row 2 = (L_theta_phi, T_theta, N_theta_phi),
    row 1 = (T_phi, M_phi_alpha, N_phi_alpha), row 0 = (T_alpha, M, N) on the alpha gimbal.
    Row 4: reaction torque on the mount (minus row 0), in mount axes.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    accels : ndarray
        Gimbal accelerations, same order, rad/s^2, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    hdot = momentum_rates_nb(angles, rates, accels, inertias, beta)
    frames = gimbal_frames_nb(angles, beta)
    out = np.empty((5, 3))
    subtree = np.zeros(3)
    for k in range(3, -1, -1):
        subtree = subtree + hdot[k]
        out[k] = frames[k].T @ subtree           # transparency -> gimbal k axes
    c = four_gimbal_dcm_nb(angles[0], angles[1], angles[2], angles[3], beta)
    out[4] = -(c.T @ subtree)                    # transparency -> mount axes
    return out


@njit(cache=True)
def kinetic_energy_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, beta: float) -> float:
    """Kinetic energy of the four gimbals, J: ``0.5 qdot^T M qdot``.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    mass, _ = mass_matrix_bias_nb(angles, rates, inertias, beta)
    return 0.5 * rates @ (mass @ rates)


@njit(cache=True)
def alpha_momentum_nb(angles: np.ndarray, rates: np.ndarray, inertias: np.ndarray, beta: float) -> float:
    """Momentum conjugate to alpha, ``(M qdot)_alpha`` (kg m^2/s): angular momentum about the fourth axis.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    mass, _ = mass_matrix_bias_nb(angles, rates, inertias, beta)
    return mass[0] @ rates


@njit(cache=True)
def rk4_free_step_nb(angles: np.ndarray, rates: np.ndarray, torques: np.ndarray,
                     inertias: np.ndarray, beta: float, dt: float):
    """One classical RK4 step (s) of the chain under constant drive torques; returns (angles, rates).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    torques : ndarray
        Drive torques of the four joints, same order, N m, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    dt : float
        The step, s.
    """
    k1a = forward_dynamics_nb(angles, rates, torques, inertias, beta)
    q2 = angles + 0.5 * dt * rates
    v2 = rates + 0.5 * dt * k1a
    k2a = forward_dynamics_nb(q2, v2, torques, inertias, beta)
    q3 = angles + 0.5 * dt * v2
    v3 = rates + 0.5 * dt * k2a
    k3a = forward_dynamics_nb(q3, v3, torques, inertias, beta)
    q4 = angles + dt * v3
    v4 = rates + dt * k3a
    k4a = forward_dynamics_nb(q4, v4, torques, inertias, beta)
    new_angles = angles + dt / 6.0 * (rates + 2.0 * v2 + 2.0 * v3 + v4)
    new_rates = rates + dt / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    return new_angles, new_rates


@njit(cache=True)
def simulate_free_nb(angles0: np.ndarray, rates0: np.ndarray, torques: np.ndarray,
                     inertias: np.ndarray, beta: float, dt: float, n_steps: int, every: int):
    """RK4 run of ``n_steps`` steps under constant torques; returns samples every ``every`` steps.

    Returns ``(angles, rates)`` arrays of shape (n_steps // every + 1, 4).

    Parameters
    ----------
    angles0 : ndarray
        Initial gimbal angles ``(alpha, phi, theta, psi)``, rad, shape (4,).
    rates0 : ndarray
        Initial gimbal rates, same order, rad/s, shape (4,).
    torques : ndarray
        Drive torques of the four joints, same order, N m, shape (4,).
    inertias : ndarray
        Principal moments of the alpha, phi, theta, psi gimbals about their own (x, y, z)
        axes, kg m^2, shape (4, 3) (:func:`check_inertias`).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    dt : float
        The step, s.
    n_steps : int
        The number of RK4 steps.
    every : int
        The sampling stride: number of steps between samples.
    """
    n_out = n_steps // every + 1
    qs = np.empty((n_out, 4))
    vs = np.empty((n_out, 4))
    q = angles0.copy()
    v = rates0.copy()
    qs[0] = q
    vs[0] = v
    j = 1
    for i in range(1, n_steps + 1):
        q, v = rk4_free_step_nb(q, v, torques, inertias, beta, dt)
        if i % every == 0:
            qs[j] = q
            vs[j] = v
            j += 1
    return qs, vs


# ----------------------------------------------------------------------------
# Checked wrapper
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class CoupledTorques:
    """Torques transmitted between the gimbals (N m), in the paper's names.

    Each gimbal's entry is the torque it receives from its outer neighbour, in its own axes.

    Attributes
    ----------
    yaw_from_pitch : ndarray
        ``(L_psi_theta, M_psi_theta, T_psi)``, yaw-gimbal axes, N m, shape (3,).
    pitch_from_roll : ndarray
        ``(L_theta_phi, T_theta, N_theta_phi)``, pitch-gimbal axes, N m, shape (3,).
    roll_from_alpha : ndarray
        ``(T_phi, M_phi_alpha, N_phi_alpha)``, roll-gimbal axes, N m, shape (3,).
    alpha_from_mount : ndarray
        ``(T_alpha, M, N)``, alpha-gimbal axes, N m, shape (3,).
    mount_reaction : ndarray
        The torque the gimbals put on the mount, mount axes, N m, shape (3,).
    """

    yaw_from_pitch: np.ndarray     # (L_psi_theta, M_psi_theta, T_psi), yaw-gimbal axes
    pitch_from_roll: np.ndarray    # (L_theta_phi, T_theta, N_theta_phi), pitch-gimbal axes
    roll_from_alpha: np.ndarray    # (T_phi, M_phi_alpha, N_phi_alpha), roll-gimbal axes
    alpha_from_mount: np.ndarray   # (T_alpha, M, N), alpha-gimbal axes
    mount_reaction: np.ndarray     # torque the gimbals put on the mount, mount axes

    @property
    def l_psi_theta(self) -> float:
        """L_psi_theta: about the yaw gimbal's x axis, N m (``yaw_from_pitch[0]``)."""
        return float(self.yaw_from_pitch[0])

    @property
    def m_psi_theta(self) -> float:
        """M_psi_theta: about the yaw gimbal's y axis, N m (``yaw_from_pitch[1]``)."""
        return float(self.yaw_from_pitch[1])

    @property
    def l_theta_phi(self) -> float:
        """L_theta_phi: about the pitch gimbal's x axis, N m (``pitch_from_roll[0]``)."""
        return float(self.pitch_from_roll[0])

    @property
    def n_theta_phi(self) -> float:
        """N_theta_phi: about the pitch gimbal's z axis, N m (``pitch_from_roll[2]``)."""
        return float(self.pitch_from_roll[2])

    @property
    def m_phi_alpha(self) -> float:
        """M_phi_alpha: about the roll gimbal's y axis, N m (``roll_from_alpha[1]``)."""
        return float(self.roll_from_alpha[1])

    @property
    def n_phi_alpha(self) -> float:
        """N_phi_alpha: about the roll gimbal's z axis, N m (``roll_from_alpha[2]``)."""
        return float(self.roll_from_alpha[2])


def check_inertias(inertias, name: str = "inertias") -> np.ndarray:
    """Return ``inertias`` as a (4, 3) float array of principal moments (kg m^2), or raise.

    Each moment must be finite and > 0, and each gimbal's three moments must satisfy the
    rigid-body triangle inequality ``I_a <= I_b + I_c``, with 0.1 % allowed: a flat body
    (a thin ring) sits on the boundary, and rounded data can step just past it.

    Parameters
    ----------
    inertias : array_like
        The principal moments, kg m^2, shape (4, 3): rows alpha, phi, theta, psi; columns the
        gimbal's own x, y, z.
    name : str
        The name the error messages give the input.
    """
    arr = require_finite(name, inertias)
    if arr.shape != (4, 3):
        raise DualdomeInputError(f"{name}: must have shape (4, 3) (gimbal x principal moment), got {arr.shape}")
    for k, gimbal in enumerate(GIMBAL_NAMES):
        for i, axis in enumerate("xyz"):
            require_positive(f"{name}[{gimbal}].I{axis}", arr[k, i])
        a, b, c = arr[k]
        tol = 1.0 + 1e-3
        if a > (b + c) * tol or b > (a + c) * tol or c > (a + b) * tol:
            moments = ", ".join(f"{float(x):.6g}" for x in arr[k])
            raise DualdomeInputError(f"{name}[{gimbal}]: principal moments ({moments}) break the "
                                     "triangle inequality I_a <= I_b + I_c of a rigid body")
    return np.ascontiguousarray(arr, dtype=float)


class FourGimbalDynamics:
    """Forward and inverse dynamics of the offset four-gimbal chain.

    Parameters
    ----------
    inertias : array_like (4, 3)
        Principal moments (kg m^2) of the alpha, phi, theta, psi gimbals about their own
        (x, y, z) axes (see the module docstring for the frames).
    beta : float
        Fixed offset of the roll axis from the fourth axis, rad, in (0, pi/2].
    """

    def __init__(self, inertias, beta: float = OFFSET_BETA):
        self.inertias = check_inertias(inertias)
        self.beta = require_in_range("beta", beta, 0.0, 0.5 * math.pi, lo_open=True)

    def mass_matrix(self, angles) -> np.ndarray:
        """The (4, 4) mass matrix M(q), kg m^2.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        """
        mass, _ = mass_matrix_bias_nb(_vec4("angles", angles), np.zeros(4), self.inertias, self.beta)
        return mass

    def forward(self, angles, rates, torques) -> np.ndarray:
        """Gimbal accelerations (rad/s^2) for angles (rad), rates (rad/s) and drive torques (N m).

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        torques : array_like
            Drive torques of the four joints, same order, N m, 4 values.
        """
        return forward_dynamics_nb(_vec4("angles", angles), _vec4("rates", rates),
                                   _vec4("torques", torques), self.inertias, self.beta)

    def inverse(self, angles, rates, accels) -> np.ndarray:
        """Drive torques (N m) that follow the given angles, rates and accelerations.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        accels : array_like
            Gimbal accelerations, same order, rad/s^2, 4 values.
        """
        return inverse_dynamics_nb(_vec4("angles", angles), _vec4("rates", rates),
                                   _vec4("accels", accels), self.inertias, self.beta)

    def inverse_history(self, angles, rates, accels) -> np.ndarray:
        """Drive torques (N, 4) along a history of (N, 4) angles, rates and accelerations.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)`` of each sample, rad, shape (N, 4).
        rates : array_like
            Gimbal rates, rad/s, shape (N, 4).
        accels : array_like
            Gimbal accelerations, rad/s^2, shape (N, 4).
        """
        q = _hist("angles", angles)
        v = _hist("rates", rates)
        a = _hist("accels", accels)
        if not (q.shape == v.shape == a.shape):
            raise DualdomeInputError(f"rates, accels: must match angles' shape {q.shape}")
        return _inverse_history_nb(q, v, a, self.inertias, self.beta)

    def coupled_torques(self, angles, rates, accels) -> CoupledTorques:
        """Torques transmitted between gimbals and the reaction on the mount (N m).

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        accels : array_like
            Gimbal accelerations, same order, rad/s^2, 4 values.
        """
        out = coupled_torques_nb(_vec4("angles", angles), _vec4("rates", rates),
                                 _vec4("accels", accels), self.inertias, self.beta)
        return CoupledTorques(out[3].copy(), out[2].copy(), out[1].copy(), out[0].copy(), out[4].copy())

    def kinetic_energy(self, angles, rates) -> float:
        """Kinetic energy, J.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        """
        return float(kinetic_energy_nb(_vec4("angles", angles), _vec4("rates", rates), self.inertias, self.beta))

    def alpha_momentum(self, angles, rates) -> float:
        """Momentum conjugate to alpha (angular momentum about the fourth axis), kg m^2/s.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        """
        return float(alpha_momentum_nb(_vec4("angles", angles), _vec4("rates", rates), self.inertias, self.beta))

    def simulate(self, angles0, rates0, duration: float, dt: float, torques=(0.0, 0.0, 0.0, 0.0),
                 every: int = 1):
        """Fixed-step RK4 run under constant drive torques; returns ``(t, angles, rates)``.

        Parameters
        ----------
        angles0 : array_like
            Initial gimbal angles ``(alpha, phi, theta, psi)``, rad, 4 values.
        rates0 : array_like
            Initial gimbal rates, rad/s, 4 values.
        duration : float
            The run's length, s (rounded to a whole number of steps).
        dt : float
            The step, s.
        torques : array_like
            The constant drive torques, N m, 4 values (none by default).
        every : int
            The sampling stride: number of steps between samples.

        Returns
        -------
        t : ndarray
            Sample times, s, shape (n,).
        angles, rates : ndarray
            Gimbal angles (rad) and rates (rad/s) at those times, shape (n, 4).
        """
        duration = require_positive("duration", duration)
        dt = require_positive("dt", dt)
        every = int(require_positive("every", every))
        n = int(round(duration / dt))
        if n < 1:
            raise DualdomeInputError(f"dt: must not exceed duration ({duration:g} s), got {dt:g} s")
        qs, vs = simulate_free_nb(_vec4("angles0", angles0), _vec4("rates0", rates0),
                                  _vec4("torques", torques), self.inertias, self.beta, dt, n, every)
        t = np.arange(qs.shape[0]) * dt * every
        return t, qs, vs


@njit(cache=True)
def _inverse_history_nb(q, v, a, inertias, beta):
    out = np.empty_like(q)
    for i in range(q.shape[0]):
        out[i] = inverse_dynamics_nb(q[i], v[i], a[i], inertias, beta)
    return out


def _vec4(name: str, v) -> np.ndarray:
    arr = require_finite(name, v).reshape(-1)
    if arr.size != 4:
        raise DualdomeInputError(f"{name}: must hold 4 values (alpha, phi, theta, psi), got {arr.size}")
    return np.ascontiguousarray(arr, dtype=float)


def _hist(name: str, v) -> np.ndarray:
    arr = require_finite(name, v)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise DualdomeInputError(f"{name}: must have shape (N, 4), got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=float)
