"""Every public name of dualdome has a docstring that names each parameter and gives each number its unit.

In the spirit of python-control's ``docstrings_test.py``, with a unit rule added (the conventions: SI
inside, another unit only in a name suffix, docstrings with units and frames). Checked, for every public
module of dualdome (no part of its dotted name starting with ``_``) and every public class, function
and method *defined* in it (``__module__`` is the module: a re-exported import is checked where it is
defined; a numba ``njit`` function through its dispatcher's ``py_func`` and ``__doc__``):

(a) it has a docstring (a module, a class, a function, a method, a property);
(b) every parameter is named in the docstring: as ````name```` anywhere, or as an entry of a numpydoc
    section (``name : type`` or ``a, b : type`` under a ``Parameters``/``Attributes``/... heading).
    ``self``, ``cls`` and ``*args``/``**kwargs`` are not parameters here. A class's parameters are its
    dataclass fields or pydantic model fields (those not starting with ``_``), else its ``__init__``'s;
    they may be named in the class docstring or in ``__init__``'s;
(c) every *numeric* parameter has a unit. Numeric means: its annotation (as written, or pydantic's
    field type) mentions ``float``, ``int``, ``ndarray``/``NDArray``/``ArrayLike``, or schema's
    ``Number``/``Count``, and is not a ``Callable`` (``bool`` is not numeric); or, without an
    annotation, its default is an ``int`` or ``float`` that is not a ``bool``. Its unit is there when
    the name ends in a unit suffix (``range_ft``, ``theta_deg``, ``dt_s``, ``rate_hz``: see
    :data:`UNIT_SUFFIXES`), or when its description (the numpydoc entry with its type line, or the
    clause around each ````name````: :func:`mention_clauses`) names a unit (m, s, rad,
    rad/s, kg m^2, N m, Pa, g, ...: see :data:`UNIT_WORDS`) or says the number is dimensionless
    ("dimensionless", "1" or "-" as the unit, a count, an index, a flag, a ratio, a name, a
    quaternion, a DCM, a unit vector: see :data:`DIMENSIONLESS_WORDS`).

A module may be exempted only by naming it in :data:`NOT_YET_CHECKED` (empty: every module is
checked); the list cannot name a module that does not exist.
Each failure names ``module.qualname`` and the parameter.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil
import re
import sys
import textwrap

import pytest

import dualdome

# Modules exempted from the check: none (every module of dualdome is checked).
NOT_YET_CHECKED = ()

# A name ending in ``_<one of these>`` carries its unit (the last ``_`` part, lower case:
# ``inertia_slug_ft2`` ends in ``ft2``, ``rate_rad_s`` in ``s``).
UNIT_SUFFIXES = frozenset("""
    m km mm cm um ft in nmi m2 m3 ft2 ft3 in2
    s ms us min hz s2 s3 mps fps kt kts knots
    rad deg rad2 deg2 rpm
    kg g lb lbm lbf slug n nm pa psi w v
    pct percent
