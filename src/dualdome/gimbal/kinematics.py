"""Kinematics of the offset four-axis gimbal (paper Section 8, Fig. 8, Eq. 1).

The chain, outer to inner, with passive elementary matrices (``frames.dcm_x`` ...)::

    C = [psi]_z [theta]_y [phi]_x [beta]_y [alpha]_x          (projector mount -> transparency)

* ``alpha``: fourth (outermost, redundant) axis, the mount's x axis.
* ``beta``: fixed offset of the roll axis from the fourth axis (30 deg in the paper;
  90 deg is the classical perpendicular four-gimbal, 0 makes the fourth axis useless).
* ``phi``: roll gimbal (x), ``theta``: pitch gimbal (y, the middle gimbal that locks
  at +-90 deg), ``psi``: yaw gimbal (z), which carries the transparencies.

Angle arrays are ordered outer to inner: ``(alpha, phi, theta, psi)``. Angular
velocities are of the transparency relative to the mount, in transparency
components, rad/s. ``theta`` is kept on the principal branch [-pi/2, pi/2]; ``phi``
and ``psi`` are unwrapped to stay continuous with a previous solution.

The plain-array functions (``*_nb``) are numba-compiled for the hot loops; the class
:class:`OffsetFourGimbal` wraps them with input checks for interactive use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_in_range, require_rotation
from ..frames import (dcm_x, dcm_x_into, dcm_y, dcm_y_into, dcm_z, dcm_z_into, mat_mul3, mat_mul3_into,
                      mat_mul_t3_into, mat_t_vec3_into)
from ..paper_tables import OFFSET_BETA

# cos(theta) below this is treated as gimbal lock: phi and psi are then not separately
# defined (only psi + sin(theta) * phi is), and the inner Jacobian is singular.
LOCK_COS_THETA = 1e-12

# The lock margin: |cos(theta)| below this (theta within 0.573 deg of +-90 deg) counts as
# "at gimbal lock" for the rates. Inside it the inner inverse is regularised (see
# _solve_inner): 1/cos(theta) is replaced by cos(theta)/LOCK_MARGIN_COS^2, so that
# |phi_dot| <= |w_perp| / LOCK_MARGIN_COS and |psi_dot| <= |w_z| + |w_perp| / LOCK_MARGIN_COS
# (w: the right-hand side in the pitch gimbal's axes turned back by psi); outside it the
# inverse is exact. Frames inside the margin are flagged (station channel ses/lock_flag).
LOCK_MARGIN_COS = 1e-2


@njit(cache=True)
def wrap_to_pi(angle: float) -> float:
    """``angle`` (rad) brought into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def dcm_transparency_from_mount_nb(dcm_body_from_ned: np.ndarray, dcm_body_from_mount: np.ndarray,
                                   dcm_t_from_ned: np.ndarray) -> np.ndarray:
    """``C = dcm_T_from_ned @ dcm_ned_from_body @ dcm_body_from_mount``: the transparency, held
    inertially fixed, seen from the projector mount, which turns with the aircraft.

    Parameters
    ----------
    dcm_body_from_ned : ndarray
        The aircraft's attitude: DCM body from NED, shape (3, 3).
    dcm_body_from_mount : ndarray
        The projector mount's fixed orientation in the aircraft: DCM body from mount, shape (3, 3).
    dcm_t_from_ned : ndarray
        The transparency's inertially fixed orientation: DCM transparency from NED, shape (3, 3).

    Returns
    -------
    ndarray
        C, the DCM transparency from mount, shape (3, 3).
    """
    out = np.empty((3, 3))
    dcm_transparency_from_mount_into_nb(dcm_body_from_ned, dcm_body_from_mount, dcm_t_from_ned,
                                        np.empty((3, 3)), out)
    return out


