"""Eq. (4): ``f = H K sin(|theta| - cone)``, continuous at the cone edge (the paper's final form)."""

import math

from numba import njit

from ._spec import CONE, GAIN, LawSpec


@njit(cache=True)
def magnitude_nb(gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f = K sin(|theta| - cone)`` (rad/s) for |theta| >= cone, else 0: ``gain`` K (rad/s),
    ``cone`` half-angle (rad), pitch-gimbal angle ``theta`` (rad); ``theta_min`` (rad) is not used."""
    a = abs(theta)
    return gain * math.sin(a - cone) if a >= cone else 0.0


LAW = LawSpec(name="eq4", equation="Eq. (4)", formula="f = H(|theta| - cone) K sin(|theta| - cone)",
              doc=__doc__.splitlines()[0], parameters=(GAIN, CONE), magnitude_nb=magnitude_nb)