""".split())

# Unit words and symbols a description may name (whole words; combined ones such as rad/s, kg m^2,
# N m or m s^-1 are found through their parts).
UNIT_WORDS = (
    r"m|km|mm|cm|µm|um|ft|nmi|inch|inches|metres?|meters?|feet|foot"
    r"|s|ms|µs|ns|min|Hz|kHz|MHz|seconds?|hertz"
    r"|rad|mrad|deg|°|arcmin|radians?|degrees?|rpm"
    r"|kg|g|lb|lbm|lbf|slugs?|N|Pa|kPa|psi|W|V|J|newtons?|pascals?|kilograms?"
    r"|kt|kts|knots?|bytes?|percent|%"
)
DIMENSIONLESS_WORDS = (
    r"dimensionless|unitless|non-?dimensional|counts?|index|indices|flag|ratio|fraction|names?"
    r"|labels?|seed|Mach|number of|per unit|codes?|exit status"
    r"|quaternions?|DCMs?|unit vectors?|direction cosines?"
    r"|any units?|same units?|units? of"
)
_UNIT_RE = re.compile(rf"(?<![\w'’.\-])(?:{UNIT_WORDS}|{DIMENSIONLESS_WORDS})(?![\w'’])")
# "1" or "-" standing as the unit: "damping ratio, 1", "(-)", "gain, -."
_BARE_UNIT_RE = re.compile(r"(?:[,(:\[]|\bunit)\s*[1\-](?=\s*(?:[,;)\]]|\.(?:\s|$)|$))")

_NUMERIC_TOKENS = {"float", "int", "ndarray", "NDArray", "ArrayLike", "Number", "Count", "float64",
                   "int64", "complex"}
_SECTION_HEADINGS = {"Parameters", "Attributes", "Other Parameters", "Keyword Arguments", "Fields"}
_NOT_PARAMETERS = {"self", "cls"}


# ---------------------------------------------------------------------------------------------
# Walking the package
# ---------------------------------------------------------------------------------------------


def public_modules(package=dualdome) -> list[str]:
    """Dotted names of ``package`` and of every module below it with no part starting with ``_``."""
    names = [package.__name__]
    for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def _defined_in(obj, module_name: str) -> bool:
    return getattr(getattr(obj, "py_func", obj), "__module__", None) == module_name


def _is_function(obj) -> bool:
    return inspect.isfunction(obj) or inspect.isfunction(getattr(obj, "py_func", None))


def _function(obj):
    """The plain Python function behind a function, an njit dispatcher, a static or class method."""
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    obj = getattr(obj, "wrapped", obj)             # a pydantic validator's descriptor proxy
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    return getattr(obj, "py_func", obj)


def _members(module):
    """(qualified name, object) of the public classes and functions defined in ``module``."""
    for name, obj in sorted(vars(module).items()):
        if name.startswith("_") or not name.isidentifier() or not _defined_in(obj, module.__name__):
            continue
        if inspect.isclass(obj) or _is_function(obj):
            yield name, obj


# ---------------------------------------------------------------------------------------------
# Reading a docstring
# ---------------------------------------------------------------------------------------------


def section_entries(doc: str) -> dict[str, str]:
    """Each name of a numpydoc parameter-like section entry -> its type line and description."""
    lines = inspect.cleandoc(doc).splitlines()
    entries: dict[str, str] = {}
    in_section, current = False, None
    for i, line in enumerate(lines):
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if nxt.strip() and set(nxt.strip()) == {"-"} and line.strip():
            in_section, current = line.strip() in _SECTION_HEADINGS, None
            continue
        if not in_section or (line.strip() and set(line.strip()) == {"-"}):
            continue
        if line and not line[0].isspace():
            match = re.fullmatch(r"\s*(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s*(?::\s*(.*))?", line)
            if match is None:
                current = None
                continue
            current = [n.strip().lstrip("*") for n in match.group(1).split(",")]
            for n in current:
                entries[n] = match.group(2) or ""
        elif current is not None:
            for n in current:
                entries[n] += "\n" + line.strip()
    return entries


def mention_clauses(doc: str, name: str) -> list[str]:
    """The clause around each ````name```` of ``doc``: the words before it (from the clause's start or
    the previous ````mark````) and after it, up to the end of the clause (``;``, ``. ``, a blank line
    or the next ````mark````).

    A run of names (````lat````, ````lon```` and ````h````; roll ````phi````, pitch ````theta````: names
    apart by punctuation or at most two words) shares the clause that follows the last.
    """
    clauses = []
    mark = re.compile(rf"``\*{{0,2}}{re.escape(name)}(?:\s*=[^`]*)?``")
    run = re.compile(r"(?:[\s,/=@.()-]*(?:[A-Za-z.-]+[\s,/=@.()-]+){0,2}``[^`]+``)*")
    end = re.compile(r";|\.(?:\s|$)|\n\s*\n|``")
    for m in mark.finditer(doc):
        before = doc[:m.start()]
        start = max(before.rfind(x) + len(x) if x in before else 0
                    for x in (";", ". ", ".\n", "\n\n", "``"))
        after = run.match(doc, m.end()).end()
        stop = end.search(doc, after)
        clause = before[start:] + " " + doc[m.end():stop.start() if stop else len(doc)]
        clauses.append(" ".join(clause.split()))
    return clauses


def names_a_unit(text: str) -> bool:
    """Whether ``text`` names a unit, or says the quantity has none."""
    return bool(_UNIT_RE.search(text) or _BARE_UNIT_RE.search(text))


def has_unit_suffix(name: str) -> bool:
    """Whether ``name`` ends in ``_<unit>`` (:data:`UNIT_SUFFIXES`)."""
    return "_" in name.strip("_") and name.rsplit("_", 1)[1].lower() in UNIT_SUFFIXES


def is_numeric(annotation, default=inspect.Parameter.empty) -> bool:
    """Whether a parameter with this annotation (a type or its text) and default is a number."""
    if annotation is inspect.Parameter.empty or annotation is None:
        return isinstance(default, (int, float)) and not isinstance(default, bool)
    text = annotation if isinstance(annotation, str) else inspect.formatannotation(annotation)
    tokens = set(re.findall(r"\w+", text))
    return bool(tokens & _NUMERIC_TOKENS) and "Callable" not in tokens


# ---------------------------------------------------------------------------------------------
# Checking
# ---------------------------------------------------------------------------------------------


def _signature_parameters(func) -> list[tuple[str, object, object]]:
    """(name, annotation, default) of the parameters of ``func`` that must be documented."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in _NOT_PARAMETERS or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        out.append((p.name, p.annotation, p.default))
    return out


