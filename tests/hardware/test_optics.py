"""Projection errors of the hardware twin (paper Sec. 8.3, Fig. 10): V0, B, Delta.

Truths: with the hardware exactly on the commands Delta must vanish (both interface laws
are exact); with a known servo error the figure must match a first-order estimate from
rigid-body kinematics, independent of the ray tracing: for a yaw gimbal lagging by eps,
a turn of the scene by -eps about the yaw axis k plus the parallax of the head's
translation eps k x G; for a pure delay tau of the whole sky-Earth projector while the
aircraft turns at omega, ``Delta = -tau (omega - (omega.B) B)``.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_quat, quat_exp_step
from dualdome.gimbal.kinematics import four_gimbal_dcm_nb
from dualdome.hardware.optics import Optics, ProjectionHardwareState
from dualdome.interface.sky_earth import SkyEarthInterface
from dualdome.interface.target import TargetInterface
from dualdome.units import DEG, FOOT


@pytest.fixture(scope="module")
def station():
    optics = Optics()
    return optics, SkyEarthInterface(optics.sky_earth), TargetInterface(optics.target)


def random_quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def commanded_state(station, q, los_ned, alpha=0.0, omega=np.zeros(3)):
    optics, ses, tgt = station
    ses.reset()
    tgt.reset()
    se = ses.compute(q, omega, alpha)
    c_bn = dcm_from_quat(q)
    t = tgt.compute(c_bn @ los_ned, 3000 * FOOT, np.eye(3), c_bn)
    return ProjectionHardwareState(se.angles, se.lamp_position, t.mirror_angles), se


def random_visible_los(rng, q):
    """A NED line of sight that the pilot sees (inside the field of view)."""
    c_bn = dcm_from_quat(q)
    while True:
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        body = c_bn @ u
        if body[2] < 0.8 and math.atan2(abs(body[1]), body[0]) < 170 * DEG:
            return u


def test_delta_is_zero_with_perfect_servos(station):
    optics = station[0]
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(300):
        q = random_quat(rng)
        los = random_visible_los(rng, q)
        state, _ = commanded_state(station, q, los, alpha=rng.uniform(-3, 3))
        err = optics.observe(state, los)
        assert np.allclose(err.v0, dcm_from_quat(q) @ los, atol=1e-12)
        worst = max(worst, err.separation_deg)
    assert worst < 1e-9


def test_delta_from_a_lagging_yaw_gimbal_matches_the_first_order_estimate(station):
    optics, ses, _ = station
    geom = optics.sky_earth
    rng = np.random.default_rng(1)
    eps = 2e-4                               # rad: e.g. psi_dot = 2 rad/s lagging 0.1 ms
    for _ in range(30):
        q = random_quat(rng)
        los = random_visible_los(rng, q)
        state, se = commanded_state(station, q, los, alpha=rng.uniform(-3, 3))
        lagged = ProjectionHardwareState(state.ses_angles - np.array([0, 0, 0, eps]), state.lamp_position,
                                         state.mirror_angles)
        err = optics.observe(lagged, los)
        c = four_gimbal_dcm_nb(*se.angles, geom.beta)
        s_from_t = geom.dcm_body_from_mount @ c.T
        k = s_from_t @ np.array([0.0, 0.0, 1.0])              # yaw axis, sphere axes
        b = err.b
        # The head turns by -eps about k through the gimbal centre G: a turn about the eye
        # (moves the scene by -eps k x B) plus a translation t = eps k x G of lamp and
        # transparency, which slides the spot on the screen by t less its component
        # along the ray d (screen normal n = B): parallax of size eps |G| / R.
        t = eps * np.cross(k, geom.gimbal_centre)
        lamp_offset = geom.lamp_offsets[0 if los[2] < 0 else 1]
        lamp = geom.gimbal_centre + s_from_t @ (se.lamp_position + lamp_offset)
        screen = geom.screen_radius * b
        d = (screen - lamp) / np.linalg.norm(screen - lamp)
        slide = (t - (t @ b) / (b @ d) * d) / geom.screen_radius
        v0_estimate = b - eps * np.cross(k, b) + slide
        estimate = np.cross(v0_estimate, b) / DEG
        # What is left: the lamp no longer at the homothety centre after the translation,
        # (k - 1) t, about 4 % of the slide.
        assert np.allclose(err.delta_deg, estimate, rtol=0.0, atol=0.02 * eps / DEG)
        assert np.allclose(err.delta_in, err.delta_deg * 240 * math.pi / 180, rtol=1e-12)


def test_delta_from_a_servo_delay_during_a_turn_matches_omega_tau(station):
    optics = station[0]
    rng = np.random.default_rng(2)
    omega = np.array([4.0, 2.0, 1.0])        # Table 2, third case, rad/s
    tau = 1e-3                               # s
    for _ in range(20):
        q_then = random_quat(rng)
        q_now = quat_exp_step(q_then, omega, tau)
        los = random_visible_los(rng, q_now)
        late, _ = commanded_state(station, q_then, los)     # the SES shows the attitude of tau ago
        now, _ = commanded_state(station, q_now, los)       # the mirror is on time
        err = optics.observe(ProjectionHardwareState(late.ses_angles, late.lamp_position, now.mirror_angles), los)
        b = err.b
        estimate = -tau * (omega - (omega @ b) * b) / DEG
        assert np.linalg.norm(err.delta_deg - estimate) < 0.01 * np.linalg.norm(estimate)
        # The paper's Delta X, Y, Z: the component differences B - V0 of the unit rays (numpy here),
        # read as angles; to first order the rotation estimate turned 90 deg about the ray.
        np.testing.assert_allclose(err.components_deg, (err.b - err.v0) / DEG, rtol=0, atol=1e-12)
        np.testing.assert_allclose(err.components_in, (err.b - err.v0) * 240.0, rtol=1e-12, atol=1e-12)
        comp_estimate = np.cross(estimate, err.v0)
        assert np.linalg.norm(err.components_deg - comp_estimate) < 0.01 * np.linalg.norm(comp_estimate)


def test_displaced_eye_sees_both_images_from_its_own_position(station):
    optics = station[0]
    rng = np.random.default_rng(3)
    q = random_quat(rng)
    los = random_visible_los(rng, q)
    state, _ = commanded_state(station, q, los)
    eye = np.array([0.0, 0.02, -0.03])
    err = optics.observe(state, los, eye=eye)
    # Same screen points, looked at from the moved eye: the separation is the parallax
    # between them, bounded by |eye| * (gap between the two rays' origins' views) and small.
    centred = optics.observe(state, los)
    assert centred.separation_deg < 1e-9
    assert err.separation_deg < math.degrees(2 * np.linalg.norm(eye) / optics.sky_earth.screen_radius)
    assert not np.allclose(err.v0, centred.v0, atol=1e-6)


def test_bad_input_names_the_field(station):
    optics = station[0]
    good = ProjectionHardwareState(np.zeros(4), np.zeros(3), np.zeros(2))
    with pytest.raises(DualdomeInputError, match="^target_direction_ned"):
        optics.observe(good, [0.0, 0.0, 0.0])
    with pytest.raises(DualdomeInputError, match="^ses_angles"):
        optics.observe(ProjectionHardwareState(np.zeros(3), np.zeros(3), np.zeros(2)), [1.0, 0, 0])
    with pytest.raises(DualdomeInputError, match="^mirror_angles"):
        optics.observe(ProjectionHardwareState(np.zeros(4), np.zeros(3), [np.nan, 0.0]), [1.0, 0, 0])
    with pytest.raises(DualdomeInputError, match="^eye"):
        optics.observe(good, [1.0, 0, 0], eye=[0.0, 0.0, 30.0])
