"""The simulator loop and the station, against independent truths: the commanded gimbal
angles reproduce the aircraft attitude through Eq. (1); perfect servos put both images on
the true line of sight (Delta X, Y, Z at numerical zero) and the servo model does not; the
perfect-servo torques drive the forward dynamics to the recorded accelerations; vehicles
are stepped from the frame-start state, so their order cannot matter."""

import math

import numpy as np
import pytest

from standins import record, standin_simulator
from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_quat
from dualdome.gimbal.dynamics import forward_dynamics_nb
from dualdome.gimbal.kinematics import four_gimbal_dcm_nb
from dualdome.hardware.ses_gimbals import load_default_inertias
from dualdome.sim.recorder import is_complete, n_frames, open_log
from dualdome.sim.simulator import Simulator
from dualdome.sim.station import DomeStation

BETA = math.radians(30.0)


def test_frames_time_and_progress():
    sim = standin_simulator(duration=3.0)
    calls = []
    stats = sim.run(None, progress=lambda k, n: calls.append((k, n)))
    assert stats.frames == 151 and math.isclose(stats.simulated_s, 3.0)
    assert [k for k, _ in calls] == [50, 100, 150, 150] and all(n == 150 for _, n in calls)
    assert stats.real_time_factor > 0


def test_commanded_angles_reproduce_the_attitude(standin_log):
    # The transparency is inertially fixed: C(commanded angles) = dcm_ned_from_body (identity mounts).
    with open_log(standin_log) as log:
        assert is_complete(log) and n_frames(log) == 301
        for s in ("A", "B"):
            q = log[f"{s}/vehicle/quat_body_from_ned"][:]
            cmd = log[f"{s}/ses/commanded_angles"][:]
            for k in range(0, len(q), 17):
                c = four_gimbal_dcm_nb(cmd[k, 0], cmd[k, 1], cmd[k, 2], cmd[k, 3], BETA)
                np.testing.assert_allclose(c, dcm_from_quat(q[k]).T, atol=1e-12)


def test_commanded_rates_match_finite_differences(standin_log):
    with open_log(standin_log) as log:
        t = log["time"][:]
        cmd = log["A/ses/commanded_angles"][:]
        rates = log["A/ses/commanded_rates"][:]
    fd = np.gradient(np.unwrap(cmd, axis=0), t, axis=0)
    # Central differences at 50 Hz: agreement to a few per cent of the peak rate.
    inner = slice(5, -5)
    err = np.abs(fd[inner, 1:] - rates[inner, 1:]).max()
    assert err < 0.03 * np.abs(rates[:, 1:]).max()


def test_perfect_servos_give_zero_errors_and_the_model_does_not(tmp_path):
    record(standin_simulator("perfect"), tmp_path / "p.h5")
    with open_log(tmp_path / "p.h5") as log:
        for s in ("A", "B"):
            assert np.abs(log[f"{s}/display/delta_rotation"][:]).max() < 1e-12
            np.testing.assert_array_equal(log[f"{s}/ses/angles"][:], log[f"{s}/ses/commanded_angles"][:])
            np.testing.assert_array_equal(log[f"{s}/ses/lamp"][:], log[f"{s}/ses/commanded_lamp"][:])
            # Both images land on the true line of sight from the eye.
            los = log[f"{s}/geometry/los_body"][:]
            np.testing.assert_allclose(log[f"{s}/display/v0"][:], los, atol=1e-12)
            np.testing.assert_allclose(log[f"{s}/display/b"][:], los, atol=1e-12)
    record(standin_simulator("model"), tmp_path / "m.h5")
    with open_log(tmp_path / "m.h5") as log:
        model = np.abs(log["A/display/delta_rotation"][:]).max(axis=0)
        lag = np.abs(log["A/ses/tracking_errors"][:]).max()
        v0, b, delta = log["A/display/v0"][:], log["A/display/b"][:], log["A/display/delta_rotation"][:]
        diff = log["A/display/delta_components"][:]
    assert np.all(model > 1e-6)
    # 25 rad/s servos following ~1.5 rad/s stay within a few degrees of their commands.
    assert model.max() < math.radians(5.0) and lag < math.radians(10.0)
    # Delta is the rotation vector V0 -> B: its size is the angle between the rays.
    angle = np.arccos(np.clip(np.sum(v0 * b, axis=1), -1.0, 1.0))
    np.testing.assert_allclose(np.linalg.norm(delta, axis=1), angle, atol=1e-7)
    np.testing.assert_allclose(np.cross(delta, np.cross(v0, b)), 0.0, atol=1e-12)
    # The paper's Delta X, Y, Z are the component differences of the unit rays (recomputed here
    # with numpy from the logged V0 and B), to first order the rotation vector crossed with V0.
    np.testing.assert_allclose(diff, b - v0, rtol=0, atol=1e-15)
    second_order = 0.5 * np.linalg.norm(delta, axis=1).max() ** 2
    np.testing.assert_allclose(diff, np.cross(delta, v0), atol=second_order + 1e-15)