@njit(cache=True)
def dcm_transparency_from_mount_into_nb(dcm_body_from_ned: np.ndarray, dcm_body_from_mount: np.ndarray,
                                        dcm_t_from_ned: np.ndarray, tmp: np.ndarray, out: np.ndarray) -> None:
    """:func:`dcm_transparency_from_mount_nb` into ``out``: no allocation (the tracker's hot loop).

    Parameters
    ----------
    dcm_body_from_ned, dcm_body_from_mount, dcm_t_from_ned : ndarray
        As :func:`dcm_transparency_from_mount_nb`: DCMs (dimensionless), shape (3, 3).
    tmp : ndarray
        Scratch, overwritten (any units), shape (3, 3).
    out : ndarray
        Output: C, the DCM transparency from mount (dimensionless), shape (3, 3).
    """
    mat_mul_t3_into(dcm_t_from_ned, dcm_body_from_ned, tmp)
    mat_mul3_into(tmp, dcm_body_from_mount, out)


@njit(cache=True)
def four_gimbal_dcm_nb(alpha: float, phi: float, theta: float, psi: float, beta: float) -> np.ndarray:
    """``C = [psi]_z [theta]_y [phi]_x [beta]_y [alpha]_x`` (mount -> transparency).

    Parameters
    ----------
    alpha, phi, theta, psi : float
        Gimbal angles, outer to inner (fourth axis, roll, pitch, yaw), rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    ndarray
        C, the DCM transparency from mount, shape (3, 3).
    """
    return mat_mul3(dcm_z(psi), mat_mul3(dcm_y(theta), mat_mul3(dcm_x(phi), mat_mul3(dcm_y(beta), dcm_x(alpha)))))


