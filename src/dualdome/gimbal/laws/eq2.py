"""Eq. (2): ``f = K |sin theta|``; limit-cycles about a nonzero minimum of |theta| (Sec. 8.1)."""

import math

from numba import njit

from ._spec import GAIN, LawSpec


@njit(cache=True)
def magnitude_nb(gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f = K |sin theta|`` (rad/s): ``gain`` K (rad/s), pitch-gimbal angle ``theta`` (rad); the
    ``cone`` (rad) and ``theta_min`` (rad) are not used."""
    return gain * abs(math.sin(theta))


LAW = LawSpec(name="eq2", equation="Eq. (2)", formula="f = K |sin theta|", doc=__doc__.splitlines()[0],
              parameters=(GAIN,), magnitude_nb=magnitude_nb)
