"""Occlusion study: pitch-hub shadows vs beta, and what each projector cannot reach.

Truths: the pitch axis is perpendicular to the roll axis, which stays within beta of the
fourth axis, so the hub axis keeps at least 90 deg - beta from it (closed form
``cos = sin(phi) sin(beta)``); the reachable |theta| is bounded by the 90 deg - beta
cone (paper Sec. 8.1); segment distances against brute-force sampling; a solid put on a
light path must block exactly that path.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.facility.projectors import SkyEarthGeometry
from dualdome.studies.occlusion import (blocked_nb, pitch_hub_shadow_study, plot_occlusion, projector_reach,
                                        segment_distance_nb)
from dualdome.units import FOOT


@pytest.fixture(scope="module")
def study():
    return pitch_hub_shadow_study(betas_deg=(15, 30, 60, 90), n_attitudes=80, seed=1, fov_grid=(36, 12))


def test_pitch_hub_keeps_out_of_the_cone_about_the_fourth_axis(study):
    # Never closer than 90 - beta, and a sweep of random attitudes comes close to the bound.
    assert np.all(study.clear_cone_deg >= study.clear_cone_bound_deg - 1e-9)
    assert np.all(study.clear_cone_deg <= study.clear_cone_bound_deg + 5.0)


def test_beta_trades_the_clear_cone_against_theta_and_rates(study):
    # The cone the drive law tolerates is 90 - beta; the price of a small beta is a larger
    # |theta| and so larger gimbal rates.
    assert np.all(study.max_theta_deg <= 90.0 - study.beta_deg + 1e-6)
    assert np.all(np.diff(study.clear_cone_deg) < 0)
    assert np.all(np.diff(study.rate_amplification) < 0)
    assert study.clear_cone_deg[-1] < 5.0            # beta = 90: the hubs can come straight ahead
    # The hubs shadow a small part of the field of view whatever beta is (their size).
    assert np.all((0.0 < study.mean_shadow_fraction) & (study.mean_shadow_fraction < 0.05))
    assert "beta" in study.table()


def test_segment_distance_against_sampling():
    rng = np.random.default_rng(0)
    s = np.linspace(0.0, 1.0, 801)
    for _ in range(40):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        pts_p = p0 + s[:, None] * (p1 - p0)
        pts_q = q0 + s[:, None] * (q1 - q0)
        brute = np.min(np.linalg.norm(pts_p[:, None, :] - pts_q[None, :, :], axis=2))
        assert segment_distance_nb(p0, p1, q0, q1) == pytest.approx(brute, abs=5e-3)
        brute_pt = np.min(np.linalg.norm(pts_p - q0, axis=1))
        assert segment_distance_nb(p0, p1, q0, q0) == pytest.approx(brute_pt, abs=5e-3)


def test_a_solid_on_the_light_path_blocks_only_that_path():
    radius = 20 * FOOT
    src = np.array([0.0, 0.0, -1.0])
    dirs = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    mid = 0.5 * (src + radius * dirs[0])
    capsule = np.array([[*mid, *mid, 0.3]])
    out = blocked_nb(np.repeat(src[None], 3, axis=0), dirs, radius, capsule)
    assert out.tolist() == [True, False, False]


def test_projector_reach_reports_the_other_projectors_shadow():
    # Move the sky-Earth head into the target light's way straight ahead of the mirror.
    reach = projector_reach(fov_grid=(48, 16))
    assert 0.0 <= reach.target_blocked_fraction < 0.2
    blocking = SkyEarthGeometry.from_data(gimbal_centre=np.array([2.0, 0.0, 0.5]) * FOOT)
    moved = projector_reach(sky_earth=blocking, fov_grid=(48, 16))
    assert moved.target_blocked_fraction > reach.target_blocked_fraction
    ahead = moved.directions[:, 0] > math.cos(math.radians(5))
    assert moved.target_blocked[ahead].all()


def test_plot_shows_the_study(study):
    reach = projector_reach(fov_grid=(48, 16))
    fig = plot_occlusion(study, reach)
    assert len(fig.axes) == 3
    xs = fig.axes[1].lines[0].get_xdata()
    assert np.allclose(xs, study.beta_deg)


def test_bad_input_names_the_field():
    with pytest.raises(DualdomeInputError, match="^betas_deg"):
        pitch_hub_shadow_study(betas_deg=(0.0,))
    with pytest.raises(DualdomeInputError, match="^n_attitudes"):
        pitch_hub_shadow_study(n_attitudes=0)
