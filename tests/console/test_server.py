"""The console's web server on a stand-in Facility (console_harness.FakeFacility): what it streams,
what it passes on, what it refuses. The real Facility's end-to-end tests are test_server_live.py,
test_fuzz.py and test_token.py."""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("websockets")

from console_harness import SRC, FakeFacility, Receiver, get_json, http_get, served  # noqa: E402

from dualdome.console import server as srv  # noqa: E402
from dualdome.console.server import ConsoleHub, TokenBucket, create_app  # noqa: E402
from dualdome.errors import DualdomeInputError  # noqa: E402


@pytest.fixture
def fake():
    return FakeFacility()


@pytest.fixture
def console(fake):
    """(facility stand-in, port) of the app served on loopback without a token."""
    with served(create_app(fake, token=None)) as port:
        yield fake, port


def _ws(port, query=""):
    return Receiver(f"ws://127.0.0.1:{port}/ws{query}")


def _frame(k, running=True, paused=False):
    return {"frame": k, "t_s": k / 50.0, "running": running, "paused": paused,
            "timing": {"lateness_p50_ms": 0.1, "lateness_p99_ms": 0.5, "compute_p50_ms": 0.3,
                       "compute_p99_ms": 0.4, "overruns": 0, "real_time_factor": 1.0},
            "values": {"A/vehicle/p": 0.01 * k, "A/ses/alpha": [1.0, float("nan")]}}


def test_hello_then_layout(console):
    fake, port = console
    c = _ws(port)
    try:
        hello = c.wait_for(lambda m: m["type"] == "hello")
        assert hello["protocol"] == 1 and hello["client_id"]
        assert hello["scenarios"] == fake.scenarios() and hello["laws"] == fake.laws()
        assert hello["holders"] == {"A": None, "B": None}
        layout = c.wait_for(lambda m: m["type"] == "layout")
        assert layout["vehicles"] == fake.run_layout["vehicles"]
        assert [m["type"] for _, m in c.received[:2]] == ["hello", "layout"]
    finally:
        c.close()


def test_frames_follow_the_snapshot_and_stop_when_it_stays(console):
    """A frame is sent when the snapshot changed, not while it stays (paused); non-finite floats
    arrive as null (JSON has no NaN)."""
    fake, port = console
    c = _ws(port)
    try:
        c.wait_for(lambda m: m["type"] == "hello")
        for k in range(1, 6):
            fake.snap = _frame(k)
            c.wait_for(lambda m, k=k: m["type"] == "frame" and m["frame"] == k, what=f"frame {k}")
        frame = c.of_type("frame")[-1]
        assert frame["values"]["A/ses/alpha"] == [1.0, None]
        assert frame["timing"]["overruns"] == 0
        n = len(c.of_type("frame"))
        time.sleep(0.3)                      # twelve polls of an unchanged snapshot
        assert len(c.of_type("frame")) == n
        fake.snap = _frame(5, paused=True)   # the same frame, paused: a change
        c.wait_for(lambda m: m["type"] == "frame" and m["paused"])
    finally:
        c.close()


class _StuckSocket:
    """A websocket whose sends block until the test lets them go (a slow client)."""

    def __init__(self):
        self.sent: list[str] = []
        self.go = asyncio.Event()

    async def send_text(self, text):
        await self.go.wait()
        self.sent.append(text)


def test_a_slow_client_skips_frames_never_queues_them(fake):
    """100 frames while the client's send is blocked: afterwards it gets the latest only (a
    latest-value slot, no queue)."""

    async def scenario():
        hub = ConsoleHub(fake)
        sock = _StuckSocket()
        client = hub.connect(sock)
        sender = asyncio.create_task(hub.send_loop(client))
        fake.snap = _frame(0)
        hub.poll_frame()
        await asyncio.sleep(0.01)            # the sender is now blocked in its first send
        for k in range(1, 101):
            fake.snap = _frame(k)
            assert hub.poll_frame()
        sock.go.set()
        await asyncio.sleep(0.05)
        sender.cancel()
        return [json.loads(t) for t in sock.sent]

    sent = asyncio.run(scenario())
    frames = [m["frame"] for m in sent if m["type"] == "frame"]
    assert frames[-1] == 100
    assert len(frames) <= 2, frames          # frame 0 (if it was read before the block) and frame 100


