"""Real-time pacing of ``dualdome run --realtime``: lateness, computing time and overruns.

Runs the default scenario (or ``--scenario``) for ``--seconds`` of simulated time three ways, in
this order, in separate processes so that each starts alike:

* ``free``      -- not paced (``--serial``: the stations in the loop's process, as a paced run
  has them): the yardstick of a frame's computing time with warm caches, frame after frame;
* ``paced``     -- ``--realtime`` at ``--speed``, with the real-time scheduler where the OS allows
  it (root here: ``SCHED_FIFO``);
* ``paced_other`` -- the same under the default scheduler (the benchmark sets ``DUALDOME_NO_FIFO=1``,
  which :func:`dualdome.sim.realtime.realtime_scheduling` honours), to show what SCHED_FIFO buys.

Lateness (how late a frame began after its release time) and computing time come from the logs'
``realtime/*`` channels (every frame, not a sample); the ratios are paced/free computing time
(the cost of sleeping between frames: caches and branch predictors go cold) and SCHED_OTHER /
SCHED_FIFO lateness. Prints JSON. Run:
``python3 benchmarks/bench_realtime.py [--seconds 60] [--speed 1]`` (about 2 × seconds / speed of wall time).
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

import numpy as np


def _run(args, out: Path, env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dualdome", "run", *args, "--out", str(out), "--force", "--no-progress"],
                   check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _timing(log_path: Path) -> dict:
    from dualdome.sim.recorder import n_frames, open_log

    with open_log(log_path) as log:
        n = n_frames(log)
        late = np.asarray(log["realtime/lateness"][2:n]) * 1e3     # frame 0: initial, 1: priming
        comp = np.asarray(log["realtime/compute"][2:n]) * 1e3
        overruns = int(log["realtime/overruns"][n - 1])
    q = lambda a, p: float(np.percentile(a, p))                       # noqa: E731
    return {"frames": int(late.size), "lateness_p50_ms": q(late, 50), "lateness_p99_ms": q(late, 99),
            "lateness_max_ms": float(late.max()), "compute_p50_ms": q(comp, 50), "compute_p99_ms": q(comp, 99),
            "overruns": overruns}


def _free_compute_ms(log_path: Path, wall_loop_s: float) -> float:
    from dualdome.sim.recorder import n_frames, open_log

    with open_log(log_path) as log:
        return 1e3 * wall_loop_s / (n_frames(log) - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per run")
    parser.add_argument("--speed", type=float, default=1.0, help="real-time factor of the paced runs")
    parser.add_argument("--scenario", default=None, help="scenario file (default: the embedded one)")
    args = parser.parse_args()
    base = ([args.scenario] if args.scenario else []) + ["--duration", str(args.seconds)]
    env = dict(os.environ)
    out = {"seconds": args.seconds, "speed": args.speed}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        free = subprocess.run([sys.executable, "-m", "dualdome", "run", *base, "--serial", "--out", str(tmp / "free"),
                               "--force", "--no-progress"], check=True, env=env, capture_output=True, text=True)
        loop_s = float(free.stdout.split(" s in ")[1].split(" s")[0])
        out["free_compute_mean_ms"] = _free_compute_ms(tmp / "free" / "log.h5", loop_s)
        _run(base + ["--realtime", "--speed", str(args.speed)], tmp / "paced", env)
        out["paced"] = _timing(tmp / "paced" / "log.h5")
        _run(base + ["--realtime", "--speed", str(args.speed)], tmp / "other", dict(env, DUALDOME_NO_FIFO="1"))
        out["paced_other"] = _timing(tmp / "other" / "log.h5")
    out["paced_compute_p50_over_free_mean"] = out["paced"]["compute_p50_ms"] / out["free_compute_mean_ms"]
    out["lateness_p99_other_over_fifo"] = (out["paced_other"]["lateness_p99_ms"]
                                           / max(out["paced"]["lateness_p99_ms"], 1e-6))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
