"""The two readings of Sec. 2.3's "mounted at a 25 deg inclination to the sphere horizontal"
(docs/projection.md): the one used puts both mirror singular points outside the normal field
of view; the other cannot, whatever the lean's azimuth.

Independent truth: the singular points are where the line through the mirror centre along the
azimuth axis meets the screen, solved here as a quadratic (not with the module's ray code),
and the field of view is the paper's (Sec. 2.1: 340 deg horizontal, here |az| <= 170 deg, and
from overhead to 60 deg below the horizon).
"""

import math

import numpy as np
import pytest

from dualdome.facility.projectors import TargetProjectorGeometry
from dualdome.units import DEG


def axis(tilt_from_vertical, lean_azimuth):
    """Unit azimuth axis leaning ``tilt_from_vertical`` from up toward ``lean_azimuth`` (sphere axes)."""
    return np.array([math.sin(tilt_from_vertical) * math.cos(lean_azimuth),
                     math.sin(tilt_from_vertical) * math.sin(lean_azimuth), -math.cos(tilt_from_vertical)])


def screen_hits(m, a, radius):
    """The two points m + t a on |x| = R (t > 0 and t < 0), as unit directions from the eye."""
    b, c = m @ a, m @ m - radius * radius
    out = []
    for t in (-b + math.sqrt(b * b - c), -b - math.sqrt(b * b - c)):
        p = m + t * a
        out.append(p / np.linalg.norm(p))
    return out


def in_view(u):
    return abs(math.atan2(u[1], u[0])) <= 170 * DEG and math.asin(-u[2]) >= -60 * DEG


def test_reading_used_keeps_both_singular_points_out_of_view_and_matches_the_module():
    g = TargetProjectorGeometry.from_data()
    a = axis(25 * DEG, 180 * DEG)
    np.testing.assert_allclose(g.axis, a, atol=1e-12)
    hits = screen_hits(g.mirror_centre, a, g.screen_radius)
    pts = g.discontinuity_points()
    for h, p in zip(hits, pts):
        np.testing.assert_allclose(h, p / np.linalg.norm(p), atol=1e-12)
    assert not any(in_view(h) for h in hits)


def test_other_reading_puts_a_singular_point_in_view_for_every_lean():
    g = TargetProjectorGeometry.from_data()
    for lean in np.arange(0.0, 360.0, 5.0) * DEG:
        hits = screen_hits(g.mirror_centre, axis(65 * DEG, lean), g.screen_radius)   # 25 deg above horizontal
        assert any(in_view(h) for h in hits), f"lean azimuth {lean / DEG:g} deg"
    # the rearward lean of the data file: the beam-into-lens point straight ahead, 30.6 deg down
    lower = screen_hits(g.mirror_centre, axis(65 * DEG, math.pi), g.screen_radius)[1]
    assert abs(math.atan2(lower[1], lower[0])) < 1e-9
    assert math.degrees(math.asin(-lower[2])) == pytest.approx(-30.6, abs=0.05)

