"""The facility process: the dual simulator flown in real time for the control console.

The console's web server (:mod:`dualdome.console.server`) never runs simulation code: the
frames are computed in a second OS process, started here with multiprocessing's "spawn" (a
fresh interpreter: nothing of the server's threads or event loop is inherited), so that the
server's work (JSON, websockets, the page's requests) never holds the GIL a frame is waiting
for. The two talk through

* a pipe: the server's commands (start, pause, resume, step, reset, stop, configure, speed,
  input, systest, quit) to the facility, and the facility's messages (layout, state, event,
  run_ended, systest, error) back; the facility reads its commands once per frame (the
  pacer's ``poll``) and every 5 ms while paused or idle;
* one shared-memory block per run holding the latest frame: a header (frame, time, running,
  paused, the pacer's timing summary, the peaks of Δ per station) and the recorder's row of that
  frame as it was written to the log (its float64, int8 and text records, byte for byte),
  behind a sequence lock (the writer makes the sequence number odd while it writes; a reader
  keeps a copy only when it read the same even number before and after), so the loop never
  waits for a reader and a reader never sees half a frame.

Each run writes a run folder ``out_dir/run-NNN`` through :func:`dualdome.job.run_scenario`,
paced by a :class:`~dualdome.sim.realtime.Pacer`: the log as ``dualdome run`` writes it (with
the ``realtime/*`` timing channels), the report and replay when the run completes; a run the
operator stops or resets is closed as interrupted "by the operator" (no report, as for a run a
signal stops). Table 1 exceedances are found live (each channel component's first crossing of
its limit) and sent as events, with the run's own events (ground impact, fuel, overruns).

The protocol of messages and commands is in ``docs/console.md``.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import signal
import time
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np

from ..errors import DualdomeInputError

_HEADER = ("seq", "frame", "t_s", "running", "paused", "lateness_p50_ms", "lateness_p99_ms",
           "compute_p50_ms", "compute_p99_ms", "overruns", "real_time_factor", "slips")
_H = {name: i for i, name in enumerate(_HEADER)}
_HEADER_WORDS = 16                   # float64 words before the per-station peaks (room to grow)
IDLE_POLL_S = 0.005                  # how often an idle facility reads its commands, s
SUMMARY_EVERY = 10                   # frames between updates of the timing summary in the header
START_TIMEOUT_S = 180.0              # the facility process's imports and first answer, s
COMMANDS = ("start", "pause", "resume", "step", "reset", "stop", "configure", "speed", "input",
            "systest", "quit")


# ====================================================================== the server's side

class Facility:
    """The facility process, seen from the web server (all calls return at once).

    Parameters
    ----------
    scenario : str, Path or None
        The scenario flown by a "start" without a name (None: the embedded default).
    out_dir : Path
        Where each run's folder (``run-NNN``) is written.
    speed : float
        Simulated seconds per wall-clock second of the runs (1: real time).
    """

    def __init__(self, scenario=None, *, out_dir: Path = Path("dualdome-console"), speed: float = 1.0):
        self.scenario = None if scenario is None else str(scenario)
        self.out_dir = Path(out_dir)
        self.speed = float(speed)
        self._conn = None
        self._proc = None
        self._inbox: list[dict] = []
        self._layout: dict | None = None
        self._shm: shared_memory.SharedMemory | None = None
        self._views = None
        self._snapshot: dict | None = None
        self._snapshot_seq = -1.0
        self._info: dict = {"scenarios": [], "laws": []}
        self._state = {"running": False, "paused": False}
        self._events = 0
        self._run_dir = ""

    # -------------------------------------------------------------- process

    def start_process(self, timeout: float = START_TIMEOUT_S) -> None:
        """Spawn the facility process and wait up to ``timeout`` s for its first answer (its imports
        take seconds)."""
        from ..sim.realtime import Pacer

        Pacer(0.02, self.speed)                               # a bad speed is refused here, by name
        ctx = mp.get_context("spawn")
        parent, child = ctx.Pipe(duplex=True)
        config = {"scenario": self.scenario, "out_dir": str(self.out_dir), "speed": self.speed}
        # Not a daemon: a daemonic process may not start children, and a completed run's report
        # draws its figures in a forked child (outputs/report.py). close() ends the process; if the
        # server dies without it, the facility reads EOF on its pipe and ends by itself.
        self._proc = ctx.Process(target=facility_main, args=(child, config), name="dualdome-facility",
                                 daemon=False)
        self._proc.start()
        child.close()
        self._conn = parent
        try:
            if not parent.poll(timeout):
                raise EOFError
            ready = parent.recv()
        except (EOFError, OSError):
            code = self._proc.exitcode
            self.close()
            raise RuntimeError(f"the facility process did not start (exit status {code}; within "
                               f"{timeout:g} s); a program that starts it must guard its main code with "
                               f"`if __name__ == \"__main__\":` (multiprocessing's spawn imports it again)") from None
        if ready.get("type") == "error":
            self.close()
            raise DualdomeInputError(ready["error"])
        self._info = ready

    def send(self, command: dict) -> None:
        """Pass one ``command`` (a dict, already validated by the server) to the facility process."""
        if self._conn is None:
            raise RuntimeError("the facility process is not running")
        try:
            self._conn.send(command)
        except (BrokenPipeError, OSError):
            self._inbox.append({"type": "error", "error": "the facility process has ended"})

    def messages(self) -> list[dict]:
        """The facility's messages since the last call (the layout, state changes, events ...)."""
        conn = self._conn
        while conn is not None:
            try:
                if not conn.poll(0):
                    break
                msg = conn.recv()
            except (EOFError, OSError):
                self._inbox.append({"type": "error", "error": "the facility process has ended"})
                self._conn = None
                break
            self._note(msg)
            self._inbox.append(msg)
        out, self._inbox = self._inbox, []
        return out

    def _note(self, msg: dict) -> None:
        kind = msg.get("type")
        if kind == "layout":
            self._attach(msg)
        elif kind == "state":
            self._state = {"running": msg["running"], "paused": msg["paused"]}
        elif kind == "event":
            self._events += 1
        elif kind == "run_ended":
            self._state = {"running": False, "paused": False}

    def _attach(self, layout: dict) -> None:
        """Map the run's shared memory block (named in its layout message)."""
        self._detach()
        private = layout.pop("_shared")
        self._layout = layout
        self._run_dir = layout["run"]["run_dir"]
        self._events = 0
        # The facility process created the block and unlinks it when its run ends (the two
        # processes share one resource tracker: spawn hands the server's to the facility).
        self._shm = shared_memory.SharedMemory(name=private["name"])
        buf = self._shm.buf
        n_head = private["header_words"]
        head = np.ndarray((n_head,), np.float64, buf, 0)
        offset = 8 * n_head
        rows = {}
        for kind, (dtype, width) in private["rows"].items():
            dt = np.dtype(dtype)
            rows[kind] = np.ndarray((width,), dt, buf, offset)
            offset += dt.itemsize * width
        self._views = (head, rows, private["places"], private["stations"])
        self._snapshot, self._snapshot_seq = None, -1.0

    def _detach(self) -> None:
        self._views = None
        if self._shm is not None:
            try:
                self._shm.close()
            except BufferError:               # a numpy view still held by a reader: the OS frees it later
                pass
            self._shm = None

    def snapshot(self) -> dict | None:
        """The latest frame: frame, t_s, running, paused, timing, values (by channel path); None before a run."""
        if self._views is None:
            return None
        head, rows, places, stations = self._views
        for _ in range(100):                          # the sequence lock: retry while the writer writes
            seq = head[0]
            if seq == self._snapshot_seq:
                return self._snapshot
            if seq % 2.0 == 1.0:
                time.sleep(0)
                continue
            h = head.copy()
            copies = {kind: r.copy() for kind, r in rows.items()}
            if head[0] == seq:
                break
        else:
            return self._snapshot
        if h[_H["frame"]] < 0:
            return None
        values = {}
        for path, (kind, start, stop, shape, dtype) in places.items():
            col = copies[kind][start:stop]
            if kind == "S":
                values[path] = bytes(col[0]).rstrip(b"\0").decode("utf-8", "replace")
            elif shape:
                values[path] = [float(x) for x in col]
            else:
                values[path] = float(col[0])
        peaks = {s: {"dX": float(h[_HEADER_WORDS + 3 * i]), "dY": float(h[_HEADER_WORDS + 3 * i + 1]),
                     "dZ": float(h[_HEADER_WORDS + 3 * i + 2])} for i, s in enumerate(stations)}
        snap = {"frame": int(h[_H["frame"]]), "t_s": float(h[_H["t_s"]]), "running": bool(h[_H["running"]]),
                "paused": bool(h[_H["paused"]]),
                "timing": {k: _finite_or_none(h[_H[k]]) for k in ("lateness_p50_ms", "lateness_p99_ms",
                                                                   "compute_p50_ms", "compute_p99_ms",
                                                                   "real_time_factor")},
                "values": values, "delta_peaks_deg": peaks}
        snap["timing"]["overruns"] = int(h[_H["overruns"]])
        snap["timing"]["slips"] = int(h[_H["slips"]])
        self._snapshot, self._snapshot_seq = snap, seq
        return snap

    def status(self) -> dict:
        """The body of ``GET /api/status``."""
        snap = self.snapshot()
        timing = snap["timing"] if snap else {}
        run = (self._layout or {}).get("run", {})
        return {"t_s": snap["t_s"] if snap else 0.0, "frame": snap["frame"] if snap else 0,
                "running": self._state["running"], "paused": self._state["paused"],
                "lateness_p50_ms": timing.get("lateness_p50_ms"), "lateness_p99_ms": timing.get("lateness_p99_ms"),
                "compute_p50_ms": timing.get("compute_p50_ms"), "compute_p99_ms": timing.get("compute_p99_ms"),
                "overruns": timing.get("overruns", 0), "real_time_factor": timing.get("real_time_factor"),
                "delta_peaks_deg": snap["delta_peaks_deg"] if snap else {},
                "run_dir": self._run_dir, "scenario": run.get("scenario", ""), "events": self._events,
                "alive": self.alive}

    def layout(self) -> dict | None:
        """The present run's layout message (None before the first run)."""
        return self._layout

    def scenarios(self) -> list[str]:
        """The scenario names the "start" command accepts."""
        return list(self._info.get("scenarios", []))

    def laws(self) -> list[str]:
        """The drive laws a station may be configured with."""
        return list(self._info.get("laws", []))

    @property
    def alive(self) -> bool:
        """Whether the facility process is running."""
        return self._proc is not None and self._proc.is_alive()

    def close(self, timeout: float = 30.0) -> None:
        """Stop the run (its log closed, marked interrupted unless it had finished) and the process,
        waiting up to ``timeout`` s for it to end before it is killed."""
        if self._conn is not None:
            try:
                self._conn.send({"command": "quit"})
            except (BrokenPipeError, OSError):
                pass
        if self._proc is not None:
            self._proc.join(timeout)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(5.0)
            self._proc = None
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        self._detach()


