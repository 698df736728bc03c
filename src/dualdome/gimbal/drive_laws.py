"""Drive laws of the redundant fourth (alpha) axis, paper Section 8.1, Eqs. (2)-(4).

Every law commands ``alpha_dot = f(theta) * sgn(sin theta * sin phi)`` (rad/s).

Direction. In this package's convention (passive matrices, Eq. 1,
``C = [psi]_z [theta]_y [phi]_x [beta]_y [alpha]_x``) the pitch-gimbal angle at fixed
attitude moves with alpha as ``d theta / d alpha = -sin(beta) sin(phi)`` (derived in
``docs/conventions.md``). So ``theta_dot = -f sin(beta) |sin phi| sgn(sin theta)``: the
sign factor ``sgn(sin theta sin phi)`` always drives |theta| down. The paper writes
``sgn(-sin theta sin phi)`` in its own angle senses; the physics is the same.

Magnitudes ``f(theta)`` (``gain`` K in rad/s, ``cone`` in rad, default 60 deg = 90 deg - beta):

* ``Eq2``:            ``f = K |sin theta|`` (limit-cycles about a nonzero minimum of |theta|)
* ``Eq2Constrained``: Eq. (2), but alpha_dot = 0 where K sin theta cannot be driven to zero
  (the attitude's reachable minimum of |theta| is above zero) unless |theta| is still
  outside the cone: the paper's "minimize theta to two different levels, one at 0 deg and
  the other at 60 deg" (Sec. 8.1)
* ``Eq3``:            ``f = K H``, H = 1 if |theta| >= cone else 0 (a step at the cone edge)
* ``Eq4``:            ``f = H K sin(|theta| - cone)`` (continuous at the cone edge)
* ``Frozen``:         ``f = 0``: a three-gimbal system, for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from ..errors import DualdomeInputError, require_in_range, require_positive
from ..paper_tables import DRIVE_CONE
from .kinematics import min_theta_nb

LAW_FROZEN = 0
LAW_EQ2 = 2
LAW_EQ2_CONSTRAINED = 5
LAW_EQ3 = 3
LAW_EQ4 = 4

# theta_min below this counts as "theta can be driven to zero" for the constrained Eq. (2).
REACHABLE_ZERO = 1e-9

# |sin phi| at or below this is taken as sin phi = 0 by the direction (the tie-break): phi
# comes out of an Euler resolution of C whose rounding is ~1e-15 rad, so below this the
# sign of sin phi says nothing.
TIEBREAK_SIN_PHI = 1e-12


@njit(cache=True)
def direction_tiebreak_nb(theta: float, phi: float) -> bool:
    """True where :func:`drive_direction_nb` takes its sign from the tie-break, not from sin phi:
    sin theta != 0 and ``|sin phi| <= TIEBREAK_SIN_PHI``. (The law "decides" by the tie-break
    on a frame where this holds and the commanded alpha rate is nonzero.)"""
    return math.sin(theta) != 0.0 and abs(math.sin(phi)) <= TIEBREAK_SIN_PHI


@njit(cache=True)
def count_tiebreaks_nb(angles, alpha_rate) -> int:
    """Samples of a history on which the law's direction came from the tie-break: a nonzero
    commanded ``alpha_rate`` (rad/s, (N,)) with :func:`direction_tiebreak_nb` true at the
    angles ``(alpha, phi, theta, psi)`` (rad, (N, 4))."""
    n = 0
    for k in range(alpha_rate.shape[0]):
        if alpha_rate[k] != 0.0 and direction_tiebreak_nb(angles[k, 2], angles[k, 1]):
            n += 1
    return n


@njit(cache=True)
def drive_direction_nb(theta: float, phi: float) -> float:
    """``sgn(sin theta sin phi)``: the alpha direction that lowers |theta|.

    0 when theta = 0. When sin(phi) is exactly 0 with theta != 0, the present alpha is an
    extremum of |theta| over alpha: at the maximum (phi = 0) either direction lowers |theta|
    and a zero would leave the law stuck on that unstable equilibrium (a pure pitch from
    alpha = 0 does that), so sin(phi) = 0 is taken as +0 there: direction sgn(sin theta).
    """
    st = math.sin(theta)
    if not (math.isfinite(st) and math.isfinite(phi)):
        return math.nan          # a non-finite angle has no direction (never a finite +-1)
    if st == 0.0:
        return 0.0
    x = st if direction_tiebreak_nb(theta, phi) else st * math.sin(phi)
    return 1.0 if x > 0.0 else -1.0


@njit(cache=True)
def drive_magnitude_nb(law: int, gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f(theta)`` of law ``law`` (rad/s); ``theta_min``: the attitude's reachable min |theta| (rad)."""
    a = abs(theta)
    if not math.isfinite(a):
        return math.nan          # the comparisons below would return a finite 0 for NaN
    if law == LAW_EQ2:
        return gain * abs(math.sin(theta))
    if law == LAW_EQ2_CONSTRAINED:
        if theta_min <= REACHABLE_ZERO or a > cone:
            return gain * abs(math.sin(theta))
        return 0.0
    if law == LAW_EQ3:
        return gain if a >= cone else 0.0
    if law == LAW_EQ4:
        return gain * math.sin(a - cone) if a >= cone else 0.0
    return 0.0


