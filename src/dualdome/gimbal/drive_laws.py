"""Drive laws of the redundant fourth (alpha) axis, paper Section 8.1, Eqs. (2)-(4): the registry.

Every law commands ``alpha_dot = f(theta) * sgn(sin theta * sin phi)`` (rad/s). The
direction is common to all and lives here; each law's magnitude ``f(theta)`` is one module
of :mod:`dualdome.gimbal.laws` (``frozen``, ``eq2``, ``eq2c``, ``eq3``, ``eq4``: the paper's
equations there), found at import and listed in :data:`LAWS`.

Direction. In this package's convention (passive matrices, Eq. 1,
``C = [psi]_z [theta]_y [phi]_x [beta]_y [alpha]_x``) the pitch-gimbal angle at fixed
attitude moves with alpha as ``d theta / d alpha = -sin(beta) sin(phi)`` (derived in
``docs/conventions.md``). So ``theta_dot = -f sin(beta) |sin phi| sgn(sin theta)``: the
sign factor ``sgn(sin theta sin phi)`` always drives |theta| down. The paper writes
``sgn(-sin theta sin phi)`` in its own angle senses; the physics is the same.

Dispatch. The numba frame kernels (``sim.station.interface_frame_nb``) call
:func:`alpha_rate_for_attitude_nb` with the law as an integer ``code`` (its place in
:data:`LAWS`), so that a station's law rides in its float parameter array and the kernels
keep one signature whatever the law. The dispatch is built once, at import, as a chain of
small closures, one per law (``if law == code: return kernel(...)``, else the next link).
Why this and not the law's njit function as a first-class argument of the kernels (both
were tried): the function cannot ride in the station's parameter array, so every kernel
between the station and the law would change signature and numba would compile the frame
kernels once per law; numba's first-class function types (a tuple of kernels unrolled with
``literal_unroll``) work and cache but are "experimental" (a warning at every cold
compile). The closures are ordinary cached njit functions: numba keys a closure's cache on
the values it captures, so a new or reordered law gets new code; the default run's log is
bit-identical to the integer-coded version it replaced and its cold start no slower
(docs/performance.md has no separate figure: one call a frame and station). A code no law
has gives NaN, never a silent zero (the run then stops naming the channel). Like every
numba cache, a kernel of another module that calls this dispatch keeps its cached copy
until its own file changes: clear the cache after adding a law.

The gain K: the default is the station's (``drive_gain_per_s`` of
``data/station_defaults.toml``, chosen by the drive-sizing study there), used by
:func:`make_law` when no gain is given, by the ``gimbal`` command and by the station.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from ..data_files import station_defaults_file
from ..errors import DualdomeInputError, require_in_range, require_positive
from ..paper_tables import DRIVE_CONE
from .kinematics import min_theta_pair_nb
from .laws import GAIN, LawSpec, discover

# |sin phi| at or below this is taken as sin phi = 0 by the direction (the tie-break): phi
# comes out of an Euler resolution of C whose rounding is ~1e-15 rad, so below this the
# sign of sin phi says nothing.
TIEBREAK_SIN_PHI = 1e-12


@njit(cache=True)
def direction_tiebreak_nb(theta: float, phi: float) -> bool:
    """True where :func:`drive_direction_nb` takes its sign from the tie-break, not from sin phi:
    sin theta != 0 and ``|sin phi| <= TIEBREAK_SIN_PHI``. (The law "decides" by the tie-break
    on a frame where this holds and the commanded alpha rate is nonzero.)

    Parameters
    ----------
    theta, phi : float
        Pitch- and roll-gimbal angles of Eq. (1), rad.
    """
    return math.sin(theta) != 0.0 and abs(math.sin(phi)) <= TIEBREAK_SIN_PHI


@njit(cache=True)
def count_tiebreaks_nb(angles, alpha_rate) -> int:
    """Samples of a history on which the law's direction came from the tie-break: a nonzero
    commanded ``alpha_rate`` (rad/s, (N,)) with :func:`direction_tiebreak_nb` true at the
    ``angles`` ``(alpha, phi, theta, psi)`` of each sample, rad, shape (N, 4)."""
    n = 0
    for k in range(alpha_rate.shape[0]):
        if alpha_rate[k] != 0.0 and direction_tiebreak_nb(angles[k, 2], angles[k, 1]):
            n += 1
    return n


@njit(cache=True)
def drive_direction_nb(theta: float, phi: float) -> float:
    """``sgn(sin theta sin phi)``: the alpha direction that lowers |theta|, at the pitch- and
    roll-gimbal angles ``theta`` and ``phi`` (rad, Eq. 1); +1, -1, 0 or NaN (dimensionless).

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



