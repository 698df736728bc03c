"""The page messages' validation (dualdome.console.messages): what is accepted round-trips, what is
not is refused with one line naming what is wrong."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dualdome.console.messages import (MAX_MESSAGE_BYTES, CommandMessage, InputMessage, MessageError,
                                       parse_message)

STICK = {"type": "input", "vehicle": "A", "pitch": 0.0, "roll": 0.0, "yaw": 0.0, "throttle": 0.5}

GOOD = [
    {"type": "command", "command": c} for c in ("start", "pause", "resume", "step", "reset", "stop")
] + [
    {"type": "command", "command": "start", "scenario": "default"},
    {"type": "configure", "station": "A"},
    {"type": "configure", "station": "A", "drive_law": "eq4", "gain_rad_s": 20},
    {"type": "speed", "speed": 100},
    {"type": "speed", "speed": 1e-3},
    {"type": "claim", "vehicle": "B"},
    {"type": "release", "vehicle": "B"},
    dict(STICK, pitch=-1, roll=1, yaw=-1, throttle=0),
    {"type": "systest", "station": "B"},
    {"type": "systest", "station": "B", "drive": "alpha"},
]


@pytest.mark.parametrize("message", GOOD, ids=lambda m: m["type"] + ":" + str(m.get("command", "")))
def test_protocol_messages_are_accepted_and_keep_their_values(message):
    parsed = parse_message(json.dumps(message))
    assert parsed.type == message["type"]
    for key, value in message.items():
        assert getattr(parsed, key) == value


# (raw text, words the error must contain)
BAD = [
    ("", "not valid JSON"),
    ("{", "not valid JSON"),
    ("[1, 2]", "JSON object"),
    ("42", "JSON object"),
    ("null", "JSON object"),
    ('{"command": "start"}', 'no "type"'),
    ('{"type": "launch"}', "unknown \"type\" 'launch'"),
    ('{"type": 7}', '"type"'),
    ('{"type": "command", "command": "explode"}', "command:"),
    ('{"type": "command", "command": "pause", "scenario": "x"}', "only with command 'start'"),
    ('{"type": "command", "command": "start", "extra": 1}', "extra: unknown field"),
    ('{"type": "speed", "speed": 0}', "speed: Input should be greater than 0"),
    ('{"type": "speed", "speed": 101}', "speed:"),
    ('{"type": "speed", "speed": -1}', "speed:"),
    ('{"type": "speed", "speed": "1"}', "speed: Input should be a valid number"),
    ('{"type": "speed", "speed": true}', "speed: Input should be a valid number"),
    ('{"type": "speed", "speed": NaN}', "speed: Input should be a finite number"),
    ('{"type": "speed", "speed": Infinity}', "speed: Input should be a finite number"),
    ('{"type": "speed", "speed": -Infinity}', "speed:"),
    ('{"type": "speed", "speed": 1e999}', "speed: Input should be a finite number"),
    ('{"type": "speed"}', "speed: Field required"),
    ('{"type": "configure", "station": "A", "gain_rad_s": 0}', "gain_rad_s:"),
    ('{"type": "configure", "station": "A", "gain_rad_s": 1e6}', "gain_rad_s:"),
    ('{"type": "configure", "station": 1}', "station: Input should be a valid string"),
    ('{"type": "claim", "vehicle": ""}', "vehicle:"),
    ('{"type": "claim", "vehicle": "A\\u0007"}', "vehicle: String should match pattern"),
    ('{"type": "claim", "vehicle": ["A"]}', "vehicle:"),
    ('{"type": "claim", "vehicle": {"$gt": ""}}', "vehicle:"),
    ('{"type": "claim", "vehicle": "' + "v" * 200 + '"}', "vehicle: String should have at most 128"),
    (json.dumps(dict(STICK, pitch=1.5)), "pitch: Input should be less than or equal to 1"),
    (json.dumps(dict(STICK, throttle=-0.1)), "throttle: Input should be greater than or equal to 0"),
    (json.dumps({k: v for k, v in STICK.items() if k != "yaw"}), "yaw: Field required"),
    ("[" * 3000 + "]" * 3000, "larger than"),
    ("[" * 1000 + "]" * 1000, "recursion limit"),
    ('{"a":' * 600 + "1" + "}" * 600, "recursion limit"),
    ("x" * (MAX_MESSAGE_BYTES + 1), f"larger than {MAX_MESSAGE_BYTES} bytes"),
    ("é" * (MAX_MESSAGE_BYTES // 2 + 1), f"larger than {MAX_MESSAGE_BYTES} bytes"),    # 2 bytes each
]


@pytest.mark.parametrize("text, words", BAD, ids=[w for _, w in BAD])
def test_anything_else_is_refused_naming_what_is_wrong(text, words):
    with pytest.raises(MessageError) as info:
        parse_message(text)
    line = str(info.value)
    assert words in line
    assert "\n" not in line and len(line) < 400


def test_binary_is_refused():
    with pytest.raises(MessageError, match="binary message"):
        parse_message(b'{"type": "command", "command": "start"}')


finite_axis = st.floats(-1.0, 1.0, allow_nan=False)


@given(pitch=finite_axis, roll=finite_axis, yaw=finite_axis, throttle=st.floats(0.0, 1.0))
def test_every_stick_position_in_range_round_trips(pitch, roll, yaw, throttle):
    parsed = parse_message(json.dumps(dict(STICK, pitch=pitch, roll=roll, yaw=yaw, throttle=throttle)))
    assert isinstance(parsed, InputMessage)
    assert (parsed.pitch, parsed.roll, parsed.yaw, parsed.throttle) == (pitch, roll, yaw, throttle)


@given(x=st.floats(allow_nan=True, allow_infinity=True))
def test_a_stick_axis_outside_its_range_or_not_finite_is_refused(x):
    text = json.dumps(dict(STICK, roll=x))       # json writes NaN / Infinity for those
    if math.isfinite(x) and -1.0 <= x <= 1.0:
        assert parse_message(text).roll == x
    else:
        with pytest.raises(MessageError, match="roll:"):
            parse_message(text)


def test_models_are_frozen():
    parsed = parse_message('{"type": "command", "command": "stop"}')
    assert isinstance(parsed, CommandMessage)
    with pytest.raises(Exception):
        parsed.command = "start"