def own_doc(obj) -> str:
    """The docstring ``obj`` itself has, cleaned: not one inherited from a base class or an overridden
    method (what ``inspect.getdoc`` would fall back to), nor the signature a dataclass writes in
    place of a missing one."""
    if inspect.isclass(obj):
        doc = obj.__dict__.get("__doc__")
        if dataclasses.is_dataclass(obj) and doc and doc.startswith(obj.__name__ + "("):
            doc = None
    else:
        doc = getattr(obj, "__doc__", None)
    return inspect.cleandoc(doc) if isinstance(doc, str) else ""


def _class_parameters(cls) -> tuple[list[tuple[str, object, object]], str]:
    """The parameters of class ``cls`` and the docstring text that may document them."""
    doc = own_doc(cls)
    fields = getattr(cls, "model_fields", None)
    if isinstance(fields, dict) and fields:                                   # pydantic
        params = [(n, f.annotation, f.default) for n, f in fields.items() if not n.startswith("_")]
    elif dataclasses.is_dataclass(cls):
        params = [(f.name, f.type, f.default) for f in dataclasses.fields(cls)
                  if not f.name.startswith("_")]
    else:
        params = []
    init = cls.__dict__.get("__init__")
    if init is not None and inspect.isfunction(init):
        if not params:
            params = _signature_parameters(init)
        doc += "\n\n" + own_doc(init)
    return params, doc


def _check_parameters(where: str, params, doc: str) -> list[str]:
    problems = []
    entries = section_entries(doc)
    for name, annotation, default in params:
        clauses = mention_clauses(doc, name)
        if name not in entries and not clauses:
            problems.append(f"{where}: parameter {name!r} not named in the docstring")
            continue
        if is_numeric(annotation, default) and not has_unit_suffix(name):
            text = "\n".join(clauses + [entries.get(name, "")])
            if not names_a_unit(text):
                problems.append(f"{where}: numeric parameter {name!r} has no unit (name suffix or "
                                f"description)")
    return problems


def _check_function(where: str, func) -> list[str]:
    doc = own_doc(func)
    if not doc.strip():
        return [f"{where}: no docstring"]
    return _check_parameters(where, _signature_parameters(func), doc)


def _check_class(where: str, cls) -> list[str]:
    problems = [] if own_doc(cls).strip() else [f"{where}: no docstring"]
    params, doc = _class_parameters(cls)
    if doc.strip():
        problems += _check_parameters(where, params, doc)
    for name, attr in sorted(vars(cls).items()):
        if name.startswith("_"):
            continue
        if isinstance(attr, property):
            if not (attr.fget and own_doc(attr.fget).strip()):
                problems.append(f"{where}.{name}: no docstring")
            continue
        func = _function(attr)
        if inspect.isfunction(func) and func.__module__ == cls.__module__:
            problems += _check_function(f"{where}.{name}", func)
    return problems


def check_module(module) -> list[str]:
    """Every problem of ``module`` and its public members, one line each naming module.qualname."""
    problems = [] if own_doc(module).strip() else [f"{module.__name__}: no docstring"]
    for name, obj in _members(module):
        where = f"{module.__name__}.{name}"
        if inspect.isclass(obj):
            problems += _check_class(where, obj)
        else:
            problems += _check_function(where, _function(obj))
    return problems


# ---------------------------------------------------------------------------------------------
# The tests
# ---------------------------------------------------------------------------------------------

MODULES = public_modules()
CHECKED = [m for m in MODULES if m not in NOT_YET_CHECKED]


def test_not_yet_checked_names_real_modules():
    assert sorted(set(NOT_YET_CHECKED) - set(MODULES)) == []


@pytest.mark.parametrize("module_name", CHECKED)
def test_docstrings(module_name):
    problems = check_module(importlib.import_module(module_name))
    assert not problems, "\n" + "\n".join(problems)


