"""alpha held: the three-gimbal system the fourth axis improves on (for comparison)."""

from numba import njit

from ._spec import LawSpec


@njit(cache=True)
def magnitude_nb(gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f = 0`` (rad/s) whatever the ``gain`` (rad/s), ``cone`` (rad), ``theta`` (rad) and
    ``theta_min`` (rad)."""
    return 0.0


LAW = LawSpec(name="frozen", equation="", formula="f = 0", doc=__doc__.splitlines()[0], parameters=(),
              magnitude_nb=magnitude_nb)
