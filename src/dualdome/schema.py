"""What every pydantic schema of dualdome shares: strict numbers, and one line per problem.

Scenarios (:mod:`dualdome.sim.scenario`) and hardware data files
(:mod:`dualdome.data_files`) are validated by pydantic models. Both take their
numbers as :data:`Number` / :data:`Count` (text and true/false are not numbers) and report
each problem as ``<field path>: <what is wrong>, got <value>``, worded here once.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BeforeValidator


def _reject_text_and_bool(value):
    # pydantic's lax mode would read "5" or true as a number; a file that says so is a
    # mistake, not a number.
    if isinstance(value, (str, bool)):
        raise ValueError(f"must be a number, got {value!r}")
    return value


Number = Annotated[float, BeforeValidator(_reject_text_and_bool)]
Count = Annotated[int, BeforeValidator(_reject_text_and_bool)]

_MESSAGES = {
    "missing": lambda e: "required value missing",
    "greater_than": lambda e: f"must be > {e['ctx']['gt']:g}",
    "greater_than_equal": lambda e: f"must be >= {e['ctx']['ge']:g}",
    "less_than": lambda e: f"must be < {e['ctx']['lt']:g}",
    "less_than_equal": lambda e: f"must be <= {e['ctx']['le']:g}",
    "finite_number": lambda e: "must be finite",
    "float_type": lambda e: "must be a number",
    "float_parsing": lambda e: "must be a number",
    "int_type": lambda e: "must be an integer",
    "int_from_float": lambda e: "must be an integer",
    "bool_type": lambda e: "must be true or false",
    "bool_parsing": lambda e: "must be true or false",
    "string_type": lambda e: "must be a string",
    "list_type": lambda e: "must be a list",
    "dict_type": lambda e: "must be a table",
    "model_type": lambda e: "must be a table",
    "too_short": lambda e: f"must have at least {e['ctx']['min_length']} items",
    "too_long": lambda e: f"must have at most {e['ctx']['max_length']} items",
    "string_too_short": lambda e: f"must have at least {e['ctx']['min_length']} characters",
    "string_too_long": lambda e: f"must have at most {e['ctx']['max_length']} characters",
    "literal_error": lambda e: f"must be one of {e['ctx']['expected']}",
    "union_tag_invalid": lambda e: f"kind must be one of {e['ctx']['expected_tags']}",
    "union_tag_not_found": lambda e: "required value missing: kind",
    "extra_forbidden": lambda e: "unknown key",
}

_NO_VALUE = ("missing", "union_tag_not_found", "extra_forbidden")   # nothing worth quoting back


def describe(err: dict) -> str:
    """What is wrong, for one entry ``err`` of ``ValidationError.errors()``: ``"must be > 0, got -1.0"``.

    A value the user wrote is quoted back (cut to 40 characters) unless the message already
    quotes it; a validator's own ``ValueError`` text is used as it is.
    """
    kind = err["type"]
    if kind == "value_error":
        msg = err["msg"].removeprefix("Value error, ")
    else:
        msg = _MESSAGES.get(kind, lambda e: e["msg"])(err)
    value = err.get("input")
    if kind not in _NO_VALUE and isinstance(value, (int, float, str, bool)) and ", got " not in msg:
        shown = repr(value)
        msg += f", got {shown if len(shown) <= 40 else shown[:37] + '...'}"
    return msg