@njit(cache=True)
def inner_dcm_nb(c: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Right side of Eq. (1): ``[psi]_z [theta]_y [phi]_x = C [alpha]_x^-1 [beta]_y^-1``.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
    alpha : float
        Fourth-axis (outermost) gimbal angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    out = np.empty((3, 3))
    inner_dcm_into_nb(c, alpha, beta, np.empty((2, 3, 3)), out)
    return out


@njit(cache=True)
def inner_dcm_into_nb(c: np.ndarray, alpha: float, beta: float, work: np.ndarray, out: np.ndarray) -> None:
    """:func:`inner_dcm_nb` into ``out``: no allocation.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount (dimensionless), shape (3, 3).
    alpha : float
        Fourth-axis gimbal angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    work : ndarray
        Scratch, overwritten (any units), shape (2, 3, 3).
    out : ndarray
        Output: ``[psi]_z [theta]_y [phi]_x`` (dimensionless), shape (3, 3).
    """
    dcm_x_into(alpha, work[0])
    mat_mul_t3_into(c, work[0], work[1])
    dcm_y_into(beta, work[0])
    mat_mul_t3_into(work[1], work[0], out)


@njit(cache=True)
def inner_angles_nb(c: np.ndarray, alpha: float, beta: float,
                    phi_prev: float, psi_prev: float, has_prev: bool) -> np.ndarray:
    """Solve Eq. (1) for ``(phi, theta, psi)`` (rad) given C and alpha.

    With ``M = [psi]_z [theta]_y [phi]_x``: ``M[2,0] = sin(theta)``,
    ``(M[2,1], M[2,2]) = cos(theta) (-sin phi, cos phi)``. ``psi`` is then taken from
    ``M [phi]_x^T [theta]_y^T = [psi]_z``, which makes the three angles reproduce C
    whatever small error phi carries; at lock (cos(theta) < ``LOCK_COS_THETA``) phi is
    held at its previous value (0 without one) and psi takes all of ``psi + sin(theta) phi``.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
    alpha : float
        Fourth-axis (outermost) gimbal angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    phi_prev, psi_prev : float
        Roll and yaw angles of the previous solution, rad: phi and psi are unwrapped to stay
        within pi of them (and phi is held at ``phi_prev`` at lock).
    has_prev : bool
        Flag: whether ``phi_prev`` and ``psi_prev`` hold a previous solution (False: none).

    Returns
    -------
    ndarray
        ``(phi, theta, psi)``, rad, shape (3,).
    """
    out = np.empty(3)
    inner_angles_into_nb(c, alpha, beta, phi_prev, psi_prev, has_prev, np.empty((4, 3, 3)), out)
    return out


@njit(cache=True)
def inner_phi_theta_into_nb(c: np.ndarray, alpha: float, beta: float, phi_prev: float, has_prev: bool,
                            work: np.ndarray, m: np.ndarray):
    """``(phi, theta)`` (rad) of :func:`inner_angles_nb` without psi (what a drive law needs): no allocation.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount (dimensionless), shape (3, 3).
    alpha : float
        Fourth-axis gimbal angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    phi_prev : float
        Roll angle of the previous solution, rad (phi is unwrapped near it, held at it at lock).
    has_prev : bool
        Flag: whether ``phi_prev`` holds a previous solution.
    work : ndarray
        Scratch, overwritten (any units), shape (2, 3, 3).
    m : ndarray
        Output: the inner DCM of :func:`inner_dcm_nb` (dimensionless), shape (3, 3).
    """
    inner_dcm_into_nb(c, alpha, beta, work, m)
    cos_theta = math.hypot(m[2, 1], m[2, 2])
    theta = math.atan2(m[2, 0], cos_theta)
    if cos_theta > LOCK_COS_THETA:
        phi = math.atan2(-m[2, 1], m[2, 2])
        if has_prev:
            phi = phi_prev + wrap_to_pi(phi - phi_prev)
    elif cos_theta <= LOCK_COS_THETA:
        phi = phi_prev if has_prev else 0.0
    else:
        phi = math.nan               # a non-finite C: no angle is finite (not the held phi)
    return phi, theta


@njit(cache=True)
def inner_angles_into_nb(c: np.ndarray, alpha: float, beta: float, phi_prev: float, psi_prev: float,
                         has_prev: bool, work: np.ndarray, out: np.ndarray) -> None:
    """:func:`inner_angles_nb` into ``out``: no allocation (the tracker's hot loop).

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount (dimensionless), shape (3, 3).
    alpha : float
        Fourth-axis gimbal angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    phi_prev, psi_prev : float
        Roll and yaw angles of the previous solution, rad.
    has_prev : bool
        Flag: whether ``phi_prev`` and ``psi_prev`` hold a previous solution.
    work : ndarray
        Scratch, overwritten (any units), shape (4, 3, 3).
    out : ndarray
        Output: ``(phi, theta, psi)``, rad, shape (3,).
    """
    m = work[2]
    phi, theta = inner_phi_theta_into_nb(c, alpha, beta, phi_prev, has_prev, work[0:2], m)
    z = work[3]
    dcm_x_into(phi, work[0])
    mat_mul_t3_into(m, work[0], work[1])
    dcm_y_into(theta, work[0])
    mat_mul_t3_into(work[1], work[0], z)
    psi = math.atan2(z[0, 1], z[0, 0])
    if has_prev:
        psi = psi_prev + wrap_to_pi(psi - psi_prev)
    out[0] = phi
    out[1] = theta
    out[2] = psi


@njit(cache=True)
def joint_axes_nb(angles: np.ndarray, beta: float) -> np.ndarray:
    """Unit axes of the four joints (rows: alpha, phi, theta, psi) in transparency components.

    The transparency's angular velocity relative to the mount is ``axes.T @ rates``.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    ndarray
        The four unit vectors, one a row, shape (4, 3).
    """
    axes = np.empty((4, 3))
    joint_axes_into_nb(angles, beta, np.empty((4, 3, 3)), axes)
    return axes


@njit(cache=True)
def joint_axes_into_nb(angles: np.ndarray, beta: float, work: np.ndarray, axes: np.ndarray) -> None:
    """:func:`joint_axes_nb` into ``axes``: no allocation.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, rad, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    work : ndarray
        Scratch, overwritten (any units), shape (4, 3, 3).
    axes : ndarray
        Output: the four unit joint axes, one a row, transparency components (dimensionless), shape (4, 3).
    """
    phi, theta, psi = angles[1], angles[2], angles[3]
    zp, zy, zyx = work[0], work[1], work[3]
    dcm_z_into(psi, zp)
    dcm_y_into(theta, work[2])
    mat_mul3_into(zp, work[2], zy)
    dcm_x_into(phi, work[2])
    mat_mul3_into(zy, work[2], zyx)
    sb, cb = math.sin(beta), math.cos(beta)
    # alpha axis: mount x, which is (cos b, 0, sin b) in the roll gimbal's base frame.
    for i in range(3):
        axes[0, i] = zyx[i, 0] * cb + zyx[i, 2] * sb
        axes[1, i] = zy[i, 0]
        axes[2, i] = zp[i, 1]
    axes[3, 0] = 0.0
    axes[3, 1] = 0.0
    axes[3, 2] = 1.0


@njit(cache=True)
def _axes_t_dot(axes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``axes.T @ x`` for the (4, 3) joint axes and 4 joint values, written out (no BLAS call)."""
    out = np.zeros(3)
    for k in range(4):
        for i in range(3):
            out[i] += axes[k, i] * x[k]
    return out


@njit(cache=True)
def angular_velocity_nb(angles: np.ndarray, rates: np.ndarray, beta: float) -> np.ndarray:
    """Transparency angular velocity relative to the mount (rad/s, transparency axes) from gimbal rates.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    return _axes_t_dot(joint_axes_nb(angles, beta), rates)


@njit(cache=True)
def _solve_inner(angles: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``[u_phi u_theta u_psi] x = rhs`` for the inner three; returns (x0, x1, x2, cos_theta).

    In the axes of the pitch gimbal turned back by psi, the inner Jacobian is
    ``[[c_theta, 0, 0], [0, 1, 0], [s_theta, 0, 1]]`` with determinant cos(theta), so
    ``x0 = w0 / c_theta``. Within the lock margin (``|c_theta| < LOCK_MARGIN_COS = eps``) the
    regularised inverse ``x0 = w0 c_theta / eps^2`` is used instead: continuous with the exact
    one at ``|c_theta| = eps``, 0 at lock, and bounded everywhere by ``|x0| <= |w0| / eps``
    (so ``|x2| <= |w2| + |w0| / eps``). Outside the margin the solution is exact.
    """
    out = np.empty(4)
    _solve_inner_into(angles, rhs, np.empty((3, 3)), np.empty(3), out)
    return out


@njit(cache=True)
def _solve_inner_into(angles: np.ndarray, rhs: np.ndarray, work: np.ndarray, w: np.ndarray,
                      out: np.ndarray) -> None:
    """:func:`_solve_inner` into ``out`` (4,) with ``work`` (3, 3) and ``w`` (3,) as scratch."""
    theta, psi = angles[2], angles[3]
    dcm_z_into(psi, work)
    mat_t_vec3_into(work, rhs, w)
    c_theta = math.cos(theta)
    s_theta = math.sin(theta)
    eps = LOCK_MARGIN_COS
    if abs(c_theta) >= eps:
        out[0] = w[0] / c_theta
    else:
        # also the NaN branch: a NaN angle gives NaN rates, never a finite value
        out[0] = w[0] * c_theta / (eps * eps)
    out[1] = w[1]
    out[2] = w[2] - s_theta * out[0]
    out[3] = c_theta


@njit(cache=True)
def gimbal_rates_nb(angles: np.ndarray, omega: np.ndarray, alpha_dot: float, beta: float) -> np.ndarray:
    """Gimbal rates ``(alpha_dot, phi_dot, theta_dot, psi_dot)`` (rad/s) and cos(theta) as a 5th element.

    ``omega``: transparency angular velocity relative to the mount, transparency axes, rad/s.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    omega : ndarray
        Transparency angular velocity relative to the mount, transparency axes, rad/s, shape (3,).
    alpha_dot : float
        The commanded fourth-axis rate, rad/s.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    out = np.empty(5)
    gimbal_rates_into_nb(angles, omega, alpha_dot, beta, np.empty((4, 3, 3)), np.empty((4, 3)),
                         np.empty((3, 3)), out)
    return out


@njit(cache=True)
def gimbal_rates_into_nb(angles: np.ndarray, omega: np.ndarray, alpha_dot: float, beta: float,
                         work: np.ndarray, axes: np.ndarray, vectors: np.ndarray, out: np.ndarray) -> None:
    """:func:`gimbal_rates_nb` into ``out``: no allocation.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, rad, shape (4,).
    omega : ndarray
        Transparency angular velocity relative to the mount, transparency axes, rad/s, shape (3,).
    alpha_dot : float
        The commanded fourth-axis rate, rad/s.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    work : ndarray
        Scratch, overwritten (any units), shape (4, 3, 3).
    axes : ndarray
        Output too: the joint axes of ``angles`` (dimensionless), shape (4, 3).
    vectors : ndarray
        Scratch, overwritten (any units), shape (3, 3).
    out : ndarray
        Output: the four rates, rad/s, and cos(theta) (dimensionless), shape (5,).
    """
    joint_axes_into_nb(angles, beta, work, axes)
    rhs = vectors[0]
    for i in range(3):
        rhs[i] = omega[i] - alpha_dot * axes[0, i]
    out[0] = alpha_dot
    _solve_inner_into(angles, rhs, work[0], vectors[1], out[1:5])


@njit(cache=True)
def velocity_product_nb(angles: np.ndarray, rates: np.ndarray, beta: float) -> np.ndarray:
    """``J_dot @ rates``: the part of the angular acceleration from the gimbal rates alone.

    A joint axis u_k is fixed in gimbal k, so seen from the transparency it turns at
    minus the angular velocity of the transparency relative to gimbal k:
    ``du_k/dt = u_k x sum_{j>k} rate_j u_j``.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    ndarray
        Transparency axes, rad/s^2, shape (3,).
    """
    out = np.empty(3)
    _velocity_product_into(joint_axes_nb(angles, beta), rates, np.empty(3), out)
    return out


@njit(cache=True)
def _velocity_product_into(axes: np.ndarray, rates: np.ndarray, outboard: np.ndarray, out: np.ndarray) -> None:
    """:func:`velocity_product_nb` from the joint ``axes`` (4, 3) into ``out`` (3,, rad/s^2), ``outboard``
    (3,) scratch."""
    for i in range(3):
        out[i] = 0.0
        outboard[i] = 0.0  # angular velocity of the transparency relative to gimbal k
    for k in range(3, -1, -1):
        u = axes[k]
        out[0] += rates[k] * (u[1] * outboard[2] - u[2] * outboard[1])
        out[1] += rates[k] * (u[2] * outboard[0] - u[0] * outboard[2])
        out[2] += rates[k] * (u[0] * outboard[1] - u[1] * outboard[0])
        for i in range(3):
            outboard[i] += rates[k] * u[i]


@njit(cache=True)
def angular_acceleration_nb(angles: np.ndarray, rates: np.ndarray, accels: np.ndarray,
                            beta: float) -> np.ndarray:
    """Transparency angular acceleration relative to the mount (rad/s^2, transparency axes).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    accels : ndarray
        Gimbal accelerations, same order, rad/s^2, shape (4,).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    return _axes_t_dot(joint_axes_nb(angles, beta), accels) + velocity_product_nb(angles, rates, beta)


@njit(cache=True)
def gimbal_accelerations_nb(angles: np.ndarray, rates: np.ndarray, omega_dot: np.ndarray,
                            alpha_ddot: float, beta: float) -> np.ndarray:
    """Gimbal accelerations ``(alpha, phi, theta, psi)`` (rad/s^2) and cos(theta) as a 5th element.

    ``omega_dot``: derivative, as seen in the transparency, of its angular velocity
    relative to the mount (transparency axes, rad/s^2); ``rates``: all four gimbal rates.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, shape (4,).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (4,).
    omega_dot : ndarray
        Transparency angular acceleration relative to the mount, transparency axes, rad/s^2, shape (3,).
    alpha_ddot : float
        The fourth-axis acceleration, rad/s^2.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.
    """
    out = np.empty(5)
    gimbal_accelerations_into_nb(angles, rates, omega_dot, alpha_ddot, beta, np.empty((4, 3, 3)),
                                 np.empty((4, 3)), np.empty((3, 3)), out)
    return out


@njit(cache=True)
def gimbal_accelerations_into_nb(angles: np.ndarray, rates: np.ndarray, omega_dot: np.ndarray,
                                 alpha_ddot: float, beta: float, work: np.ndarray, axes: np.ndarray,
                                 vectors: np.ndarray, out: np.ndarray) -> None:
    """:func:`gimbal_accelerations_nb` into ``out``: no allocation.

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, rad, shape (4,).
    rates : ndarray
        Gimbal rates, rad/s, shape (4,).
    omega_dot : ndarray
        Transparency angular acceleration relative to the mount, transparency axes, rad/s^2, shape (3,).
    alpha_ddot : float
        The fourth-axis acceleration, rad/s^2.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    work : ndarray
        Scratch, overwritten (any units), shape (4, 3, 3).
    axes : ndarray
        Output too: the joint axes of ``angles`` (dimensionless), shape (4, 3).
    vectors : ndarray
        Scratch, overwritten (any units), shape (3, 3).
    out : ndarray
        Output: the four accelerations, rad/s^2, and cos(theta) (dimensionless), shape (5,).
    """
    joint_axes_into_nb(angles, beta, work, axes)
    gimbal_accelerations_from_axes_into_nb(angles, rates, omega_dot, alpha_ddot, axes, work[0], vectors, out)


@njit(cache=True)
def gimbal_accelerations_from_axes_into_nb(angles: np.ndarray, rates: np.ndarray, omega_dot: np.ndarray,
                                           alpha_ddot: float, axes: np.ndarray, work: np.ndarray,
                                           vectors: np.ndarray, out: np.ndarray) -> None:
    """:func:`gimbal_accelerations_into_nb` from joint axes already at hand (:func:`gimbal_rates_into_nb` leaves them).

    Parameters
    ----------
    angles : ndarray
        Gimbal angles ``(alpha, phi, theta, psi)``, rad, shape (4,).
    rates : ndarray
        Gimbal rates, rad/s, shape (4,).
    omega_dot : ndarray
        Transparency angular acceleration relative to the mount, transparency axes, rad/s^2, shape (3,).
    alpha_ddot : float
        The fourth-axis acceleration, rad/s^2.
    axes : ndarray
        The joint axes of ``angles`` (dimensionless), shape (4, 3).
    work : ndarray
        Scratch, overwritten (any units), shape (3, 3).
    vectors : ndarray
        Scratch, overwritten (any units), shape (3, 3).
    out : ndarray
        Output: the four accelerations, rad/s^2, and cos(theta) (dimensionless), shape (5,).
    """
    vp, rhs = vectors[0], vectors[1]
    _velocity_product_into(axes, rates, vectors[2], vp)
    for i in range(3):
        rhs[i] = omega_dot[i] - vp[i] - alpha_ddot * axes[0, i]
    out[0] = alpha_ddot
    _solve_inner_into(angles, rhs, work, vectors[2], out[1:5])


@njit(cache=True)
def sin_theta_terms_nb(c: np.ndarray, beta: float) -> np.ndarray:
    """``sin(theta)(alpha) = a + b sin(alpha - delta)``: returns ``(a, b, delta)``.

    With ``g = C^T e_z`` the yaw (transparency z) axis in mount components,
    ``sin theta = g_x cos b + sin b (g_y sin alpha - g_z cos alpha)``.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    ndarray
        ``(a, b, delta)``: a and b dimensionless, delta rad, shape (3,).
    """
    a, b, delta = _sin_theta_terms(c, beta)
    out = np.empty(3)
    out[0] = a
    out[1] = b
    out[2] = delta
    return out


@njit(cache=True)
def _sin_theta_terms(c: np.ndarray, beta: float):
    """:func:`sin_theta_terms_nb` as a tuple ``(a, b, delta)`` (no allocation)."""
    gx, gy, gz = c[2, 0], c[2, 1], c[2, 2]
    return gx * math.cos(beta), math.sin(beta) * math.hypot(gy, gz), math.atan2(gz, gy)


@njit(cache=True)
def min_theta_nb(c: np.ndarray, beta: float) -> np.ndarray:
    """Smallest |theta| (rad) any alpha reaches for attitude C, and one alpha (rad) that reaches it.

    The alpha is the closed-form arg-min of |theta| over alpha: the default initial
    fourth-axis angle (``min_theta`` start) of the station and the tracker.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad; paper: 30 deg.

    Returns
    -------
    ndarray
        ``(theta_min, alpha)``, rad, shape (2,); NaN for a non-finite C.
    """
    theta_min, alpha = min_theta_pair_nb(c, beta)
    out = np.empty(2)
    out[0] = theta_min
    out[1] = alpha
    return out


@njit(cache=True)
def min_theta_pair_nb(c: np.ndarray, beta: float):
    """:func:`min_theta_nb` as a tuple ``(theta_min, alpha)``, rad (no allocation): the one implementation.

    Parameters
    ----------
    c : ndarray
        Attitude C of Eq. (1): the DCM transparency from mount (dimensionless), shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    """
    a, b, delta = _sin_theta_terms(c, beta)
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(delta)):
        return math.nan, math.nan    # a non-finite attitude has no minimum (min() would hide the NaN)
    if abs(a) <= b and b > 0.0:
        return 0.0, wrap_to_pi(delta + math.asin(-a / b))
    # |sin theta| is least where sin(alpha - delta) = -sign(a).
    s = 1.0 if a > 0.0 else -1.0
    return math.asin(min(1.0, abs(a) - b)), wrap_to_pi(delta - s * 0.5 * math.pi)


# ----------------------------------------------------------------------------
# Checked, documented wrapper
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GimbalRates:
    """Gimbal rates (rad/s), outer to inner, and whether the inner Jacobian was singular.

    Attributes
    ----------
    rates : ndarray
        ``(alpha_dot, phi_dot, theta_dot, psi_dot)`` (or the accelerations, rad/s^2, from
        :meth:`OffsetFourGimbal.accelerations`), rad/s, shape (4,).
    cos_theta : float
        cos(theta), dimensionless: the determinant of the inner 3x3 Jacobian.
    singular : bool
        True within the lock margin (``|cos theta| < LOCK_MARGIN_COS``): phi_dot and psi_dot
        are then the regularised, bounded inverse, not the exact one.
    """

    rates: np.ndarray        # (alpha_dot, phi_dot, theta_dot, psi_dot), rad/s
    cos_theta: float         # determinant of the inner 3x3 Jacobian
    singular: bool           # True within the lock margin (|cos theta| < LOCK_MARGIN_COS): phi_dot
                             # and psi_dot are then the regularised, bounded inverse (not exact)


class OffsetFourGimbal:
    """The offset four-axis gimbal ``C = [psi]_z [theta]_y [phi]_x [beta]_y [alpha]_x``.

    Parameters
    ----------
    beta : float
        Offset of the roll axis from the fourth axis, rad, in (0, pi/2]. Paper: 30 deg.
    """

    def __init__(self, beta: float = OFFSET_BETA):
        self.beta = require_in_range("beta", beta, 0.0, 0.5 * math.pi, lo_open=True)

    @property
    def cone(self) -> float:
        """The largest reachable minimum |theta|, ``pi/2 - beta`` (rad): the paper's 60 deg cone."""
        return 0.5 * math.pi - self.beta

    def dcm(self, alpha: float, phi: float, theta: float, psi: float) -> np.ndarray:
        """Mount -> transparency DCM for the four gimbal angles (rad).

        Parameters
        ----------
        alpha, phi, theta, psi : float
            Gimbal angles, outer to inner (fourth axis, roll, pitch, yaw), rad.
        """
        a = require_finite("angles", [alpha, phi, theta, psi])
        return four_gimbal_dcm_nb(a[0], a[1], a[2], a[3], self.beta)

    def inner_angles(self, c, alpha: float, previous=None) -> np.ndarray:
        """``(phi, theta, psi)`` (rad) from C and alpha; continuous from ``previous`` (phi, theta, psi).

        Parameters
        ----------
        c : array_like
            Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
        alpha : float
            Fourth-axis (outermost) gimbal angle, rad.
        previous : array_like or None
            The previous ``(phi, theta, psi)``, rad, 3 values; None: no previous solution.
        """
        c = require_rotation("C", c)
        alpha = float(require_finite("alpha", alpha))
        if previous is None:
            return inner_angles_nb(c, alpha, self.beta, 0.0, 0.0, False)
        prev = require_finite("previous", previous).reshape(-1)
        if prev.size != 3:
            raise DualdomeInputError(f"previous: must hold (phi, theta, psi), got {prev.size} values")
        return inner_angles_nb(c, alpha, self.beta, prev[0], prev[2], True)

    def rates(self, angles, omega, alpha_dot: float) -> GimbalRates:
        """Gimbal rates from the transparency's angular velocity relative to the mount and alpha_dot.

        ``angles``: (alpha, phi, theta, psi), rad; ``omega``: rad/s, transparency axes.
        Within the lock margin (``singular``) the rates are the regularised inverse of
        :func:`_solve_inner`, bounded by ``|phi_dot| <= |omega - alpha_dot u_alpha| / LOCK_MARGIN_COS``.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        omega : array_like
            Transparency angular velocity relative to the mount, transparency axes, rad/s, 3 values.
        alpha_dot : float
            The commanded fourth-axis rate, rad/s.
        """
        angles = self._angles(angles)
        omega = self._vector("omega", omega)
        out = gimbal_rates_nb(angles, omega, float(require_finite("alpha_dot", alpha_dot)), self.beta)
        return GimbalRates(out[:4].copy(), float(out[4]), bool(abs(out[4]) < LOCK_MARGIN_COS))

    def angular_velocity(self, angles, rates) -> np.ndarray:
        """Inverse of :meth:`rates`: transparency angular velocity (rad/s, transparency axes).

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        """
        return angular_velocity_nb(self._angles(angles), self._rates("rates", rates), self.beta)

    def accelerations(self, angles, rates, omega_dot, alpha_ddot: float) -> GimbalRates:
        """Gimbal accelerations (rad/s^2) from the transparency's angular acceleration (transparency axes).

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        omega_dot : array_like
            Transparency angular acceleration relative to the mount, transparency axes, rad/s^2, 3 values.
        alpha_ddot : float
            The fourth-axis acceleration, rad/s^2.
        """
        out = gimbal_accelerations_nb(self._angles(angles), self._rates("rates", rates),
                                      self._vector("omega_dot", omega_dot),
                                      float(require_finite("alpha_ddot", alpha_ddot)), self.beta)
        return GimbalRates(out[:4].copy(), float(out[4]), bool(abs(out[4]) < LOCK_MARGIN_COS))

    def angular_acceleration(self, angles, rates, accels) -> np.ndarray:
        """Transparency angular acceleration (rad/s^2, transparency axes) from gimbal rates and accelerations.

        Parameters
        ----------
        angles : array_like
            Gimbal angles ``(alpha, phi, theta, psi)``, outer to inner, rad, 4 values.
        rates : array_like
            Gimbal rates, same order, rad/s, 4 values.
        accels : array_like
            Gimbal accelerations, same order, rad/s^2, 4 values.
        """
        return angular_acceleration_nb(self._angles(angles), self._rates("rates", rates),
                                       self._rates("accels", accels), self.beta)

    def min_theta(self, c) -> tuple[float, float]:
        """``(theta_min, alpha)``: the smallest |theta| (rad) any alpha reaches for C, and that alpha.

        Parameters
        ----------
        c : array_like
            Attitude C of Eq. (1): the DCM transparency from mount, shape (3, 3).
        """
        out = min_theta_nb(require_rotation("C", c), self.beta)
        return float(out[0]), float(out[1])

    @staticmethod
    def _vector(name: str, v) -> np.ndarray:
        arr = require_finite(name, v).reshape(-1)
        if arr.size != 3:
            raise DualdomeInputError(f"{name}: must be a 3-vector, got {arr.size} values")
        return arr

    @staticmethod
    def _rates(name: str, v) -> np.ndarray:
        arr = require_finite(name, v).reshape(-1)
        if arr.size != 4:
            raise DualdomeInputError(f"{name}: must hold 4 values (alpha, phi, theta, psi), got {arr.size}")
        return arr

    def _angles(self, angles) -> np.ndarray:
        return self._rates("angles", angles)
