"""The coupled sky-Earth gimbal hardware model: data, hot loop, RK4 order, limits, input checks.

Independent truths: numerical integration of the thin shells and rings (the inertia data);
the readable forward dynamics of dualdome.gimbal.dynamics (the hot loop's accelerations);
RK4's fourth order (error ratio ~16 when the step halves); the reference second-order
response (small-signal tracking of each gimbal in the coupled chain).
"""

import math
import tomllib

import numpy as np
import pytest
from scipy import signal

from dualdome.errors import DualdomeInputError
from dualdome.gimbal.dynamics import forward_dynamics_nb
from dualdome.hardware import ses_gimbals as ses
from dualdome.hardware.servo import (
    P_COULOMB, P_SLEW, P_STALL, SERVO_ROW, friction_torque_nb, reference_transfer_function,
)
from dualdome.units import INCH


@pytest.fixture(scope="module")
def hw():
    return ses.SesGimbals(dt=0.001)


def test_inertia_data_are_the_geometry_estimate():
    geom = tomllib.loads(ses._data_path("ses_inertias.toml").read_text())
    assert np.allclose(ses.load_default_inertias(), ses.inertias_from_geometry(geom), rtol=1e-3)


def test_shell_and_ring_formulas_against_numerical_integration():
    """The yaw gimbal's moments by summing area elements of the two domes and the flanges."""
    geom = tomllib.loads(ses._data_path("ses_inertias.toml").read_text())
    y = geom["yaw_gimbal"]
    rho_ac = geom["materials"]["acrylic_density_kg_m3"]
    rho_al = geom["materials"]["aluminium_density_kg_m3"]
    wall = y["hemisphere_wall_in"] * INCH
    r = 0.5 * y["hemisphere_outer_diameter_in"] * INCH - 0.5 * wall
    s = 0.5 * y["hemisphere_separation_in"] * INCH
    n = 400
    pol = (np.arange(n) + 0.5) * (0.5 * math.pi / n)        # polar angle from the dome's pole
    az = (np.arange(2 * n) + 0.5) * (2 * math.pi / (2 * n))
    pp, aa = np.meshgrid(pol, az, indexing="ij")
    dm = rho_ac * wall * r * r * np.sin(pp) * (0.5 * math.pi / n) * (2 * math.pi / (2 * n))
    x = r * np.sin(pp) * np.cos(aa)
    yy = r * np.sin(pp) * np.sin(aa)
    z = s + r * np.cos(pp)                                   # upper dome, flat face toward the centre
    ix_shell = np.sum(dm * (yy ** 2 + z ** 2))
    iz_shell = np.sum(dm * (x ** 2 + yy ** 2))
    # each flange: an annulus of rectangular section centred at z = s, summed over volume elements
    rf = y["flange_mean_radius_in"] * INCH
    w, h = y["flange_radial_width_in"] * INCH, y["flange_axial_height_in"] * INCH
    k = 40
    rr = rf - 0.5 * w + (np.arange(k) + 0.5) * (w / k)
    zz = s - 0.5 * h + (np.arange(k) + 0.5) * (h / k)
    rg, zg, ag = np.meshgrid(rr, zz, az, indexing="ij")
    dm_f = rho_al * rg * (w / k) * (h / k) * (2 * math.pi / (2 * n))
    ix_fl = np.sum(dm_f * ((rg * np.sin(ag)) ** 2 + zg ** 2))
    iz_fl = np.sum(dm_f * rg ** 2)
    ix = 2 * (ix_shell + ix_fl)                               # two domes, two flanges, mirror images
    iz = 2 * (iz_shell + iz_fl)
    est = ses.inertias_from_geometry(geom)[3]
    assert est[0] == pytest.approx(ix, rel=1e-4) and est[1] == pytest.approx(ix, rel=1e-4)
    assert est[2] == pytest.approx(iz, rel=1e-4)


