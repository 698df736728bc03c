"""Rotations, written once: passive DCMs, scalar-first quaternions, 3-2-1 Euler angles.

Conventions (see ``docs/conventions.md``):

* Elementary matrices are *passive*, as in the paper's Eq. (1): ``dcm_x(a)`` gives
  the components in a frame turned by ``a`` about x of a vector whose components
  were known in the old frame, ``v_new = dcm_x(a) @ v_old``.
* A DCM is named by direction: ``dcm_body_from_ned @ v_ned == v_body``.
* A quaternion is ``(w, x, y, z)``, scalar first, and stands for the same passive
  change of frame as the DCM it converts to: ``q_body_from_ned``. Its kinematics
  with the body rates ``omega_body`` (rad/s, body components) are
  ``q_dot = 0.5 * q (x) (0, omega_body)``.
* 3-2-1 (aerospace) Euler angles ``(phi, theta, psi)`` = (roll, pitch, yaw), rad:
  ``dcm_body_from_ned = dcm_x(phi) @ dcm_y(theta) @ dcm_z(psi)``, the angles JSBSim
  reports as ``attitude/phi-rad``, ``attitude/theta-rad``, ``attitude/psi-rad``.

scipy's ``Rotation`` is *active* and scalar-last; :func:`quat_to_scipy` and
:func:`quat_from_scipy` are the only crossings. ``Rotation.from_quat(...).as_matrix()``
of our ``q_body_from_ned`` is ``dcm_ned_from_body``, the transpose.

All functions here are numba-compiled and take/return plain float arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ----------------------------------------------------------------------------
# Elementary passive rotations, Eq. (1) of the paper: v_new = [a] v_old
# ----------------------------------------------------------------------------


@njit(cache=True)
def dcm_x_into(angle: float, out: np.ndarray) -> None:
    """:func:`dcm_x` of ``angle`` (rad) written into ``out`` (3, 3): no allocation."""
    c = math.cos(angle)
    s = math.sin(angle)
    out[0, 0] = 1.0
    out[0, 1] = 0.0
    out[0, 2] = 0.0
    out[1, 0] = 0.0
    out[1, 1] = c
    out[1, 2] = s
    out[2, 0] = 0.0
    out[2, 1] = -s
    out[2, 2] = c


@njit(cache=True)
def dcm_x(angle: float) -> np.ndarray:
    """Passive rotation by ``angle`` (rad) about x: ``[[1,0,0],[0,c,s],[0,-s,c]]``."""
    out = np.empty((3, 3))
    dcm_x_into(angle, out)
    return out


@njit(cache=True)
def dcm_y_into(angle: float, out: np.ndarray) -> None:
    """:func:`dcm_y` of ``angle`` (rad) written into ``out`` (3, 3): no allocation."""
    c = math.cos(angle)
    s = math.sin(angle)
    out[0, 0] = c
    out[0, 1] = 0.0
    out[0, 2] = -s
    out[1, 0] = 0.0
    out[1, 1] = 1.0
    out[1, 2] = 0.0
    out[2, 0] = s
    out[2, 1] = 0.0
    out[2, 2] = c


@njit(cache=True)
def dcm_y(angle: float) -> np.ndarray:
    """Passive rotation by ``angle`` (rad) about y: ``[[c,0,-s],[0,1,0],[s,0,c]]``."""
    out = np.empty((3, 3))
    dcm_y_into(angle, out)
    return out


@njit(cache=True)
def dcm_z_into(angle: float, out: np.ndarray) -> None:
    """:func:`dcm_z` of ``angle`` (rad) written into ``out`` (3, 3): no allocation."""
    c = math.cos(angle)
    s = math.sin(angle)
    out[0, 0] = c
    out[0, 1] = s
    out[0, 2] = 0.0
    out[1, 0] = -s
    out[1, 1] = c
    out[1, 2] = 0.0
    out[2, 0] = 0.0
    out[2, 1] = 0.0
    out[2, 2] = 1.0


@njit(cache=True)
def dcm_z(angle: float) -> np.ndarray:
    """Passive rotation by ``angle`` (rad) about z: ``[[c,s,0],[-s,c,0],[0,0,1]]``."""
    out = np.empty((3, 3))
    dcm_z_into(angle, out)
    return out


@njit(cache=True)
def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix of the 3-vector ``v`` (any unit): ``skew(v) @ b == cross(v, b)``."""
    out = np.zeros((3, 3))
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    return out


