"""Speed of the whole facility: the default scenario against two bare JSBSim F-16s.

All variants fly the same simulated time in the same run, alternated so machine load hits
them alike, and report their speed as a multiple of real time:

* ``bare``       -- two ``jsbsim.FGFDMExec`` F-16s, trimmed, ``run()`` at the JSBSim step the
  default scenario uses (frame_dt / substeps), no pilots.
* ``vehicles``   -- the default scenario's two piloted aircraft through the simulator loop,
  no stations, no recording.
* ``stations``   -- ``vehicles`` + both stations (interface computing, hardware twin, optics).
* ``facility``   -- ``stations`` + the HDF5 recorder: what ``dualdome run`` does before the
  report (the report and replay are written afterwards, timed apart).

The issue's goal: ``facility`` at least 0.8x the speed of ``bare``.
Run: ``python3 benchmarks/bench_simulator.py [--seconds 30] [--repeats 3]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path


def bare_pair(dt: float):
    from _bare_jsbsim import bare_f16s

    return bare_f16s(dt, 30000.0, 0.95, norths_ft=(0.0, -3000.0))


def time_bare(seconds: float, dt: float) -> float:
    a, b = bare_pair(dt)
    n = int(round(seconds / dt))
    run_a, run_b = a.run, b.run
    t0 = time.perf_counter()
    for _ in range(n):
        run_a()
        run_b()
    return seconds / (time.perf_counter() - t0)


def time_simulator(seconds: float, with_stations: bool, record: bool) -> float:
    from dualdome.sim.build import build_simulator
    from dualdome.sim.recorder import Recorder
    from dualdome.sim.scenario import load_scenario

    scenario = load_scenario().model_copy(update={"duration_s": seconds})
    sim = build_simulator(scenario)
    if not with_stations:
        sim.stations = []
    sim.start()
    if not record:
        return sim.run().real_time_factor
    with tempfile.TemporaryDirectory() as tmp:
        with Recorder(Path(tmp) / "log.h5", sim.channels(), frame_dt=sim.dt) as rec:
            return sim.run(rec).real_time_factor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per variant")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    from dualdome.vehicle.adapters import JSBSIM_MAX_DT
    from dualdome.sim.scenario import load_scenario

    import math

    frame_dt = load_scenario().frame_dt
    dt = frame_dt / max(1, math.ceil(frame_dt / JSBSIM_MAX_DT - 1e-9))
    time_simulator(2.0, True, True)           # warm the numba caches
    results = {k: [] for k in ("bare", "vehicles", "stations", "facility")}
    for _ in range(args.repeats):
        results["bare"].append(time_bare(args.seconds, dt))
        results["vehicles"].append(time_simulator(args.seconds, False, False))
        results["stations"].append(time_simulator(args.seconds, True, False))
        results["facility"].append(time_simulator(args.seconds, True, True))
    best = {k: max(v) for k, v in results.items()}
    out = {"simulated_s": args.seconds, "jsbsim_dt_s": dt, "frame_dt_s": frame_dt,
           "real_time_factor": {k: round(v, 2) for k, v in best.items()},
           "speed_vs_bare": {k: round(v / best["bare"], 3) for k, v in best.items()},
           "goal": "facility >= 0.8 x bare"}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
