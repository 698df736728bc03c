"""The fourth-axis drive laws, one module per law (each defines ``LAW``, a :class:`LawSpec`).

To add a law: a module here with its numba magnitude kernel and ``LAW = LawSpec(...)``,
and a test. :mod:`dualdome.gimbal.drive_laws` finds it (every module of this package whose
name does not start with ``_``) and gives it a code in the kernels' dispatch.
"""

from __future__ import annotations

import importlib
import pkgutil

from ._spec import CONE, GAIN, LawParameter, LawSpec

# The paper's order first (Eqs. 2-4, then the frozen comparison); a law added later follows.
_ORDER = ("eq2", "eq2c", "eq3", "eq4", "frozen")


def discover() -> tuple[LawSpec, ...]:
    """Every law of this package, in ``_ORDER`` then by module name."""
    names = [m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")]
    names.sort(key=lambda n: (_ORDER.index(n) if n in _ORDER else len(_ORDER), n))
    specs = []
    for name in names:
        spec = importlib.import_module(f"{__name__}.{name}").LAW
        if spec.name != name:
            raise RuntimeError(f"drive law module {name!r} defines a LAW named {spec.name!r}")
        specs.append(spec)
    return tuple(specs)


__all__ = ["CONE", "GAIN", "LawParameter", "LawSpec", "discover"]
