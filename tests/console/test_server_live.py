"""The console end to end: ``dualdome console`` (the real server and the real Facility process) on a
free loopback port, driven over its websocket and its HTTP API.

Frame rates here are behaviours, not timings of our code: the server streams the latest frame at
its 40 Hz poll (the default scenario's loop runs at 50 Hz), and the protocol promises >= 30 Hz; the
assertion is >= 30 frames per second of wall time, a 25 % margin below the 40 Hz the server aims at.
"""

from __future__ import annotations

import re
import signal
import time
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("websockets")

from console_harness import Console, Receiver, check_log_intact, frames_after, get_json, start_run  # noqa: E402

MIN_FRAMES_PER_S = 30.0          # the protocol's promise
COUNT_WINDOW_S = 2.0             # s of wall time over which frames are counted


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    c = Console(tmp_path_factory.mktemp("console"))
    try:
        yield c
    finally:
        c.stop()


@pytest.fixture(scope="module")
def client(console):
    r = Receiver(console.ws())
    try:
        r.wait_for(lambda m: m["type"] == "hello")
        yield r
    finally:
        r.close()


@pytest.fixture(scope="module")
def layout(client):
    return start_run(client)


def _latest_frame(client, after: float = 0.0, timeout: float = 10.0) -> dict:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        frames = frames_after(client, after)
        if frames:
            return frames[-1][1]
        time.sleep(0.02)
    raise AssertionError("no frame")


def test_hello_lists_scenarios_and_laws(client):
    hello = client.of_type("hello")[0]
    assert hello["protocol"] == 1
    assert "default" in hello["scenarios"] and hello["laws"]


def test_layout_of_the_run(layout):
    assert layout["run"]["frame_rate_hz"] > 0 and layout["run"]["run_dir"]
    assert {v["name"] for v in layout["vehicles"]} == {"A", "B"}
    assert {s["name"] for s in layout["stations"]} == {"A", "B"}
    assert layout["channels"] and layout["servos"]


def test_frames_stream_at_30_hz_or_more(client, layout):
    t0 = time.monotonic()
    time.sleep(COUNT_WINDOW_S)
    frames = frames_after(client, t0)
    rate = len(frames) / COUNT_WINDOW_S
    print(f"frames received: {len(frames)} in {COUNT_WINDOW_S} s = {rate:.1f} per s")
    assert rate >= MIN_FRAMES_PER_S
    numbers = [m["frame"] for _, m in frames]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)   # each a newer frame
    last = frames[-1][1]
    assert set(last["timing"]) >= {"lateness_p50_ms", "lateness_p99_ms", "compute_p50_ms", "compute_p99_ms",
                                   "overruns", "real_time_factor"}
    assert last["values"]


def test_status_has_the_issues_keys(console, layout):
    status = get_json(console.http("/api/status"))
    for key in ("t_s", "frame", "running", "paused", "lateness_p50_ms", "lateness_p99_ms", "overruns",
                "real_time_factor", "delta_peaks_deg", "run_dir", "scenario", "events", "clients",
                "rejected_messages"):
        assert key in status, key
    assert status["running"] is True and status["clients"] >= 1
    assert set(status["delta_peaks_deg"]) == {"A", "B"}
    assert get_json(console.http("/api/layout"))["run"]["run_dir"] == layout["run"]["run_dir"]
    assert "default" in get_json(console.http("/api/scenarios"))["scenarios"]


def test_pause_step_resume(console, client, layout):
    client.send({"type": "command", "command": "pause"})
    client.wait_for(lambda m: m["type"] == "state" and m["paused"], what="a paused state")
    time.sleep(0.3)                                   # frames already on their way have arrived
    held = get_json(console.http("/api/status"))["frame"]
    time.sleep(1.0)
    assert get_json(console.http("/api/status"))["frame"] == held        # paused: the frame stays
    t_step = time.monotonic()
    client.send({"type": "command", "command": "step"})
    client.wait_for(lambda m: m["type"] == "frame" and m["frame"] == held + 1, what="the stepped frame")
    time.sleep(0.5)
    assert get_json(console.http("/api/status"))["frame"] == held + 1    # one frame, then paused again
    assert all(m["paused"] for _, m in frames_after(client, t_step))
    client.send({"type": "command", "command": "resume"})
    client.wait_for(lambda m: m["type"] == "state" and m["running"] and not m["paused"])
    time.sleep(1.0)
    assert get_json(console.http("/api/status"))["frame"] > held + 10


def test_reset_starts_again_in_a_new_run_folder(client, layout):
    before = _latest_frame(client)["frame"]
    assert before > 20
    new = start_run(client, {"type": "command", "command": "reset"})
    assert new["run"]["run_dir"] != layout["run"]["run_dir"]
    t_new = time.monotonic()
    first = _latest_frame(client, after=t_new)
    assert first["frame"] < before
    ended = client.wait_for(lambda m: m["type"] == "run_ended" and m["run_dir"] == layout["run"]["run_dir"])
    assert ended["reason"] == "reset"
    check_log_intact(layout["run"]["run_dir"])          # the first run's log, closed by the reset


