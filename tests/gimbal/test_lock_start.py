"""Starts at and near gimbal lock (issue 9, section 2): the regularised inverse gives bounded rates
(checked against its closed-form bound), the tracker and the station start finite, bounded and
flagged, and the default alpha0 is the arg-min of |theta| (checked against a brute-force search)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_quat, quat_from_euler321
from dualdome.gimbal import OffsetFourGimbal
from dualdome.gimbal.drive_laws import Eq3, Eq4
from dualdome.gimbal.kinematics import LOCK_MARGIN_COS, four_gimbal_dcm_nb
from dualdome.gimbal.tracker import track_body_rates
from dualdome.sim.recorder import Recorder, channel_paths, is_complete, open_log
from dualdome.sim.simulator import Simulator
from dualdome.sim.station import DomeStation

sys.path.insert(0, str(Path(__file__).parents[1] / "sim"))
from standins import ConstantRateVehicle  # noqa: E402

BETA = math.radians(30.0)
g = OffsetFourGimbal(BETA)
rng = np.random.default_rng(9)


def lock_angles(n):
    """n gimbal states with theta within 1e-9 rad of +-90 deg (and exactly pi/2 in floating point)."""
    out = []
    for i in range(n):
        alpha, phi, psi = rng.uniform(-math.pi, math.pi, 3)
        sign = 1.0 if i % 2 else -1.0
        delta = 0.0 if i < 2 else rng.uniform(-1e-9, 1e-9)
        out.append(np.array([alpha, phi, sign * (0.5 * math.pi - abs(delta)), psi]))
    return out


def test_rates_at_lock_obey_the_closed_form_bound():
    # |phi_dot| <= |w| / eps, |theta_dot| <= |w|, |psi_dot| <= |w| (1 + 1/eps), with
    # w = omega - alpha_dot u_alpha, |w| <= |omega| + |alpha_dot| (u_alpha a unit vector).
    for angles in lock_angles(400):
        omega = rng.normal(size=3) * 5.0
        alpha_dot = rng.normal() * 5.0
        res = g.rates(angles, omega, alpha_dot)
        w = np.linalg.norm(omega) + abs(alpha_dot)
        assert res.singular and np.all(np.isfinite(res.rates))
        assert abs(res.rates[1]) <= w / LOCK_MARGIN_COS * (1 + 1e-12)
        assert abs(res.rates[2]) <= w * (1 + 1e-12)
        assert abs(res.rates[3]) <= w * (1 + 1.0 / LOCK_MARGIN_COS) * (1 + 1e-12)
        acc = g.accelerations(angles, res.rates, omega, alpha_dot)
        assert acc.singular and np.all(np.isfinite(acc.rates))


def test_singular_inverse_returns_zero_at_theta_pi_over_2_in_floating_point():
    # cos(pi/2) = 6.1e-17 in floating point: the old eps = 1e-12 gave 4.9e6 rad/s here.
    res = g.rates([0.3, 0.2, math.pi / 2, 0.1], [0.1, 0.2, 0.3], 0.0)
    assert res.singular
    assert abs(res.rates[1]) < 1e-12
    assert np.all(np.abs(res.rates) < 1.0)


def test_inverse_is_exact_outside_the_margin_and_continuous_at_its_edge():
    for _ in range(200):
        angles = rng.uniform(-math.pi, math.pi, 4)
        c = rng.uniform(LOCK_MARGIN_COS, 1.0)
        angles[2] = math.copysign(math.acos(c), rng.uniform(-1, 1))
        r = rng.normal(size=4)
        omega = g.angular_velocity(angles, r)          # forward kinematics, no inverse involved
        back = g.rates(angles, omega, r[0])
        assert not back.singular
        np.testing.assert_allclose(back.rates, r, atol=1e-9 / c)
    # at |cos theta| = eps the two branches meet
    angles = np.array([0.1, 0.2, math.acos(LOCK_MARGIN_COS), 0.3])
    omega = np.array([0.4, -0.2, 0.7])
    inside, outside = angles.copy(), angles.copy()
    inside[2] = math.acos(LOCK_MARGIN_COS * (1 - 1e-9))
    outside[2] = math.acos(LOCK_MARGIN_COS * (1 + 1e-9))
    np.testing.assert_allclose(g.rates(inside, omega, 0.0).rates, g.rates(outside, omega, 0.0).rates,
                               rtol=1e-6)


def attitude_for(angles, beta=BETA, dcm_body_from_mount=np.eye(3), dcm_t_from_ned=np.eye(3)):
    """The aircraft attitude (quaternion NED -> body) that puts the gimbal at ``angles``.

    C = dcm_t_from_ned dcm_body_from_ned^T dcm_body_from_mount, so dcm_body_from_ned =
    dcm_body_from_mount C^T dcm_t_from_ned.
    """
    c = four_gimbal_dcm_nb(*angles, beta)
    dcm_bn = dcm_body_from_mount @ c.T @ dcm_t_from_ned
    q = Rotation.from_matrix(dcm_bn.T).as_quat()       # active body-in-NED = passive NED -> body
    return np.array([q[3], q[0], q[1], q[2]])


def euler321_of(q):
    # scipy: intrinsic ZYX of the active rotation (body in NED) gives yaw, pitch, roll
    yaw, pitch, roll = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_euler("ZYX")
    return roll, pitch, yaw


def test_tracker_lock_starts_are_finite_bounded_and_flagged():
    rates = np.array([1.0, 0.5, 0.2])
    for angles in lock_angles(12):
        q = attitude_for(angles)
        att = euler321_of(q)
        np.testing.assert_allclose(dcm_from_quat(quat_from_euler321(*att)), dcm_from_quat(q), atol=1e-12)
        res = track_body_rates(rates, 0.4, Eq4(10.0), dt=0.002, lag=0.1, alpha0=angles[0], attitude0=att)
        assert abs(abs(res.angles[0, 2]) - 0.5 * math.pi) < 1e-6       # it did start at lock
        assert abs(res.cos_theta[0]) < LOCK_MARGIN_COS                 # ... and says so
        for arr in (res.angles, res.rates, res.accels):
            assert np.all(np.isfinite(arr))
        # the t = 0 rates within the closed-form bound of the regularised inverse
        w = np.linalg.norm(res.omega_body[0]) + abs(res.rates[0, 0])
        assert np.all(np.abs(res.rates[0, 1:]) <= w * (1 + 1 / LOCK_MARGIN_COS) + 1e-12)
        start, run = res.start_transient(), res.maxima(skip_start=True)
        assert all(math.isfinite(v) for v in list(start.values()) + list(run.values()))


def brute_min_abs_theta(c, beta, n=20001):
    """min over alpha of |theta| from the Eq. (1) element sin(theta) = M[2, 0], by a dense grid."""
    best = math.inf
    for a in np.linspace(-math.pi, math.pi, n):
        m = c @ Rotation.from_euler("x", a).as_matrix() @ Rotation.from_euler("y", beta).as_matrix()
        # passive [alpha]_x^T is the active rotation by +alpha: M = C [alpha]_x^T [beta]_y^T
        best = min(best, abs(math.asin(max(-1.0, min(1.0, m[2, 0])))))
    return best


def test_default_alpha0_minimises_theta_for_the_initial_attitude():
    for pitch in (0.0, 30.0, 60.0, 85.0):
        att = (0.3, math.radians(pitch), -0.4)
        res = track_body_rates((1.0, 0.0, 0.0), 0.01, Eq4(1.0), dt=0.002, attitude0=att)
        c = dcm_from_quat(quat_from_euler321(*att)).T
        assert abs(res.angles[0, 2]) == pytest.approx(brute_min_abs_theta(c, BETA), abs=1e-3)
        assert abs(res.angles[0, 2]) < abs(math.radians(90.0) - 1e-3)


def station_sim(own, station, duration=0.5):
    other = ConstantRateVehicle("B", (0.0, 0.0, 0.0), position_ned=(3000.0, 200.0, -6500.0))
    return Simulator([own, other], [station], frame_rate_hz=50.0, duration_s=duration)


def run_values(sim, path):
    """Fly ``sim`` into a log at ``path``; every station channel, as arrays (the log must be complete)."""
    with Recorder(path, sim.channels(), frame_dt=sim.dt) as rec:
        sim.run(rec)
    with open_log(path) as log:
        assert is_complete(log)
        return {p: log[p][:] for p in channel_paths(log) if p.startswith("A/") and "/vehicle/" not in p}


def check_bounded_and_flagged(v, station, lock_expected):
    slew = np.array([d.slew_rate for d in station.ses_params.drives])
    for k, x in v.items():
        assert np.all(np.isfinite(x)), k
    # the hardware never far beyond the slew rates (coupling can push a drive a little past
    # its no-load speed); the optics error stays an angle
    assert np.all(np.abs(v["A/ses/rates"]) <= 1.25 * slew)
    assert np.all(np.linalg.norm(v["A/display/delta_rotation"], axis=1) <= math.pi)
    if lock_expected:
        assert v["A/ses/lock_flag"][0] == 1
    over_slew = np.abs(v["A/ses/commanded_rates"]) > slew
    if over_slew.any():
        # rate commands the drives cannot follow show as slew/stall limit flags
        assert np.any(v["A/ses/limit_flags"] != 0)


def test_station_start_pitched_60_deg_with_alpha0_zero_is_bounded_and_flagged(tmp_path):
    own = ConstantRateVehicle("A", (0.0, 0.1, 0.0), euler321=(0.0, math.radians(60.0), 0.0))
    station = DomeStation("A", frame_dt=0.02, alpha0=0.0, gain=10.0)
    v = run_values(station_sim(own, station), tmp_path / "log.h5")
    assert abs(v["A/ses/cos_theta"][0]) < LOCK_MARGIN_COS     # the start really is at lock
    check_bounded_and_flagged(v, station, lock_expected=True)


def test_station_sweep_of_lock_starts(tmp_path):
    station = DomeStation("A", frame_dt=0.02, gain=10.0)
    g_ = station.ses_geometry
    for i, angles in enumerate(lock_angles(6)):
        q = attitude_for(angles, station.beta, g_.dcm_body_from_mount, g_.dcm_t_from_ned)
        own = ConstantRateVehicle("A", (0.5, 0.3, 0.1), lag=0.2, euler321=euler321_of(q))
        st = DomeStation("A", frame_dt=0.02, alpha0=float(angles[0]), gain=10.0)
        v = run_values(station_sim(own, st, duration=0.3), tmp_path / f"log{i}.h5")
        assert abs(v["A/ses/cos_theta"][0]) < LOCK_MARGIN_COS
        check_bounded_and_flagged(v, st, lock_expected=True)


@pytest.mark.parametrize("beta_deg", [80.0, 85.0, 89.0, 89.9, 89.999999])
def test_beta_80_to_90_with_explicit_alpha0_is_bounded_and_flagged(beta_deg, tmp_path):
    # level flight, alpha0 = 0: theta starts at -beta, as close to lock as beta is to 90 deg
    own = ConstantRateVehicle("A", (0.2, 0.1, 0.0))
    st = DomeStation("A", frame_dt=0.02, beta=math.radians(beta_deg), alpha0=0.0, gain=10.0)
    v = run_values(station_sim(own, st, duration=0.4), tmp_path / "log.h5")
    assert v["A/ses/commanded_angles"][0, 2] == pytest.approx(-math.radians(beta_deg), abs=1e-9)
    check_bounded_and_flagged(v, st, lock_expected=math.cos(math.radians(beta_deg)) < LOCK_MARGIN_COS)


@pytest.mark.parametrize("beta_deg", [80.0, 89.0, 89.999999])
def test_beta_80_to_90_default_alpha0_starts_at_theta_zero(beta_deg, tmp_path):
    own = ConstantRateVehicle("A", (0.2, 0.1, 0.0))
    st = DomeStation("A", frame_dt=0.02, beta=math.radians(beta_deg), gain=10.0)
    v = run_values(station_sim(own, st, duration=0.2), tmp_path / "log.h5")
    assert abs(v["A/ses/commanded_angles"][0, 2]) < 1e-9
    check_bounded_and_flagged(v, st, lock_expected=False)


def test_beta_90_refused_with_the_reason():
    with pytest.raises(DualdomeInputError, match="cone"):
        DomeStation("A", frame_dt=0.02, beta=0.5 * math.pi)
    from dualdome.sim.scenario import ScenarioError, parse_scenario

    text = ('mode = "noncooperative"\nduration_s = 1.0\n[vehicles.A]\nkind = "prescribed"\n'
            'body_rates_rad_s = [0.0, 0.0, 0.0]\n[vehicles.B]\nkind = "prescribed"\n'
            'body_rates_rad_s = [0.0, 0.0, 0.0]\ninitial = {north_ft = 3000.0}\n'
            '[stations.A]\nbeta_deg = 90.0\n')
    with pytest.raises(ScenarioError, match=r"stations.A.beta_deg: must be < 90 deg.*cone"):
        parse_scenario(text)


def test_eq3_start_at_the_cone_edge_is_a_start_transient_not_the_run_peak():
    # pitch3 with alpha0 = 0 from 30 deg pitch: theta starts at -60 deg, the Eq. (3) step edge
    res = track_body_rates((0.0, 3.0, 0.0), 2.0, Eq3(50.0), dt=0.002, alpha0=0.0,
                           attitude0=(0.0, math.radians(30.0), 0.0))
    start, run, whole = res.start_transient(), res.maxima(skip_start=True), res.maxima()
    assert whole["phi_rate"] == max(start["phi_rate"], run["phi_rate"])
    assert start["phi_rate"] > run["phi_rate"]          # the 4962 deg/s peak is the t = 0 sample
    assert start["phi_rate"] == pytest.approx(abs(res.rates[0, 1]))