@njit(cache=True)
def alpha_rate_nb(law: int, gain: float, cone: float, theta: float, phi: float,
                  theta_min: float) -> float:
    """Commanded fourth-axis rate ``alpha_dot`` (rad/s) of law ``law`` at gimbal angles theta, phi (rad)."""
    return drive_magnitude_nb(law, gain, cone, theta, theta_min) * drive_direction_nb(theta, phi)


@njit(cache=True)
def alpha_rate_for_attitude_nb(law: int, gain: float, cone: float, c, beta: float,
                               theta: float, phi: float) -> float:
    """``alpha_dot`` (rad/s) at attitude C (mount -> transparency) and gimbal angles theta, phi (rad).

    Only the constrained Eq. (2) needs the attitude (its reachable minimum of |theta|).
    """
    theta_min = min_theta_nb(c, beta)[0] if law == LAW_EQ2_CONSTRAINED else 0.0
    return alpha_rate_nb(law, gain, cone, theta, phi, theta_min)


@dataclass(frozen=True)
class DriveLaw:
    """A fourth-axis drive law: its code, gain K (rad/s) and cone angle (rad)."""

    gain: float = 1.0
    cone: float = DRIVE_CONE
    code: int = LAW_FROZEN
    name: str = "frozen"

    def __post_init__(self):
        # Stored as floats so the numba kernels see one signature whatever the caller passed.
        object.__setattr__(self, "gain", require_positive("gain", self.gain, allow_zero=True))
        object.__setattr__(self, "cone", require_in_range("cone", self.cone, 0.0, 0.5 * math.pi, lo_open=True))

    def __call__(self, theta: float, phi: float, theta_min: float = 0.0) -> float:
        """``alpha_dot`` (rad/s) for gimbal angles theta, phi (rad) and reachable min |theta| (rad)."""
        return alpha_rate_nb(self.code, self.gain, self.cone, float(theta), float(phi), float(theta_min))


def Frozen(gain: float = 0.0, cone: float = DRIVE_CONE) -> DriveLaw:
    """alpha held: the three-gimbal system the fourth axis improves on."""
    return DriveLaw(gain, cone, LAW_FROZEN, "frozen")


def Eq2(gain: float, cone: float = DRIVE_CONE) -> DriveLaw:
    """Eq. (2): ``f = K |sin theta|``."""
    return DriveLaw(gain, cone, LAW_EQ2, "eq2")


def Eq2Constrained(gain: float, cone: float = DRIVE_CONE) -> DriveLaw:
    """Section 8.1's first fix: Eq. (2) with alpha_dot = 0 where sin theta cannot reach zero."""
    return DriveLaw(gain, cone, LAW_EQ2_CONSTRAINED, "eq2c")


def Eq3(gain: float, cone: float = DRIVE_CONE) -> DriveLaw:
    """Eq. (3): ``f = K H(|theta| - cone)``, a step at the cone."""
    return DriveLaw(gain, cone, LAW_EQ3, "eq3")


def Eq4(gain: float, cone: float = DRIVE_CONE) -> DriveLaw:
    """Eq. (4): ``f = H K sin(|theta| - cone)``."""
    return DriveLaw(gain, cone, LAW_EQ4, "eq4")


LAWS = {"frozen": Frozen, "eq2": Eq2, "eq2c": Eq2Constrained, "eq3": Eq3, "eq4": Eq4}


def make_law(name: str, gain: float, cone: float = DRIVE_CONE) -> DriveLaw:
    """Law by name (``frozen``, ``eq2``, ``eq2c``, ``eq3``, ``eq4``)."""
    try:
        factory = LAWS[name.lower()]
    except (KeyError, AttributeError):
        raise DualdomeInputError(f"law: unknown drive law {name!r}; choose one of {', '.join(LAWS)}") from None
    return factory(gain, cone)