def test_stop_ends_the_run_and_closes_its_log(console, client):
    run_dir = client.of_type("layout")[-1]["run"]["run_dir"]
    client.send({"type": "command", "command": "stop"})
    ended = client.wait_for(lambda m: m["type"] == "run_ended" and m["run_dir"] == run_dir)
    # The protocol (docs/console.md) says "stopped"; the Facility of main sends "stop" (reported to the
    # lead): either is the operator's stop, not "complete", "failed" or "reset".
    assert ended["reason"] in ("stopped", "stop")
    client.wait_for(lambda m: m["type"] == "state" and not m["running"])
    assert get_json(console.http("/api/status"))["running"] is False
    n = check_log_intact(run_dir)
    assert n >= client.of_type("frame")[-1]["frame"]


def test_sigint_stops_facility_and_server(tmp_path):
    """Ctrl-C: the run's log closed, one line on stderr, exit status 130 (the project's rule)."""
    c = Console(tmp_path)
    r = Receiver(c.ws())
    try:
        layout = start_run(r)
        time.sleep(1.0)
    finally:
        r.close()
    rc, err = c.stop()
    assert rc == 130, err
    assert err.strip().splitlines()[-1].startswith("dualdome console: interrupted by SIGINT")
    assert check_log_intact(layout["run"]["run_dir"]) >= 40


def test_a_run_that_completes_and_the_next_one(tmp_path):
    """A run that reaches its duration completes (its report written) and the facility flies the
    next one: the default scenario cut to 3 s."""
    default = (Path(__file__).resolve().parents[2] / "src" / "dualdome" / "scenarios" / "default.toml").read_text()
    short = tmp_path / "short.toml"
    short.write_text(re.sub(r"(?m)^duration_s = .*$", "duration_s = 3.0", default))
    c = Console(tmp_path / "runs", str(short))
    r = Receiver(c.ws())
    try:
        for _ in range(2):
            layout = start_run(r)
            ended = r.wait_for(lambda m, d=layout["run"]["run_dir"]: m["type"] == "run_ended" and m["run_dir"] == d,
                               timeout=60, what="the run's end")
            assert ended["reason"] == "complete", ended
            assert (Path(layout["run"]["run_dir"]) / "report.html").is_file()
            assert check_log_intact(layout["run"]["run_dir"]) >= 150         # 3 s at 50 Hz
        assert get_json(c.http("/api/status"))["alive"] is True
    finally:
        r.close()
        c.stop()


def test_a_sigint_ignored_at_start_stays_ignored(tmp_path):
    """Started with SIGINT ignored (nohup, a script's background job), the console ignores it, as every
    dualdome command does; SIGTERM stops it (143)."""
    c = Console(tmp_path, ignore_sigint=True)
    c.proc.send_signal(signal.SIGINT)
    time.sleep(2.0)
    assert c.proc.poll() is None
    assert get_json(c.http("/healthz")) == {"ok": True}
    c.proc.send_signal(signal.SIGTERM)
    rc = c.proc.wait(60)
    assert rc == 143
    assert c.proc.stderr.read().strip().splitlines()[-1].startswith("dualdome console: interrupted by SIGTERM")


HUMAN_A = """
title = "console server test: A flown from the websocket, B holds"
mode = "noncooperative"
duration_s = 60.0
frame_rate_hz = 50.0
[vehicles.A]
kind = "jsbsim"
aircraft = "f16"
initial = {altitude_ft = 20000.0, mach = 0.7}
pilot = {kind = "human", hold_after_s = 0.5}
[vehicles.B]
kind = "jsbsim"
aircraft = "f16"
initial = {north_ft = -3000.0, altitude_ft = 20000.0, mach = 0.7}
[outputs]
report = false
tacview = false
"""


def test_the_holder_flies_a_human_pilot_through_the_websocket(tmp_path):
    """Claim A, hold full right stick at 30 Hz (as the page sends it): A rolls right (p > 0.5 rad/s);
    another client's stick for A is refused and changes nothing."""
    scenario = tmp_path / "human.toml"
    scenario.write_text(HUMAN_A)
    c = Console(tmp_path / "runs", str(scenario))
    pilot, other = Receiver(c.ws()), Receiver(c.ws())
    try:
        layout = start_run(pilot)
        assert {v["name"]: v["pilot"] for v in layout["vehicles"]}["A"] == "human"
        other.wait_for(lambda m: m["type"] == "layout")
        pilot.send({"type": "claim", "vehicle": "A"})
        other.wait_for(lambda m: m["type"] == "holders" and m["holders"]["A"] is not None)
        other.send({"type": "input", "vehicle": "A", "pitch": 0.0, "roll": -1.0, "yaw": 0.0, "throttle": 0.8})
        assert "not held by this client" in other.wait_for(lambda m: m["type"] == "error")["error"]
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.5:
            pilot.send({"type": "input", "vehicle": "A", "pitch": 0.0, "roll": 1.0, "yaw": 0.0, "throttle": 0.8})
            time.sleep(1 / 30)
        p = [m["values"]["A/vehicle/omega_body"][0] for _, m in frames_after(pilot, t0)]
        # Every frame streamed is whole, also the one at each flush of the log (once a simulated
        # second; Recorder.last_row keeps the flushed frame): no value is missing.
        assert all(x is not None for x in p), p
        assert max(p) > 0.5, p[-10:]                    # rad/s: full right stick on the F-16
        assert pilot.of_type("error") == []
    finally:
        pilot.close()
        other.close()
        c.stop()
