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


# (row, goal, benchmark script, its arguments (full, quick), how to read the figure from its JSON)
ROWS = [
    ("whole facility / two bare JSBSim F-16s, one thread", ">= 0.5",
     "bench_simulator.py", (["--seconds", "30", "--repeats", "5"], ["--seconds", "5", "--repeats", "1"]),
     lambda r: r["speed_vs_bare"]["facility_serial"]),
    ("whole facility / two bare JSBSim F-16s, second core", ">= 0.75",
     "bench_simulator.py", None, lambda r: r["speed_vs_bare"]["facility"]),
    ("per-frame cost, 1,500 s run / 150 s run", "<= 1.05",
     "bench_simulator.py", (["--growth", "--long", "1500"], ["--growth", "--long", "100"]),
     lambda r: r["per_frame_cost_ratio"]),
    ("memory growth, 1,500 s run - 150 s run, MB", "flat",
     "bench_simulator.py", None, lambda r: r["rss_growth_mb"]),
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
            shown = f"{value:,.3g}" if isinstance(value, float) else str(value)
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
