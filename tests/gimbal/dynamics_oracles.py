"""Readable second implementations of the four-gimbal dynamics, kept as test oracles.

dualdome.gimbal.dynamics holds one mass matrix (``mass_matrix_bias_into_nb``, scalar loops
into scratch arrays for the hot loops) and one Cholesky solver (``solve_spd4_into_nb``).
These are the same equations written the way the module docstring states them, in numpy:
the mass matrix from the per-gimbal kinematics of ``body_kinematics_nb``, and a textbook
Cholesky factorisation with forward and back substitution.
"""

import numpy as np

from dualdome.gimbal.dynamics import body_kinematics_nb


def mass_matrix_bias(angles, rates, inertias, beta):
    """``(M, h)`` of ``M(q) qddot + h(q, qdot) = T``: ``M_ij = sum_{k >= max(i,j)} u_i . I_k u_j``,
    ``h_i = sum_{k >= i} u_i . (I_k c_k + omega_k x I_k omega_k)``; (4, 4) kg m^2, (4,) N m."""
    axes, omega, bias_acc, inertia_t = body_kinematics_nb(np.asarray(angles, float), np.asarray(rates, float),
                                                          np.asarray(inertias, float), float(beta))
    mass = np.zeros((4, 4))
    bias = np.zeros(4)
    for k in range(4):
        ik = inertia_t[k]
        hdot_bias = ik @ bias_acc[k] + np.cross(omega[k], ik @ omega[k])
        for i in range(k + 1):
            bias[i] += axes[i] @ hdot_bias
            for j in range(k + 1):
                mass[i, j] += axes[i] @ ik @ axes[j]
    return mass, bias


def solve_spd(a, b):
    """``x`` of ``a x = b`` for a symmetric positive-definite ``a``: ``a = L L^T``, then
    ``L y = b`` forward and ``L^T x = y`` back."""
    a = np.asarray(a, float)
    n = a.shape[0]
    low = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = a[i, j] - low[i, :j] @ low[j, :j]
            low[i, j] = np.sqrt(s) if i == j else s / low[j, j]
    y = np.empty(n)
    for i in range(n):
        y[i] = (b[i] - low[i, :i] @ y[:i]) / low[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        x[i] = (y[i] - low[i + 1:, i] @ x[i + 1:]) / low[i, i]
    return x
