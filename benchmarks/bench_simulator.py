"""Speed of the whole facility: the default scenario against two bare JSBSim F-16s.

All variants fly the same simulated time in the same process, alternated so machine load hits
them alike (medians of ``--repeats``), and report their speed as a multiple of real time and as a
ratio to ``bare``:

* ``bare``             -- two ``jsbsim.FGFDMExec`` F-16s, trimmed, ``run()`` at the JSBSim step
  the default scenario uses (frame_dt / substeps), no pilots: the yardstick.
* ``vehicles``         -- the default scenario's two piloted aircraft through the simulator
  loop, no stations, no recording.
* ``facility_serial``  -- vehicles, both stations (interface computing, hardware twin, optics,
  cockpit) and the HDF5 recorder, all in one process: what ``dualdome run --serial`` does
  before the report.
* ``facility``         -- the same with the stations in a second process behind the vehicles
  (``pipeline="process"``, what ``dualdome run`` does on two or more CPUs).

``--growth`` instead measures how the per-frame cost grows with the run's length: the
facility's wall time over ``--long`` simulated seconds against ``--long / 10`` (each in its own
process, so the resident memory is that run's own), per-frame cost ratio and peak RSS, and within
the long run the per-frame cost of each tenth of it (the last tenth against the second, the first
holding the start-up: the same
run, so the same start-up and machine state; the two runs differ in their flight too). JSBSim's
fuel is frozen there: the default aircraft would run dry at about 320 s and crash, ending the
run early in another flight regime.

Run: ``python3 benchmarks/bench_simulator.py [--seconds 30] [--repeats 5] [--growth]``;
prints JSON. A tree other than the installed one (main before a change): ``PYTHONPATH=TREE/src``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def bare_pair(dt: float):
    from _bare_jsbsim import bare_f16s

    return bare_f16s(dt, 30000.0, 0.95, norths_ft=(0.0, -3000.0))


def time_bare(seconds: float, dt: float) -> float:
    """Real-time factor of two bare F-16s stepped at ``dt`` for ``seconds`` of simulated time."""
    a, b = bare_pair(dt)
    n = int(round(seconds / dt))
    run_a, run_b = a.run, b.run
    t0 = time.perf_counter()
    for _ in range(n):
        run_a()
        run_b()
    return seconds / (time.perf_counter() - t0)


def time_simulator(seconds: float, *, stations: bool, record: bool, pipeline: str = "serial",
                   fuel_frozen: bool = False, progress=None) -> float:
    """Real-time factor of the default scenario's loop (trims excluded) over ``seconds``.

    ``fuel_frozen``: JSBSim burns no fuel (``propulsion/fuel_freeze``), so that a long run flies
    its whole length (the default aircraft run dry at about 320 s and then crash)."""
    from dualdome.sim.build import build_simulator
    from dualdome.sim.recorder import Recorder
    from dualdome.sim.scenario import load_scenario

    scenario = load_scenario().model_copy(update={"duration_s": seconds})
    sim = build_simulator(scenario)
    if not stations:
        sim.stations = []
    if hasattr(sim, "pipeline"):          # main before the pipeline had only the serial loop
        sim.pipeline = pipeline
    sim.start()
    if fuel_frozen:
        for v in sim.vehicles:
            v.fdm._fdm["propulsion/fuel_freeze"] = 1.0
    if not record:
        return sim.run(progress=progress).real_time_factor
    with tempfile.TemporaryDirectory() as tmp:
        with Recorder(Path(tmp) / "log.h5", sim.channels(), frame_dt=sim.dt) as rec:
            return sim.run(rec, progress=progress).real_time_factor


def jsbsim_dt() -> tuple[float, float]:
    """(frame step, JSBSim step) of the default scenario, s."""
    from dualdome.sim.scenario import load_scenario
    from dualdome.vehicle.adapters import JSBSIM_MAX_DT

    frame_dt = load_scenario().frame_dt
    return frame_dt, frame_dt / max(1, math.ceil(frame_dt / JSBSIM_MAX_DT - 1e-9))


def speeds(seconds: float, repeats: int) -> dict:
    """The variants of the module docstring, medians of ``repeats`` alternated rounds."""
    frame_dt, dt = jsbsim_dt()
    time_simulator(2.0, stations=True, record=True)           # warm the numba caches
    variants = {
        "bare": lambda: time_bare(seconds, dt),
        "vehicles": lambda: time_simulator(seconds, stations=False, record=False),
        "facility_serial": lambda: time_simulator(seconds, stations=True, record=True, pipeline="serial"),
        "facility": lambda: time_simulator(seconds, stations=True, record=True, pipeline="process"),
    }
    results = {k: [] for k in variants}
    for _ in range(repeats):
        for k, run in variants.items():
            results[k].append(run())
    med = {k: statistics.median(v) for k, v in results.items()}
    return {"simulated_s": seconds, "repeats": repeats, "jsbsim_dt_s": dt, "frame_dt_s": frame_dt,
            "real_time_factor": {k: round(v, 2) for k, v in med.items()},
            "speed_vs_bare": {k: round(v / med["bare"], 3) for k, v in med.items()},
            "goal": "facility_serial >= 0.5 x bare; facility (second core) >= 0.75 x bare"}


def _one_run(seconds: float) -> dict:
    """The facility over ``seconds`` in this process: wall per frame, over the run and in each
    tenth of it (from the progress callback, once per simulated second), and peak RSS."""
    marks = []
    rtf = time_simulator(seconds, stations=True, record=True, pipeline="process", fuel_frozen=True,
                         progress=lambda k, n: marks.append((k, time.perf_counter())))
    frame_dt = jsbsim_dt()[0]
    tenths: dict[int, list] = {}
    for k, t in marks[:-1]:                         # the last call repeats the end
        tenths.setdefault(min(9, int(10 * k * frame_dt / seconds)), []).append((k, t))
    windows = [(m[-1][1] - m[0][1]) / (m[-1][0] - m[0][0]) * 1e6 for _, m in sorted(tenths.items()) if len(m) > 1]
    return {"seconds": seconds, "us_per_frame": frame_dt / rtf * 1e6,
            "us_per_frame_by_tenth": [round(w, 1) for w in windows],
            "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def growth(long_s: float) -> dict:
    """Per-frame cost and peak memory of a ``long_s`` run against a tenth of it (own processes)."""
    runs = {}
    for seconds in (long_s / 10.0, long_s):
        out = subprocess.run([sys.executable, __file__, "--one-run", str(seconds)], capture_output=True,
                             text=True, check=True, env=dict(os.environ))
        runs[seconds] = json.loads(out.stdout.strip().splitlines()[-1])
    short, long_ = runs[long_s / 10.0], runs[long_s]
    tenths = long_["us_per_frame_by_tenth"]
    return {"short": short, "long": long_,
            "per_frame_cost_ratio": round(long_["us_per_frame"] / short["us_per_frame"], 3),
            # the second tenth, not the first: the first holds the start-up (the stations' process
            # forks and loads its kernels, the caches warm up)
            "last_tenth_over_second": round(tenths[-1] / tenths[1], 3) if len(tenths) > 2 else None,
            "rss_growth_mb": round(long_["max_rss_mb"] - short["max_rss_mb"], 1),
            "goal": "per-frame cost ratio <= 1.05, memory flat"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per variant")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--growth", action="store_true", help="per-frame cost of a long run against a short one")
    parser.add_argument("--long", type=float, default=1500.0, help="the long run of --growth, simulated s")
    parser.add_argument("--one-run", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    if args.one_run is not None:
        time_simulator(2.0, stations=True, record=True)       # warm the numba caches
        print(json.dumps(_one_run(args.one_run)))
        return
    print(json.dumps(growth(args.long) if args.growth else speeds(args.seconds, args.repeats), indent=2))


if __name__ == "__main__":
    main()
