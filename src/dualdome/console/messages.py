"""The messages a console page may send the web server, as strict pydantic models.

Every websocket text message is checked here before anything acts on it (docs/console.md, "The
protocol"): a raw size limit before parsing (:data:`MAX_MESSAGE_BYTES`), then one JSON object whose
``"type"`` picks the model (a discriminated union), every field strictly typed (no string for a
number, no number for a string, no bool for a number), every number finite and in its range,
no field the model does not name. :func:`parse_message` returns the model or raises
:class:`MessageError` with one line that names what is wrong; the server answers that line to the
client as ``{"type": "error", ...}`` and counts it.

What the models cannot know (whether a vehicle or a station exists in the present run, who holds a
vehicle's controls, the scenario names the facility offers) the server checks next to the state it
holds (:mod:`dualdome.console.server`).
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, TypeAdapter, ValidationError, model_validator

from ..errors import DualdomeInputError

MAX_MESSAGE_BYTES = 4096        # bytes of UTF-8 text: the largest message a page sends is ~200 bytes
MAX_NAME_CHARS = 128            # characters of a vehicle, station, scenario, law or drive name
MAX_SPEED = 100.0               # real-time factor, dimensionless: the largest "speed" a page may ask for
MAX_GAIN_RAD_S = 1000.0         # rad/s: a station's drive-law gain (cli.MAX_GAIN, data/station_defaults.toml)
COMMANDS = ("start", "pause", "resume", "step", "reset", "stop")

# A name: printable text, no control characters (it is shown on the page and written to the log).
Name = Annotated[str, StringConstraints(min_length=1, max_length=MAX_NAME_CHARS, pattern=r"^[^\x00-\x1f\x7f]+$")]
StickAxis = Annotated[float, Field(ge=-1.0, le=1.0)]


class MessageError(DualdomeInputError):
    """A page's message refused: not JSON, too large, binary, or not one of the protocol's messages.

    ``str()`` is the one line the client is sent back.
    """


class _PageMessage(BaseModel):
    """The rules every page message shares: strict types, finite numbers, no unknown field."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class CommandMessage(_PageMessage):
    """An operator's command to the facility: start, pause, resume, step, reset or stop.

    Attributes
    ----------
    type : "command"
    command : one of :data:`COMMANDS`
    scenario : the scenario name to start (a name from the facility's list; only with "start",
        None: the console's own scenario)
    """

    type: Literal["command"]
    command: Literal["start", "pause", "resume", "step", "reset", "stop"]
    scenario: Name | None = None

    @model_validator(mode="after")
    def _scenario_only_with_start(self):
        if self.scenario is not None and self.command != "start":
            raise ValueError(f"scenario is given only with command 'start', not {self.command!r}")
        return self


class ConfigureMessage(_PageMessage):
    """A station's fourth-gimbal drive law and gain for the next start or reset ("between runs").

    Attributes
    ----------
    type : "configure"
    station : the station's name
    drive_law : a drive-law name (None: unchanged)
    gain_rad_s : the drive law's gain K, rad/s, in (0, :data:`MAX_GAIN_RAD_S`] (None: unchanged)
    """

    type: Literal["configure"]
    station: Name
    drive_law: Name | None = None
    gain_rad_s: Annotated[float, Field(gt=0.0, le=MAX_GAIN_RAD_S)] | None = None


class SpeedMessage(_PageMessage):
    """The real-time factor of the next start.

    Attributes
    ----------
    type : "speed"
    speed : real-time factor, dimensionless, in (0, :data:`MAX_SPEED`] (1: real time, 0.5: half speed)
    """

    type: Literal["speed"]
    speed: Annotated[float, Field(gt=0.0, le=MAX_SPEED)]


class ClaimMessage(_PageMessage):
    """Take a vehicle's controls (refused while another client holds them).

    Attributes
    ----------
    type : "claim"
    vehicle : the vehicle's name
    """

    type: Literal["claim"]
    vehicle: Name


class ReleaseMessage(_PageMessage):
    """Give a held vehicle's controls back.

    Attributes
    ----------
    type : "release"
    vehicle : the vehicle's name
    """

    type: Literal["release"]
    vehicle: Name