def test_facility_messages_are_broadcast(console):
    fake, port = console
    a, b = _ws(port), _ws(port)
    try:
        for c in (a, b):
            c.wait_for(lambda m: m["type"] == "layout")
        fake.outbox.append({"type": "event", "t_s": 1.0, "source": "A", "kind": "overrun", "message": "late"})
        fake.outbox.append({"type": "state", "running": True, "paused": True, "t_s": 1.0, "frame": 50})
        for c in (a, b):
            c.wait_for(lambda m: m["type"] == "event" and m["kind"] == "overrun")
            c.wait_for(lambda m: m["type"] == "state" and m["paused"])
    finally:
        a.close(), b.close()


def test_commands_are_checked_then_passed_on(console):
    fake, port = console
    c = _ws(port)
    try:
        c.wait_for(lambda m: m["type"] == "layout")
        good = [({"type": "command", "command": "start", "scenario": "other"}, {"command": "start", "scenario": "other"}),
                ({"type": "command", "command": "pause"}, {"command": "pause"}),
                ({"type": "command", "command": "step"}, {"command": "step"}),
                ({"type": "speed", "speed": 0.5}, {"command": "speed", "speed": 0.5}),
                ({"type": "configure", "station": "B", "drive_law": "eq3", "gain_rad_s": 12},
                 {"command": "configure", "station": "B", "drive_law": "eq3", "gain_rad_s": 12.0}),
                ({"type": "systest", "station": "A"}, {"command": "systest", "station": "A"})]
        bad = [{"type": "command", "command": "start", "scenario": "nowhere"},
               {"type": "configure", "station": "C"},
               {"type": "configure", "station": "A", "drive_law": "eq9"},
               {"type": "systest", "station": "Z"}]
        for message, _ in good:
            c.send(message)
        for message in bad:
            c.send(message)
        errors = c.wait_count("error", len(bad))
        assert ["nowhere" in errors[0]["error"], "'C'" in errors[1]["error"], "eq9" in errors[2]["error"],
                "'Z'" in errors[3]["error"]] == [True] * 4
        assert [e["rejected"] for e in errors] == [1, 2, 3, 4]
        assert fake.sent == [expected for _, expected in good]
        assert get_json(f"http://127.0.0.1:{port}/api/status")["rejected_messages"] == len(bad)
    finally:
        c.close()


def test_one_holder_per_vehicle_and_input_only_from_it(console):
    fake, port = console
    a, b = _ws(port), _ws(port)
    try:
        for c in (a, b):
            c.wait_for(lambda m: m["type"] == "layout")
        a_id = a.of_type("hello")[0]["client_id"]
        stick = {"type": "input", "vehicle": "A", "pitch": 0.25, "roll": -0.5, "yaw": 0.0, "throttle": 0.75}
        a.send({"type": "claim", "vehicle": "A"})
        b.wait_for(lambda m: m["type"] == "holders" and m["holders"]["A"] == a_id)
        b.send({"type": "claim", "vehicle": "A"})
        assert "held by client " + a_id in b.wait_for(lambda m: m["type"] == "error")["error"]
        b.send(stick)
        assert "not held by this client" in b.wait_count("error", 2)[1]["error"]
        a.send(stick)
        a.send({"type": "claim", "vehicle": "B"})
        a.send(dict(stick, vehicle="B"))      # B's pilot is not a human one
        assert "'pursuit' pilot" in a.wait_for(lambda m: m["type"] == "error")["error"]
        assert fake.sent == [{"command": "input", "vehicle": "A", "pitch": 0.25, "roll": -0.5, "yaw": 0.0,
                              "throttle": 0.75}]
        a.close()                             # a holder that disconnects releases
        b.wait_for(lambda m: m["type"] == "holders" and m["holders"] == {"A": None, "B": None})
        b.send({"type": "claim", "vehicle": "A"})
        b_id = b.of_type("hello")[0]["client_id"]
        b.wait_for(lambda m: m["type"] == "holders" and m["holders"]["A"] == b_id)
        b.send({"type": "release", "vehicle": "A"})
        b.wait_for(lambda m: m["type"] == "holders" and m["holders"]["A"] is None)
    finally:
        a.close(), b.close()


