"""Why the spiral profiles never move the fourth gimbal (issue 9; docs/dynamics.md).

With alpha at rest (alpha = 0, where every run starts) the pitch-gimbal angle is fixed by
the aircraft's pitch theta_a and bank phi_a alone (the heading is the yaw gimbal's):

    sin(theta) = -(sin theta_a cos beta + cos theta_a cos phi_a sin beta)

i.e. minus the sine of the elevation of the roll-gimbal axis, the body axis beta above the
nose. Eqs. (3) and (4) start alpha only when |theta| reaches 90 deg - beta = 60 deg. An upright
(|phi_a| <= 90 deg) descending (theta_a <= 0) attitude gives |sin theta| <= cos beta |sin theta_a|
+ 0 < cos beta unless theta_a = -90 deg: no spiral short of a vertical dive leaves the cone,
and a steeper descending spiral does not change that. The closed form is derived by hand
(the third row of C [beta]_y^-1); the truth it is checked against is the package's own
Euler resolution of Eq. (1).
"""

import math

import numpy as np
import pytest

from dualdome.frames import dcm_from_euler321, quat_from_dcm
from dualdome.gimbal.kinematics import OffsetFourGimbal
from dualdome.studies.maneuver_errors import roll_axis_elevation
from dualdome.studies.maneuvers import load_profile

BETA = math.radians(30.0)
CONE = 0.5 * math.pi - BETA
rng = np.random.default_rng(9)


def closed_form_sin_theta(pitch, bank, beta=BETA):
    return -(math.sin(pitch) * math.cos(beta) + math.cos(pitch) * math.cos(bank) * math.sin(beta))


def test_theta_at_rest_depends_on_pitch_and_bank_only():
    g = OffsetFourGimbal(BETA)
    for _ in range(400):
        bank, heading = rng.uniform(-math.pi, math.pi, 2)
        pitch = rng.uniform(-0.5 * math.pi, 0.5 * math.pi)
        c = dcm_from_euler321(bank, pitch, heading).T       # transparency (NED) from mount (body)
        theta = g.inner_angles(c, 0.0)[1]
        assert math.sin(theta) == pytest.approx(closed_form_sin_theta(pitch, bank), abs=1e-12)
        # the same through the roll-axis elevation the study reports
        q = quat_from_dcm(dcm_from_euler321(bank, pitch, heading))
        assert math.sin(theta) == pytest.approx(-math.sin(roll_axis_elevation(q)[0]), abs=1e-12)


def test_no_upright_descending_attitude_leaves_the_cone():
    g = OffsetFourGimbal(BETA)
    worst = 0.0
    for pitch_deg in np.arange(-89.0, 0.01, 1.0):
        for bank_deg in np.arange(-90.0, 90.01, 2.5):
            c = dcm_from_euler321(math.radians(bank_deg), math.radians(pitch_deg), 0.3).T
            worst = max(worst, abs(g.inner_angles(c, 0.0)[1]))
    # the bound: |theta| <= asin(cos beta |sin theta_a|), 59.96 deg at theta_a = -89 deg
    assert worst < CONE
    assert math.degrees(worst) > 59.0        # and a nearly vertical dive does come close


def test_shipped_spirals_stay_well_inside_the_cone():
    for name in ("spiral_4g", "spiral_8g"):
        rec = load_profile(name)
        elevation = np.abs(roll_axis_elevation(rec.quat_body_from_ned, BETA))
        bank = np.abs(rec.euler[:, 0])
        print(f"\n{name}: peak |roll-axis elevation| {math.degrees(elevation.max()):.1f} deg "
              f"(cone {math.degrees(CONE):.0f}), peak |bank| {math.degrees(bank.max()):.1f} deg")
        # Nearly upright all the way round (the bank overshoots 90 deg by ~1 deg at roll-in) and
        # descending at ~-15 deg: the roll axis rises no higher than in level flight (beta = 30 deg)
        # and sinks no lower than about -15 deg, 30 deg inside the 60 deg cone.
        assert bank.max() < math.radians(95.0)
        assert elevation.max() < CONE - math.radians(25.0)