def _finite_or_none(x: float):
    return float(x) if math.isfinite(x) else None


# ====================================================================== the facility process

def facility_main(conn, config: dict) -> None:
    """The facility process's body (spawned by :meth:`Facility.start_process`): ``conn`` is its end
    of the pipe, ``config`` the scenario, out_dir and speed it was started with."""
    # The server owns the terminal: it stops this process with "quit" (a Ctrl-C reaches both).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    try:
        facility = _FacilityLoop(conn, config)
    except DualdomeInputError as exc:                  # the user's scenario: its own one line
        conn.send({"type": "error", "error": str(exc)})
        return
    except Exception as exc:                           # noqa: BLE001 -- reported to the server
        conn.send({"type": "error", "error": f"{type(exc).__name__}: {exc}"})
        return
    conn.send({"type": "ready", "scenarios": facility.scenario_names(), "laws": facility.laws})
    facility.serve()


class _Quit(Exception):
    """The server asked the facility to end (or its pipe closed)."""


class _FacilityLoop:
    """What runs in the facility process: commands while idle, paced runs (module docstring)."""

    def __init__(self, conn, config: dict):
        from ..gimbal.drive_laws import LAWS
        from ..sim.scenario import load_scenario

        self.conn = conn
        self.out_dir = Path(config["out_dir"])
        self.speed = float(config["speed"])
        self.default = config["scenario"]
        load_scenario(self.default)                    # a scenario that does not load ends the start here
        self.laws = sorted(LAWS)
        self.settings: dict[str, dict] = {}            # station -> fields set by "configure"
        self.next_run = self._first_free_run()
        self.quitting = False                          # "quit" arrived during a run

    # -------------------------------------------------------------- scenarios

    def scenario_names(self) -> list[str]:
        """"default" (the scenario the console was started with) and the *.toml files beside it."""
        names = ["default"]
        folder = Path(self.default).resolve().parent if self.default else None
        if folder is not None:
            names += sorted(p.stem for p in folder.glob("*.toml") if p.stem != "default")
        return names

    def _scenario(self, name: str | None):
        from ..sim.scenario import load_scenario, with_station_settings

        if name in (None, "", "default"):
            scenario = load_scenario(self.default)
        else:
            if name not in self.scenario_names():
                raise DualdomeInputError(f"scenario: no scenario {name!r} (one of {', '.join(self.scenario_names())})")
            scenario = load_scenario(Path(self.default).resolve().parent / f"{name}.toml")
        for station, fields in self.settings.items():
            if station in scenario.station_names:
                scenario = with_station_settings(scenario, station, fields, "the console")
        return scenario

    def _first_free_run(self) -> int:
        n = 1
        while (self.out_dir / f"run-{n:03d}").exists():
            n += 1
        return n

    # -------------------------------------------------------------- idle

    def serve(self) -> None:
        """Answer commands until "quit" (or the server's end): runs happen inside :meth:`_start`."""
        try:
            while True:
                if self.conn.poll(IDLE_POLL_S):
                    self._idle_command(self._recv())
        except _Quit:
            return

    def _recv(self) -> dict:
        try:
            return self.conn.recv()
        except (EOFError, OSError):
            raise _Quit from None

    def send(self, msg: dict) -> None:
        """One message to the server (a closed pipe ends the facility)."""
        try:
            self.conn.send(msg)
        except (BrokenPipeError, OSError):
            raise _Quit from None

    def error(self, text: str) -> None:
        """A one-line error message to the server."""
        self.send({"type": "error", "error": text})

    def _idle_command(self, cmd: dict) -> None:
        name = cmd.get("command")
        try:
            if name == "quit":
                raise _Quit
            if name in ("start", "reset"):
                self._start(cmd.get("scenario"))
            elif name == "configure":
                self._configure(cmd)
            elif name == "speed":
                self._set_speed(cmd.get("speed"))
            elif name == "systest":
                self._systest(cmd)
            elif name in ("pause", "resume", "step", "stop", "input"):
                self.error(f"{name}: no run is going (start one first)")
            else:
                self.error(f"command: unknown command {name!r}")
        except DualdomeInputError as exc:
            self.error(str(exc))

    def _configure(self, cmd: dict) -> None:
        station = cmd.get("station")
        fields = {}
        if cmd.get("drive_law") is not None:
            fields["drive_law"] = cmd["drive_law"]
        if cmd.get("gain_rad_s") is not None:
            fields["drive_gain_per_s"] = cmd["gain_rad_s"]
        merged = dict(self.settings.get(station, {}), **fields)
        scenario = self._scenario_for_check()
        if station not in scenario.station_names:
            raise DualdomeInputError(f"configure.station: no station {station!r} (stations: "
                                     f"{', '.join(scenario.station_names)})")
        from ..sim.scenario import with_station_settings

        with_station_settings(scenario, station, merged, "the console")     # validated now, used at the next start
        self.settings[station] = merged
        self.send({"type": "configured", "station": station, "settings": merged,
                   "note": "applies at the next start or reset"})

    def _scenario_for_check(self):
        from ..sim.scenario import load_scenario

        return load_scenario(self.default)

    def _set_speed(self, speed) -> None:
        from ..sim.realtime import Pacer

        Pacer(0.02, speed)                                 # refused by name if bad
        self.speed = float(speed)
        self.send({"type": "configured", "speed": self.speed, "note": "applies at the next start or reset"})

    def _systest(self, cmd: dict) -> None:
        """The hardware twin's system test of a station's drives (:mod:`dualdome.hardware.system_test`),
        run here, between runs or while one is paused; the result saved as JSON in out_dir."""
        from ..hardware.system_test import DRIVES, TwinConfig, system_test
        from ..sim.build import make_station

        scenario = self._scenario(None)                    # the settings "configure" made apply
        station = cmd.get("station")
        if station not in scenario.station_names:
            raise DualdomeInputError(f"systest.station: no station {station!r} (stations: "
                                     f"{', '.join(scenario.station_names)})")
        drive = cmd.get("drive")
        if drive is not None and drive not in DRIVES:
            raise DualdomeInputError(f"systest.drive: no drive {drive!r} (one of {', '.join(DRIVES)})")
        twin = TwinConfig.from_station(make_station(station, scenario.station(station), scenario))
        result = system_test(twin, drives=None if drive is None else [drive], station=station)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = result.save(self.out_dir / f"systest-{station}-{time.strftime('%Y%m%d-%H%M%S')}.json")
        self.send({"type": "systest", "station": station, "result": result.to_dict(), "path": str(path),
                   "table": result.table()})

    # -------------------------------------------------------------- runs

    def _start(self, name: str | None) -> None:
        """Fly runs of scenario ``name`` until one ends other than by a reset."""
        from ..sim.realtime import OperatorStop

        scenario = self._scenario(name)
        while True:
            run_dir = self.out_dir / f"run-{self.next_run:03d}"
            self.next_run += 1
            run = _Run(self, scenario, name or "default", run_dir)
            try:
                outcome = run.fly()
            except OperatorStop as stop:
                self.send({"type": "run_ended", "reason": stop.reason, "message": stop.message(),
                           "run_dir": str(run_dir)})
                if self.quitting:
                    raise _Quit from None
                if run.pending_start is not None:      # "start" during a run: the new run now
                    name = run.pending_start
                    scenario = self._scenario(name)
                    continue
                if stop.reason == "reset":
                    continue                             # again from the initial conditions
                return
            finally:
                run.release()
            self.send(outcome)
            return


