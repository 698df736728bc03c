"""N vehicles: a three-vehicle scenario (two stations and a third aircraft C) through ``dualdome
run``, checked against truths computed here from the logged ECEF positions and attitudes; and the
scenario's bad fleets, each one line naming its field.

The fleet: A, a JSBSim F-16 whose pilot chases C; B, prescribed straight flight 3,000 ft behind
A; C, prescribed straight flight 6,000 ft ahead of A and 3,000 ft to its right. Station A shows C,
station B shows A; C has no sphere.
"""

import contextlib
import io
import math

import numpy as np
import pyacmi
import pytest

from dualdome.cli import main
from dualdome.frames import quat_to_scipy
from dualdome.sim.recorder import is_complete, n_frames, open_log
from dualdome.sim.scenario import ScenarioError, parse_scenario

FLEET = """
title = "three aircraft: A chases C, B watches A"
mode = "noncooperative"
duration_s = 4.0
frame_rate_hz = 50.0
hardware_substeps = 5
[vehicles.A]
kind = "jsbsim"
initial = {altitude_ft = 25000.0, mach = 0.9}
pilot = {kind = "pursuit", target = "C", law = "pure"}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {altitude_ft = 25000.0, mach = 0.9, north_ft = -3000.0, east_ft = -500.0}
[vehicles.C]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {altitude_ft = 25000.0, mach = 0.8, north_ft = 6000.0, east_ft = 3000.0}
[stations.A]
target = "C"
[stations.B]
target = "A"
"""


