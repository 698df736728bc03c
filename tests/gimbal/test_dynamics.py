"""Forward/inverse dynamics of the four-gimbal chain: mount reaction, power balance, input checks.

Independent truths used here: the power balance dE/dt = T . qdot (work of constant torques
along an RK4 run); the mount reaction as minus the rate of the total angular momentum
(finite difference). The paper's Eqs. (5)-(8) are checked in
tests/validation/test_gimbal_dynamics_paper_eqs.py.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.gimbal.dynamics import (
    FourGimbalDynamics,
    body_kinematics_nb,
    check_inertias,
    coupled_torques_nb,
    forward_dynamics_nb,
    kinetic_energy_nb,
    rk4_free_step_nb,
)
from dualdome.gimbal.kinematics import four_gimbal_dcm_nb

INERTIAS = np.array([[2.0, 1.5, 1.6],     # alpha
                     [1.0, 0.6, 1.2],     # phi
                     [0.4, 0.2, 0.3],     # theta
                     [0.25, 0.25, 0.24]])  # psi (Ix = Iy, as the paper's Eq. 5 assumes)
BETA = math.radians(30.0)


def total_momentum_mount(angles, rates, inertias, beta):
    axes, omega, _, inertia_t = body_kinematics_nb(angles, rates, inertias, beta)
    h_t = sum(inertia_t[k] @ omega[k] for k in range(4))
    c = four_gimbal_dcm_nb(angles[0], angles[1], angles[2], angles[3], beta)
    return c.T @ h_t


def test_mount_reaction_is_minus_the_total_momentum_rate():
    rng = np.random.default_rng(11)
    angles = rng.uniform(-1, 1, 4)
    rates = rng.normal(0, 2, 4)
    torques = rng.normal(0, 3, 4)
    acc = forward_dynamics_nb(angles, rates, torques, INERTIAS, BETA)
    reaction = coupled_torques_nb(angles, rates, acc, INERTIAS, BETA)[4]
    h = 1e-5
    hp = total_momentum_mount(angles + h * rates + 0.5 * h * h * acc, rates + h * acc, INERTIAS, BETA)
    hm = total_momentum_mount(angles - h * rates + 0.5 * h * h * acc, rates - h * acc, INERTIAS, BETA)
    assert np.allclose(reaction, -(hp - hm) / (2 * h), rtol=1e-6, atol=1e-7)


def test_power_balance_along_a_driven_run():
    """dE/dt = T . qdot: the work of the drive torques is the change of kinetic energy."""
    angles = np.array([0.3, -0.4, 0.5, 0.1])
    rates = np.array([0.5, -1.0, 0.7, 2.0])
    torques = np.array([1.0, -0.5, 0.3, 0.2])
    dt = 1e-4
    work = 0.0
    e0 = kinetic_energy_nb(angles, rates, INERTIAS, BETA)
    q, v = angles, rates
    for _ in range(2000):
        q_new, v_new = rk4_free_step_nb(q, v, torques, INERTIAS, BETA, dt)
        work += torques @ (q_new - q)          # constant torques: work = T . delta q exactly
        q, v = q_new, v_new
    assert kinetic_energy_nb(q, v, INERTIAS, BETA) - e0 == pytest.approx(work, rel=1e-9)


def test_wrapper_round_trip_and_named_torques():
    dyn = FourGimbalDynamics(INERTIAS)
    angles, rates, torques = [0.1, 0.2, -0.3, 0.4], [1.0, -2.0, 0.5, 3.0], [0.5, 1.0, -1.0, 0.2]
    acc = dyn.forward(angles, rates, torques)
    assert np.allclose(dyn.inverse(angles, rates, acc), torques, rtol=1e-12)
    ct = dyn.coupled_torques(angles, rates, acc)
    assert ct.yaw_from_pitch[2] == pytest.approx(0.2)
    assert ct.pitch_from_roll[1] == pytest.approx(-1.0)
    assert ct.roll_from_alpha[0] == pytest.approx(1.0)
    hist = dyn.inverse_history(np.tile(angles, (3, 1)), np.tile(rates, (3, 1)), np.tile(acc, (3, 1)))
    assert np.allclose(hist, np.tile(torques, (3, 1)))
    mass = dyn.mass_matrix(angles)
    assert np.allclose(mass, mass.T) and np.all(np.linalg.eigvalsh(mass) > 0)


@pytest.mark.parametrize("bad, field", [
    (np.where(np.arange(12).reshape(4, 3) == 4, 0.0, 1.0), "inertias[phi].Iy"),
    (np.where(np.arange(12).reshape(4, 3) == 9, -1.0, 1.0), "inertias[psi].Ix"),
    (np.where(np.arange(12).reshape(4, 3) == 0, np.nan, 1.0), "inertias"),
    (np.ones((3, 3)), "inertias"),
    (np.array([[1, 1, 1], [5, 1, 1], [1, 1, 1], [1, 1, 1]], float), "inertias[phi]"),
])
def test_bad_inertias_are_refused_by_name(bad, field):
    with pytest.raises(DualdomeInputError, match=r"^" + field.replace("[", r"\[").replace("]", r"\]")):
        check_inertias(bad)


def test_bad_beta_and_state_are_refused():
    with pytest.raises(DualdomeInputError, match="^beta"):
        FourGimbalDynamics(INERTIAS, beta=0.0)
    dyn = FourGimbalDynamics(INERTIAS)
    with pytest.raises(DualdomeInputError, match="^rates"):
        dyn.forward([0, 0, 0, 0], [0, np.inf, 0, 0], [0, 0, 0, 0])
    with pytest.raises(DualdomeInputError, match="^dt"):
        dyn.simulate([0, 0, 0, 0], [0, 0, 0, 0], 1.0, -0.01)


def test_hot_loop_kernel_equals_the_readable_one():
    # The readable versions are the oracles of tests/gimbal/dynamics_oracles.py.
    from dynamics_oracles import mass_matrix_bias, solve_spd

    from dualdome.gimbal.dynamics import mass_matrix_bias_into_nb

    rng = np.random.default_rng(21)
    for _ in range(200):
        q, v, t = rng.uniform(-4, 4, 4), rng.normal(0, 3, 4), rng.normal(0, 5, 4)
        beta = rng.uniform(0.05, 1.5)
        inertias = rng.uniform(0.05, 2.0, (4, 3))
        mass, bias = mass_matrix_bias(q, v, inertias, beta)
        m2, b2 = np.empty((4, 4)), np.empty(4)
        mass_matrix_bias_into_nb(q, v, inertias, beta, m2, b2, np.empty((4, 3, 3)), np.empty((4, 3)), np.empty((3, 3)))
        assert np.allclose(m2, mass, rtol=1e-13, atol=1e-14) and np.allclose(b2, bias, rtol=1e-12, atol=1e-13)
        assert np.allclose(forward_dynamics_nb(q, v, t, inertias, beta),
                           solve_spd(mass, t - bias), rtol=1e-10, atol=1e-12)


def test_the_spd_solver_against_a_textbook_cholesky_and_lapack():
    from dynamics_oracles import solve_spd

    from dualdome.gimbal.dynamics import solve_spd4_nb

    rng = np.random.default_rng(5)
    for _ in range(100):
        r = rng.normal(0, 1, (4, 4))
        a, b = r @ r.T + 0.1 * np.eye(4), rng.normal(0, 3, 4)
        x = solve_spd4_nb(a, b)
        assert np.allclose(x, solve_spd(a, b), rtol=1e-10, atol=1e-12)
        assert np.allclose(x, np.linalg.solve(a, b), rtol=1e-9, atol=1e-11)
