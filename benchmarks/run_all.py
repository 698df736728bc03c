"""Every speed figure of the project in one command: runs each benchmark (each with its own yardstick
measured in the same run) and prints one table, the goals beside.

Run: ``python3 benchmarks/run_all.py [--baseline OTHER/src] [--quick] [--json OUT.json]``.

* ``--baseline SRC``: another source tree (main before a change) measured in the same run, each
  benchmark's way (the recorder, vehicle, hardware, tracker and cold-start benchmarks run it
  beside this tree themselves; the facility benchmark is run again on it), in a "before" column.
* ``--quick``: shorter variants (fewer repeats, shorter runs), a check that everything runs; the
  figures in docs/performance.md come from a full run.

Each benchmark runs in its own process (the cold start needs a fresh numba cache, the memory
figures a fresh process); their raw JSON goes to the ``--json`` file. The sky-Earth row needs
MuJoCo (the ``bench`` extra).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _json_of(stdout: str) -> dict:
    """The JSON object a benchmark printed last (JSBSim may print before it)."""
    start = stdout.rfind("\n{")
    return json.loads(stdout[start + 1:] if start >= 0 else stdout)


def _run(script: str, args: list[str], src: str | None = None) -> dict:
    """``script args`` in a child (``src``: on that source tree, with its own numba cache); its JSON."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = src
        env["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / "nbcache-run-all-baseline")
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(HERE / script), *args], capture_output=True, text=True, env=env)
    if out.returncode != 0:
        return {"error": (out.stderr.strip().splitlines() or ["failed"])[-1][:120]}
    result = _json_of(out.stdout)
    result["_wall_s"] = round(time.perf_counter() - t0, 1)
    return result


def _longest(result: dict, prefix: str, suffix: str = "s"):
    """The entry ``<prefix><seconds><suffix>`` of the longest run in a bench_recorder result."""
    keys = [k for k in result if k.startswith(prefix) and k.endswith(suffix)
            and k[len(prefix):-len(suffix)].replace(".", "").isdigit()]
    return result[max(keys, key=lambda k: float(k[len(prefix):-len(suffix)]))]


# Each benchmark: (script, full arguments, quick arguments, how it measures a baseline:
# "rerun" (run again on the baseline tree) or the arguments that make it measure one itself).
BENCHES = {
    "facility": ("bench_simulator.py", ["--seconds", "30", "--repeats", "5"], ["--seconds", "5", "--repeats", "1"],
                 "rerun"),
    "growth": ("bench_simulator.py", ["--growth", "--long", "1500"], ["--growth", "--long", "100"], "rerun"),
    "recorder": ("bench_recorder.py", [], ["--long", "150", "--short", "15", "--repeats", "1"], ["--old-src"]),
    "vehicles": ("bench_vehicles.py", ["--seconds", "30", "--repeats", "5"], ["--seconds", "5", "--repeats", "1"],
                 ["--compare"]),
    "cold": ("bench_cold_start.py", [], ["--duration", "5"], ["--baseline"]),
    "ses": ("bench_ses_dynamics.py", [], ["--steps", "5000", "--repeats", "1"], ["--baseline-src"]),
    "tracker": ("bench_tracker.py", [], ["--duration", "2", "--repeats", "1"], ["--baseline-src"]),
}

