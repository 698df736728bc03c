"""The user guide states every scenario field's range, and states it as the schema has it.

The table between the ``<!-- scenario-ranges -->`` markers of docs/user-guide.md is compared
with one built here from the pydantic models' own bounds; run this file as a script to print
the table afresh after a schema change.
"""

from __future__ import annotations

import re
import typing
from pathlib import Path

from pydantic.fields import FieldInfo

from dualdome.sim import scenario as sc

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "user-guide.md"
BEGIN, END = "<!-- scenario-ranges:begin -->", "<!-- scenario-ranges:end -->"

TABLES = [
    ("(top level)", sc.Scenario), ("[origin]", sc.Origin), ("jsbsim vehicle", sc.JSBSimVehicleConfig),
    ("jsbsim initial", sc.InitialConditions), ("prescribed vehicle", sc.PrescribedVehicleConfig),
    ("prescribed initial", sc.PrescribedInitialConditions), ("maneuver pilot", sc.ManeuverPilot),
    ("pursuit pilot", sc.PursuitPilot), ("formation pilot", sc.FormationPilot), ("human pilot", sc.HumanPilot),
    ("[stations.NAME]", sc.StationConfig),
    ("[outputs]", sc.Outputs),
]


def _flat(metadata):
    for m in metadata:
        if isinstance(m, FieldInfo):       # Field(...) inside Annotated keeps its bounds in .metadata
            yield from _flat(m.metadata)
        else:
            yield m


def _bounds(metadata, what: str = "characters") -> str:
    metadata = list(_flat(metadata))
    lo = hi = None
    left, right = "[", "]"
    for m in metadata:
        if getattr(m, "gt", None) is not None:
            lo, left = m.gt, "("
        if getattr(m, "ge", None) is not None:
            lo, left = m.ge, "["
        if getattr(m, "lt", None) is not None:
            hi, right = m.lt, ")"
        if getattr(m, "le", None) is not None:
            hi, right = m.le, "]"
    if lo is not None or hi is not None:
        return f"{left}{lo:g}, {hi:g}{right}"
    sizes = [(getattr(m, "min_length", None), getattr(m, "max_length", None)) for m in metadata]
    lo_n = max((a for a, _ in sizes if a is not None), default=None)
    hi_n = min((b for _, b in sizes if b is not None), default=None)
    if lo_n is not None and lo_n == hi_n:
        return f"{lo_n} {what}"
    if lo_n == 1 and what == "characters":
        return "not empty"
    if hi_n is not None:
        return f"at most {hi_n} {what}"
    if lo_n is not None:
        return f"at least {lo_n} {what}"
    return ""


def _inner_types(annotation):
    """Every type inside ``annotation`` (unions, lists, Annotated), depth first."""
    yield annotation
    for arg in typing.get_args(annotation):
        yield from _inner_types(arg)


def _range(info) -> str:
    types = list(_inner_types(info.annotation))
    literals = [t for t in types if typing.get_origin(t) is typing.Literal]
    if literals:
        return "one of " + ", ".join(f'"{v}"' for v in typing.get_args(literals[0]))
    is_list = any(typing.get_origin(t) is list for t in types)
    text = _bounds(info.metadata, "items" if is_list else "characters")
    for t in types:
        if is_list and typing.get_origin(t) is typing.Annotated:
            item = _bounds(t.__metadata__)
            if item:
                text = (text + "; " if text else "") + f"each {item}"
                break
    return text


def _default(info) -> str:
    if info.is_required():
        return "required"
    d = info.get_default(call_default_factory=True)
    if isinstance(d, sc.BaseModel):
        return "table"
    return "—" if d is None else (repr(d) if isinstance(d, str) else str(d).lower() if isinstance(d, bool) else str(d))


def ranges_table() -> str:
    rows = ["| table | key | default | range |", "|---|---|---|---|"]
    for table, cls in TABLES:
        for key, info in cls.model_fields.items():
            if key == "kind":
                continue
            r = _range(info)
            rows.append(f"| {table} | `{key}` | {_default(info)} | {r or 'any'} |")
    return "\n".join(rows)


def test_user_guide_states_every_field_range_as_the_schema_does():
    text = GUIDE.read_text(encoding="utf-8")
    assert BEGIN in text and END in text, "docs/user-guide.md lacks the scenario-ranges markers"
    block = text[text.index(BEGIN) + len(BEGIN):text.index(END)].strip()
    assert block == ranges_table(), "docs/user-guide.md is out of date; run this file as a script:\n" + ranges_table()


def test_every_number_field_has_a_range():
    # A number without bounds is a number nobody checked.
    for table, cls in TABLES:
        for key, info in cls.model_fields.items():
            if re.search(r"float|int", str(info.annotation)):
                assert _range(info), f"{table}.{key} has no range"


if __name__ == "__main__":
    print(ranges_table())
