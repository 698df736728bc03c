"""Vehicle layer speed: the default scenario's two piloted F-16s against two bare JSBSim F-16s.

Per 50 Hz frame of the default scenario (``dualdome/scenarios/default.toml``: A flies the loop /
split S / spiral sequence, B pursues with the lead law; three JSBSim steps a frame), CPU time of
this process:

* ``bare``     -- two trimmed ``jsbsim.FGFDMExec`` F-16s (30,000 ft, Mach 0.95), ``run()`` three
  times each (the yardstick, :mod:`_bare_jsbsim`).
* ``vehicles`` -- the two vehicles as the simulator steps them (``PilotedJSBSim.step``: the
  pilot's law, the controls, three JSBSim steps, the state), B's pilot given A's
  start-of-frame state.
* ``layer``    -- ``vehicles`` + both stations' relative geometry
  (``geometry.relative_geometry_record``, A seeing B and B seeing A): what issue 12 calls the
  vehicle layer. ``layer / bare`` is its figure (goal <= 1.5).

Each round trims fresh vehicles (not timed) and flies ``--seconds`` of the scenario, bare and
layer alternated so machine load hits them alike; medians of the rounds.

``--compare SRC`` runs the same measurement in subprocesses with ``PYTHONPATH=SRC`` (another
tree's ``src``, e.g. main before a change) and with this tree's ``src``, alternated, and prints
both with the ratio of their ``layer / bare`` figures; each figure is against the bare JSBSim
of its own process.

Run: ``python3 benchmarks/bench_vehicles.py [--seconds 30] [--repeats 5] [--compare ../base/src
[--base-cache DIR]]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _bare(frame_dt: float, substeps: int):
    sys.path.insert(0, str(HERE))
    from _bare_jsbsim import bare_f16s

    a, b = bare_f16s(frame_dt / substeps, 30000.0, 0.95, norths_ft=(0.0, -3000.0))
    run_a, run_b = a.run, b.run
    steps = range(substeps)

    def bare(n: int) -> None:
        for _ in range(n):
            for _ in steps:
                run_a()
            for _ in steps:
                run_b()
    return bare


def _layer(scenario, geometry: bool):
    """A fresh, trimmed pair of the scenario's vehicles and a function flying ``n`` frames of them."""
    from dualdome.geometry import relative_geometry_record
    from dualdome.sim.build import build_vehicle

    a, b = build_vehicle(scenario, "A"), build_vehicle(scenario, "B")
    held = [a.initialize(), b.initialize()]
    dt = scenario.frame_dt if hasattr(scenario, "frame_dt") else 1.0 / scenario.frame_rate_hz

    def fly(n: int) -> None:
        sa, sb = held
        for _ in range(n):
            sa, sb = a.step(dt, None), b.step(dt, sa)
            if geometry:
                relative_geometry_record(sa, sb)
                relative_geometry_record(sb, sa)
        held[:] = [sa, sb]
    return fly


def measure(seconds: float, repeats: int) -> dict:
    """``repeats`` rounds of ``seconds`` simulated: us per frame, medians, and ``layer / bare``."""
    from dualdome.sim.scenario import load_scenario
    from dualdome.vehicle.adapters import substeps_per_frame

    scenario = load_scenario()
    frame_dt = 1.0 / scenario.frame_rate_hz
    substeps = substeps_per_frame(frame_dt)
    n = int(round(seconds / frame_dt))
    samples: dict[str, list[float]] = {"bare": [], "vehicles": [], "layer": []}
    _layer(scenario, True)(20)                    # compile / load the kernels
    for _ in range(repeats):
        fns = {"bare": _bare(frame_dt, substeps), "vehicles": _layer(scenario, False),
               "layer": _layer(scenario, True)}
        for name, fn in fns.items():
            t0 = time.process_time()
            fn(n)
            samples[name].append((time.process_time() - t0) / n * 1e6)
    med = {k: statistics.median(v) for k, v in samples.items()}
    return {"frame_dt_s": frame_dt, "jsbsim_steps_per_frame": substeps, "frames_per_round": n,
            "rounds": repeats, "us_per_frame": {k: round(v, 2) for k, v in med.items()},
            "vehicles_over_bare": round(med["vehicles"] / med["bare"], 3),
            "layer_over_bare": round(med["layer"] / med["bare"], 3)}


def _worker(src: str, seconds: float, repeats: int, cache: str | None) -> dict:
    env = dict(os.environ, PYTHONPATH=src)
    if cache:
        env["NUMBA_CACHE_DIR"] = cache
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--seconds", str(seconds),
                          "--repeats", str(repeats)], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def compare(base_src: str, seconds: float, repeats: int, base_cache: str | None = None) -> dict:
    """This tree against ``base_src`` (numba cache ``base_cache``, None: this process's), one round
    per subprocess, alternated; medians."""
    new_src = str(HERE.parent / "src")
    runs: dict[str, list[dict]] = {"base": [], "new": []}
    for _ in range(repeats):
        runs["base"].append(_worker(base_src, seconds, 1, base_cache))
        runs["new"].append(_worker(new_src, seconds, 1, None))

    def summary(rs: list[dict]) -> dict:
        keys = rs[0]["us_per_frame"]
        return {"us_per_frame": {k: round(statistics.median(r["us_per_frame"][k] for r in rs), 2) for k in keys},
                "vehicles_over_bare": round(statistics.median(r["vehicles_over_bare"] for r in rs), 3),
                "layer_over_bare": round(statistics.median(r["layer_over_bare"] for r in rs), 3),
                "layer_over_bare_each": [r["layer_over_bare"] for r in rs]}
    base, new = summary(runs["base"]), summary(runs["new"])
    return {"base_src": base_src, "new_src": new_src, "seconds_per_round": seconds, "rounds": repeats,
            "base": base, "new": new,
            "layer_overhead_us_base": round(base["us_per_frame"]["layer"] - base["us_per_frame"]["bare"], 2),
            "layer_overhead_us_new": round(new["us_per_frame"]["layer"] - new["us_per_frame"]["bare"], 2),
            "new_over_base_layer_over_bare": round(new["layer_over_bare"] / base["layer_over_bare"], 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per round")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--compare", metavar="SRC", help="another tree's src folder to measure against")
    parser.add_argument("--base-cache", metavar="DIR", help="NUMBA_CACHE_DIR for the --compare tree")
    args = parser.parse_args()
    result = compare(args.compare, args.seconds, args.repeats, args.base_cache) if args.compare else measure(args.seconds,
                                                                                           args.repeats)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
