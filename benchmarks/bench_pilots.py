"""Pilot cost: microseconds per ``Pilot.controls`` call against one bare JSBSim F-16 step.

All figures come from the same run on the same machine, the variants alternated over
``--repeats`` rounds so machine load hits them alike; the median round is reported.

* ``jsbsim_step`` -- ``FGFDMExec.run()`` of a trimmed F-16 (the yardstick).
* one entry per pilot -- ``pilot.command(state, other)`` (what the simulator calls: the
  compiled law, the commands as an array; ``--path controls``: ``pilot.controls``, which also
  makes a ``Controls`` record) on live states of two trimmed F-16s (the maneuver pilots in their
  level-entry phase, the others in their normal law).

``ratio`` is the pilot's time per call over one JSBSim step.
Run: ``python3 benchmarks/bench_pilots.py [--calls 5000] [--repeats 5] [--path command|controls]``;
prints JSON (a tree without ``Pilot.command`` is timed through ``controls``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time


def make_subjects():
    from _bare_jsbsim import bare_f16s

    from dualdome.vehicle import pilots as P
    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    fdm, = bare_f16s(1 / 120, 20000.0, 0.8)
    a, b = JSBSimVehicle("f16", "A"), JSBSimVehicle("f16", "B")
    sa = a.initialize(altitude=6096.0, mach=0.8)
    sb = b.initialize(altitude=6096.0, mach=0.8, position_ned=(-450.0, 150.0, 0.0))
    pilots = {"loop": (P.Loop(), None), "split_s": (P.SplitS(), None), "spiral": (P.Spiral(), None),
              "sequence": (P.Sequence.default(), None), "cruise": (P.Cruise(), None),
              "pursuit_pure": (P.Pursuit("pure"), sa), "pursuit_lead": (P.Pursuit("lead"), sa),
              "formation": (P.Formation(), sa)}
    return fdm, sb, pilots


def time_calls(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n * 1e6


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--path", choices=("command", "controls"), default="command")
    args = parser.parse_args(argv)
    fdm, state, pilots = make_subjects()
    for pilot, other in pilots.values():       # compile numba kernels, set up memories
        pilot.controls(state, other)
    path = args.path if all(hasattr(p, "command") for p, _ in pilots.values()) else "controls"
    rounds: dict[str, list[float]] = {"jsbsim_step": []}
    for _ in range(args.repeats):
        rounds["jsbsim_step"].append(time_calls(fdm.run, args.calls))
        for name, (pilot, other) in pilots.items():
            call = getattr(pilot, path)
            rounds.setdefault(name, []).append(time_calls(lambda f=call, o=other: f(state, o), args.calls))
    med = {k: statistics.median(v) for k, v in rounds.items()}
    base = med["jsbsim_step"]
    out = {"us_per_call": {k: round(v, 2) for k, v in med.items()},
           "ratio_to_jsbsim_step": {k: round(v / base, 2) for k, v in med.items() if k != "jsbsim_step"},
           "calls": args.calls, "repeats": args.repeats, "path": path}
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
