"""Kinematic tracker speed on the Table 2 cases, RK4 steps per second; prints JSON.

Each step: four drive-law evaluations that solve Eq. (1), then the gimbal angles, rates and
accelerations of the sample (Eq. 4, K = 100 rad/s, dt = 2 ms, 20 s: 10,000 steps a case).

Baseline, measured in the same run: the same benchmark on another dualdome tree (``--baseline-src``,
default the ``DUALDOME_BASELINE_SRC`` environment variable; none: no baseline) in a subprocess with its
own numba cache (``BASELINE_NUMBA_CACHE_DIR``), its repeats interleaved with this tree's; best of the
repeats each. Run: ``python3 benchmarks/bench_tracker.py [--baseline-src DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def measure(duration: float, repeats: int) -> dict[str, float]:
    """Steps per second of each Table 2 case, best of ``repeats`` runs of ``duration`` s."""
    from dualdome.gimbal.drive_laws import Eq4
    from dualdome.gimbal.tracker import TABLE2_PRESETS, track_body_rates

    law = Eq4(100.0)
    dt = 0.002
    track_body_rates((0.0, 3.0, 0.0), 0.01, law, dt=dt)  # compile outside the timing
    out = {}
    for name, rates in TABLE2_PRESETS.items():
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            res = track_body_rates(rates, duration, law, dt=dt, alpha0=0.3, attitude0=(0.0, 0.5, 0.0))
            best = min(best, time.perf_counter() - t0)
        out[name] = (len(res.t) - 1) / best
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-src", default=os.environ.get("DUALDOME_BASELINE_SRC"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.duration, 1)))
        return
    rounds, base_rounds = [], []
    for _ in range(args.repeats):          # interleaved: the machine is shared
        if args.baseline_src:
            env = dict(os.environ, PYTHONPATH=args.baseline_src,
                       NUMBA_CACHE_DIR=os.environ.get("BASELINE_NUMBA_CACHE_DIR", "/tmp/nbcache-bench-baseline"))
            proc = subprocess.run([sys.executable, __file__, "--child", "--duration", str(args.duration)],
                                  env=env, capture_output=True, text=True, check=True)
            base_rounds.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        rounds.append(measure(args.duration, 1))
    best = {k: max(r[k] for r in rounds) for k in rounds[0]}
    out = {"law": "eq4, K = 100 rad/s", "dt_s": 0.002, "duration_s": args.duration, "repeats": args.repeats,
           "steps_per_s": best}
    if base_rounds:
        base = {k: max(r[k] for r in base_rounds) for k in base_rounds[0]}
        out["baseline"] = {"src": args.baseline_src, "steps_per_s": base}
        out["ratio"] = {k: best[k] / base[k] for k in best}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
