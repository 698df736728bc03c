"""Sky-Earth-sun interface computing (paper Sec. 2.4, 4.1): gimbal angles, lamp drive for
correct mapping, rate commands, sun projector.

Truths: the optics twin's ray trace (lamp -> transparency point -> screen, a ray-sphere
intersection that knows nothing of the homothety), Eq. (1) reassembled from the angles,
finite differences along an exactly integrated constant-rate motion.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_quat, quat_exp_step
from dualdome.gimbal.kinematics import four_gimbal_dcm_nb
from dualdome.facility.projectors import SkyEarthGeometry
from dualdome.hardware.optics import horizon_ray_nb
from dualdome.facility.sphere import screen_point_nb
from dualdome.interface.sky_earth import SkyEarthInterface
from dualdome.units import DEG, FOOT, INCH


def random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def angle_between(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


def trace(geom, angles, lamp, u_ned):
    return horizon_ray_nb(angles, lamp, u_ned, np.zeros(3), geom.gimbal_centre, geom.dcm_body_from_mount,
                          geom.dcm_t_from_ned, geom.beta, geom.screen_radius, geom.transparency_radius,
                          geom.separation)[1]


def naive_carriage(geom, u_ned):
    """Carriage position that puts the lit hemisphere's lamp at its own centre (the naive design)."""
    sky = (geom.dcm_t_from_ned @ u_ned)[2] < 0.0    # the sky hemisphere is on -z_T
    centre = np.array([0.0, 0.0, -0.5 * geom.separation if sky else 0.5 * geom.separation])
    return centre - geom.lamp_offsets[0 if sky else 1]


def mapping_errors(geom, n_attitudes, n_points, seed):
    rng = np.random.default_rng(seed)
    ses = SkyEarthInterface(geom)
    worst = worst_naive = 0.0
    for _ in range(n_attitudes):
        q = random_quat(rng)
        ses.reset()
        cmd = ses.compute(q, np.zeros(3), rng.uniform(-math.pi, math.pi))
        c_bn = dcm_from_quat(q)
        for _ in range(n_points):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            truth = c_bn @ u
            worst = max(worst, angle_between(trace(geom, cmd.angles, cmd.lamp_position, u), truth))
            worst_naive = max(worst_naive, angle_between(trace(geom, cmd.angles, naive_carriage(geom, u), u), truth))
    return worst / DEG, worst_naive / DEG


def test_correct_mapping_is_exact_over_ten_thousand_points():
    worst, naive = mapping_errors(SkyEarthGeometry.from_data(), 25, 400, seed=11)
    print(f"\nworst mapping error: correct {worst:.2e} deg, naive (lamp at centre) {naive:.2f} deg")
    assert worst < 1e-6
    assert naive > 1.0          # the offset is not negligible: the lamp drive is needed


def test_correct_mapping_holds_for_other_geometries():
    rng = np.random.default_rng(5)
    for _ in range(3):
        g = SkyEarthGeometry.from_data(gimbal_centre=rng.uniform(-4, 4, 3) * FOOT,
                                       dcm_body_from_mount=dcm_from_quat(random_quat(rng)),
                                       dcm_t_from_ned=dcm_from_quat(random_quat(rng)),
                                       beta=rng.uniform(10, 90) * DEG, separation=8.0 * INCH)
        assert mapping_errors(g, 4, 100, seed=int(rng.integers(1000)))[0] < 1e-6


def test_lamp_off_its_point_breaks_the_mapping():
    # The homothety centre is the only exact lamp point: 1 mm off gives a visible error.
    geom = SkyEarthGeometry.from_data()
    ses = SkyEarthInterface(geom)
    cmd = ses.compute(np.array([1.0, 0, 0, 0]), np.zeros(3), 0.0)
    u = np.array([1.0, 0.0, -0.2]) / math.hypot(1.0, 0.2)
    moved = cmd.lamp_position + np.array([0.0, 1e-3, 0.0])
    assert angle_between(trace(geom, cmd.angles, moved, u), u) > 1e-3 * DEG


def test_gimbal_angles_solve_eq1():
    rng = np.random.default_rng(2)
    geom = SkyEarthGeometry.from_data()
    ses = SkyEarthInterface(geom)
    for _ in range(50):
        q = random_quat(rng)
        alpha = rng.uniform(-3, 3)
        ses.reset()
        a = ses.compute(q, np.zeros(3), alpha).angles
        c_expected = geom.dcm_t_from_ned @ dcm_from_quat(q).T @ geom.dcm_body_from_mount
        assert a[0] == alpha
        assert np.allclose(four_gimbal_dcm_nb(a[0], a[1], a[2], a[3], geom.beta), c_expected, atol=1e-12)


