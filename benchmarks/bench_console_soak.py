"""Soak of the console: the default scenario at real time for N seconds with a browser's load on it.

``dualdome console`` (the real web server and the real Facility process) on a free loopback port;
this script is the page: one websocket client that reads every frame the server streams (and parses
it, as a page does). The default scenario lasts 150 s, so a soak longer than one run starts the next
run when one ends ("start" again, as an operator would): 600 s are four runs back to back.

Reported (JSON on stdout, or into ``--json FILE``):

* per run: the loop's own lateness p50/p99 (ms), compute p99 (ms), overruns and real-time factor, as
  the last frame of the run reports them (the Facility's statistics over the run), the frames the run
  flew and the frames received per second of its wall time;
* over the soak: the largest lateness p99, the median p50, all overruns, frames received per second;
* CPU of each process over the soak (% of one core): the server, the facility process and its
  children (the stations' process), multiprocessing's resource tracker, and this client;
* the machine: CPUs and load average at the end (this machine is shared: read the figures with it).

Run: ``python3 benchmarks/bench_console_soak.py [--seconds 600] [--speed 1] [--baseline] [--json OUT]``
(with ``PYTHONPATH=src`` in a source tree). ``--baseline`` is the yardstick: the same soak with no
client streaming (each run started by a client that leaves; the figures from ``/api/status``, read once
a second). ``DUALDOME_NO_FIFO=1`` in the environment keeps the loop off ``SCHED_FIFO``. A 20 s version runs in the tests
(tests/console/test_server_soak.py), which prints these figures and asserts only behaviour.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

URL_RE = re.compile(r"dualdome console: (http://\S+)")
CLOCK_TICKS_HZ = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float | None:
    """User + system CPU time of process ``pid``, s (None: gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_HZ


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _role(pid: int) -> str:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return "gone"
    return "resource_tracker" if "resource_tracker" in cmd else "facility"


def process_tree(root: int) -> dict[int, str]:
    """pid -> role ("server", "facility", "resource_tracker") of ``root`` (the console) and below."""
    roles = {root: "server"}
    todo = [(c, None) for c in _children(root)]
    while todo:
        pid, parent_role = todo.pop()
        roles[pid] = parent_role or _role(pid)      # a child of the facility is the facility's
        todo += [(c, roles[pid]) for c in _children(pid)]
    return roles


class CpuMeter:
    """CPU of the console's processes between :meth:`start` and :meth:`stop`, by role."""

    def __init__(self, root: int):
        self.root = root
        self.t0 = self.t1 = 0.0
        self.before: dict[int, tuple[str, float]] = {}
        self.peak: dict[int, tuple[str, float]] = {}

    def _read(self) -> dict[int, tuple[str, float]]:
        return {pid: (role, cpu) for pid, role in process_tree(self.root).items()
                if (cpu := _cpu_s(pid)) is not None}

    def start(self) -> None:
        self.t0, self.before = time.monotonic(), self._read()
        self.client0 = time.process_time()

    def sample(self) -> None:
        """Keep each process's latest CPU time (a run's stations' process ends with its run)."""
        for pid, value in self._read().items():
            self.peak[pid] = value

    def stop(self) -> dict:
        self.sample()
        self.t1 = time.monotonic()
        wall = self.t1 - self.t0
        by_role: dict[str, float] = {}
        for pid, (role, cpu) in self.peak.items():
            base = self.before.get(pid, (role, 0.0))[1]
            by_role[role] = by_role.get(role, 0.0) + (cpu - base)
        by_role["client"] = time.process_time() - self.client0
        return {role: round(100.0 * cpu / wall, 1) for role, cpu in sorted(by_role.items())}


def start_console(out_dir: Path, scenario: str | None, speed: float) -> tuple[subprocess.Popen, str]:
    """``dualdome console`` on a free loopback port; returns the process and its URL."""
    args = [sys.executable, "-m", "dualdome", "console"] + ([scenario] if scenario else [])
    args += ["--port", "0", "--out", str(out_dir), "--speed", str(speed)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            raise RuntimeError(f"dualdome console ended ({proc.wait()}): {proc.stderr.read()}")
        if (m := URL_RE.search(line)):
            # Keep both pipes drained: a console whose pipe filled would block on its next line.
            proc.stderr_lines = []
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
            threading.Thread(target=lambda: proc.stderr_lines.extend(proc.stderr), daemon=True).start()
            return proc, m.group(1)
    proc.kill()
    raise RuntimeError("dualdome console printed no URL")


def _run_figures(frames: list[tuple[float, dict]], run_dir: str | None) -> dict:
    t_first, first = frames[0]
    t_last, last = frames[-1]
    timing = last.get("timing", {})
    wall = t_last - t_first
    return {"run_dir": run_dir, "frames_flown": last["frame"], "t_s": last["t_s"],
            "frames_received": len(frames),
            "frames_received_per_s": round((len(frames) - 1) / wall, 1) if wall > 0 else None,
            **{k: timing.get(k) for k in ("lateness_p50_ms", "lateness_p99_ms", "compute_p50_ms",
                                          "compute_p99_ms", "overruns", "real_time_factor")}}


async def _stream(ws_url: str, seconds: float, meter: CpuMeter) -> tuple[list[dict], dict]:
    import websockets

    runs: list[dict] = []
    counts = {"messages": 0, "frames": 0, "events": 0, "errors": 0}
    async with websockets.connect(ws_url, max_size=None, open_timeout=60) as ws:
        await ws.send(json.dumps({"type": "command", "command": "start"}))
        frames: list[tuple[float, dict]] = []
        run_dir = None
        t_end = None
        last_sample = 0.0
        while True:
            now = time.monotonic()
            if t_end is not None and now >= t_end:
                break
            # Until the first frame the run may be compiling (a cold numba cache: about 70 s here).
            quiet_s = 30.0 if t_end is not None else 300.0
            try:
                text = await asyncio.wait_for(ws.recv(), timeout=quiet_s)
            except asyncio.TimeoutError:
                raise RuntimeError(f"no message from the console for {quiet_s:g} s") from None
            message = json.loads(text)           # the page parses every message too
            counts["messages"] += 1
            kind = message.get("type")
            if kind == "frame" and message.get("running"):
                if t_end is None:                # the soak starts with the first running frame
                    meter.start()
                    t_end = time.monotonic() + seconds
                frames.append((time.monotonic(), message))
                counts["frames"] += 1
            elif kind == "layout":
                run_dir = message["run"]["run_dir"]
            elif kind == "event":
                counts["events"] += 1
            elif kind == "error":
                counts["errors"] += 1
            elif kind == "run_ended":
                if frames:
                    runs.append(dict(_run_figures(frames, run_dir), reason=message.get("reason")))
                frames = []
                if t_end is not None and time.monotonic() < t_end:
                    await ws.send(json.dumps({"type": "command", "command": "start"}))
            if now - last_sample > 5.0:
                meter.sample()
                last_sample = now
        if frames:
            runs.append(dict(_run_figures(frames, run_dir), reason="soak ended"))
    return runs, counts


async def _idle(ws_url: str, status_url: str, seconds: float, meter: CpuMeter) -> tuple[list[dict], dict]:
    """The baseline: the console runs with no client streaming. A client starts each run and leaves;
    the run's figures come from ``/api/status``, read once a second."""
    import urllib.request

    import websockets

    async def start() -> None:
        async with websockets.connect(ws_url, max_size=None, open_timeout=60) as ws:
            await ws.send(json.dumps({"type": "command", "command": "start"}))
            while True:
                message = json.loads(await asyncio.wait_for(ws.recv(), timeout=300.0))
                if message.get("type") == "frame" and message.get("running"):
                    return

    def status() -> dict:
        with urllib.request.urlopen(status_url, timeout=10) as r:
            return json.loads(r.read())

    runs: list[dict] = []
    await start()
    meter.start()
    t_end = time.monotonic() + seconds
    last = status()
    while time.monotonic() < t_end:
        await asyncio.sleep(1.0)
        meter.sample()
        now = status()
        if not now["running"]:
            runs.append(_status_figures(last, "ended"))
            await start()
            now = status()
        last = now
    runs.append(_status_figures(last, "soak ended"))
    return runs, {"messages": 0, "frames": 0, "events": 0, "errors": 0}


def _status_figures(status: dict, reason: str) -> dict:
    return {"run_dir": status.get("run_dir"), "frames_flown": status.get("frame"), "t_s": status.get("t_s"),
            "frames_received": 0, "frames_received_per_s": None,
            **{k: status.get(k) for k in ("lateness_p50_ms", "lateness_p99_ms", "compute_p50_ms",
                                          "compute_p99_ms", "overruns", "real_time_factor")},
            "reason": reason}


def soak(seconds: float = 600.0, scenario: str | None = None, speed: float = 1.0,
         out_dir: Path | None = None, stream: bool = True) -> dict:
    """Run the soak; returns its figures (see the module's docstring).

    Parameters
    ----------
    seconds : wall time of the soak, s, from the first running frame
    scenario : scenario file for the console (None: the embedded default scenario)
    speed : real-time factor, dimensionless
    out_dir : the console's run folders (None: a temporary folder, removed afterwards)
    stream : a client reads every frame (the soak); False: none does (the baseline: the console idle
        beside the loop, each run started by a client that leaves)
    """
    with tempfile.TemporaryDirectory(prefix="console-soak-") as tmp:
        out = Path(out_dir) if out_dir is not None else Path(tmp)
        proc, url = start_console(out, scenario, speed)
        try:
            ws_url = url.replace("http://", "ws://", 1).split("?")[0].rstrip("/") + "/ws"
            meter = CpuMeter(proc.pid)
            if stream:
                runs, counts = asyncio.run(_stream(ws_url, seconds, meter))
            else:
                status_url = url.split("?")[0].rstrip("/") + "/api/status"
                runs, counts = asyncio.run(_idle(ws_url, status_url, seconds, meter))
            cpu = meter.stop()
            wall = meter.t1 - meter.t0
        finally:
            # SIGTERM: a script's background job (how a soak is often started) has SIGINT ignored.
            proc.send_signal(signal.SIGTERM)
            try:
                rc = proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
    p99 = [r["lateness_p99_ms"] for r in runs if r["lateness_p99_ms"] is not None]
    p50 = [r["lateness_p50_ms"] for r in runs if r["lateness_p50_ms"] is not None]
    return {
        "seconds": round(wall, 1), "scenario": scenario or "default", "speed": speed,
        "client": "reads every frame" if stream else "none (baseline)",
        "scheduler": "SCHED_OTHER (DUALDOME_NO_FIFO)" if os.environ.get("DUALDOME_NO_FIFO") else
                     "SCHED_FIFO where allowed (the facility's default)",
        "runs": runs,
        "lateness_p99_ms_max": max(p99) if p99 else None,
        "lateness_p50_ms_median": statistics.median(p50) if p50 else None,
        "overruns_total": sum(r["overruns"] or 0 for r in runs),
        "frames_received": counts["frames"],
        "frames_received_per_s": round(counts["frames"] / wall, 1) if wall > 0 else None,
        "messages": counts, "cpu_percent_of_one_core": cpu, "console_exit_status": rc,
        "console_stderr_tail": "".join(getattr(proc, "stderr_lines", [])[-5:]),
        "machine": {"cpus": os.cpu_count(), "load_average_1_5_15": [round(x, 2) for x in os.getloadavg()]},
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="wall time of the soak, s (default 600)")
    parser.add_argument("--scenario", default=None, help="scenario file (default: the embedded default)")
    parser.add_argument("--speed", type=float, default=1.0, help="real-time factor (default 1)")
    parser.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    parser.add_argument("--baseline", action="store_true",
                        help="no client streams (the console idle beside the loop): the yardstick")
    args = parser.parse_args(argv)
    figures = soak(args.seconds, args.scenario, args.speed, stream=not args.baseline)
    text = json.dumps(figures, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