# 3-vector and 3x3 products written out: numba sends ``@`` on tiny arrays to BLAS, which
# costs about a microsecond a call, more than the arithmetic.


@njit(cache=True)
def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` x ``b`` for 3-vectors (any units; the result carries their product)."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def dot3(a: np.ndarray, b: np.ndarray) -> float:
    """``a`` . ``b`` for 3-vectors (any units; the result carries their product)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def mat_vec3_into(c: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """:func:`mat_vec3`: ``c`` @ ``v`` into ``out``, for a 3x3 matrix ``c`` (any units) and 3-vectors ``v``, ``out``
    (any units; ``out`` not ``v``).
    """
    for i in range(3):
        out[i] = c[i, 0] * v[0] + c[i, 1] * v[1] + c[i, 2] * v[2]


@njit(cache=True)
def mat_vec3(c: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``c`` @ ``v`` for a 3x3 matrix and a 3-vector (any units; a DCM ``c`` keeps the unit of ``v``)."""
    out = np.empty(3)
    mat_vec3_into(c, v, out)
    return out


@njit(cache=True)
def mat_t_vec3_into(c: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """:func:`mat_t_vec3`: ``c``.T @ ``v`` into ``out``, for a 3x3 matrix ``c`` (any units) and 3-vectors ``v``,
    ``out`` (any units; ``out`` not ``v``).
    """
    for i in range(3):
        out[i] = c[0, i] * v[0] + c[1, i] * v[1] + c[2, i] * v[2]


@njit(cache=True)
def mat_t_vec3(c: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``c``.T @ ``v`` for a 3x3 matrix and a 3-vector (any units; a DCM ``c`` keeps the unit of ``v``)."""
    out = np.empty(3)
    mat_t_vec3_into(c, v, out)
    return out


@njit(cache=True)
def mat_mul3_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """:func:`mat_mul3`: ``a`` @ ``b`` into ``out``, 3x3 matrices ``a``, ``b``, ``out`` (any units; ``out`` neither ``a`` nor ``b``)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit(cache=True)
def mat_mul3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` @ ``b`` for 3x3 matrices (any units; DCMs in, a DCM out)."""
    out = np.empty((3, 3))
    mat_mul3_into(a, b, out)
    return out


@njit(cache=True)
def mat_mul_t3_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """:func:`mat_mul_t3`: ``a`` @ ``b``.T into ``out``, 3x3 matrices ``a``, ``b``, ``out`` (any units; ``out`` neither ``a`` nor ``b``)."""
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[j, 0] + a[i, 1] * b[j, 1] + a[i, 2] * b[j, 2]


@njit(cache=True)
def mat_mul_t3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a`` @ ``b``.T for 3x3 matrices (any units; DCMs in, a DCM out)."""
    out = np.empty((3, 3))
    mat_mul_t3_into(a, b, out)
    return out


@njit(cache=True)
def mat_t_mul3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a``.T @ ``b`` for 3x3 matrices (any units; DCMs in, a DCM out)."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[0, i] * b[0, j] + a[1, i] * b[1, j] + a[2, i] * b[2, j]
    return out


# ----------------------------------------------------------------------------
# Quaternions, scalar first
# ----------------------------------------------------------------------------


@njit(cache=True)
def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a`` (x) ``b`` of two quaternions; ``q_c_from_a = q_b_from_a (x) q_c_from_b``."""
    out = np.empty(4)
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]
    return out


@njit(cache=True)
def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate of the quaternion ``q`` (the inverse of a unit quaternion): ``q_a_from_b`` from
    ``q_b_from_a``."""
    out = np.empty(4)
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]
    return out


