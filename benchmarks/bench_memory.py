"""Memory against run length: the whole ``dualdome run`` (trims, loop, recorder, report, replay)
of a long scenario flown for a short and a long time, and the CSV export of a long log.

Each figure is the peak resident set size of its own process (``/usr/bin/time``-free:
``ru_maxrss`` of a child), so nothing of one measurement stays in another. The scenario is the
default one with the maneuvers spaced by level legs of 600 s (the default sequence ends near
the ground after about 150 s), full internal fuel and ``on_ground_impact = "continue"``, so
that every run flies its whole duration (checked from the logs' frame counts).

Run: ``python3 benchmarks/bench_memory.py [--short 150] [--long 1500] [--export 3600]``;
prints JSON. The issue's goals: the long run within 10 % of the short one; the export of a
3,600 s log under 300 MB.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path


def _scenario(folder: Path) -> Path:
    from dualdome.sim.scenario import default_scenario_text

    # Full internal tanks (6,972 lb: A runs dry near 2,800 s) and the run carries on after a
    # ground impact, so every run flies its whole duration.
    text = default_scenario_text().replace('sequence = ["loop", "split_s", "spiral"]',
                                           'sequence = ["loop", "level", "split_s", "level", "loop"]\n'
                                           'level_leg_s = 600.0')
    text = text.replace("fuel_lbs = 3000.0", "fuel_lbs = 6972.0")
    text = text.replace('on_ground_impact = "stop"', 'on_ground_impact = "continue"')
    assert "6972" in text and '"continue"' in text
    path = folder / "long.toml"
    path.write_text(text)
    return path


def _child_maxrss_mb(args: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run([sys.executable, "-m", "dualdome", *args], check=True, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # ru_maxrss of RUSAGE_CHILDREN is the largest of all children so far: run the smaller first.
    return max(before, after) / 1024.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", type=float, default=150.0)
    parser.add_argument("--long", type=float, default=1500.0)
    parser.add_argument("--export", type=float, default=3600.0)
    a = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = _scenario(folder)
        out = {}
        from dualdome.sim.recorder import open_log

        for key, seconds in (("short", a.short), ("long", a.long)):
            out[f"run_{seconds:g}_s_maxrss_mb"] = _child_maxrss_mb(
                ["run", str(scenario), "--duration", str(seconds), "--out", str(folder / key), "--no-progress"])
            with open_log(folder / key / "log.h5") as log:
                out[f"run_{seconds:g}_s_frames"] = int(log["time"].shape[0])
        out["long_over_short"] = out[f"run_{a.long:g}_s_maxrss_mb"] / out[f"run_{a.short:g}_s_maxrss_mb"]
        subprocess.run([sys.executable, "-m", "dualdome", "run", str(scenario), "--duration", str(a.export),
                        "--out", str(folder / "hour"), "--no-progress"], check=True, capture_output=True)
        with open_log(folder / "hour" / "log.h5") as log:
            out[f"export_{a.export:g}_s_frames"] = int(log["time"].shape[0])
        code = ("import json, resource, sys; from dualdome.outputs.export import export_csv; "
                "export_csv(sys.argv[1], sys.argv[2]); "
                "print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss))")
        proc = subprocess.run([sys.executable, "-c", code, str(folder / "hour" / "log.h5"), str(folder / "csv")],
                              check=True, capture_output=True, text=True)
        out[f"export_{a.export:g}_s_maxrss_mb"] = json.loads(proc.stdout.strip().splitlines()[-1]) / 1024.0
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