# --------------------------------------------------------------------------- the registry and its dispatch

LAWS: dict[str, LawSpec] = {spec.name: spec for spec in discover()}
LAW_CODES: dict[str, int] = {name: code for code, name in enumerate(LAWS)}


@njit(cache=True)
def _no_law_magnitude_nb(law: int, gain: float, cone: float, theta: float, theta_min: float) -> float:
    return math.nan           # no law has this code


@njit(cache=True)
def _no_law_needs_min_nb(law: int) -> bool:
    return False


def _link(code: int, spec: LawSpec, rest_magnitude, rest_needs_min):
    """One link of the dispatch chain: law ``code`` here, every other code passed on."""
    kernel, needs_min = spec.magnitude_nb, spec.needs_reachable_min

    @njit(cache=True)
    def magnitude_link_nb(law, gain, cone, theta, theta_min):
        if law == code:
            return kernel(gain, cone, theta, theta_min)
        return rest_magnitude(law, gain, cone, theta, theta_min)

    @njit(cache=True)
    def needs_min_link_nb(law):
        if law == code:
            return needs_min
        return rest_needs_min(law)

    return magnitude_link_nb, needs_min_link_nb


def _build_dispatch():
    magnitude, needs_min = _no_law_magnitude_nb, _no_law_needs_min_nb
    for name, code in reversed(LAW_CODES.items()):     # the first law is the first test
        magnitude, needs_min = _link(code, LAWS[name], magnitude, needs_min)
    return magnitude, needs_min


_magnitude_dispatch_nb, _needs_reachable_min_nb = _build_dispatch()


@njit(cache=True)
def drive_magnitude_nb(law: int, gain: float, cone: float, theta: float, theta_min: float) -> float:
    """``f(theta)`` of the law coded ``law`` (rad/s); NaN for a code no law has.

    Parameters
    ----------
    law : int
        The law's code: its index in :data:`LAWS` (:data:`LAW_CODES`).
    gain : float
        The law's gain K, rad/s.
    cone : float
        The law's cone angle, rad (used by the laws with a cone, Eq. 3).
    theta : float
        Pitch-gimbal angle, rad.
    theta_min : float
        The attitude's reachable minimum of |theta| over alpha, rad (0 for a law that does not need it).
    """
    if not math.isfinite(theta):
        return math.nan          # a law's comparisons would return a finite 0 for NaN
    return _magnitude_dispatch_nb(law, gain, cone, theta, theta_min)


@njit(cache=True)
def alpha_rate_nb(law: int, gain: float, cone: float, theta: float, phi: float,
                  theta_min: float) -> float:
    """Commanded fourth-axis rate ``alpha_dot`` (rad/s) of law ``law`` at gimbal angles theta, phi (rad):
    :func:`drive_magnitude_nb` times :func:`drive_direction_nb`.

    Parameters
    ----------
    law : int
        The law's code: its index in :data:`LAWS` (:data:`LAW_CODES`).
    gain : float
        The law's gain K, rad/s.
    cone : float
        The law's cone angle, rad.
    theta, phi : float
        Pitch- and roll-gimbal angles of Eq. (1), rad.
    theta_min : float
        The attitude's reachable minimum of |theta| over alpha, rad.
    """
    return drive_magnitude_nb(law, gain, cone, theta, theta_min) * drive_direction_nb(theta, phi)


