"""What a fourth-axis drive law is: a named record of its equation, parameters and numba kernel.

A law module of this package (one file per law) defines ``LAW = LawSpec(...)``;
:mod:`dualdome.gimbal.drive_laws` finds every such module and builds the dispatch the
numba frame kernels call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a drive law: its name (as :class:`~dualdome.gimbal.drive_laws.DriveLaw`
    holds it), unit, meaning and where its default comes from."""

    name: str
    unit: str
    doc: str
    default: str


GAIN = LawParameter("gain", "rad/s", "K, the law's rate scale",
                    "drive_gain_per_s of data/station_defaults.toml")
CONE = LawParameter("cone", "rad", "the cone half-angle about the lock axis the law clears",
                    "90 deg - beta (dualdome.paper_tables.DRIVE_CONE at the paper's beta = 30 deg)")


@dataclass(frozen=True)
class LawSpec:
    """A fourth-axis drive law, ``alpha_dot = f(theta) * sgn(sin theta sin phi)``.

    Attributes
    ----------
    name : str
        The name scenarios and the CLI use (``"eq4"``).
    equation : str
        Where the paper gives it (``"Eq. (4)"``), or ``""`` for a law of dualdome's own.
    formula : str
        ``f(theta)`` written out.
    doc : str
        One line: what the law does.
    parameters : tuple of LawParameter
        The parameters its magnitude depends on.
    magnitude_nb : numba function ``(gain, cone, theta, theta_min) -> f`` (rad/s)
        ``gain`` K (rad/s), ``cone`` (rad), pitch-gimbal angle ``theta`` (rad, finite: the
        dispatch returns NaN for a non-finite one first), ``theta_min`` the attitude's
        reachable minimum of |theta| (rad; 0.0 unless ``needs_reachable_min``).
    needs_reachable_min : bool
        True if the magnitude depends on ``theta_min`` (it costs a search over alpha).
    """

    name: str
    equation: str
    formula: str
    doc: str
    parameters: tuple[LawParameter, ...]
    magnitude_nb: Callable[[float, float, float, float], float]
    needs_reachable_min: bool = False