def test_a_new_layout_keeps_the_holders_of_vehicles_it_still_has(console):
    fake, port = console
    c = _ws(port)
    try:
        c.wait_for(lambda m: m["type"] == "layout")
        me = c.of_type("hello")[0]["client_id"]
        c.send({"type": "claim", "vehicle": "A"})
        c.wait_for(lambda m: m["type"] == "holders" and m["holders"]["A"] == me)
        layout = dict(fake.run_layout, vehicles=[{"name": "A", "pilot": "human"}, {"name": "C", "pilot": "human"}])
        fake.outbox.append(layout)
        c.wait_for(lambda m: m["type"] == "holders" and m["holders"] == {"A": me, "C": None})
    finally:
        c.close()


def test_inputs_over_the_rate_limit_are_dropped_and_counted(console):
    fake, port = console
    c = _ws(port)
    try:
        c.wait_for(lambda m: m["type"] == "layout")
        c.send({"type": "claim", "vehicle": "A"})
        n = 600
        t0 = time.monotonic()
        for i in range(n):
            c.send({"type": "input", "vehicle": "A", "pitch": 0.0, "roll": (i % 100) / 100, "yaw": 0.0,
                    "throttle": 0.5})
        c.send({"type": "command", "command": "pause"})            # after all the inputs
        c.wait_for(lambda m: m["type"] == "error" and "inputs dropped" in m["error"])
        deadline = time.monotonic() + 10
        while {"command": "pause"} not in fake.sent and time.monotonic() < deadline:
            time.sleep(0.02)
        elapsed = time.monotonic() - t0
        passed = sum(1 for s in fake.sent if s["command"] == "input")
        status = get_json(f"http://127.0.0.1:{port}/api/status")
        assert passed + status["dropped_inputs"] == n
        # The bucket lets through its depth plus the rate times the time the inputs took to arrive.
        assert passed <= srv.INPUT_BURST + srv.INPUT_RATE_HZ * elapsed + 1
        assert status["dropped_inputs"] > 0
    finally:
        c.close()


def test_token_bucket_against_its_definition():
    now = [0.0]
    bucket = TokenBucket(10.0, 3, clock=lambda: now[0])
    assert [bucket.take() for _ in range(4)] == [True, True, True, False]
    now[0] = 0.25                             # 2.5 tokens back
    assert [bucket.take() for _ in range(3)] == [True, True, False]
    now[0] = 100.0                            # never more than the depth
    assert sum(bucket.take() for _ in range(10)) == 3


def test_binary_huge_and_oversized_messages(console):
    fake, port = console
    c = _ws(port)
    try:
        c.wait_for(lambda m: m["type"] == "layout")
        c.send(b"\x00\x01binary")
        c.send("x" * 100_000)
        c.send(json.dumps({"type": "claim", "vehicle": "A" * 5000}))
        errors = c.wait_count("error", 3)
        assert "binary" in errors[0]["error"]
        assert "larger than 4096 bytes" in errors[1]["error"] and "larger than" in errors[2]["error"]
        c.send("y" * (srv.WS_MAX_BYTES + 1))    # past uvicorn's frame limit: the connection closes
        deadline = time.monotonic() + 10
        while c.closed_code is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert c.closed_code == 1009
        assert fake.sent == []
    finally:
        c.close()


def test_http_api(console):
    fake, port = console
    status = get_json(f"http://127.0.0.1:{port}/api/status")
    for key in ("t_s", "frame", "running", "paused", "lateness_p50_ms", "lateness_p99_ms", "overruns",
                "delta_peaks_deg", "clients", "rejected_messages"):
        assert key in status
    assert get_json(f"http://127.0.0.1:{port}/api/layout")["vehicles"] == fake.run_layout["vehicles"]
    assert get_json(f"http://127.0.0.1:{port}/api/scenarios") == {"scenarios": fake.scenarios(),
                                                                  "laws": fake.laws()}
    code, body, _ = http_get(f"http://127.0.0.1:{port}/")
    assert code == 200 and "<title" in body.lower()
    assert get_json(f"http://127.0.0.1:{port}/healthz") == {"ok": True}


