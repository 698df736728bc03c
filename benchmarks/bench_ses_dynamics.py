"""Time per step of the coupled sky-Earth gimbal hardware model against MuJoCo's RK4 ``mj_step``.

Run on demand (not in CI): ``python3 benchmarks/bench_ses_dynamics.py [--baseline-src DIR]``. Needs
``mujoco`` (benchmark-only extra: ``pip install ".[bench]"``). Prints JSON.

dualdome: one ``ses_step_nb`` = classical RK4 (4 evaluations) of the four torque-lagged
servos with limits and friction on the torque-coupled four-gimbal dynamics (12 states).
MuJoCo: the equivalent four-hinge chain (the same diagonal inertias, hinge axes x, x
offset 30 deg, y, z about a common centre), four PD position actuators standing for the
servos, no gravity, ``integrator="RK4"``, its contact and constraint stages disabled (nothing
there to collide or constrain). Both timed two ways: one call per step from a Python loop (how a
Python simulator calls them), and N steps inside compiled code (one ``ses_frame_nb`` of N
substeps / ``mj_step(..., nstep=N)``).

The baseline: the same measurement of another dualdome tree (``--baseline-src``, default the
``DUALDOME_BASELINE_SRC`` environment variable; none: no baseline) in a subprocess, interleaved with
this tree's repeats; every ratio is against MuJoCo timed in the same process, best of the repeats.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

from dualdome.hardware import ses_gimbals as ses


def mujoco_model(params: ses.SesGimbalParams, dt: float):
    import mujoco

    names = ("alpha", "phi", "theta", "psi")
    axes = ("1 0 0", "1 0 0", "0 1 0", "0 0 1")
    body_xml = ""
    close = ""
    for k, name in enumerate(names):
        ix, iy, iz = params.inertias[k]
        euler = f' euler="0 {math.degrees(params.beta):g} 0"' if name == "phi" else ""
        body_xml += (f'<body name="{name}"{euler}><joint name="{name}" type="hinge" axis="{axes[k]}"/>'
                     f'<inertial pos="0 0 0" mass="1" diaginertia="{ix:.6g} {iy:.6g} {iz:.6g}"/>')
        close += "</body>"
    act = "".join(f'<position joint="{n}" kp="{g.kp:.6g}" kv="{g.kv:.6g}"/>' for n, g in zip(names, params.gains))
    # balanceinertia: the thin rings sit on the triangle inequality, which MuJoCo checks strictly
    xml = (f'<mujoco><compiler balanceinertia="true"/><option timestep="{dt}" integrator="RK4" gravity="0 0 0">'
           f'<flag contact="disable" constraint="disable"/></option>'
           f'<worldbody>{body_xml}{close}</worldbody><actuator>{act}</actuator></mujoco>')
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def time_dualdome(hw: ses.SesGimbals, n: int):
    state = hw.initial_state(np.zeros(4))
    cmd = np.array([0.3, -0.5, 0.4, 0.6, 0.5, 1.0, -0.5, 2.0])
    p = hw.params_array
    dt = hw.dt
    ses.ses_step_nb(state, cmd, p, dt)                       # compile / load cache
    t0 = time.perf_counter()
    s = state
    for _ in range(n):
        s = ses.ses_step_nb(s, cmd, p, dt)
    per_call = (time.perf_counter() - t0) / n
    hold = cmd.copy()
    hold[4:] = 0.0                                           # a held command over the N substeps
    ses.ses_frame_nb(state, hold, p, dt, 10)
    t0 = time.perf_counter()
    ses.ses_frame_nb(state, hold, p, dt, n)
    in_loop = (time.perf_counter() - t0) / n
    return per_call, in_loop


def time_mujoco(params: ses.SesGimbalParams, dt: float, n: int):
    import mujoco

    model, data = mujoco_model(params, dt)
    data.ctrl[:] = [0.3, -0.5, 0.4, 0.6]
    mujoco.mj_step(model, data)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    per_call = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n)
    in_loop = (time.perf_counter() - t0) / n
    return per_call, in_loop


def measure_once(steps: int, dt: float) -> list[float]:
    """[dualdome per call, dualdome compiled, MuJoCo per call, MuJoCo compiled], s per step."""
    params = ses.SesGimbalParams.design()
    hw = ses.SesGimbals(params, dt=dt)
    return list(time_dualdome(hw, steps) + time_mujoco(params, dt, steps))


def _figures(rows) -> dict:
    best = np.min(np.array(rows), axis=0)
    return {"dualdome_per_call_us": best[0] * 1e6, "mujoco_per_call_us": best[2] * 1e6,
            "ratio_per_call": best[0] / best[2], "dualdome_compiled_us": best[1] * 1e6,
            "mujoco_compiled_us": best[3] * 1e6, "ratio_compiled": best[1] / best[3]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dt", type=float, default=0.001)
    ap.add_argument("--baseline-src", default=os.environ.get("DUALDOME_BASELINE_SRC"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(measure_once(args.steps, args.dt)))
        return
    rows, base_rows = [], []
    for _ in range(args.repeats):       # interleaved, best of N: the machine is shared
        if args.baseline_src:
            env = dict(os.environ, PYTHONPATH=args.baseline_src,
                       NUMBA_CACHE_DIR=os.environ.get("BASELINE_NUMBA_CACHE_DIR", "/tmp/nbcache-bench-baseline"))
            proc = subprocess.run([sys.executable, __file__, "--child", "--steps", str(args.steps), "--dt",
                                   str(args.dt)], env=env, capture_output=True, text=True, check=True)
            base_rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        rows.append(measure_once(args.steps, args.dt))
    out = {"steps": args.steps, "repeats": args.repeats, "dt_s": args.dt, "best_of_repeats": True,
           "mujoco": "RK4, contact and constraint stages disabled", "this_tree": _figures(rows)}
    if base_rows:
        out["baseline"] = dict(_figures(base_rows), src=args.baseline_src)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