@njit(cache=True)
def quat_normalize_into(q: np.ndarray, out: np.ndarray) -> None:
    """:func:`quat_normalize` of the quaternion ``q`` into ``out`` (4 each, dimensionless; ``out`` may be ``q``)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[0] < 0.0 else 1.0
    k = sign / n
    for i in range(4):
        out[i] = q[i] * k


@njit(cache=True)
def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion along ``q`` (a nonzero quaternion, scalar first) with a non-negative scalar part."""
    out = np.empty(4)
    quat_normalize_into(q, out)
    return out


@njit(cache=True)
def dcm_from_quat_into(q: np.ndarray, out: np.ndarray) -> None:
    """:func:`dcm_from_quat` of the unit quaternion ``q`` into the DCM ``out`` (3, 3) (both dimensionless)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = w * w + x * x - y * y - z * z
    out[0, 1] = 2.0 * (x * y + w * z)
    out[0, 2] = 2.0 * (x * z - w * y)
    out[1, 0] = 2.0 * (x * y - w * z)
    out[1, 1] = w * w - x * x + y * y - z * z
    out[1, 2] = 2.0 * (y * z + w * x)
    out[2, 0] = 2.0 * (x * z + w * y)
    out[2, 1] = 2.0 * (y * z - w * x)
    out[2, 2] = w * w - x * x - y * y + z * z


@njit(cache=True)
def dcm_from_quat(q: np.ndarray) -> np.ndarray:
    """Passive DCM of the unit quaternion ``q``: ``dcm_b_from_a`` from ``q_b_from_a``."""
    out = np.empty((3, 3))
    dcm_from_quat_into(q, out)
    return out


@njit(cache=True)
def quat_from_dcm(c: np.ndarray) -> np.ndarray:
    """Unit quaternion (w >= 0) of the passive DCM ``c``, by Shepperd's method (no loss near any angle)."""
    tr = c[0, 0] + c[1, 1] + c[2, 2]
    q = np.empty(4)
    # Pick the largest of the four squared components to divide by: never near zero.
    k = 0
    best = tr
    for i in range(3):
        if c[i, i] > best:
            best = c[i, i]
            k = i + 1
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (c[1, 2] - c[2, 1]) / s
        q[2] = (c[2, 0] - c[0, 2]) / s
        q[3] = (c[0, 1] - c[1, 0]) / s
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + 2.0 * c[0, 0] - tr)
        q[0] = (c[1, 2] - c[2, 1]) / s
        q[1] = 0.25 * s
        q[2] = (c[0, 1] + c[1, 0]) / s
        q[3] = (c[0, 2] + c[2, 0]) / s
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + 2.0 * c[1, 1] - tr)
        q[0] = (c[2, 0] - c[0, 2]) / s
        q[1] = (c[0, 1] + c[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (c[1, 2] + c[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + 2.0 * c[2, 2] - tr)
        q[0] = (c[0, 1] - c[1, 0]) / s
        q[1] = (c[0, 2] + c[2, 0]) / s
        q[2] = (c[1, 2] + c[2, 1]) / s
        q[3] = 0.25 * s
    return quat_normalize(q)


@njit(cache=True)
def quat_derivative_into(q: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
    """:func:`quat_derivative` of the unit quaternion ``q`` (dimensionless) at body rate ``omega`` (rad/s) into ``out`` (4,, 1/s; not ``q``)."""
    # 0.5 q (x) (0, omega), the Hamilton product written out with b[0] = 0
    w0, w1, w2 = omega[0], omega[1], omega[2]
    out[0] = 0.5 * (q[0] * 0.0 - q[1] * w0 - q[2] * w1 - q[3] * w2)
    out[1] = 0.5 * (q[0] * w0 + q[1] * 0.0 + q[2] * w2 - q[3] * w1)
    out[2] = 0.5 * (q[0] * w1 - q[1] * w2 + q[2] * 0.0 + q[3] * w0)
    out[3] = 0.5 * (q[0] * w2 + q[1] * w1 - q[2] * w0 + q[3] * 0.0)


@njit(cache=True)
def quat_derivative(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``q_dot`` (1/s) of the unit quaternion ``q`` = ``q_b_from_a`` when frame b turns at ``omega``
    (rad/s, b components) relative to a."""
    out = np.empty(4)
    quat_derivative_into(q, omega, out)
    return out


@njit(cache=True)
def quat_exp_step(q: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """Exact update of the unit quaternion ``q`` = ``q_b_from_a`` over ``dt`` (s) at constant body rate
    ``omega`` (rad/s, b components)."""
    rate = math.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    half = 0.5 * rate * dt
    d = np.empty(4)
    d[0] = math.cos(half)
    # sin(half)/rate, written so that rate -> 0 stays exact (series below 1e-8 rad).
    if half > 1e-8:
        k = math.sin(half) / rate
    else:
        k = 0.5 * dt * (1.0 - half * half / 6.0)
    d[1] = k * omega[0]
    d[2] = k * omega[1]
    d[3] = k * omega[2]
    return quat_normalize(quat_multiply(q, d))


# ----------------------------------------------------------------------------
# 3-2-1 Euler angles (JSBSim's phi, theta, psi)
# ----------------------------------------------------------------------------


@njit(cache=True)
def dcm_from_euler321(phi: float, theta: float, psi: float) -> np.ndarray:
    """``dcm_body_from_ned = dcm_x(phi) @ dcm_y(theta) @ dcm_z(psi)``: roll ``phi``, pitch ``theta`` and
    yaw ``psi`` (rad)."""
    return mat_mul3(dcm_x(phi), mat_mul3(dcm_y(theta), dcm_z(psi)))


@njit(cache=True)
def euler321_from_dcm(c: np.ndarray) -> np.ndarray:
    """``(phi, theta, psi)`` in rad from the DCM ``c`` = ``dcm_body_from_ned``; theta in [-pi/2, pi/2],
    psi in (-pi, pi].

    At theta = +-90 deg only psi -+ phi is defined; phi is then returned as 0.
    """
    out = np.empty(3)
    s_theta = -c[0, 2]
    cos_theta = math.hypot(c[0, 0], c[0, 1])
    out[1] = math.atan2(s_theta, cos_theta)
    if cos_theta > 1e-12:
        out[0] = math.atan2(c[1, 2], c[2, 2])
        out[2] = math.atan2(c[0, 1], c[0, 0])
    else:
        # Gimbal lock of the Euler sequence: put all the rotation in psi.
        out[0] = 0.0
        out[2] = math.atan2(-c[1, 0], c[1, 1])
    return out


@njit(cache=True)
def quat_from_euler321(phi: float, theta: float, psi: float) -> np.ndarray:
    """``q_body_from_ned`` from the 3-2-1 Euler angles roll ``phi``, pitch ``theta`` and yaw ``psi`` (rad)."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    q = np.empty(4)
    q[0] = cr * cp * cy + sr * sp * sy
    q[1] = sr * cp * cy - cr * sp * sy
    q[2] = cr * sp * cy + sr * cp * sy
    q[3] = cr * cp * sy - sr * sp * cy
    return quat_normalize(q)


@njit(cache=True)
def euler321_from_quat(q: np.ndarray) -> np.ndarray:
    """``(phi, theta, psi)`` in rad from the unit quaternion ``q`` = ``q_body_from_ned``."""
    return euler321_from_dcm(dcm_from_quat(q))


# ----------------------------------------------------------------------------
# scipy boundary (active, scalar last)
# ----------------------------------------------------------------------------


def quat_to_scipy(q):
    """scipy ``Rotation`` of the unit quaternion ``q`` = ``q_b_from_a`` (scalar first); as an active
    rotation it maps b components to a components."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(np.array([q[1], q[2], q[3], q[0]]))


def quat_from_scipy(rotation) -> np.ndarray:
    """Inverse of :func:`quat_to_scipy`: our scalar-first ``q_b_from_a``, w >= 0, of the scipy
    ``rotation``."""
    x, y, z, w = rotation.as_quat()
    return quat_normalize(np.array([w, x, y, z], dtype=float))