def test_rate_commands_match_finite_differences():
    geom = SkyEarthGeometry.from_data()
    ses = SkyEarthInterface(geom)
    rng = np.random.default_rng(8)
    omega = np.array([1.2, -0.6, 0.4])
    alpha_dot = 0.3
    dt = 1e-6
    for _ in range(10):
        q0 = random_quat(rng)
        alpha0 = rng.uniform(-1, 1)
        ses.reset()
        c0 = ses.compute(q0, omega, alpha0, alpha_dot)
        c1 = ses.compute(quat_exp_step(q0, omega, dt), omega, alpha0 + alpha_dot * dt, alpha_dot)
        if abs(c0.cos_theta) < 0.2:
            continue
        assert np.allclose((c1.angles - c0.angles) / dt, c0.rates, rtol=1e-4, atol=1e-5)
        assert np.allclose((c1.lamp_position - c0.lamp_position) / dt, c0.lamp_rate, rtol=1e-4, atol=1e-8)


def test_angles_stay_continuous_through_repeated_rolls():
    ses = SkyEarthInterface()
    q = np.array([1.0, 0, 0, 0])
    omega = np.array([8.0, 0.3, 0.1])     # Table 1 roll rate
    prev = None
    for _ in range(600):
        q = quat_exp_step(q, omega, 0.005)
        a = ses.compute(q, omega, 0.0).angles
        if prev is not None:
            assert np.all(np.abs(a[1:] - prev[1:]) < 0.2)
        prev = a


def test_sun_spot_lands_at_the_zenith_and_has_the_right_size():
    geom = SkyEarthGeometry.from_data()
    ses = SkyEarthInterface(geom)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = random_quat(rng)
        ses.reset()
        cmd = ses.compute(q, np.zeros(3), rng.uniform(-3, 3))
        c = four_gimbal_dcm_nb(*cmd.angles, geom.beta)
        s_from_t = geom.dcm_body_from_mount @ c.T
        lamp = geom.gimbal_centre + s_from_t @ (cmd.lamp_position + geom.lamp_offsets[0])
        spot = screen_point_nb(lamp, s_from_t @ cmd.sun_direction, geom.screen_radius)
        zenith = dcm_from_quat(q) @ np.array([0.0, 0.0, -1.0])
        assert angle_between(spot / np.linalg.norm(spot), zenith) < 1e-9
        # The 1/2-deg sun disk: the cap of angular radius rho about the zenith on the sky
        # transparency lands rho from the zenith as seen from the eye (the homothety keeps
        # angles about the centres), and the reported beam half-angle is the widest ray to it.
        rho = 0.5 * geom.sun_disk_diameter
        widest = 0.0
        for ang in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
            u = np.array([math.sin(rho) * math.cos(ang), math.sin(rho) * math.sin(ang), -math.cos(rho)])
            landed = trace(geom, cmd.angles, cmd.lamp_position, u)
            assert angle_between(landed, zenith) == pytest.approx(rho, rel=1e-6)
            point = geom.gimbal_centre + s_from_t @ (np.array([0, 0, -0.5 * geom.separation])
                                                     + geom.transparency_radius * u)
            widest = max(widest, angle_between(point - lamp, s_from_t @ cmd.sun_direction))
        assert ses.sun_beam_half_angle(cmd) == pytest.approx(widest, rel=1e-9)


def test_bad_input_names_the_field():
    with pytest.raises(DualdomeInputError, match="^gimbal_centre"):
        SkyEarthGeometry.from_data(gimbal_centre=np.array([0.0, 0.0, -19.8]) * FOOT)
    with pytest.raises(DualdomeInputError, match="^separation"):
        SkyEarthGeometry.from_data(separation=1.0 * INCH)
    with pytest.raises(DualdomeInputError, match="^beta"):
        SkyEarthGeometry.from_data(beta=0.0)
    ses = SkyEarthInterface()
    with pytest.raises(DualdomeInputError, match="^quat_body_from_ned"):
        ses.compute([1.0, 1.0, 0, 0], np.zeros(3), 0.0)
    with pytest.raises(DualdomeInputError, match="^omega_body"):
        ses.compute([1.0, 0, 0, 0], [np.nan, 0, 0], 0.0)
    with pytest.raises(DualdomeInputError, match="^alpha"):
        ses.compute([1.0, 0, 0, 0], np.zeros(3), np.inf)
