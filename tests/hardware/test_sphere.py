"""The projection sphere: screen points, field of view, degrees <-> inches (paper Sec. 2.1, 8.4)."""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.facility.sphere import Sphere, azimuth_elevation_nb, direction_from_azimuth_elevation_nb
from dualdome.units import DEG, FOOT


@pytest.fixture(scope="module")
def sphere():
    return Sphere.from_data()


def test_one_degree_is_about_four_inches(sphere):
    # Paper Sec. 8.4: "One degree of angular separation corresponds to 4 in." on a 40-ft sphere;
    # exactly the circumference 2 pi 240 in over 360 deg.
    assert sphere.inches_per_degree == pytest.approx(2 * math.pi * 240.0 / 360.0, rel=1e-12)
    assert 3.5 < sphere.inches_per_degree < 4.5
    assert sphere.inches_to_degrees(sphere.degrees_to_inches(1.7)) == pytest.approx(1.7)


def test_screen_point_from_centre_is_radius_times_direction(sphere):
    d = np.array([0.3, -0.4, 0.5])
    p = sphere.screen_point(d)
    assert np.allclose(p, sphere.radius * d / np.linalg.norm(d), atol=1e-12)


def test_screen_point_from_displaced_eye_round_trip(sphere):
    rng = np.random.default_rng(3)
    for _ in range(200):
        eye = rng.uniform(-1, 1, 3) * FOOT
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        p = sphere.screen_point(d, eye=eye)
        assert np.linalg.norm(p) == pytest.approx(sphere.radius, rel=1e-13)
        assert np.allclose(sphere.direction_to(p, eye=eye), d, atol=1e-12)


def test_field_of_view_region(sphere):
    def inside(az_deg, el_deg):
        return sphere.in_field_of_view(direction_from_azimuth_elevation_nb(az_deg * DEG, el_deg * DEG))

    assert inside(0, 0) and inside(169, 0) and inside(-169, 10) and inside(90, -59)
    assert not inside(171, 0) and not inside(180, 30) and not inside(0, -61)
    assert sphere.in_field_of_view([0, 0, -1])        # directly overhead
    assert not sphere.in_field_of_view([0, 0, 1])     # straight down


def test_field_of_view_grid_is_inside_and_equal_area(sphere):
    grid = sphere.field_of_view_grid(40, 40)
    assert all(sphere.in_field_of_view(d) for d in grid[::17])
    # Uniform in sin(el) from sin(-60) to 1: the mean of sin(el) is the midpoint.
    sin_el = -grid[:, 2]
    assert sin_el.mean() == pytest.approx(0.5 * (1 + math.sin(-60 * DEG)), abs=1e-12)
    az = np.array([azimuth_elevation_nb(d)[0] for d in grid])
    assert np.abs(az).max() <= 170 * DEG


def test_bad_input_names_the_field(sphere):
    with pytest.raises(DualdomeInputError, match="^direction"):
        sphere.screen_point([0, 0, 0])
    with pytest.raises(DualdomeInputError, match="^direction"):
        sphere.in_field_of_view([np.nan, 0, 1])
    with pytest.raises(DualdomeInputError, match="^eye"):
        sphere.screen_point([1, 0, 0], eye=[25 * FOOT, 0, 0])
    with pytest.raises(DualdomeInputError, match="^radius"):
        Sphere(radius=-1.0)