def test_perfect_servo_torques_are_the_inverse_dynamics(tmp_path):
    record(standin_simulator("perfect", duration=3.0), tmp_path / "p.h5")
    inertias = load_default_inertias()
    with open_log(tmp_path / "p.h5") as log:
        q, v = log["A/ses/angles"][:], log["A/ses/rates"][:]
        a, tau = log["A/ses/accels"][:], log["A/ses/torques"][:]
    for k in range(1, len(q), 13):
        np.testing.assert_allclose(forward_dynamics_nb(q[k], v[k], tau[k], inertias, BETA), a[k],
                                   rtol=1e-9, atol=1e-9)
    assert np.abs(tau).max() > 0.1


def test_vehicle_order_does_not_matter(tmp_path):
    record(standin_simulator(order=("A", "B")), tmp_path / "ab.h5")
    record(standin_simulator(order=("B", "A")), tmp_path / "ba.h5")
    with open_log(tmp_path / "ab.h5") as ab, open_log(tmp_path / "ba.h5") as ba:
        for path in ("A/geometry/range", "B/display/delta_rotation", "A/vehicle/position_ned"):
            np.testing.assert_array_equal(ab[path][:], ba[path][:])


def test_geometry_against_the_states(standin_log):
    with open_log(standin_log) as log:
        pa = log["A/vehicle/position_ned"][:]
        pb = log["B/vehicle/position_ned"][:]
        qa = log["A/vehicle/quat_body_from_ned"][:]
        rng = log["A/geometry/range"][:]
        los = log["A/geometry/los_body"][:]
        t = log["time"][:]
        rr = log["A/geometry/range_rate"][:]
        ea = log["A/vehicle/position_ecef"][:]
        eb = log["B/vehicle/position_ecef"][:]
        lat_a, lon_a = log["A/vehicle/latitude"][:], log["A/vehicle/longitude"][:]
    # The stand-ins fly in an Earth-fixed tangent plane (their position_ned): the CG-to-CG distance
    # there, and between the logged ECEF positions, is the range (no eye offset).
    np.testing.assert_allclose(rng, np.linalg.norm(pb - pa, axis=1), rtol=1e-12)
    np.testing.assert_allclose(rng, np.linalg.norm(eb - ea, axis=1), rtol=1e-12)
    k = 100
    # The LOS in A's body axes: the ECEF difference turned into A's local NED (its north, east,
    # down unit vectors, written out here), then into A's body by the logged attitude.
    sl, cl, so, co = np.sin(lat_a[k]), np.cos(lat_a[k]), np.sin(lon_a[k]), np.cos(lon_a[k])
    ned_from_ecef = np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])
    np.testing.assert_allclose(los[k], dcm_from_quat(qa[k]) @ ned_from_ecef @ (eb[k] - ea[k]) / rng[k], atol=1e-12)
    np.testing.assert_allclose(rr[10:-10], np.gradient(rng, t)[10:-10], rtol=0.02, atol=0.5)


def test_bad_simulator_inputs():
    sim = standin_simulator()
    with pytest.raises(DualdomeInputError, match="^vehicles:"):
        Simulator(sim.vehicles[:1], [], frame_rate_hz=50, duration_s=1)
    with pytest.raises(DualdomeInputError, match="^stations:"):
        Simulator(sim.vehicles, [DomeStation("C", frame_dt=0.02)], frame_rate_hz=50, duration_s=1)
    with pytest.raises(DualdomeInputError, match="^frame_rate_hz"):
        Simulator(sim.vehicles, [], frame_rate_hz=0, duration_s=1)
    with pytest.raises(DualdomeInputError, match="^servos"):
        DomeStation("A", frame_dt=0.02, servos="ideal")
    with pytest.raises(DualdomeInputError, match="^law"):
        DomeStation("A", frame_dt=0.02, law="eq9")
    with pytest.raises(DualdomeInputError, match="^hardware_substeps: 1 per 0.02 s frame"):
        DomeStation("A", frame_dt=0.02, substeps=1)


def test_cockpit_attitude_indicator_reproduces_the_attitude(standin_log):
    from dualdome.frames import dcm_x, dcm_y, dcm_z

    with open_log(standin_log) as log:
        ai = log["A/cockpit/attitude_indicator"][:]
        q = log["A/vehicle/quat_body_from_ned"][:]
        g = log["A/cockpit/g_meter"][:]
    for k in range(0, len(q), 29):
        np.testing.assert_allclose(dcm_x(ai[k, 0]) @ dcm_y(ai[k, 1]) @ dcm_z(ai[k, 2]), dcm_from_quat(q[k]),
                                   atol=1e-12)
    assert np.all(np.abs(np.diff(ai, axis=0)) < 0.5)          # continuous: no 180 deg jumps
    assert np.all(g[:, 1] <= g[:, 0]) and np.all(g[:, 0] <= g[:, 2])
