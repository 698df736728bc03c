"""Fuzz: 1,000 malformed and hostile websocket messages, then a flood, while the real loop runs
(``dualdome console``, the real Facility process). Every message is answered with an error and
counted; the loop's frame count keeps advancing at real time; the run's log is intact afterwards.

Real time here is a behaviour, not a timing of our code: the frames gained over the fuzz are
compared with the wall time elapsed times the run's frame rate and speed. The margin (at least
70 %) absorbs this shared 2-core machine's noise; a loop the server slowed (it shares no GIL with
the server, only the CPUs) would fall far behind, and a catch-up burst would show as more than real
time (at most 10 % and five frames over).
"""

from __future__ import annotations

import json
import random
import time

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("websockets")

from console_harness import Console, Receiver, check_log_intact, frames_after, get_json, start_run  # noqa: E402

N_HOSTILE = 1000
N_FLOOD = 2000
MIN_REAL_TIME = 0.7              # frames gained / (wall time x frame rate x speed), at least
MAX_REAL_TIME = 1.1              # ... and at most (no catch-up burst), plus five frames


def hostile_messages(n: int, seed: int = 13) -> list[str | bytes]:
    """``n`` messages the console must refuse, each of one of the kinds below, in a shuffled order."""
    rng = random.Random(seed)
    stick = {"type": "input", "vehicle": "A", "pitch": 0.0, "roll": 0.0, "yaw": 0.0, "throttle": 0.5}
    junk = ["", " ", "{", "}", "[]", "null", "true", "0", "-1", '"start"', "{}", "undefined", "<script>",
            "\u0000", "{'type': 'command'}", "💥" * 10]
    kinds = [
        # wrong types
        lambda: json.dumps({"type": "speed", "speed": rng.choice(["1", None, [1], {"x": 1}, True])}),
        lambda: json.dumps(dict(stick, **{rng.choice(["pitch", "roll", "yaw", "throttle"]): rng.choice(["0", None, [0], True])})),
        lambda: json.dumps({"type": "claim", "vehicle": rng.choice([1, None, ["A"], {"$ne": 0}, True])}),
        lambda: json.dumps({"type": rng.choice([1, None, ["command"], {"a": 1}, True]), "command": "start"}),
        # non-finite and out of range
        lambda: '{"type": "speed", "speed": %s}' % rng.choice(["NaN", "Infinity", "-Infinity", "1e999", "0", "-5", "1e6"]),
        lambda: json.dumps(stick).replace('"roll": 0.0', '"roll": ' + rng.choice(["NaN", "Infinity", "2", "-1.0001", "1e308"])),
        lambda: json.dumps({"type": "configure", "station": "A", "gain_rad_s": rng.choice([0, -1, 1e9])}),
        # huge payloads (over the 4 kB limit: refused unread)
        lambda: json.dumps({"type": "claim", "vehicle": "A" * rng.randint(5000, 60000)}),
        lambda: "[" + ",".join(["1e308"] * rng.randint(1000, 5000)) + "]",
        # unknown commands and types, extra and missing fields
        lambda: json.dumps({"type": "command", "command": rng.choice(["explode", "shutdown", "exec", "STOP", ""])}),
        lambda: json.dumps({"type": rng.choice(["eval", "admin", "frame", "hello", "error", ""])}),
        lambda: json.dumps({"type": "command", "command": "pause", "scenario": "../../etc/passwd"}),
        lambda: json.dumps({"type": "command", "command": "start", "scenario": rng.choice(["../../etc/passwd", "nope", "x" * 100])}),
        lambda: json.dumps(dict(stick, extra=1)),
        lambda: json.dumps({"type": "input", "vehicle": "A"}),
        # deep JSON
        lambda: "[" * rng.randint(300, 2000) + "]" * rng.randint(0, 10),
        lambda: '{"a":' * rng.randint(250, 800) + "1" + "}" * 3,
        # binary frames
        lambda: bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))),
        lambda: json.dumps({"type": "command", "command": "start"}).encode(),   # valid JSON, but binary
        # not a holder, no such vehicle or station
        lambda: json.dumps(dict(stick, vehicle=rng.choice(["A", "B"]), roll=rng.uniform(-1, 1))),
        lambda: json.dumps({"type": "release", "vehicle": rng.choice(["A", "B"])}),
        lambda: json.dumps({"type": "claim", "vehicle": rng.choice(["Z", "a", "A ", "AA"])}),
        lambda: json.dumps({"type": "systest", "station": rng.choice(["Z", "", "C"])}),
        lambda: json.dumps({"type": "configure", "station": "A", "drive_law": rng.choice(["eq99", "rm -rf", "x"])}),
        # junk text
        lambda: rng.choice(junk),
        lambda: "".join(chr(rng.randint(1, 0xD7FF)) for _ in range(rng.randint(1, 200))),
    ]
    return [kinds[i % len(kinds)]() for i in rng.sample(range(n), n)]


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    c = Console(tmp_path_factory.mktemp("fuzz"))
    try:
        yield c
    finally:
        c.stop()