def ecef_from_ned(lat, lon):
    """Columns: the local north, east and down unit vectors in ECEF (WGS-84 geodetic lat, lon)."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]]).T


@pytest.fixture(scope="module")
def fleet_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fleet")
    (folder / "fleet.toml").write_text(FLEET)
    out = folder / "run"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["run", str(folder / "fleet.toml"), "--out", str(out), "--no-progress"])
    return code, out, printed.getvalue()


def test_three_vehicles_run_end_to_end(fleet_run):
    code, out, _ = fleet_run
    assert code == 0
    assert sorted(p.name for p in out.iterdir() if p.name != "csv") == ["log.h5", "replay.txt.acmi", "report.html"]
    with open_log(out / "log.h5") as log:
        assert is_complete(log) and n_frames(log) == 201
        assert {k for k in log if f"{k}/vehicle" in log} == {"A", "B", "C"}
        assert "A/geometry/range" in log and "B/geometry/range" in log and "C/geometry" not in log
    assert main(["export", str(out), "--csv"]) == 0
    assert sorted(p.name for p in (out / "csv").iterdir()) == ["A.csv", "B.csv", "C.csv"]


def test_station_ranges_are_the_distances_to_their_targets(fleet_run):
    from dualdome.sim.build import build_vehicle

    _, out, _ = fleet_run
    # A's eye relative to its CG (body axes): the F-16 file's eye point, as trimmed at the start.
    eye_a = build_vehicle(parse_scenario(FLEET), "A").initialize().eye_body
    assert 0.5 < np.linalg.norm(eye_a) < 10.0
    with open_log(out / "log.h5") as log:
        p = {v: log[f"{v}/vehicle/position_ecef"][:] for v in "ABC"}
        lat, lon, q = (log[f"A/vehicle/{k}"][:] for k in ("latitude", "longitude", "quat_body_from_ned"))
        range_a, range_b = log["A/geometry/range"][:], log["B/geometry/range"][:]
    # Station A: A's eye (CG + eye offset turned body -> own NED -> ECEF) to C's CG.
    eye_ecef = np.array([p["A"][k] + ecef_from_ned(lat[k], lon[k]) @ quat_to_scipy(q[k]).apply(eye_a)
                         for k in range(len(lat))])
    # The eye offset moves with the CG as fuel burns: well under a millimetre in 4 s.
    np.testing.assert_allclose(range_a, np.linalg.norm(p["C"] - eye_ecef, axis=1), rtol=0, atol=1e-3)
    # Station B: a prescribed vehicle's eye is its CG.
    np.testing.assert_allclose(range_b, np.linalg.norm(p["A"] - p["B"], axis=1), rtol=1e-12)
    # Neither shows the vehicle it would show by mistake (B, to A's station; C, to B's).
    assert np.all(np.abs(range_a - np.linalg.norm(p["B"] - p["A"], axis=1)) > 500.0)
    assert np.all(np.abs(range_b - np.linalg.norm(p["C"] - p["B"], axis=1)) > 500.0)


def test_the_pursuer_chases_its_own_target(fleet_run):
    _, out, _ = fleet_run
    with open_log(out / "log.h5") as log:
        v = log["A/vehicle/velocity_ned"][:]
        los_ned_start = log["C/vehicle/position_ned"][0] - log["A/vehicle/position_ned"][0]
    # C is ahead and to the right (B behind and to the left): A's track turns right, toward C.
    track = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    assert los_ned_start[1] > 0.0 and track[-1] - track[0] > math.radians(1.0)


def test_replay_holds_one_object_per_vehicle(fleet_run):
    _, out, _ = fleet_run
    acmi = pyacmi.Acmi()
    acmi.load_acmi(str(out / "replay.txt.acmi"))
    assert len(acmi.objects) == 3
    by_pilot = {obj.get_value("Pilot"): (obj_id, obj) for obj_id, obj in acmi.objects.items()}
    assert set(by_pilot) == {"A", "B", "C"}
    with open_log(out / "log.h5") as log:
        t = log["time"][:]
        for name, (obj_id, obj) in by_pilot.items():
            tf = acmi.timeframes[-1]
            k = int(np.argmin(np.abs(t - tf)))
            assert obj.latitude(tf) == pytest.approx(math.degrees(log[f"{name}/vehicle/latitude"][k]), abs=2e-7)
            assert obj.longitude(tf) == pytest.approx(math.degrees(log[f"{name}/vehicle/longitude"][k]), abs=2e-7)
    # Each station's aircraft locks its station's target; C has no station and locks nothing.
    assert by_pilot["A"][1].get_value("LockedTarget") == by_pilot["C"][0]
    assert by_pilot["B"][1].get_value("LockedTarget") == by_pilot["A"][0]
    assert by_pilot["C"][1].get_value("LockedTarget") is None


def test_report_and_summary_name_each_stations_target(fleet_run):
    _, out, printed = fleet_run
    page = (out / "report.html").read_text(encoding="utf-8")
    a, b = page.index("<h2>Station A</h2>"), page.index("<h2>Station B</h2>")
    assert "Target (the vehicle this sphere shows): <b>C</b>" in page[a:b]
    assert "Target (the vehicle this sphere shows): <b>A</b>" in page[b:]
    assert "relative rate of climb A - C" in page and "relative rate of climb B - A" in page
    assert "targets: station A shows C, station B shows A" in printed


# ---------------------------------------------------------------------- bad fleets


def problems(text):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    return info.value.problems


def test_unknown_station_target():
    assert problems(FLEET.replace('target = "C"\n[stations.B]', 'target = "Z"\n[stations.B]')) == [
        "stations.A.target: must name another vehicle (B, C), got 'Z'"]


def test_station_target_is_not_its_own_vehicle():
    assert problems(FLEET.replace('[stations.B]\ntarget = "A"', '[stations.B]\ntarget = "B"')) == [
        "stations.B.target: must name another vehicle (A, C), got 'B'"]
    # Two vehicles: the same rule, the other vehicle named.
    two = FLEET[:FLEET.index("[vehicles.C]")].replace('target = "C", ', 'target = "B", ')
    assert problems(two + '[stations.A]\ntarget = "A"\n') == [
        "stations.A.target: must name the other vehicle (B), got 'A'"]


def test_three_vehicles_need_station_targets():
    stations = FLEET.index("[stations.A]")
    untargeted = FLEET[:stations] + "[stations.A]\n[stations.B]\n"
    assert problems(untargeted) == [
        "stations.A.target: required with 3 vehicles (the vehicle this sphere shows: one of B, C)",
        "stations.B.target: required with 3 vehicles (the vehicle this sphere shows: one of A, C)"]
    assert problems(FLEET[:stations]) == [
        'stations: with 3 vehicles, name each sphere\'s vehicle ([stations.NAME] with its target = "...")']


def test_pilot_reference_must_be_another_vehicle_of_the_fleet():
    assert problems(FLEET.replace('target = "C", law', 'target = "D", law')) == [
        "vehicles.A.pilot.target: must name another vehicle (B, C), got 'D'"]
    assert problems(FLEET.replace('target = "C", law', 'target = "A", law')) == [
        "vehicles.A.pilot.target: must name another vehicle (B, C), got 'A'"]


def test_every_pair_starts_apart_and_the_fleet_is_bounded():
    close = FLEET.replace("north_ft = 6000.0, east_ft = 3000.0", "north_ft = -3000.0, east_ft = -480.0")
    assert problems(close) == ["vehicles.C.initial: must start at least 50 ft from vehicle B, got 20 ft"]
    many = FLEET + "".join(f'[vehicles.V{i}]\nkind = "prescribed"\nbody_rates_rad_s = [0.0, 0.0, 0.0]\n'
                           f"initial = {{north_ft = {1000.0 * (i + 10)}}}\n" for i in range(14))
    assert problems(many) == ["vehicles: at most 16 vehicles, got 17"]


def test_the_dual_default_stays_two_stations_each_showing_the_other():
    from dualdome.sim.scenario import load_scenario

    s = load_scenario()
    assert s.station_names == ["A", "B"]
    assert (s.station_target("A"), s.station_target("B")) == ("B", "A")


# ---------------------------------------------------------------------- the simulator's wiring


def test_each_vehicle_gets_its_references_start_of_frame_state_and_each_station_its_target():
    from standins import ConstantRateVehicle

    from dualdome.errors import DualdomeInputError
    from dualdome.sim.simulator import Simulator

    class Watcher(ConstantRateVehicle):
        """Records the name and time of the state it is handed each frame."""

        def __init__(self, name, reference=None, **kw):
            super().__init__(name, **kw)
            self.reference, self.seen = reference, []

        def step(self, dt, other):
            self.seen.append(None if other is None else (other.name, other.t, self.t))
            return super().step(dt, other)

    class Probe:
        """A station that records the (own, target) names and times it is stepped with."""

        def __init__(self, name):
            self.name, self.seen = name, []

        def channels(self):
            return []

        def initialize(self, own, other):
            self.seen.append((own.name, other.name, own.t, other.t))
            return {}

        def step(self, own, other, dt):
            self.seen.append((own.name, other.name, own.t, other.t))
            return {}

    def fleet():
        return [Watcher("A", "C"), Watcher("B", position_ned=(-900.0, 0.0, -6000.0)),
                Watcher("C", "A", position_ned=(1800.0, 900.0, -6000.0))]

    vehicles, stations = fleet(), [Probe("A"), Probe("B")]
    sim = Simulator(vehicles, stations, frame_rate_hz=50.0, duration_s=0.1, targets={"A": "C", "B": "A"})
    assert sim.station_targets == {"A": "C", "B": "A"}
    sim.run()
    a, b, c = vehicles
    # Every frame: the reference's state from the start of the frame (its time = the own time).
    assert [s[0] for s in a.seen] == ["C"] * 5 and all(math.isclose(t_o, t_s) for _, t_o, t_s in a.seen)
    assert [s[0] for s in c.seen] == ["A"] * 5 and all(math.isclose(t_o, t_s) for _, t_o, t_s in c.seen)
    assert b.seen == [None] * 5
    assert [s[:2] for s in stations[0].seen] == [("A", "C")] * 6
    assert [s[:2] for s in stations[1].seen] == [("B", "A")] * 6
    # With three vehicles a station's target must be given, and be another vehicle.
    with pytest.raises(DualdomeInputError, match=r"^stations\.B\.target: required with 3 vehicles"):
        Simulator(fleet(), [Probe("B")], frame_rate_hz=50.0, duration_s=0.1)
    with pytest.raises(DualdomeInputError, match=r"^stations\.B\.target: must name another vehicle"):
        Simulator(fleet(), [Probe("B")], frame_rate_hz=50.0, duration_s=0.1, targets={"B": "B"})
    with pytest.raises(DualdomeInputError, match=r"^vehicles\.A: its pilot flies against 'Z'"):
        Simulator([Watcher("A", "Z"), Watcher("B")], [], frame_rate_hz=50.0, duration_s=0.1)