def test_hot_loop_accelerations_are_the_readable_forward_dynamics(hw):
    rng = np.random.default_rng(2)
    p = hw.params_array
    inertias = p[ses.I_INERTIAS:ses.I_SERVOS].reshape(4, 3)
    for _ in range(50):
        x = np.concatenate([rng.uniform(-1.2, 1.2, 4), rng.normal(0, 2, 4), rng.normal(0, 20, 4)])
        cmd_pos, cmd_rate = rng.uniform(-1, 1, 4), rng.normal(0, 1, 4)
        dx = ses.ses_derivative_nb(x, cmd_pos, cmd_rate, p)
        net = np.array([x[8 + i] - friction_torque_nb(x[4 + i], p[ses.I_SERVOS + SERVO_ROW * i:
                                                                    ses.I_SERVOS + SERVO_ROW * (i + 1)])
                        for i in range(4)])
        assert np.allclose(dx[4:8], forward_dynamics_nb(x[:4], x[4:8], net, inertias, p[0]), rtol=1e-12, atol=1e-10)
        assert np.array_equal(dx[:4], x[4:8])


def sine_commands(n, frame_dt, amps=(0.3, 0.5, 0.4, 0.6), freqs=(0.5, 0.8, 1.1, 1.4)):
    t = np.arange(n) * frame_dt
    w = 2 * np.pi * np.array(freqs)
    pos = np.array(amps) * np.sin(np.outer(t, w))
    rate = np.array(amps) * w * np.cos(np.outer(t, w))
    return pos, rate


def test_rk4_is_fourth_order():
    frame = 0.004
    pos, rate = sine_commands(250, frame)
    runs = []
    for dt in (0.004, 0.002, 0.001):
        runs.append(ses.SesGimbals(dt=dt).run(pos, rate, frame_dt=frame).angles[-1])
    e1 = np.linalg.norm(runs[0] - runs[2])
    e2 = np.linalg.norm(runs[1] - runs[2])
    # (e1 / e2) = (h^4 - (h/4)^4) / ((h/2)^4 - (h/4)^4) = 17 for a fourth-order method
    assert 12.0 < e1 / e2 < 22.0


def test_substeps_equal_single_steps(hw):
    pos, rate = sine_commands(20, 0.004)
    frames = hw.run(pos, rate, frame_dt=0.004)
    state = hw.initial_state(pos[0])
    for i in range(20):
        for j in range(4):
            state = hw.step(state, pos[i] + j * 0.001 * rate[i], rate[i])
    assert np.allclose(frames.angles[-1], state[:4], rtol=0, atol=1e-14)
    # the per-frame kernel the simulator calls does the same
    s = hw.initial_state(pos[0])
    for i in range(20):
        s = ses.ses_frame_nb(s, np.concatenate([pos[i], rate[i]]), hw.params_array, hw.dt, 4)
    assert np.allclose(s[:4], state[:4], rtol=0, atol=1e-14)


def test_small_commands_track_like_the_reference(hw):
    """Each gimbal in the coupled chain follows a small smooth command like wn = 25, zeta = 0.7."""
    frame = 0.002
    n = 1500
    amp = 0.2    # rad: Coulomb friction's static error T_c / Kp (<= 2 mrad) stays ~1 % of it
    pos, rate = sine_commands(n, frame, amps=(amp, amp, amp, amp))
    out = ses.SesGimbals(dt=0.001).run(pos, rate, frame_dt=frame)
    t = np.arange(n + 1) * frame
    pos_full = np.vstack([pos, pos[-1] + frame * rate[-1]])
    for i in range(4):
        _, y_ref, _ = signal.lsim(signal.lti(*reference_transfer_function()), pos_full[:, i], t, X0=None)
        err = out.angles[:, i] - y_ref
        # inertia away from the design point, coupling and friction: a few percent of the amplitude
        assert np.max(np.abs(err[200:])) < 0.05 * amp, i


