"""The recorder's cost per frame against the run's length, old recorder against new, same run.

The channel set is the default scenario's (``build_simulator(load_scenario()).channels()``:
110 channels, 232 float64 columns, 16 int8, 2 text). Each measurement is its own process
(so its peak resident set size is its own) recording ``seconds`` of 50 Hz frames, flushes
and close included, into a fresh log in a temporary folder:

* ``append``: ``Recorder.append(t, values)`` with a dict of values by channel path (what the
  loop does today; the only way into the old recorder);
* ``fast_channels`` (new only): ``next_row()``, each channel's columns (``columns(path)``)
  written in place, ``commit(t)``: the fast path filled channel by channel;
* ``fast_rows`` (new only): ``next_row()`` filled with one copy per kind of value (float64,
  int8, text), ``commit(t)``: the recorder's own cost once the loop hands it whole rows.

The old recorder is imported from ``--old-src`` (main before issue 12, a worktree of it),
the new one from this checkout's ``src``; the runs are interleaved (old, new, old, new ...),
``--repeats`` times, and the figures are medians. Per frame: CPU time of the process (user +
system: what the recorder costs the loop's core, less sensitive to other work on the machine
than the wall clock, also given). Memory: peak RSS of each process, and its growth over the
RSS before the first frame (``VmHWM`` and ``VmRSS`` of ``/proc/self/status``). Then the
log is read back with that code's ``open_log``: every channel whole, one after the other
(the report's order), and blocks of 1,000 frames of every channel (the CSV export's), CPU
time, and the peak RSS after reading.

Run: ``python3 benchmarks/bench_recorder.py [--old-src /work/wt/base12/src] [--short 150]
[--long 1500] [--repeats 3]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

NEW_SRC = str(Path(__file__).resolve().parents[1] / "src")

CHILD = r"""
import json, os, pickle, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
from dualdome.sim.recorder import Channel, Recorder, channel_paths, open_log
spec_path, mode, seconds, log_path = sys.argv[2], sys.argv[3], float(sys.argv[4]), sys.argv[5]
with open(spec_path, "rb") as fh:
    specs = pickle.load(fh)
channels = [Channel(path, tuple(shape), unit, dtype=dtype) for path, shape, unit, dtype in specs]
# Values as the loop gives them: float64 scalars and arrays, int8 flags, the phase's text.
def value(shape, dtype):
    if dtype.startswith("S"):
        return "split_s"
    if shape == ():
        return np.float64(0.25) if dtype == "f8" else 1
    return np.full(shape, 0.25) if dtype == "f8" else np.ones(shape, dtype=dtype)
values = {c.path: value(c.shape, c.dtype) for c in channels}
frames = int(round(seconds * 50)) + 1
def status_mb(key):
    # /proc: ru_maxrss would carry the parent's peak over the fork (its simulator and all).
    with open("/proc/self/status") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith(key + ":")) / 1024.0
rec = Recorder(log_path, channels, frame_dt=0.02, flush_interval_s=1.0)
if mode == "fast_channels":
    kinds = list(rec.kinds)
    where = [(kinds.index(rec.columns(c.path)[0]), rec.columns(c.path)[1],
              np.ravel(np.asarray(values[c.path], dtype=c.dtype))) for c in channels]
elif mode == "fast_rows":
    row = rec.next_row()
    for (kind, cols), v in ((rec.columns(c.path), values[c.path]) for c in channels):
        getattr(row, kind)[cols] = np.ravel(np.asarray(v))
    whole = [np.array(r) for r in row]
rss0 = status_mb("VmRSS")
c0, w0 = time.process_time(), time.perf_counter()
if mode == "append":
    for k in range(frames):
        rec.append(k * 0.02, values)
elif mode == "fast_channels":
    for k in range(frames):
        row = rec.next_row()
        for kind, cols, v in where:
            row[kind][cols] = v
        rec.commit(k * 0.02)
