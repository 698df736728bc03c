"""Scenarios with a human pilot (kind "human"): the table's defaults and checks, and a run without a
console, which gets no input and so flies on attitude hold.

Truths: the documented defaults (1 s hold, 5 % dead zone, 0.3 expo); the run's own log read
back: every frame's phase is "attitude hold", the attitude and altitude stay near the trimmed
start (Euler angles from the logged quaternion), the logged commands are those of a JSBSim
F-16's ranges and the stick forces those of the loader at the logged Mach and altitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualdome.frames import euler321_from_quat
from dualdome.interface.cockpit import ControlLoader, dynamic_pressure_nb
from dualdome.job import run_scenario
from dualdome.sim.recorder import open_log
from dualdome.sim.scenario import ScenarioError, parse_scenario
from dualdome.vehicle.adapters import make_pilot
from dualdome.vehicle.human import HumanPilot

HUMAN = """
mode = "noncooperative"
duration_s = 6.0
[vehicles.A]
kind = "jsbsim"
initial = {altitude_ft = 20000.0, mach = 0.8}
[vehicles.A.pilot]
kind = "human"
[vehicles.B]
kind = "jsbsim"
initial = {north_ft = -3000.0, altitude_ft = 20000.0, mach = 0.8}
pilot = {kind = "pursuit", target = "A"}
[outputs]
report = false
tacview = false
"""


def problems(text):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    return info.value.problems


def test_human_pilot_defaults():
    pilot = parse_scenario(HUMAN).vehicles["A"].pilot
    assert pilot.kind == "human"
    assert (pilot.hold_after_s, pilot.dead_zone, pilot.expo, pilot.invert_pitch, pilot.hold_max_load_factor_g) == \
        (1.0, 0.05, 0.3, False, 4.0)
    p = make_pilot(pilot, 0.6)
    assert isinstance(p, HumanPilot) and p.hold_after_s == 1.0 and p.throttle_trim == 0.6


@pytest.mark.parametrize("line, problem", [
    ("hold_after_s = 0", "vehicles.A.pilot.hold_after_s: must be > 0, got 0"),
    ("dead_zone = 0.5", "vehicles.A.pilot.dead_zone: must be < 0.5, got 0.5"),
    ("expo = -0.1", "vehicles.A.pilot.expo: must be >= 0, got -0.1"),
    ("invert_pitch = 1", "vehicles.A.pilot.invert_pitch: "),
    ("hold_max_load_factor_g = 12", "vehicles.A.pilot.hold_max_load_factor_g: must be <= 9, got 12"),
    ("target = \"B\"", "vehicles.A.pilot.target: not a key of this table; target belongs to a pursuit pilot"),
    ("dead_band = 0.1", "vehicles.A.pilot.dead_band: unknown key (did you mean dead_zone?)"),
])
def test_bad_human_pilot_keys_named(line, problem):
    text = HUMAN.replace('kind = "human"', f'kind = "human"\n{line}')
    got = problems(text)
    assert len(got) == 1 and got[0].startswith(problem), got


def test_run_without_a_console_flies_on_attitude_hold(tmp_path):
    run_scenario(parse_scenario(HUMAN), tmp_path / "run")
    with open_log(tmp_path / "run" / "log.h5") as log:
        # Frame 0 is the trimmed start, before any pilot has flown (phase "" for every pilot kind).
        phases = {bytes(p).decode() for p in log["A/vehicle/phase"][1:]}
        quat = log["A/vehicle/quat_body_from_ned"][...]
        altitude = log["A/vehicle/altitude"][...]
        controls = log["A/vehicle/controls"][...]
        force = log["A/cockpit/stick_force"][...]
        mach = log["A/vehicle/mach"][...]
        b_controls = log["B/vehicle/controls"][...]
    assert phases == {"attitude hold"}
    euler = np.array([euler321_from_quat(q) for q in quat])
    assert np.max(np.abs(euler[:, :2] - euler[0, :2])) < math.radians(1.0)
    assert np.max(np.abs(altitude - altitude[0])) < 15.0                       # m
    assert np.all(np.abs(controls[:, :3]) <= 1.0) and np.all((controls[:, 3] >= 0) & (controls[:, 3] <= 1))
    assert np.all(controls[1:, 2] == 0.0)                          # pedals centred in the hold (frame 0: the trim's)
    assert np.any(b_controls[:, 3] > 0.0)                                     # the pursuer's commands too
    loader = ControlLoader.from_file()
    for k in (0, len(mach) // 2, len(mach) - 1):
        want = loader.force(controls[k, :3], dynamic_pressure_nb(float(mach[k]), float(altitude[k])))
        assert force[k] == pytest.approx(want, rel=1e-12, abs=1e-12)
