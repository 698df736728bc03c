"""Where one frame of the default scenario goes: each part timed alone, in us per call.

After a short run of the default scenario (so every state is a real mid-flight one), each
part of a frame is called again and again on that state, best of ``--repeats``:

* ``jsbsim_run``        -- one bare ``FGFDMExec.run()`` of the simulator's aircraft (a frame has
  ``substeps`` of them per aircraft);
* ``read_state``        -- JSBSim properties -> VehicleState (``JSBSimVehicle._read_state``);
* ``pilot``             -- the pilot's control law (``pilot.controls``);
* ``vehicle_step``      -- one piloted vehicle frame (pilot + JSBSim substeps + read_state);
* ``station_step``      -- one station frame (``DomeStation.step``): all of the below, and the
  values dict;
* ``station_step_words`` -- the same without the values dict (``DomeStation.step_words``, the
  loop's path);
* ``station_kernel``    -- ``station_frame_nb``: interface computing, hardware twin and optics;
* ``ses_frame``         -- its sky-Earth gimbal hardware part (``ses_frame_nb``, the RK4 substeps);
* ``buffet_eye``        -- ``BuffetEyeMotion.step``: the eye on the buffet mechanism's arm;
* ``cockpit``           -- ``CockpitDrives.step_words``;
* ``record_frame``      -- both vehicles' values and ``Recorder.append`` of one frame, flushes
  included (one flush per simulated second), into a temporary file.

Station steps here repeat the same frame, so their hardware state drifts; the costs do not
depend on it. Run: ``python3 benchmarks/bench_frame_parts.py [--repeats 5]``; prints JSON.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import timeit
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--number", type=int, default=2000, help="calls per repeat")
    args = parser.parse_args()

    from dualdome.hardware.ses_gimbals import ses_frame_nb
    from dualdome.sim import station as S
    from dualdome.sim.build import build_simulator
    from dualdome.sim.channels import vehicle_values
    from dualdome.sim.recorder import Recorder
    from dualdome.sim.scenario import load_scenario

    sim = build_simulator(load_scenario().model_copy(update={"duration_s": 2.0}))
    sim.start()
    sim.run()
    a, b = sim.vehicles
    st = sim.stations[0]
    own, other = a.state, b.state
    times: dict[str, float] = {}

    def t(name, fn, number=args.number):
        fn()
        times[name] = round(min(timeit.repeat(fn, number=number, repeat=args.repeats)) / number * 1e6, 2)

    # Vehicle layer (on a copy-free path: stepping a vehicle moves the scenario on; fine here).
    t("jsbsim_run", a.fdm._run)
    t("read_state", a.fdm._read_state)
    t("pilot", lambda: a.pilot.controls(own, other))
    t("vehicle_step", lambda: a.step(sim.dt, other), number=max(1, args.number // 4))
    own, other = a.state, b.state
    # Station.
    t("station_step", lambda: st.step(own, other, st.frame_dt))
    t("station_step_words", lambda: st.step_words(own, other, st.frame_dt))
    prev = st._start.copy()
    out = np.empty(S.FRAME.words)
    mem, ses, ideal = st._frame_args[0].copy(), st._ses.copy(), st._ideal_state.copy()
    fixed = list(st._frame_args)
    fixed[0], fixed[4], fixed[6] = mem, ses, ideal     # memory, ses state, ideal servos: private copies
    vehicle_args = (own.position_ecef, own.velocity_ecef, own.quat_body_from_ned, own.omega_body,
                    own.omega_dot_body, own.eye_body, other.position_ecef, other.velocity_ecef,
                    other.quat_body_from_ned, st.frame_dt)
    eye = st._eye.copy()
    t("station_kernel", lambda: S.station_frame_nb(*vehicle_args, *fixed, prev, eye, out, False, False))
    commands = np.concatenate([prev[S.FRAME.words_of("gimbal_angles")], prev[S.FRAME.words_of("gimbal_rates")]])
    t("ses_frame", lambda: ses_frame_nb(ses, commands, st._params, st.hw_dt, st.substeps))
    t("buffet_eye", lambda: st.buffet_eye.step(0.0))
    t("cockpit", lambda: st.cockpit.step_words(own))
    # Recorder: one frame's values, flushes included.
    values: dict = {}
    for station, o, x in sim._pairs:          # (station, own vehicle index, target vehicle index)
        values.update(station.step(sim.vehicles[o].state, sim.vehicles[x].state, sim.dt))
    with tempfile.TemporaryDirectory() as tmp:
        with Recorder(Path(tmp) / "log.h5", sim.channels(), frame_dt=sim.dt) as rec:
            def record():
                vehicle_values(a.name, a.state, "", values)
                vehicle_values(b.name, b.state, "", values)
                rec.append(0.0, values)
            per_flush = rec.rows_per_flush
            t("record_frame", record, number=per_flush * max(1, args.number // per_flush))
    print(json.dumps({"us_per_call": times, "jsbsim_substeps_per_frame": a.substeps,
                      "frame_dt_s": sim.dt}, indent=2))


if __name__ == "__main__":
    main()