def test_limits_hold_in_the_coupled_chain():
    """Torque limits always; each drive's slew limit when it moves alone (others held).

    With all four slewing at once the neighbours' reaction torques can back-drive a gimbal
    past its slew rate (its drive then brakes at full stall torque): physics, not a bug;
    the printed ratio shows how far.
    """
    hw = ses.SesGimbals(dt=0.001)
    n = 3000
    p = hw.params_array
    rows = [p[ses.I_SERVOS + SERVO_ROW * i:ses.I_SERVOS + SERVO_ROW * (i + 1)] for i in range(4)]
    targets = np.array([3.0, -4.0, 1.0, 6.0])
    for i in range(4):
        pos = np.zeros((n, 4))
        pos[:, i] = targets[i]
        out = hw.run(pos, np.zeros((n, 4)), state0=hw.initial_state(np.zeros(4)))
        assert np.max(np.abs(out.torques[:, i])) <= rows[i][P_STALL] * (1 + 1e-12)
        assert np.max(np.abs(out.rates[:, i])) <= rows[i][P_SLEW] * 1.02, i
        assert np.max(np.abs(out.rates[:, i])) > 0.5 * rows[i][P_SLEW], i
        assert np.any(out.flags[:, i] & 1) and np.any(out.flags[:, i] & 2), i
        assert abs(out.errors[-1, i]) < 0.01
    out = hw.run(np.tile(targets, (n, 1)), np.zeros((n, 4)), state0=hw.initial_state(np.zeros(4)))
    ratios = [np.max(np.abs(out.rates[:, i])) / rows[i][P_SLEW] for i in range(4)]
    for i in range(4):
        assert np.max(np.abs(out.torques[:, i])) <= rows[i][P_STALL] * (1 + 1e-12)
    assert np.max(np.abs(out.errors[-1])) < 0.01
    print("all four slewing: peak rate / slew rate per gimbal", np.round(ratios, 2))


def test_too_large_a_step_is_refused_with_the_bound():
    bound = ses.max_step(ses.SesGimbalParams.design().to_array())
    assert 0.0 < bound < 0.01
    with pytest.raises(DualdomeInputError, match=rf"^dt: .*must be <= {bound:.4g} s"):
        ses.SesGimbals(dt=1.5 * bound)
    ses.SesGimbals(dt=bound)          # the bound itself is accepted


@pytest.mark.parametrize("dt", [0.0, -0.001, float("nan"), float("inf")])
def test_bad_steps_are_refused(dt):
    with pytest.raises(DualdomeInputError, match="^dt"):
        ses.SesGimbals(dt=dt)


@pytest.mark.parametrize("index, value, name", [
    (ses.I_INERTIAS + 4, -0.1, r"inertias\[phi\]\.Iy"),
    (ses.I_INERTIAS + 9, float("nan"), "params"),
    (ses.I_SERVOS + 3 * SERVO_ROW + 0, 0.0, r"servo\[psi\]\.kp"),
    (ses.I_SERVOS + 1 * SERVO_ROW + P_STALL, -5.0, r"servo\[phi\]\.stall_torque"),
    (ses.I_SERVOS + 2 * SERVO_ROW + P_SLEW, 0.0, r"servo\[theta\]\.slew_rate"),
    (ses.I_SERVOS + 0 * SERVO_ROW + P_COULOMB, -1.0, r"servo\[alpha\]\.coulomb_friction"),
    (0, 2.0, "beta"),
])
def test_bad_parameters_are_named(index, value, name):
    p = ses.SesGimbalParams.design().to_array()
    p[index] = value
    with pytest.raises(DualdomeInputError, match="^" + name):
        ses.check_params_array(p)


def test_bad_commands_are_refused(hw):
    state = hw.initial_state(np.zeros(4))
    with pytest.raises(DualdomeInputError, match="^pos_cmd"):
        hw.step(state, [0, 0, np.nan, 0], np.zeros(4))
    with pytest.raises(DualdomeInputError, match="^rate_cmd"):
        hw.run(np.zeros((5, 4)), np.zeros((4, 4)))
    with pytest.raises(DualdomeInputError, match="^frame_dt"):
        hw.run(np.zeros((5, 4)), np.zeros((5, 4)), frame_dt=0.0015)
    with pytest.raises(DualdomeInputError, match="^inertias"):
        ses.SesGimbalParams.design(inertias=np.ones((4, 2)))
