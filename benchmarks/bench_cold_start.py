"""Where a first ``dualdome run`` spends its time: numba compiles per dispatcher and signature.

Runs ``python -m dualdome run`` in a child process with a fresh, empty NUMBA_CACHE_DIR (the cold run:
what the first run after an install pays), then again with the cache it filled (the warm run), and
prints JSON::

    {"tree": {"src": ..., "cold": {...}, "warm": {...}}}      (with --baseline also "baseline", "ratios")

the cold and the warm run each with ``wall_s`` (the child's whole life, imports included), ``cpu_s`` (its CPU seconds, worker
processes it waited for included: steadier than the wall on a busy machine), ``compile_s`` (seconds inside numba's
outermost compiles), ``n_signatures`` (compiled signatures), ``n_dispatchers``, ``multi_signature``
(dispatchers compiled for more than one signature: usually int vs float arguments, a waste),
``top`` (the 15 largest exclusive compile times: the dispatcher's own pipeline, its callees' compiles
subtracted), ``outermost`` (the compiles Python started, in order, with their callees' time),
``loop_s`` and ``report_and_replay_s`` (as the run prints them), ``wall_but_loop_s`` (the wall
less the frame loop: imports, start-up, compiles or cache loads, report, replay) and
``cache_loads`` (signatures loaded from the cache rather than compiled).

Usage::

    python benchmarks/bench_cold_start.py [SCENARIO.toml] [--duration S] [--tree SRC] [--baseline SRC]
                                          [--raw FILE] [--keep]

``--tree`` runs the code of another source tree (a baseline worktree's ``src``) in the same way;
``--baseline SRC`` runs that tree first, then this one, and adds their ratios (a before/after pair
measured back to back, as docs/performance.md wants). The child's run folder and cache live in a temporary
folder, deleted afterwards unless ``--keep``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# The child: installs a listener on numba's event API, runs the dualdome command in-process, dumps what
# it saw. Kept as source text so the child imports nothing of dualdome before the listener is in place.
CHILD = r"""
import gc, json, sys, time
t_start = time.perf_counter()
from numba.core import event

stack = []          # open compiles, innermost last: [name, signature, start, child seconds]
done = []           # (name, signature, inclusive s, exclusive s, depth)


class Compiles(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        stack.append([d.py_func.__module__ + "." + d.py_func.__qualname__, str(ev.data["args"]),
                      time.perf_counter(), 0.0])

    def on_end(self, ev):
        name, sig, t0, inner = stack.pop()
        dt = time.perf_counter() - t0
        if stack:
            stack[-1][3] += dt
        done.append((name, sig, dt, dt - inner, len(stack)))


event.register("numba:compile", Compiles())
from dualdome import cli
t_import = time.perf_counter()
status = cli.main(sys.argv[2:])
t_end = time.perf_counter()

from numba.core.dispatcher import Dispatcher
loads = 0
for obj in gc.get_objects():
    if isinstance(obj, Dispatcher):
        loads += sum(getattr(obj.stats, "cache_hits", {}).values())
json.dump({"status": status, "compiles": done, "cache_loads": loads,
           "import_s": t_import - t_start, "command_s": t_end - t_import}, open(sys.argv[1], "w"))
"""


def run_child(src: Path, cache: Path, out: Path, args: list[str]) -> dict:
    """One ``dualdome run`` in a child process on source tree ``src`` with cache ``cache``; its figures."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    dump = out.parent / (out.name + ".json")
    t0, cpu0 = time.perf_counter(), _children_cpu_s()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(dump), "run", "--out", str(out), "--force",
                           "--no-progress", *args], env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu_s() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"child failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    data = json.loads(dump.read_text())
    return dict(summarise(data, wall, proc.stdout), cpu_s=round(cpu, 2)), data["compiles"]


def _children_cpu_s() -> float:
    """User + system CPU seconds of this process's finished children (steadier than wall on a busy box)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def summarise(data: dict, wall: float, stdout: str) -> dict:
    """The figures of one child: outermost compile time, signatures per dispatcher, the top 15."""
    compiles = data["compiles"]
    by_name: dict[str, set] = {}
    for name, sig, _inc, _exc, _depth in compiles:
        by_name.setdefault(name, set()).add(sig)
    top = sorted(compiles, key=lambda c: -c[3])[:15]
    # "simulated 150.0 s in 4.4 s (...); report and replay 2.6 s": the loop's and the outputs' wall.
    line = stdout.splitlines()[0] if stdout else ""
    m = re.match(r"simulated \S+ s in (\S+) s .*report and replay (\S+) s", line)
    loop_s, post_s = (float(m.group(1)), float(m.group(2))) if m else (None, None)
    return {"wall_s": round(wall, 2), "import_s": round(data["import_s"], 2),
            "command_s": round(data["command_s"], 2),
            "compile_s": round(sum(c[2] for c in compiles if c[4] == 0), 2),
            "n_signatures": len(compiles), "n_dispatchers": len(by_name),
            "cache_loads": data["cache_loads"],
            "multi_signature": {n: sorted(s) for n, s in by_name.items() if len(s) > 1},
            "top": [{"dispatcher": n, "signature": s, "exclusive_s": round(e, 3), "inclusive_s": round(i, 3)}
                    for n, s, i, e, _d in top],
            "outermost": [{"dispatcher": n, "signature": s[:160], "inclusive_s": round(i, 3)}
                          for n, s, i, _e, d in compiles if d == 0],
            "summary_line": line, "loop_s": loop_s, "report_and_replay_s": post_s,
            "wall_but_loop_s": round(wall - loop_s, 2) if loop_s is not None else None}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--duration", type=float)
    parser.add_argument("--tree", type=Path, default=Path(__file__).resolve().parents[1] / "src")
    parser.add_argument("--baseline", type=Path, help="another source tree run first, the same way, "
                        "for before/after ratios in the same run")
    parser.add_argument("--keep", action="store_true")
    parser.add_argument("--raw", type=Path, help="also write every compile (name, signature, inclusive s, "
                        "exclusive s, depth) of the cold run to this JSON file")
    a = parser.parse_args()
    args = ([a.scenario] if a.scenario else []) + (["--duration", str(a.duration)] if a.duration else [])
    tmp = Path(tempfile.mkdtemp(prefix="dd-cold-"))
    out = {}
    try:
        for name, tree in ((("baseline", a.baseline),) if a.baseline else ()) + (("tree", a.tree),):
            cold, raw = run_child(tree, tmp / name / "cache", tmp / name / "cold", args)
            warm, _ = run_child(tree, tmp / name / "cache", tmp / name / "warm", args)
            out[name] = {"src": str(tree), "cold": cold, "warm": warm}
            if a.raw and name == "tree":
                a.raw.write_text(json.dumps(raw))
    finally:
        if not a.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    if a.baseline:
        b, t = out["baseline"], out["tree"]
        out["ratios"] = {f"{run}_{key}": round(t[run][key] / b[run][key], 3)
                         for run, key in (("cold", "wall_s"), ("cold", "cpu_s"), ("cold", "compile_s"),
                                          ("cold", "n_signatures"), ("warm", "wall_s"), ("warm", "cpu_s"),
                                          ("warm", "wall_but_loop_s"), ("warm", "report_and_replay_s"))
                         if t[run].get(key) and b[run].get(key)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
