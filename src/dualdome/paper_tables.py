"""The paper's Tables 1 and 2, once, in SI units (rad, s, m, g).

Source: "Design of a Dual Wide-Angle Visual Cue Simulator", NASA Langley (``shared/paper``):
Table 1 "Maximum vehicle performance" and Table 2 "Aircraft body rates used in constant
rate test cases, rad/sec".
"""

from __future__ import annotations

import math

from .units import FOOT

# The sky-Earth projector's offset four-gimbal (Sec. 1: "the fourth axis is offset at 30°";
# Sec. 8: "the choice of beta = 30° was made on the basis of minimizing the optical shadows"),
# and the cone the drive laws keep the middle gimbal in (Sec. 8.1: "within a 60° cone"),
# 90° - beta. Everything that defaults to the paper's gimbal takes these.
OFFSET_BETA = math.radians(30.0)        # rad
DRIVE_CONE = math.radians(60.0)        # rad: 90 deg - beta, written as the paper's 60 deg (the same
                                       #   number to the last bit as before; 0.5 pi - OFFSET_BETA
                                       #   differs by 2e-16, which moves a start placed on the cone)

# Table 1, as (lower, upper) bounds. Load factors in g; everything else SI.
TABLE1_LIMITS: dict[str, tuple[float, float]] = {
    "p": (-8.0, 8.0),                                   # roll rate, rad/s
    "p_dot": (-10.0, 10.0),                             # roll acceleration, rad/s^2
    "q": (-3.0, 3.0),                                   # pitch rate, rad/s
    "q_dot": (-3.0, 3.0),                               # pitch acceleration, rad/s^2
    "r": (-3.0, 3.0),                                   # yaw rate, rad/s
    "r_dot": (-3.0, 3.0),                               # yaw acceleration, rad/s^2
    "load_factor_normal": (-3.0, 10.0),                 # g (+10 to -3 g)
    "load_factor_lateral": (-3.0, 3.0),                 # g
    "rate_of_climb": (-2000.0 * FOOT, 2000.0 * FOOT),   # individual rate of climb, m/s
    "range": (300.0 * FOOT, 45000.0 * FOOT),            # m
    "range_rate": (-6000.0 * FOOT, 6000.0 * FOOT),      # m/s
    "relative_rate_of_climb": (-3000.0 * FOOT, 3000.0 * FOOT),  # m/s
}

# Table 2, body rates (p, q, r) in rad/s, in the paper's row order, by a name that says what they are.
TABLE2_RATES: dict[str, tuple[float, float, float]] = {
    "pitch3": (0.0, 3.0, 0.0),
    "roll6pitch3": (6.0, 3.0, 0.0),
    "roll4pitch2yaw1": (4.0, 2.0, 1.0),
    "roll8": (8.0, 0.0, 0.0),
}
