"""The run job: fly a scenario and write its run folder (what ``dualdome run`` does).

A run folder holds::

    log.h5            the run log (HDF5, every channel, scenario and version inside)
    report.html       the self-contained report
    replay.txt.acmi   the Tacview replay
    csv/              after ``dualdome export RUN --csv``

The command line itself (arguments, exit statuses) is :mod:`dualdome.cli`.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from . import interrupt
from .errors import LogWriteError, NonFiniteError
from .sim.channels import DELTA_DIFFERENCES
from .sim.recorder import Recorder
from .sim.runfolder import RunFolder
from .sim.scenario import source_toml

LOG_NAME = "log.h5"
REPORT_NAME = "report.html"
REPLAY_NAME = "replay.txt.acmi"
CSV_DIR = "csv"
RUN_OUTPUTS = (LOG_NAME, REPORT_NAME, REPLAY_NAME, CSV_DIR)
DEFAULT_OUT = Path("dualdome-run")


def run_scenario(scenario, out: Path, *, force: bool = False, servos: str | None = None,
                 progress: bool = False, pipeline: str = "auto", speed: float | None = None,
                 pacer=None, on_start=None) -> dict:
    """Fly ``scenario`` and write its run folder ``out``; return the summary dict.

    ``force`` lets the run replace the outputs of an earlier run in ``out``; ``servos``
    ("model" or "perfect", None: each station's own setting) overrides every station's servos;
    ``progress`` shows a progress bar on stderr; ``pipeline`` ("auto", "process", "serial")
    says where the stations run (:class:`~dualdome.sim.simulator.Simulator`); ``speed`` (simulated s
    per wall-clock s; None: as fast as it goes) paces the loop to the wall clock at ``speed`` times real time
    (:class:`~dualdome.sim.realtime.Pacer`; the stations then run in this process); a ``pacer`` of
    the caller's own (the console's, with its controls) does the same; ``on_start`` (called as
    ``on_start(sim, recorder)``),
    if given, is called once the aircraft are trimmed and the log is open, before the first frame.

    Everything that can fail on the user's input (scenario, aircraft, trims, the folder)
    is checked before the first file is written. A run stopped by a non-finite value
    still gets its report (of the frames logged, with a "run failed" banner) and replay;
    then the :class:`NonFiniteError` is raised again, its ``outputs`` attribute listing them.

    A SIGINT/SIGTERM (:mod:`dualdome.interrupt`) raises
    :class:`~dualdome.interrupt.Interrupted`: during start-up with nothing written; during
    the frame loop after the log is closed and marked interrupted (no report or replay:
    the command ends at once); while the report or replay is written with the log complete
    and no half-written file. A log that cannot be written (a full disk) raises
    :class:`LogWriteError`, the log readable up to its last flush, no report or replay.
    """
    from .sim.build import build_simulator
    from .sim.realtime import Pacer

    try:
        folder = RunFolder(out, RUN_OUTPUTS, force=force)
        folder.check()                           # raises before any work is done
        if pacer is None and speed is not None:
            pacer = Pacer(scenario.frame_dt, speed)
        sim = build_simulator(scenario, servos=servos, pipeline="serial" if pacer else pipeline, pacer=pacer)
        interrupt.checkpoint()
        sim.start()
        interrupt.checkpoint()
    except interrupt.Interrupted as exc:
        exc.when, exc.note = "during start-up", "nothing written"
        raise
    except Exception as exc:
        stop = interrupt.consequence(exc)          # a signal that numba's compiler turned into its error
        if stop is None:
            raise
        stop.when, stop.note = "during start-up", "nothing written"
        raise stop from None
    with interrupt.deferred():                   # the folder's claim and release are not cut short
        with folder:                             # this run owns the folder until its outputs are written
            with interrupt.resumed():
                return _record_and_report(scenario, sim, out, servos, progress, on_start)


def _record_and_report(scenario, sim, out: Path, servos, progress: bool, on_start=None) -> dict:
    from .outputs.report import lock_frames_from_log, peaks_from_log, write_report
    from .outputs.tacview import write_acmi

    log_path = out / LOG_NAME
    attrs = {"scenario_toml": source_toml(scenario), "title": scenario.title,
             "mode": scenario.mode, "frame_rate_hz": scenario.frame_rate_hz,
             "hardware_substeps": scenario.hardware_substeps,
             "servos_override": servos or "",
             # Which vehicle each station shows (outputs.report.station_targets_in reads it).
             "station_targets": json.dumps(sim.station_targets)}
    bar = _progress_bar(sim.n_steps, sim.dt) if progress else None
    failed = None
    rec = None
    try:
        # Signals are only recorded from here to the closed log: the loop ends the run between
        # two frames and the recorder closes the log cleanly.
        with interrupt.deferred():
            with Recorder(log_path, sim.channels(), frame_dt=sim.dt,
                          flush_interval_s=scenario.outputs.flush_interval_s, attrs=attrs) as rec:
                if on_start is not None:
                    on_start(sim, rec)
                with _scheduling(sim) as policy:
                    stats = sim.run(rec, progress=bar.callback if bar else None)
    except NonFiniteError as exc:
        failed = exc
    except interrupt.Interrupted as exc:
        exc.readable_to_t = rec.last_t if rec is not None else None
        exc.note = "report and replay skipped"
        raise
    except LogWriteError as exc:
        exc.note = "report and replay skipped"
        raise
    finally:
        if bar:
            bar.close()
    t0 = time.perf_counter()
    outputs = [log_path]
    try:
        interrupt.checkpoint()                   # a signal while the log was being closed
        if scenario.outputs.report:
            outputs.append(write_report(log_path, out / REPORT_NAME))
        if scenario.outputs.tacview and (failed is None or failed.readable_to_t is not None):
            outputs.append(write_acmi(log_path, out / REPLAY_NAME, rate_hz=scenario.outputs.tacview_rate_hz))
    except LogWriteError as exc:                 # no room for the report or replay
        wanted = [name for name, on in (("report", scenario.outputs.report), ("replay", scenario.outputs.tacview))
                  if on and out / (REPORT_NAME if name == "report" else REPLAY_NAME) not in outputs]
        exc.note = f"the log is {'complete' if failed is None else 'failed'}; {' and '.join(wanted)} not written"
        raise
    except interrupt.Interrupted as exc:
        exc.when = "while writing the report and replay"
        exc.note = (f"log {'failed' if failed else 'complete'}; wrote {', '.join(str(o) for o in outputs)}")
        raise
    if failed is not None:
        failed.outputs = outputs
        raise failed
    return {"stats": stats, "peaks": peaks_from_log(log_path), "outputs": outputs,
            "timing": dict(sim.pacer.summary(), scheduling=policy) if sim.pacer is not None else None,
            "targets": sim.station_targets,
            "post_s": time.perf_counter() - t0, "lock_frames": lock_frames_from_log(log_path),
            "events": _logged_events(log_path)}


def _scheduling(sim):
    """The real-time scheduler around a paced run's loop (:func:`~dualdome.sim.realtime.realtime_scheduling`)."""
    import contextlib

    from .sim.realtime import realtime_scheduling

    return realtime_scheduling() if sim.pacer is not None else contextlib.nullcontext("")