else:
    for k in range(frames):
        for r, w in zip(rec.next_row(), whole):
            r[:] = w
        rec.commit(k * 0.02)
rec.close()
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
maxrss = status_mb("VmHWM")
# Reading it back as the report does: every channel whole, one after the other, then
# blocks of 1,000 frames of every channel (the CSV export's order).
c0 = time.process_time()
with open_log(log_path) as log:
    paths = channel_paths(log)
    for path in paths:
        log[path][:]
read_all = time.process_time() - c0
c0 = time.process_time()
with open_log(log_path) as log:
    n = log["time"].shape[0]
    for start in range(0, n, 1000):
        for path in paths:
            log[path][start:start + 1000]
read_blocks = time.process_time() - c0
print(json.dumps({"cpu_us_per_frame": 1e6 * cpu / frames, "wall_us_per_frame": 1e6 * wall / frames,
                  "maxrss_mb": maxrss, "rss_growth_mb": maxrss - rss0, "frames": frames,
                  "log_mb": os.path.getsize(log_path) / 2**20, "read_every_channel_ms": 1e3 * read_all,
                  "read_1000_frame_blocks_ms": 1e3 * read_blocks,
                  "reader_maxrss_mb": status_mb("VmHWM")}))
"""


def _channel_specs() -> list[tuple]:
    from dualdome.sim.build import build_simulator
    from dualdome.sim.scenario import load_scenario

    return [(c.path, tuple(c.shape), c.unit, c.dtype) for c in build_simulator(load_scenario()).channels()]


def _measure(src: str, spec: Path, mode: str, seconds: float, folder: Path) -> dict:
    log = folder / f"{mode}-{seconds:g}.h5"
    proc = subprocess.run([sys.executable, "-c", CHILD, src, str(spec), mode, repr(seconds), str(log)],
                          capture_output=True, text=True, check=True)
    log.unlink()
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old-src", default="/work/wt/base12/src", help="src folder of the old recorder")
    parser.add_argument("--short", type=float, default=150.0, help="short run, s")
    parser.add_argument("--long", type=float, default=1500.0, help="long run, s")
    parser.add_argument("--repeats", type=int, default=3)
    a = parser.parse_args()
    variants = [("old", a.old_src, "append"), ("new", NEW_SRC, "append"), ("new", NEW_SRC, "fast_channels"),
                ("new", NEW_SRC, "fast_rows")]
    runs: dict[tuple, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        spec = folder / "channels.pickle"
        specs = _channel_specs()
        spec.write_bytes(pickle.dumps(specs))
        for _ in range(a.repeats):
            for seconds in (a.short, a.long):
                for name, src, mode in variants:
                    runs.setdefault((name, mode, seconds), []).append(_measure(src, spec, mode, seconds, folder))
    out: dict = {"channels": len(specs), "repeats": a.repeats, "old_src": a.old_src, "new_src": NEW_SRC}
    for (name, mode, seconds), rs in runs.items():
        med = {k: statistics.median(r[k] for r in rs) for k in rs[0]}
        out[f"{name}_{mode}_{seconds:g}s"] = {k: round(v, 3) for k, v in med.items()}
    for name, _, mode in variants:
        short, long = out[f"{name}_{mode}_{a.short:g}s"], out[f"{name}_{mode}_{a.long:g}s"]
        out[f"{name}_{mode}_long_over_short"] = {
            "cpu_per_frame": round(long["cpu_us_per_frame"] / short["cpu_us_per_frame"], 3),
            "maxrss": round(long["maxrss_mb"] / short["maxrss_mb"], 3)}
    for seconds in (a.short, a.long):
        old = out[f"old_append_{seconds:g}s"]["cpu_us_per_frame"]
        for mode in ("append", "fast_channels", "fast_rows"):
            out[f"new_{mode}_over_old_{seconds:g}s"] = round(out[f"new_{mode}_{seconds:g}s"]["cpu_us_per_frame"] / old, 3)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
