"""Every speed figure of the project in one command: runs each benchmark (each with its own yardstick
measured in the same run) and prints one table, the goals beside.

Run: ``python3 benchmarks/run_all.py [--quick] [--json OUT.json]``. ``--quick`` runs shorter
variants (fewer repeats, shorter runs) for a check that everything runs; the figures in
docs/performance.md come from a full run. Each benchmark runs in its own process (the cold start
needs a fresh numba cache; the memory figures a fresh process); their raw JSON is kept in the
``--json`` file.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _json_of(stdout: str) -> dict:
    """The JSON object a benchmark printed last (JSBSim may print before it)."""
    start = stdout.rfind("\n{")
    start = 0 if stdout.startswith("{") and start < 0 else start + 1
    return json.loads(stdout[start:])


def _run(script: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, str(HERE / script), *args], capture_output=True, text=True)
    if out.returncode != 0:
        return {"error": (out.stderr.strip().splitlines() or ["failed"])[-1]}
    return _json_of(out.stdout)


def _longest(result: dict, prefix: str, suffix: str):
    """The entry ``<prefix><seconds><suffix>`` of the longest run in a bench_recorder result."""
    keys = [k for k in result if k.startswith(prefix) and k.endswith(suffix)
            and k[len(prefix):-len(suffix)].replace(".", "").isdigit()]
    return result[max(keys, key=lambda k: float(k[len(prefix):-len(suffix)]))]


# (row, goal, benchmark script, its arguments (full, quick) or None for the row above's run,
#  how to read the figure from its JSON)
ROWS = [
    ("whole facility / two bare JSBSim F-16s, one process", ">= 0.5",
     "bench_simulator.py", (["--seconds", "30", "--repeats", "5"], ["--seconds", "5", "--repeats", "1"]),
     lambda r: r["speed_vs_bare"]["facility_serial"]),
    ("whole facility / two bare JSBSim F-16s, second core", ">= 0.75",
     "bench_simulator.py", None, lambda r: r["speed_vs_bare"]["facility"]),
    ("per-frame cost of a long run / of a run a tenth as long", "<= 1.05",
     "bench_simulator.py", (["--growth", "--long", "1500"], ["--growth", "--long", "100"]),
     lambda r: r["per_frame_cost_ratio"]),
    ("peak memory, long run - short run, MB", "flat",
     "bench_simulator.py", None, lambda r: r["rss_growth_mb"]),
    ("recorder per frame on the loop's path, long run, CPU us", "(5-7 us)",
     "bench_recorder.py", ([], ["--long", "150", "--short", "15", "--repeats", "1"]),
     lambda r: _longest(r, "new_fast_rows_", "s")["cpu_us_per_frame"]),
    ("recorder per frame, the loop's path / the old append, long run", "",
     "bench_recorder.py", None, lambda r: _longest(r, "new_fast_rows_over_old_", "s")),
    ("vehicle layer (adapter + pilots + geometry) / bare JSBSim", "<= 1.5",
     "bench_vehicles.py", (["--seconds", "30", "--repeats", "5"], ["--seconds", "5", "--repeats", "1"]),
     lambda r: r["layer_over_bare"]),
    ("first dualdome run after install (cold numba cache), wall s", "<= 15",
     "bench_cold_start.py", ([], ["--duration", "5"]), lambda r: r["tree"]["cold"]["wall_s"]),
    ("warm dualdome run, wall s", "<= 3",
     "bench_cold_start.py", None, lambda r: r["tree"]["warm"]["wall_s"]),
    ("sky-Earth hardware step / MuJoCo mj_step RK4, compiled loops", "<= 0.4",
     "bench_ses_dynamics.py", ([], ["--steps", "5000", "--repeats", "1"]),
     lambda r: r["this_tree"]["ratio_compiled"]),
    ("sky-Earth hardware step / MuJoCo mj_step RK4, one call per step", "(0.47)",
     "bench_ses_dynamics.py", None, lambda r: r["this_tree"]["ratio_per_call"]),
    ("kinematic tracker, RK4 steps/s (slowest Table 2 case)", ">= 400k",
     "bench_tracker.py", ([], ["--duration", "2", "--repeats", "1"]), lambda r: min(r["steps_per_s"].values())),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short variants: a check that all runs")
    parser.add_argument("--json", type=Path, default=None, help="write every benchmark's JSON here")
    args = parser.parse_args()
    raw: dict = {}
    lines = []
    last = None
    for row, goal, script, argsets, read in ROWS:
        if argsets is not None:                         # a new benchmark run (else: the row before's)
            key = f"{script} {' '.join(argsets[args.quick])}"
            t0 = time.perf_counter()
            raw[key] = _run(script, *argsets[args.quick])
            raw[key]["_wall_s"] = round(time.perf_counter() - t0, 1)
            last = raw[key]
        try:
            value = read(last)
            shown = f"{value:,.0f}" if value >= 1000 else f"{value:.3g}"
        except (KeyError, TypeError, ValueError):
            shown = f"n/a ({last.get('error', 'not measured')})"
        lines.append((row, shown, goal))
        print(f"  {row}: {shown} (goal {goal})", file=sys.stderr, flush=True)
    width = max(len(r) for r, _, _ in lines)
    print(f"| {'figure':<{width}} | {'now':>12} | {'goal':>8} |")
    print(f"|{'-' * (width + 2)}|{'-' * 13}:|{'-' * 9}:|")
    for row, shown, goal in lines:
        print(f"| {row:<{width}} | {shown:>12} | {goal:>8} |")
    if args.json is not None:
        args.json.write_text(json.dumps(raw, indent=2))


if __name__ == "__main__":
    main()
