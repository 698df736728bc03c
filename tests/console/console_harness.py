"""The console tests' helpers (console_harness.py): a stand-in Facility for the server's unit tests,
the app served by uvicorn in a thread, and the real console (``dualdome console``, real Facility) as a
subprocess."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
URL_RE = re.compile(r"dualdome console: (http://\S+)")


class FakeFacility:
    """The Facility's API (docs/console.md) with a run that moves only when a test says so: what the
    server sends is recorded in ``sent``; a test sets ``snap``, queues ``outbox`` and ``run_layout``."""

    def __init__(self, vehicles=(("A", "human"), ("B", "pursuit")), stations=("A", "B")):
        self.sent: list[dict] = []
        self.outbox: list[dict] = []
        self.snap: dict | None = None
        self.run_layout = {
            "type": "layout",
            "run": {"scenario": "default", "title": "fake", "run_dir": "/tmp/none", "frame_rate_hz": 50.0,
                    "duration_s": 10.0, "speed": 1.0, "mode": "realtime"},
            "vehicles": [{"name": n, "pilot": k} for n, k in vehicles],
            "stations": [{"name": s, "target": "B", "drive_law": "eq4", "gain_rad_s": 20.0} for s in stations],
            "channels": {}, "servos": {}}
        self.closed = False

    def send(self, command):
        self.sent.append(command)

    def messages(self):
        out, self.outbox = self.outbox, []
        return out

    def snapshot(self):
        return self.snap

    def status(self):
        return {"t_s": 0.0, "frame": 0, "running": False, "paused": False, "lateness_p50_ms": 0.0,
                "lateness_p99_ms": 0.0, "overruns": 0, "real_time_factor": 1.0, "delta_peaks_deg": {},
                "run_dir": None, "scenario": "default", "events": 0}

    def layout(self):
        return self.run_layout

    def scenarios(self):
        return ["default", "other"]

    def laws(self):
        return ["eq3", "eq4", "frozen"]

    def close(self):
        self.closed = True


@contextlib.contextmanager
def served(app, host="127.0.0.1"):
    """Serve ``app`` with the console's uvicorn configuration in a thread on a free port of
    ``host``; yields the port."""
    import uvicorn

    from dualdome.console.server import bind_socket, server_config

    sock = bind_socket(host, 0)
    server = uvicorn.Server(server_config(app, sock))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.02)
    try:
        yield sock.getsockname()[1]
    finally:
        server.should_exit = True
        thread.join(10)
        sock.close()


def http_get(url: str, timeout: float = 10.0):
    """(status, body text, headers) of a GET of ``url`` (an HTTP error's status too)."""
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.status, r.read().decode(), r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode(), e.headers


def get_json(url: str):
    status, body, _ = http_get(url)
    assert status == 200, (status, body)
    return json.loads(body)


class Receiver:
    """A websocket client (the ``websockets`` library's sync client) whose every incoming message is
    read by a thread and kept by type: a test can count frames while it sends."""

    def __init__(self, url: str, **kwargs):
        from websockets.sync.client import connect

        # Entered by hand: the reader thread iterates while the test sends from its own thread.
        self._connection = connect(url, open_timeout=20, max_size=None, **kwargs)
        self.ws = self._connection.__enter__()
        self.lock = threading.Condition()
        self.received: list[tuple[float, dict]] = []     # (monotonic time s, message)
        self.closed_code = None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        from websockets.exceptions import ConnectionClosed

        try:
            for text in self.ws:
                message = json.loads(text)
                with self.lock:
                    self.received.append((time.monotonic(), message))
                    self.lock.notify_all()
        except ConnectionClosed:
            pass
        finally:
            with self.lock:
                self.closed_code = self.ws.close_code if self.ws.close_code is not None else -1
                self.lock.notify_all()

    def of_type(self, kind: str) -> list[dict]:
        with self.lock:
            return [m for _, m in self.received if m.get("type") == kind]

    def wait_for(self, predicate, timeout: float = 15.0, what: str = "a message"):
        """The first received message ``predicate`` accepts (waiting up to ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        with self.lock:
            seen = 0
            while True:
                for _, m in self.received[seen:]:
                    if predicate(m):
                        return m
                seen = len(self.received)
                left = deadline - time.monotonic()
                if left <= 0 or self.closed_code is not None:
                    raise AssertionError(f"no {what} within {timeout} s; last: {[m.get('type') for _, m in self.received[-5:]]}")
                self.lock.wait(left)

    def wait_count(self, kind: str, n: int, timeout: float = 15.0) -> list[dict]:
        deadline = time.monotonic() + timeout
        with self.lock:
            while len([1 for _, m in self.received if m.get("type") == kind]) < n:
                left = deadline - time.monotonic()
                if left <= 0 or self.closed_code is not None:
                    raise AssertionError(f"fewer than {n} {kind!r} messages within {timeout} s")
                self.lock.wait(left)
        return self.of_type(kind)

    def send(self, message):
        self.ws.send(message if isinstance(message, (str, bytes)) else json.dumps(message))

    def close(self):
        with contextlib.suppress(Exception):
            self._connection.__exit__(None, None, None)
        self.thread.join(5)


class Console:
    """``dualdome console`` started as a subprocess (the real server and the real Facility)."""

    def __init__(self, out_dir: Path, *args: str, host: str = "127.0.0.1", ignore_sigint: bool = False):
        env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""),
                   PYTHONUNBUFFERED="1")
        self.out_dir = out_dir
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "dualdome", "console", *args, "--host", host, "--port", "0", "--out", str(out_dir)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
            preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None)
        self.lines: list[str] = []
        deadline = time.monotonic() + 120
        self.url = None
        while self.url is None:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError(f"dualdome console ended: {self.proc.wait()} {self.proc.stderr.read()}")
            self.lines.append(line)
            if (m := URL_RE.search(line)):
                self.url = m.group(1)
            if time.monotonic() > deadline:
                raise RuntimeError("dualdome console printed no URL")
        threading.Thread(target=self._drain, daemon=True).start()
        parts = urllib.parse.urlsplit(self.url)
        self.port = parts.port
        self.query = ("?" + parts.query) if parts.query else ""
        self.token = urllib.parse.parse_qs(parts.query).get("token", [None])[0]

    def _drain(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    def http(self, path: str = "/", host: str = "127.0.0.1", with_token: bool = True) -> str:
        return f"http://{host}:{self.port}{path}" + (self.query if with_token else "")

    def ws(self, host: str = "127.0.0.1", with_token: bool = True) -> str:
        return f"ws://{host}:{self.port}/ws" + (self.query if with_token else "")

    def stop(self, timeout: float = 60.0) -> tuple[int, str]:
        """SIGINT, then the exit status and stderr."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        return rc, self.proc.stderr.read()



def start_run(client: "Receiver", command: dict | None = None, timeout: float = 300.0) -> dict:
    """Send a start (or ``command``) and wait for the new run's layout and its first running frame;
    returns the layout. The timeout covers a cold numba cache (CI starts on an empty one: the first
    run's kernels compile for about 70 s on this machine)."""
    before = len(client.of_type("layout"))
    client.send(command or {"type": "command", "command": "start"})
    client.wait_count("layout", before + 1, timeout=timeout)
    layout = client.of_type("layout")[before]
    client.wait_for(lambda m: m["type"] == "frame" and m["running"] and not m["paused"],
                    timeout=timeout, what="a running frame")
    return layout


def frames_after(client: "Receiver", t0: float) -> list[tuple[float, dict]]:
    """(arrival time s, frame) of every frame received after monotonic time ``t0``."""
    with client.lock:
        return [(t, m) for t, m in client.received if t >= t0 and m.get("type") == "frame"]


def check_log_intact(run_dir) -> int:
    """Open the run's log; every channel has one row per frame. Returns the frame count."""
    from dualdome.job import LOG_NAME
    from dualdome.sim.recorder import channel_paths, n_frames, open_log

    with open_log(Path(run_dir) / LOG_NAME) as log:
        n = n_frames(log)
        assert n > 0
        paths = channel_paths(log)
        assert paths
        for path in paths:
            assert log[path][...].shape[0] == n, path
    return n
