"""Eq. (3): ``f = K H(|theta| - cone)``, a step at the cone edge."""

from numba import njit

from ._spec import CONE, GAIN, LawSpec


@njit(cache=True)
def magnitude_nb(gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f = K`` (rad/s) for |theta| >= cone, else 0: ``gain`` K (rad/s), ``cone`` half-angle
    (rad), pitch-gimbal angle ``theta`` (rad); ``theta_min`` (rad) is not used."""
    return gain if abs(theta) >= cone else 0.0


LAW = LawSpec(name="eq3", equation="Eq. (3)", formula="f = K H(|theta| - cone)", doc=__doc__.splitlines()[0],
              parameters=(GAIN, CONE), magnitude_nb=magnitude_nb)
