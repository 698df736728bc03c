"""The buffet mechanism moves the pilot's eye (paper Sec. 2.2), and what that does to V0, B, Delta.

Independent truths: the arm's geometry (the eye stays at the screen radius from the pivot);
the steady-state response of a driven mass on the centring loop, |s| = a / |w_c^2 - w^2 + 2 i
zeta_c w_c w| (and a / w_c^2 for a constant push); the parallax of a screen point seen from a
displaced eye, written out here from the screen points alone (no ray tracing): a point R u
seen from e is at unit(R u - e), whose first-order turn is -(u x e) / R.
"""

import math

import numpy as np
import pytest

from dualdome.frames import dcm_from_quat
from dualdome.hardware.buffet_motion import BuffetEyeMotion
from dualdome.hardware.optics import Optics, ProjectionHardwareState
from dualdome.interface.sky_earth import SkyEarthInterface
from dualdome.interface.target import TargetInterface
from dualdome.units import DEG, FOOT, G0

R = 20.0 * FOOT


def test_eye_stays_on_the_arm_about_the_screen_point_ahead():
    m = BuffetEyeMotion(0.02, R)
    np.testing.assert_allclose(m.pivot, [R, 0.0, 0.0])
    for s in (-0.05, -1e-3, 0.0, 2e-3, 0.3):
        e = m.eye_at(s)
        assert np.linalg.norm(e - m.pivot) == pytest.approx(R, rel=1e-14)
        assert e[1] == 0.0
        assert e[2] == pytest.approx(R * math.sin(s / R), rel=1e-14)   # down for s > 0
    # a small travel is straight down, the x offset second order
    e = m.eye_at(1e-3)
    assert e[0] == pytest.approx(1e-6 / (2 * R), rel=1e-6)


@pytest.mark.parametrize("freq_hz", [5.0, 12.0, 20.0])
def test_steady_sine_travel_is_the_driven_oscillators(freq_hz):
    dt = 1e-4
    m = BuffetEyeMotion(dt, R)
    wc, zc = m.centring_frequency, m.centring_damping
    w = 2 * math.pi * freq_hz
    t = np.arange(0.0, 6.0, dt)
    z = np.empty_like(t)
    for i, ti in enumerate(t):
        z[i] = m.step(G0 * math.sin(w * (ti + 0.5 * dt)))[2]   # held over each step: its mid value
    amp = np.abs(z[t > 5.0]).max()
    want = G0 / abs(wc ** 2 - w ** 2 + 2j * zc * wc * w)
    assert amp == pytest.approx(want, rel=2e-3)
    # at the buffet's frequencies that is |a| / w^2 within 1 %: 0.62 mm at 20 Hz, 1.7 mm at 12 Hz
    assert amp == pytest.approx(G0 / w ** 2, rel=0.01 if freq_hz >= 10 else 0.05)


def test_constant_push_settles_on_the_centring_spring():
    m = BuffetEyeMotion(0.01, R)
    for _ in range(2000):
        m.step(0.5)
    assert m.state[0] == pytest.approx(0.5 / m.centring_frequency ** 2, rel=1e-9)
    assert m.reset()[2] == 0.0 and m.state[1] == 0.0


@pytest.fixture(scope="module")
def station():
    optics = Optics()
    return optics, SkyEarthInterface(optics.sky_earth), TargetInterface(optics.target)


def perfect_state(station, q, los_ned):
    optics, ses, tgt = station
    ses.reset()
    tgt.reset()
    se = ses.compute(q, np.zeros(3), 0.3)
    c_bn = dcm_from_quat(q)
    t = tgt.compute(c_bn @ los_ned, 3000 * FOOT, np.eye(3), c_bn)
    return ProjectionHardwareState(se.angles, se.lamp_position, t.mirror_angles)


def rotation_vector(a, b):
    """Small rotation taking unit a into unit b (independent of the optics module's)."""
    axis = np.cross(a, b)
    s = np.linalg.norm(axis)
    return np.zeros(3) if s == 0 else axis / s * math.atan2(s, a @ b)


CASES = [((1.0, 0.0, 0.0, 0.0), (1.0, 0.2, -0.3)), ((0.9, 0.1, -0.3, 0.2), (0.3, -1.0, -0.4)),
         ((0.7, 0.0, 0.7, 0.1), (0.2, 0.5, 0.1))]


@pytest.mark.parametrize("q, los", CASES)
def test_buffet_parallax_turns_both_images_alike_and_leaves_delta(station, q, los):
    """Perfect servos: both images on the same screen point, so the eye's travel turns V0 and B
    by the same parallax -(u x e)/R and Delta stays zero."""
    optics = station[0]
    q = np.array(q) / np.linalg.norm(q)
    los = np.array(los) / np.linalg.norm(los)
    state = perfect_state(station, q, los)
    u = dcm_from_quat(q) @ los                           # the target's direction, sphere axes
    eye = BuffetEyeMotion(0.02, R).eye_at(1.7e-3)       # 1 g at 12 Hz: 1.7 mm down
    at_centre, displaced = optics.observe(state, los), optics.observe(state, los, eye=eye)
    parallax = -np.cross(u, eye) / R
    for before, after in ((at_centre.v0, displaced.v0), (at_centre.b, displaced.b)):
        np.testing.assert_allclose(rotation_vector(before, after), parallax, atol=(1.7e-3 / R) ** 2 * 2)
    assert np.linalg.norm(parallax) > 0.5 * 1.7e-3 / R * np.linalg.norm(np.cross(u, [0, 0, 1]))
    assert np.abs(displaced.delta_deg).max() < 1e-9 and np.abs(at_centre.delta_deg).max() < 1e-9


@pytest.mark.parametrize("q, los", CASES)
def test_buffet_changes_a_real_separation_as_the_screen_points_seen_from_the_eye(station, q, los):
    """A target mirror 0.5 deg off its command separates the images on the screen; seen from the
    displaced eye, Delta is the angle between the same two screen points from there."""
    optics = station[0]
    q = np.array(q) / np.linalg.norm(q)
    los = np.array(los) / np.linalg.norm(los)
    state = perfect_state(station, q, los)
    off = ProjectionHardwareState(state.ses_angles, state.lamp_position, state.mirror_angles + [0.5 * DEG, 0.0])
    at_centre = optics.observe(off, los)
    s_h, s_t = R * at_centre.v0, R * at_centre.b         # the screen points (seen from the centre)
    u = dcm_from_quat(q) @ los
    for eye in (np.array([0.0, 0.0, 2e-3]), 2e-3 * u, np.array([0.05, -0.02, 0.03])):
        seen = optics.observe(off, los, eye=eye)
        h, t = (s_h - eye) / np.linalg.norm(s_h - eye), (s_t - eye) / np.linalg.norm(s_t - eye)
        np.testing.assert_allclose(seen.v0, h, atol=1e-12)
        np.testing.assert_allclose(seen.delta_deg, rotation_vector(h, t) / DEG, atol=1e-10)
    # Toward the images the separation grows as 1 / distance: by (e.u)/R to first order.
    d0 = at_centre.separation_deg
    d1 = optics.observe(off, los, eye=2e-3 * u).separation_deg
    assert d1 / d0 - 1.0 == pytest.approx(2e-3 / R, rel=0.05)
