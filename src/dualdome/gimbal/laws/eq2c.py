"""Eq. (2) constrained: alpha_dot = 0 where K sin theta cannot be driven to zero (Sec. 8.1's first fix).

Where the attitude's reachable minimum of |theta| is above zero, Eq. (2) is switched off
unless |theta| is still outside the cone: the paper's "minimize theta to two different
levels, one at 0 deg and the other at 60 deg" (Sec. 8.1).
"""

import math

from numba import njit

from ._spec import CONE, GAIN, LawSpec

# theta_min below this counts as "theta can be driven to zero".
REACHABLE_ZERO = 1e-9


@njit(cache=True)
def magnitude_nb(gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f = K |sin theta|`` (rad/s) where |theta| can reach 0 or is outside the cone, else 0:
    ``gain`` K (rad/s), ``cone`` half-angle (rad), pitch-gimbal angle ``theta`` (rad), the
    attitude's reachable minimum of |theta| ``theta_min`` (rad)."""
    if theta_min <= REACHABLE_ZERO or abs(theta) > cone:
        return gain * abs(math.sin(theta))
    return 0.0


LAW = LawSpec(name="eq2c", equation="Eq. (2), constrained (Sec. 8.1)",
              formula="f = K |sin theta| if min|theta| = 0 or |theta| > cone, else 0",
              doc=__doc__.splitlines()[0], parameters=(GAIN, CONE), magnitude_nb=magnitude_nb,
              needs_reachable_min=True)