def test_hostile_messages_refused_and_the_loop_keeps_real_time(console):
    watcher = Receiver(console.ws())      # an operator's page, streaming frames
    fuzzer = Receiver(console.ws())
    try:
        layout = start_run(watcher)
        rate_hz = layout["run"]["frame_rate_hz"] * layout["run"]["speed"]
        fuzzer.wait_for(lambda m: m["type"] == "layout")
        time.sleep(0.5)
        rejected_before = get_json(console.http("/api/status"))["rejected_messages"]

        messages = hostile_messages(N_HOSTILE)
        t0 = time.monotonic()
        ta0, first = frames_after(watcher, 0.0)[-1]      # the last frame before the fuzz, and when it came
        for i in range(0, N_HOSTILE, 100):                  # ten bursts of 100 over about 5 s
            for message in messages[i:i + 100]:
                fuzzer.send(message)
            time.sleep(0.5)
        fuzzer.wait_count("error", N_HOSTILE, timeout=60)
        for i in range(N_FLOOD):                            # then a flood, as fast as the socket takes it
            fuzzer.send('{"type": "speed", "speed": -%d}' % i)
        errors = fuzzer.wait_count("error", N_HOSTILE + N_FLOOD, timeout=120)
        ta1, last = frames_after(watcher, 0.0)[-1]       # the last frame by the end of it
        f0, f1 = first["frame"], last["frame"]

        assert len(errors) == N_HOSTILE + N_FLOOD           # every one answered, once
        assert [e["rejected"] for e in errors] == list(range(1, N_HOSTILE + N_FLOOD + 1))
        status = get_json(console.http("/api/status"))
        assert status["rejected_messages"] - rejected_before == N_HOSTILE + N_FLOOD
        assert status["running"] and not status["paused"]
        assert get_json(console.http("/api/layout"))["run"]["run_dir"] == layout["run"]["run_dir"]
        limited = sum("too many messages" in e["error"] for e in errors)

        gained, expected = f1 - f0, (ta1 - ta0) * rate_hz
        print(f"fuzz: {N_HOSTILE} hostile + {N_FLOOD} flood messages in {ta1 - ta0:.1f} s, {limited} refused by "
              f"the rate limit; frames gained {gained} against {expected:.0f} at real time "
              f"({gained / expected:.2f}); overruns {status['overruns']}, lateness p99 "
              f"{status['lateness_p99_ms']:.2f} ms")
        assert MIN_REAL_TIME * expected <= gained <= MAX_REAL_TIME * expected + 5

        # the watcher kept streaming through it all: no gap of a second without a frame
        stream = [t for t, _ in frames_after(watcher, t0)]
        assert max(b - a for a, b in zip(stream, stream[1:])) < 1.0

        run_dir = layout["run"]["run_dir"]
        watcher.send({"type": "command", "command": "stop"})
        watcher.wait_for(lambda m: m["type"] == "run_ended" and m["run_dir"] == run_dir, timeout=60)
        n = check_log_intact(run_dir)
        assert n >= f1
    finally:
        fuzzer.close()
        watcher.close()


def test_the_fuzz_has_every_kind():
    """The corpus really holds binary frames, oversized and deep messages."""
    messages = hostile_messages(N_HOSTILE)
    assert len(messages) == N_HOSTILE
    assert sum(isinstance(m, bytes) for m in messages) >= 50
    assert sum(isinstance(m, str) and len(m) > 4096 for m in messages) >= 50
    assert sum(isinstance(m, str) and m.startswith("[[[[") for m in messages) >= 30