@njit(cache=True)
def alpha_rate_for_attitude_nb(law: int, gain: float, cone: float, c, beta: float,
                               theta: float, phi: float) -> float:
    """``alpha_dot`` (rad/s) at attitude C (mount -> transparency) and gimbal angles theta, phi (rad).

    The attitude's reachable minimum of |theta| is searched only for a law that needs it.

    Parameters
    ----------
    law : int
        The law's code: its index in :data:`LAWS` (:data:`LAW_CODES`).
    gain : float
        The law's gain K, rad/s.
    cone : float
        The law's cone angle, rad.
    c : ndarray
        The attitude C of Eq. (1), the DCM transparency from mount, shape (3, 3).
    beta : float
        Fixed offset of the roll axis from the fourth (alpha) axis (the paper's beta, Eq. 1), rad.
    theta, phi : float
        Pitch- and roll-gimbal angles of Eq. (1), rad.
    """
    theta_min = min_theta_pair_nb(c, beta)[0] if _needs_reachable_min_nb(law) else 0.0
    return alpha_rate_nb(law, gain, cone, theta, phi, theta_min)


# --------------------------------------------------------------------------- the checked class


def default_gain() -> float:
    """The default drive-law gain K, rad/s (``drive_gain_per_s`` of ``data/station_defaults.toml``)."""
    return float(station_defaults_file().drive_gain_per_s)


def default_law_name() -> str:
    """The default drive law (``drive_law`` of ``data/station_defaults.toml``)."""
    return station_defaults_file().drive_law


@dataclass(frozen=True)
class DriveLaw:
    """A fourth-axis drive law with its parameters; calling it gives ``alpha_dot`` (rad/s).

    Attributes
    ----------
    gain : float
        The law's gain K, rad/s (0 for a law without a gain, ``frozen``).
    cone : float
        The law's cone angle, rad, in (0, pi/2]; the paper's value by default.
    code : int
        The law's code: its index in :data:`LAWS` (:data:`LAW_CODES`), what the numba kernels take.
    name : str
        The law's name, a key of :data:`LAWS`.
    """

    gain: float
    cone: float = DRIVE_CONE
    code: int = LAW_CODES["frozen"]
    name: str = "frozen"

    def __post_init__(self):
        # Stored as floats so the numba kernels see one signature whatever the caller passed.
        object.__setattr__(self, "gain", require_positive("gain", self.gain, allow_zero=True))
        object.__setattr__(self, "cone", require_in_range("cone", self.cone, 0.0, 0.5 * math.pi, lo_open=True))

    @property
    def spec(self) -> LawSpec:
        """The law's record: equation, formula, parameters, kernel."""
        return LAWS[self.name]

    def __call__(self, theta: float, phi: float, theta_min: float = 0.0) -> float:
        """``alpha_dot`` (rad/s) for gimbal angles theta, phi (rad) and reachable min |theta| (rad)."""
        return alpha_rate_nb(self.code, self.gain, self.cone, float(theta), float(phi), float(theta_min))


def make_law(name: str, gain: float | None = None, cone: float = DRIVE_CONE) -> DriveLaw:
    """The law named ``name`` (a key of :data:`LAWS`) with gain K (rad/s) and cone (rad).

    Parameters
    ----------
    name : str
        The law's name, a key of :data:`LAWS` (any case).
    gain : float or None
        The law's gain K, rad/s. None: :func:`default_gain` for a law with a gain, 0 for one
        without (``frozen``).
    cone : float
        The law's cone angle, rad.
    """
    key = name.lower() if isinstance(name, str) else None
    if key not in LAWS:
        raise DualdomeInputError(f"law: unknown drive law {name!r}; choose one of {', '.join(LAWS)}")
    if gain is None:
        gain = default_gain() if GAIN in LAWS[key].parameters else 0.0
    return DriveLaw(gain, cone, LAW_CODES[key], key)


def _factory(name: str):
    def factory(gain: float | None = None, cone: float = DRIVE_CONE) -> DriveLaw:
        return make_law(name, gain, cone)

    factory.__name__ = factory.__qualname__ = name
    factory.__doc__ = (f"{LAWS[name].equation or name}: {LAWS[name].formula}; ``gain`` K, rad/s "
                       f"(None: the default K); ``cone`` the cone angle, rad.")
    return factory


# The paper's names, for code that builds a law directly.
Frozen, Eq2, Eq2Constrained, Eq3, Eq4 = (_factory(n) for n in ("frozen", "eq2", "eq2c", "eq3", "eq4"))