def _get_with_host(port, host_header, path="/api/status"):
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: {host_header}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    return int(data.split(b" ", 2)[1])


def test_loopback_console_answers_only_loopback_host_names(console):
    """Without a token the console answers only a loopback Host: a page of another site whose name
    was rebound to 127.0.0.1 (DNS rebinding) gets 403."""
    _, port = console
    assert _get_with_host(port, f"127.0.0.1:{port}") == 200
    assert _get_with_host(port, f"localhost:{port}") == 200
    assert _get_with_host(port, f"[::1]:{port}") == 200
    assert _get_with_host(port, f"evil.example:{port}") == 403


def test_token_on_a_stand_in(fake):
    """The token on every path but /healthz: query, cookie (set when the page came with the token),
    Authorization header; the websocket closes with 1008 without it, or from another origin."""
    token = "s3cret-token"
    with served(create_app(fake, token=token)) as port:
        base = f"http://127.0.0.1:{port}"
        for path in ("/", "/api/status", "/api/layout", "/api/scenarios", "/static/x.js"):
            assert http_get(base + path)[0] == 403, path
            assert http_get(base + path + "?token=wrong")[0] == 403, path
        assert http_get(base + "/healthz")[0] == 200
        code, _, headers = http_get(base + "/?token=" + token)
        assert code == 200
        cookie = headers.get("set-cookie")
        assert cookie.startswith(f"{srv.TOKEN_COOKIE}={token}") and "httponly" in cookie.lower()
        req = urllib.request.Request(base + "/api/status",
                                                           headers={"Cookie": f"{srv.TOKEN_COOKIE}={token}"})
        with urllib.request.urlopen(req, timeout=10) as r:
            assert r.status == 200
        req = urllib.request.Request(base + "/api/status",
                                                           headers={"Authorization": f"token {token}"})
        with urllib.request.urlopen(req, timeout=10) as r:
            assert r.status == 200
        for query in ("", "?token=wrong"):
            c = _ws(port, query)
            c.thread.join(10)
            assert c.closed_code == 1008 and c.received == []
        c = _ws(port, f"?token={token}")
        try:
            c.wait_for(lambda m: m["type"] == "hello")
        finally:
            c.close()
        c = Receiver(f"ws://127.0.0.1:{port}/ws?token={token}", origin="http://evil.example")
        c.thread.join(10)
        assert c.closed_code == 1008


def test_bind_errors_name_the_option():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(DualdomeInputError, match=f"--port: port {port} on 127.0.0.1 is in use"):
            srv.bind_socket("127.0.0.1", port)
    with pytest.raises(DualdomeInputError, match="--host: cannot use 'no.such.host.invalid'"):
        srv.bind_socket("no.such.host.invalid", 0)


def test_cli_port_in_use_and_bad_host_one_line_exit_2(tmp_path):
    import os

    env = dict(os.environ, PYTHONPATH=str(SRC))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        for args, needle in ((["--port", str(port)], "is in use"), (["--host", "no.such.host.invalid"], "--host"),
                             (["--port", "70000"], "--port"), (["--speed", "0"], "--speed"),
                             ([str(tmp_path / "missing.toml"), "--port", "0"], "missing.toml")):
            r = subprocess.run([sys.executable, "-m", "dualdome", "console", *args, "--out", str(tmp_path / "o")],
                               capture_output=True, text=True, env=env, timeout=120)
            assert r.returncode == 2, (args, r.stderr)
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1 and needle in lines[0], (args, r.stderr)
    assert not (tmp_path / "o").exists()


def test_loopback_names():
    assert all(srv.is_loopback(h) for h in ("127.0.0.1", "127.1.2.3", "::1", "[::1]", "localhost", "LOCALHOST"))
    assert not any(srv.is_loopback(h) for h in ("0.0.0.0", "::", "192.0.2.1", "example.org"))
    assert srv.console_url("::1", 80, None) == "http://[::1]:80/"
    assert srv.console_url("0.0.0.0", 8765, "abc") == "http://0.0.0.0:8765/?token=abc"