class _Run:
    """One paced run of the facility: its pacer, its shared frame, its live events."""

    def __init__(self, facility: _FacilityLoop, scenario, name: str, run_dir: Path):
        self.facility, self.scenario, self.name, self.run_dir = facility, scenario, name, run_dir
        self.sim = None
        self.shm = None
        self.head = None
        self.rows = None
        self.pending_start = None

    # -------------------------------------------------------------- the run

    def fly(self) -> dict:
        """The run, from its trims to its log (and report when it completes); the run_ended message."""
        from ..errors import NonFiniteError
        from ..job import run_scenario
        from ..sim.realtime import Pacer

        pacer = Pacer(self.scenario.frame_dt, self.facility.speed, poll=self._poll, on_frame=self._on_frame)
        self.pacer = pacer
        try:
            summary = run_scenario(self.scenario, self.run_dir, pacer=pacer, on_start=self._on_start)
        except NonFiniteError as exc:
            return {"type": "run_ended", "reason": "failed", "message": str(exc), "run_dir": str(self.run_dir)}
        finally:
            self._publish_state(False)
        stats = summary["stats"]
        return {"type": "run_ended", "reason": "complete", "run_dir": str(self.run_dir),
                "message": f"complete: {stats.simulated_s:.1f} s simulated, {pacer.overruns} overruns, "
                           f"report {self.run_dir / 'report.html'}"}

    def _on_start(self, sim, recorder) -> None:
        """The run's simulator is trimmed and its recorder open: share its frame, send its layout."""
        self.sim = sim
        self.vehicles = {v.name: v for v in sim.vehicles}
        layout = recorder.layout()
        widths = {}
        for kind, start, stop, shape, dtype in layout.values():
            widths[kind] = max(widths.get(kind, 0), stop)
        row = recorder.next_row()
        kinds = {kind: (row[i].dtype.str, widths.get(kind, 0)) for i, kind in enumerate(recorder.kinds)}
        stations = [s.name for s in sim.stations]
        header_words = _HEADER_WORDS + 3 * len(stations)
        size = 8 * header_words + sum(np.dtype(d).itemsize * w for d, w in kinds.values())
        self.shm = shared_memory.SharedMemory(create=True, size=max(size, 8))
        buf = self.shm.buf
        self.head = np.ndarray((header_words,), np.float64, buf, 0)
        self.head[:] = 0.0
        self.head[_H["frame"]] = -1.0
        offset = 8 * header_words
        self.rows = []
        for i, kind in enumerate(recorder.kinds):
            dt, w = kinds[kind]
            view = np.ndarray((w,), np.dtype(dt), buf, offset)
            offset += np.dtype(dt).itemsize * w
            self.rows.append((i, view, w))
        self._delta_cols = [recorder.columns(f"{s}/display/delta_components")[1] for s in stations]
        self._limits_of(sim, recorder)
        places = {p: (kind, a, b, list(shape), dtype) for p, (kind, a, b, shape, dtype) in layout.items()}
        message = {"type": "layout",
                   "run": {"scenario": self.name, "title": self.scenario.title, "run_dir": str(self.run_dir),
                           "frame_rate_hz": self.scenario.frame_rate_hz, "duration_s": self.scenario.duration_s,
                           "speed": self.facility.speed, "mode": self.scenario.mode},
                   "vehicles": [{"name": v.name, "pilot": _pilot_kind(self.scenario, v.name)} for v in sim.vehicles],
                   "stations": [_station_info(self.scenario, s, sim) for s in stations],
                   "channels": {c.path: {"unit": c.unit, "components": list(c.components), "shape": list(c.shape),
                                         "limit": _limit_list(c.limit), "description": c.description}
                                for c in recorder.channels},
                   "servos": {s: _servo_list(self.scenario, s) for s in stations},
                   "inch_per_deg": _inch_per_deg(),
                   "_shared": {"name": self.shm.name, "header_words": header_words, "rows": kinds,
                               "places": places, "stations": stations}}
        self.facility.send(message)
        self.facility.send({"type": "event", "t_s": 0.0, "source": "console", "kind": "run_started",
                            "message": f"run started: {self.scenario.title} at {self.facility.speed:g}x real time, "
                                       f"log {self.run_dir / 'log.h5'}"})
        self._publish_state(True)

    def _limits_of(self, sim, recorder) -> None:
        """Columns of the row with a Table 1 (or drive) limit, for the live exceedance events."""
        cols, lims, names = [], [], []
        for c in recorder.channels:
            if c.limit is None or c.dtype != "f8":
                continue
            kind, sl = recorder.columns(c.path)
            limit = np.broadcast_to(np.asarray(c.limit, dtype=float), (sl.stop - sl.start,))
            comps = c.components or ("",) * (sl.stop - sl.start)
            for j in range(sl.stop - sl.start):
                cols.append(sl.start + j)
                lims.append(limit[j])
                names.append((c.path, comps[j] if j < len(comps) else str(j), c.unit, c.limit_source))
        self.limit_cols = np.array(cols, dtype=np.int64)
        self.limit_vals = np.array(lims, dtype=float)
        self.limit_names = names
        self.limit_seen = np.zeros(len(cols), dtype=bool)

    # -------------------------------------------------------------- every frame

    def _on_frame(self, k: int, recorder, events) -> None:
        row = recorder.last_row() if recorder is not None else None
        head = self.head
        if row is None or head is None:
            return
        f8 = row[0]
        head[0] += 1.0                                     # odd: being written
        head[_H["frame"]] = k
        head[_H["t_s"]] = k * self.scenario.frame_dt
        head[_H["running"]] = 1.0
        head[_H["paused"]] = 1.0 if self.pacer.paused else 0.0
        if k % SUMMARY_EVERY == 0:
            s = self.pacer.summary()
            for key in ("lateness_p50_ms", "lateness_p99_ms", "compute_p50_ms", "compute_p99_ms",
                        "real_time_factor"):
                head[_H[key]] = s[key]
        head[_H["overruns"]] = self.pacer.overruns
        head[_H["slips"]] = self.pacer.slips
        for i, sl in enumerate(self._delta_cols):
            base = _HEADER_WORDS + 3 * i
            # fmax: a frame whose Δ is undefined (NaN: no target image) does not erase the peak.
            np.fmax(head[base:base + 3], np.degrees(np.abs(f8[sl])), out=head[base:base + 3])
        for i, view, w in self.rows:
            view[:] = row[i][:w]
        head[0] += 1.0                                     # even: complete
        for e in events:
            self.facility.send({"type": "event", "t_s": e.t, "source": e.source, "kind": e.kind, "message": e.message})
        if len(self.limit_cols):
            over = np.abs(f8[self.limit_cols]) > self.limit_vals
            new = np.flatnonzero(over & ~self.limit_seen)
            for j in new:
                self.limit_seen[j] = True
                path, comp, unit, source = self.limit_names[j]
                value = float(f8[self.limit_cols[j]])
                self.facility.send({"type": "event", "t_s": k * self.scenario.frame_dt, "source": path.split("/")[0],
                                    "kind": "limit_exceeded",
                                    "message": f"{path} {comp}: {value:.3g} {unit} beyond the limit "
                                               f"{self.limit_vals[j]:.3g} {unit} ({source or 'limit'})"})

    def _poll(self, pacer) -> None:
        """The operator's commands, read between two frames (and every 5 ms while paused)."""
        conn = self.facility.conn
        while conn.poll(0):
            cmd = self.facility._recv()
            name = cmd.get("command")
            try:
                self._command(pacer, name, cmd)
            except DualdomeInputError as exc:
                self.facility.error(str(exc))

    def _command(self, pacer, name, cmd) -> None:
        if name == "pause":
            pacer.pause()
            self._publish_state(True)
        elif name == "resume":
            pacer.resume()
            self._publish_state(True)
        elif name == "step":
            if not pacer.paused:
                raise DualdomeInputError("step: pause the run first (a step is one frame of a paused run)")
            pacer.step()
        elif name in ("stop", "reset"):
            pacer.stop(name)
        elif name == "start":
            self.pending_start = cmd.get("scenario") or "default"
            pacer.stop("stop")
        elif name == "quit":
            pacer.stop("stop")
            self.facility.quitting = True
        elif name == "input":
            self._input(cmd, pacer)
        elif name == "configure":
            self.facility._configure(cmd)
        elif name == "speed":
            self.facility._set_speed(cmd.get("speed"))
        elif name == "systest":
            if not pacer.paused:
                raise DualdomeInputError("systest: pause or stop the run first (the test drives the hardware twin)")
            self.facility._systest(cmd)
        else:
            raise DualdomeInputError(f"command: unknown command {name!r}")

    def _input(self, cmd: dict, pacer) -> None:
        name = cmd.get("vehicle")
        vehicle = self.vehicles.get(name) if self.sim is not None else None
        if vehicle is None:
            raise DualdomeInputError(f"input.vehicle: no vehicle {name!r}")
        pilot = getattr(vehicle, "pilot", None)
        if not hasattr(pilot, "set_input"):
            raise DualdomeInputError(f"input.vehicle: {name} is not flown by a human pilot (pilot kind "
                                     f"{_pilot_kind(self.scenario, name)!r})")
        pilot.set_input(float(cmd["pitch"]), float(cmd["roll"]), float(cmd["yaw"]), float(cmd["throttle"]),
                        pacer.frame * self.scenario.frame_dt)

    def _publish_state(self, running: bool) -> None:
        paused = bool(running and self.pacer.paused)
        if self.head is not None:
            self.head[0] += 1.0
            self.head[_H["running"]] = 1.0 if running else 0.0
            self.head[_H["paused"]] = 1.0 if paused else 0.0
            self.head[0] += 1.0
        self.facility.send({"type": "state", "running": running, "paused": paused,
                            "t_s": self.pacer.frame * self.scenario.frame_dt, "frame": self.pacer.frame})

    def release(self) -> None:
        """Free the run's shared block (the server has mapped its own view; the OS frees it with the last)."""
        if self.shm is not None:
            self.head = None
            self.rows = None
            try:
                self.shm.close()
            except BufferError:
                pass
            try:
                self.shm.unlink()
            except FileNotFoundError:
                pass
            self.shm = None