# (row, goal, benchmark, the figure now, the figure before: functions of (result now, result on the baseline))
ROWS = [
    ("whole facility / two bare JSBSim F-16s, one process", ">= 0.5", "facility",
     lambda r, b: r["speed_vs_bare"]["facility_serial"], lambda r, b: b["speed_vs_bare"]["facility_serial"]),
    ("whole facility / two bare JSBSim F-16s, second core", ">= 0.75", "facility",
     lambda r, b: r["speed_vs_bare"]["facility"], lambda r, b: b["speed_vs_bare"]["facility"]),
    ("per-frame cost of a long run / a run a tenth as long", "<= 1.05", "growth",
     lambda r, b: r["per_frame_cost_ratio"], lambda r, b: b["per_frame_cost_ratio"]),
    ("per-frame cost, last tenth of the long run / its second tenth", "<= 1.05", "growth",
     lambda r, b: r["last_tenth_over_second"], lambda r, b: b["last_tenth_over_second"]),
    ("peak memory, long run - short run, MB", "flat", "growth",
     lambda r, b: r["rss_growth_mb"], lambda r, b: b["rss_growth_mb"]),
    ("recorder per frame on the loop's path, long run, CPU us", "5-7 us", "recorder",
     lambda r, b: _longest(r, "new_fast_rows_")["cpu_us_per_frame"],
     lambda r, b: _longest(r, "old_append_")["cpu_us_per_frame"]),
    ("vehicle layer (adapter + pilots + geometry) / bare JSBSim", "<= 1.5", "vehicles",
     lambda r, b: (r.get("new") or r)["layer_over_bare"], lambda r, b: r["base"]["layer_over_bare"]),
    ("first dualdome run after install (cold numba cache), wall s", "<= 15", "cold",
     lambda r, b: r["tree"]["cold"]["wall_s"], lambda r, b: r["baseline"]["cold"]["wall_s"]),
    ("warm dualdome run, wall s", "<= 3", "cold",
     lambda r, b: r["tree"]["warm"]["wall_s"], lambda r, b: r["baseline"]["warm"]["wall_s"]),
    ("sky-Earth hardware step / MuJoCo RK4, compiled loop", "<= 0.4", "ses",
     lambda r, b: r["this_tree"]["ratio_compiled"], lambda r, b: r["baseline"]["ratio_compiled"]),
    ("sky-Earth hardware step / MuJoCo RK4, a Python call a step", "", "ses",
     lambda r, b: r["this_tree"]["ratio_per_call"], lambda r, b: r["baseline"]["ratio_per_call"]),
    ("kinematic tracker, RK4 steps/s (slowest Table 2 case)", ">= 400k", "tracker",
     lambda r, b: min(r["steps_per_s"].values()), lambda r, b: min(r["baseline"]["steps_per_s"].values())),
]


def _shown(fn, now: dict, before: dict | None) -> str:
    try:
        value = fn(now, before)
    except (KeyError, TypeError, ValueError, AttributeError):
        return "n/a"
    return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default=None, metavar="SRC", help="another tree's src folder, measured too")
    parser.add_argument("--quick", action="store_true", help="short variants: a check that all runs")
    parser.add_argument("--json", type=Path, default=None, help="write every benchmark's JSON here")
    args = parser.parse_args()
    now, before = {}, {}
    for name, (script, full, quick, baseline_way) in BENCHES.items():
        argv = list(quick if args.quick else full)
        if args.baseline is not None and baseline_way == "rerun":
            before[name] = _run(script, argv, src=args.baseline)
        elif args.baseline is not None:
            argv += [baseline_way[0], args.baseline]
        now[name] = _run(script, argv)
        print(f"  {name}: {now[name].get('_wall_s', '?')} s {now[name].get('error', '')}", file=sys.stderr, flush=True)
    lines = [(row, _shown(f_now, now[b], before.get(b)),
              _shown(f_before, now[b], before.get(b)) if args.baseline else "", goal)
             for row, goal, b, f_now, f_before in ROWS]
    width = max(len(r) for r, *_ in lines)
    print(f"| {'figure':<{width}} | {'before':>9} | {'now':>9} | {'goal':>8} |")
    print(f"|{'-' * (width + 2)}|{'-' * 10}:|{'-' * 10}:|{'-' * 9}:|")
    for row, shown, shown_before, goal in lines:
        print(f"| {row:<{width}} | {shown_before:>9} | {shown:>9} | {goal:>8} |")
    if args.json is not None:
        args.json.write_text(json.dumps({"now": now, "before": before, "baseline": args.baseline}, indent=2))


if __name__ == "__main__":
    main()