_FABRICATED = '''
"""A fabricated module: what the checker must catch, beside what it must let pass."""
from dataclasses import dataclass
import numpy as np
from numba import njit
from pydantic import BaseModel
from math import hypot                      # re-exported: not checked here


def documented(range_ft: float, dt: float, n: int, axis: np.ndarray, name: str, scale=2.0):
    """Fine: ``range_ft`` by its suffix, ``dt`` the step, s; ``n``: number of steps; ``axis``
    the unit vector, body components (dimensionless); ``name`` has no number; ``scale``, 1."""


def no_unit(dt: float, gain: float = 1.0, x=3):
    """``dt`` the step; ``gain`` the loop gain; ``x`` the count of things."""


def unnamed(a: float, flag: bool):
    """Takes two arguments, neither of them named."""


def numpydoc(lat, lon: float, speed: float, mass: float):
    """Numpydoc entries.

    Parameters
    ----------
    lat, lon : float
        Geodetic latitude and longitude, rad.
    speed : float
        How fast.
    """


def undocumented(x):
    pass


@njit(cache=False)
def kernel(omega: np.ndarray, t: float) -> float:
    """``omega`` the body rates, rad/s."""
    return t


@dataclass
class Record:
    """A record.

    Attributes
    ----------
    height : float
        Height, m.
    """

    height: float
    weight: float

    @property
    def twice(self):
        return 2 * self.height

    def scaled(self, factor: float) -> float:
        """The height times ``factor`` (dimensionless)."""
        return factor * self.height


class Table(BaseModel):
    """A data file's table: ``length_m`` carries its unit, ``mass`` not."""

    length_m: float
    mass: float


class Plain:
    """A plain class."""

    def __init__(self, gain: float, label: str = ""):
        """``label`` names it."""


def euler(phi: float, theta: float, psi: float, c: np.ndarray):
    """Fine: roll ``phi``, pitch ``theta`` and yaw ``psi`` (rad) share a unit; the DCM ``c``."""


@dataclass
class Bare:
    x_m: float


class Child(Record):
    def scaled(self, factor: float) -> float:
        return 3 * factor * self.height
'''


def test_the_check_catches_what_it_should(tmp_path, monkeypatch):
    # A fabricated module with one of every mistake: the checker reports those, and nothing else.
    (tmp_path / "fabricated_docs.py").write_text(textwrap.dedent(_FABRICATED), encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = importlib.util.spec_from_file_location("fabricated_docs", tmp_path / "fabricated_docs.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "fabricated_docs", module)
    spec.loader.exec_module(module)
    found = sorted(check_module(module))
    expected = sorted([
        "fabricated_docs.no_unit: numeric parameter 'dt' has no unit (name suffix or description)",
        "fabricated_docs.no_unit: numeric parameter 'gain' has no unit (name suffix or description)",
        "fabricated_docs.unnamed: parameter 'a' not named in the docstring",
        "fabricated_docs.unnamed: parameter 'flag' not named in the docstring",
        "fabricated_docs.numpydoc: numeric parameter 'speed' has no unit (name suffix or description)",
        "fabricated_docs.numpydoc: parameter 'mass' not named in the docstring",
        "fabricated_docs.undocumented: no docstring",
        "fabricated_docs.kernel: parameter 't' not named in the docstring",
        "fabricated_docs.Record: parameter 'weight' not named in the docstring",
        "fabricated_docs.Record.twice: no docstring",
        "fabricated_docs.Table: numeric parameter 'mass' has no unit (name suffix or description)",
        "fabricated_docs.Plain: parameter 'gain' not named in the docstring",
        "fabricated_docs.Bare: no docstring",                # not the signature dataclass writes
        "fabricated_docs.Child: no docstring",               # not its base class's
        "fabricated_docs.Child.scaled: no docstring",        # not the overridden method's
    ])
    assert found == expected


@pytest.mark.parametrize("text, unit", [
    ("Simulation time, s.", True), ("body rates, rad/s", True), ("inertia, kg m^2", True),
    ("torque (N m)", True), ("pressure, Pa", True), ("load factor in g", True),
    ("damping ratio, 1", True), ("gain (-)", True), ("the number of frames", True),
    ("scalar-first unit quaternion", True), ("3-vectors, any unit", True),
    ("the pilot's seat", False), ("e.g. the lag", False), ("vehicle A or B", False),
    ("the loop gain", False), ("1 or 2 of them", False),
])
def test_unit_words(text, unit):
    assert names_a_unit(text) is unit


def test_unit_suffixes():
    assert [has_unit_suffix(n) for n in ("range_ft", "theta_deg", "inertia_slug_ft2", "rate_rad_s",
                                          "omega_body", "dt", "ms", "_s")] == [
        True, True, True, True, False, False, False, False]