# ====================================================================== layout helpers

def _pilot_kind(scenario, name: str) -> str:
    cfg = scenario.vehicles[name]
    pilot = getattr(cfg, "pilot", None)
    return getattr(pilot, "kind", None) or cfg.kind


def _station_info(scenario, station: str, sim) -> dict:
    from ..sim.build import station_law_and_gain

    law, gain = station_law_and_gain(scenario, station)
    return {"name": station, "target": scenario.station_target(station), "drive_law": law, "gain_rad_s": gain,
            "servos": scenario.station(station).servos}


def _limit_list(limit):
    if limit is None:
        return None
    return [float(x) for x in np.atleast_1d(np.asarray(limit, dtype=float))]


def _inch_per_deg() -> float:
    from ..outputs.report import INCH_PER_DEG

    return float(INCH_PER_DEG)


def _servo_list(scenario, station: str) -> list[dict]:
    """Every drive of a station as the console meters it: commanded, actual, error, flags, limits."""
    from ..sim.build import station_drives

    # Position limits: the paper gives none (the gimbals turn without stops; the lamp's and the
    # mirror's travels are not stated), so "limits" is None and the page scales to the data. The
    # sky-Earth drives' real limits are the torque and slew curves: their flags light when one
    # binds, and "rate_limit" is the drive's slew rate (the servo file's).
    p = f"{station}/"
    drives = station_drives(scenario, station)
    out = []
    for i, name in enumerate(("alpha", "phi", "theta", "psi")):
        out.append({"name": name, "group": "sky-Earth gimbals", "unit": "rad",
                    "commanded": [p + "ses/commanded_angles", i], "actual": [p + "ses/angles", i],
                    "error": [p + "ses/tracking_errors", i], "flag": [p + "ses/limit_flags", i],
                    "rate": [p + "ses/rates", i], "rate_limit": float(drives[i].slew_rate), "limits": None,
                    "flag_meaning": "1 stall torque, 2 slew curve, 3 both"})
    for i, name in enumerate(("x", "y", "z")):
        out.append({"name": f"lamp {name}", "group": "sky-Earth lamp", "unit": "m",
                    "commanded": [p + "ses/commanded_lamp", i], "actual": [p + "ses/lamp", i],
                    "error": None, "flag": None, "limits": None})
    for i, name in enumerate(("azimuth", "elevation")):
        out.append({"name": f"mirror {name}", "group": "target projector", "unit": "rad",
                    "commanded": [p + "target/commanded_mirror", i], "actual": [p + "target/mirror", i],
                    "error": None, "flag": None, "limits": None})
    for i, name in enumerate(("alpha", "phi", "theta", "psi")):
        out.append({"name": f"model {name}", "group": "target model gimbals", "unit": "rad",
                    "commanded": [p + "target/model_angles", i], "actual": None, "error": None,
                    "flag": None, "limits": None, "note": "not modelled: commanded = actual"})
    out.append({"name": "focus", "group": "target lens", "unit": "m", "commanded": [p + "target/focus_extension", None],
                "actual": None, "error": None, "flag": None, "limits": None,
                "note": "not modelled: commanded = actual"})
    for i, name in enumerate(("zoom camera", "zoom projector")):
        out.append({"name": name, "group": "target lens", "unit": "1", "commanded": [p + "target/zoom", i],
                    "actual": None, "error": None, "flag": [p + "target/flags", 1], "limits": None,
                    "note": "not modelled: commanded = actual"})
    return out