class InputMessage(_PageMessage):
    """The pilot's raw stick, pedal and throttle positions for a held vehicle (the pilot applies its
    dead zone and expo).

    Attributes
    ----------
    type : "input"
    vehicle : the vehicle's name (its controls held by the sending client)
    pitch : stick fore-aft, dimensionless in [-1, 1] (the human pilot's sign: > 0 stick aft, nose up)
    roll : stick left-right, dimensionless in [-1, 1] (> 0 right)
    yaw : rudder pedals, dimensionless in [-1, 1] (> 0 right)
    throttle : throttle lever, dimensionless in [0, 1] (0 idle, 1 full)
    """

    type: Literal["input"]
    vehicle: Name
    pitch: StickAxis
    roll: StickAxis
    yaw: StickAxis
    throttle: Annotated[float, Field(ge=0.0, le=1.0)]


class SystestMessage(_PageMessage):
    """Run the hardware twin's system test on a station's drives (refused during a run not paused).

    Attributes
    ----------
    type : "systest"
    station : the station's name
    drive : one drive's name (None: every drive of the station)
    """

    type: Literal["systest"]
    station: Name
    drive: Name | None = None


PageMessage = Annotated[
    Union[CommandMessage, ConfigureMessage, SpeedMessage, ClaimMessage, ReleaseMessage, InputMessage,
          SystestMessage],
    Field(discriminator="type")]
MESSAGE_TYPES = ("command", "configure", "speed", "claim", "release", "input", "systest")
_ADAPTER = TypeAdapter(PageMessage)
_MAX_ERRORS_SHOWN = 3


def parse_message(text: str | bytes) -> BaseModel:
    """The page message in websocket message ``text``, validated.

    Parameters
    ----------
    text : one websocket message; a text message is a ``str``, a binary one ``bytes`` (always
        refused: the protocol is JSON text). At most :data:`MAX_MESSAGE_BYTES` bytes of UTF-8,
        checked before any parsing.

    Returns
    -------
    One of :class:`CommandMessage`, :class:`ConfigureMessage`, :class:`SpeedMessage`,
    :class:`ClaimMessage`, :class:`ReleaseMessage`, :class:`InputMessage`, :class:`SystestMessage`.

    Raises
    ------
    MessageError
        naming what is wrong (one line, at most a few hundred characters; never echoing the message).
    """
    if isinstance(text, (bytes, bytearray, memoryview)):
        raise MessageError(f"binary message ({len(text)} bytes) refused: the protocol is JSON text")
    if not isinstance(text, str):
        raise MessageError(f"message of type {type(text).__name__} refused: the protocol is JSON text")
    # A character is at least one byte: a text longer in characters than the limit is over it in
    # bytes without encoding it (a flood of huge messages costs the server no more than a length).
    if len(text) > MAX_MESSAGE_BYTES or len(text.encode("utf-8", "surrogatepass")) > MAX_MESSAGE_BYTES:
        raise MessageError(f"message larger than {MAX_MESSAGE_BYTES} bytes refused unread "
                           f"({len(text)} characters)")
    try:
        return _ADAPTER.validate_json(text)
    except ValidationError as exc:
        raise MessageError(describe(exc)) from None


def describe(exc: ValidationError) -> str:
    """One line naming what is wrong in a page message, from pydantic's ``exc`` (the first
    few problems, each as ``field: what``)."""
    problems = exc.errors(include_url=False, include_input=False)
    lines = [_problem(p) for p in problems[:_MAX_ERRORS_SHOWN]]
    more = len(problems) - _MAX_ERRORS_SHOWN
    return "; ".join(lines) + (f"; and {more} more" if more > 0 else "")


def _problem(problem: dict) -> str:
    kind = problem["type"]
    ctx = problem.get("ctx") or {}
    types = ", ".join(MESSAGE_TYPES)
    if kind == "json_invalid":
        return f"not valid JSON: {ctx.get('error', problem['msg'])}"
    if kind == "union_tag_not_found":
        return f'no "type" field: a message is a JSON object with "type" one of {types}'
    if kind == "union_tag_invalid":
        return f'unknown "type" {_short(ctx.get("tag"))}: expected one of {types}'
    if kind in ("model_type", "model_attributes_type", "dict_type") and len(problem["loc"]) <= 1:
        return f"a message is a JSON object with \"type\" one of {types}"
    # The first location is the union's tag ("input"): the message's own field follows it.
    loc = ".".join(str(part) for part in problem["loc"][1:]) or "message"
    if kind == "value_error":
        return f"{loc}: {ctx.get('error', problem['msg'])}"
    if kind == "extra_forbidden":
        return f"{loc}: unknown field"
    return f"{loc}: {problem['msg']}"


def _short(value, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."