def _logged_events(log_path) -> list:
    """The events as the log holds them (what the report shows too)."""
    from .sim.events import events_from_log
    from .sim.recorder import open_log

    with open_log(log_path) as log:
        return events_from_log(log)


class _progress_bar:
    """tqdm bar in simulated seconds, fed by the simulator's progress callback."""

    def __init__(self, n_steps: int, dt: float):
        from tqdm import tqdm

        # No monitor thread: the bar is updated every frame anyway, and the thread outlives the bar,
        # which would keep the report from forking its figure-drawing child (outputs.report.draw_figures).
        tqdm.monitor_interval = 0
        self.dt = dt
        self.done = 0
        self.bar = tqdm(total=round(n_steps * dt, 3), unit="sim s", file=sys.stderr,
                        bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}]")

    def callback(self, k: int, n: int) -> None:
        now = round(k * self.dt, 3)
        self.bar.update(now - self.done)
        self.done = now

    def close(self) -> None:
        self.bar.close()


def format_summary(summary: dict) -> str:
    """The few lines ``dualdome run`` prints, from the ``summary`` dict :func:`run_scenario` returns."""
    stats, peaks = summary["stats"], summary["peaks"]
    lines = [f"simulated {stats.simulated_s:.1f} s in {stats.wall_s:.1f} s "
             f"({stats.real_time_factor:.1f}x real time); report and replay "
             f"{summary['post_s']:.1f} s"]
    timing = summary.get("timing")
    if timing:
        lines.append(f"real time: lateness p50 {timing['lateness_p50_ms']:.3f} ms, p99 "
                     f"{timing['lateness_p99_ms']:.3f} ms, max {timing['lateness_max_ms']:.3f} ms; computing "
                     f"p50 {timing['compute_p50_ms']:.3f} ms, p99 {timing['compute_p99_ms']:.3f} ms; "
                     f"{timing['overruns']} overruns, {timing['slips']} schedule slips; {timing['scheduling']}")
    by_station: dict[str, list] = {}
    for p in peaks:
        if p.channel.endswith(DELTA_DIFFERENCES):
            by_station.setdefault(p.channel.split("/")[0], []).append(p)
    from .outputs.report import INCH_PER_DEG

    for s, ps in by_station.items():
        parts = ", ".join(f"|Δ{p.component[1]}| {math.degrees(p.peak):.3g} deg "
                          f"({math.degrees(p.peak) * INCH_PER_DEG:.3g} in.)" for p in ps)
        lines.append(f"station {s}: peak component difference B - V0 {parts}")
    targets = summary.get("targets", {})
    if targets:
        lines.append("targets: " + ", ".join(f"station {s} shows {t}" for s, t in targets.items()))
    for s, n in summary.get("lock_frames", {}).items():
        if n:
            from .gimbal.kinematics import LOCK_MARGIN_COS

            lines.append(f"station {s}: {n} frames within the gimbal-lock margin (|cos theta| < "
                         f"{LOCK_MARGIN_COS:g}; rates from the bounded regularised inverse)")
    from .outputs.report import exceedance_lines

    # Signed, in the report's units (deg/s^2, ft/s, ...): "-4.95 < -3 g", not "4.95 > 10 g".
    crossed = exceedance_lines(peaks)
    lines.append(f"limit exceedances: {len(crossed)}")
    lines += [f"  {line}" for line in crossed]
    events = summary.get("events", [])
    lines.append(f"events: {len(events)}")
    lines += [f"  {e.line()}" for e in events]
    stop = getattr(stats, "stopped_by", None)
    if stop is not None:
        lines.append(f"run stopped at t = {stats.simulated_s:.2f} s by the ground impact of {stop.source} "
                     f"(on_ground_impact = \"stop\"; the log is complete up to that frame)")
    lines.append("wrote " + ", ".join(str(o) for o in summary["outputs"]))
    return "\n".join(lines)
