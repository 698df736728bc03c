"""Events: ground impact (JSBSim and prescribed), fuel starvation, stop/continue, the log's
/events table (also after SIGKILL), the report and the CLI summary.

Independent truths: the F-16's contact points from its own JSBSim file (parsed here) and the
logged attitude give the height of its lowest point; a straight dive's time to the ellipsoid
from the ISA speed of sound; the fuel's run-out time from JSBSim's fuel flow integrated here.
"""

import math
import os
import signal
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dualdome.cli import main
from dualdome.frames import dcm_from_quat
from dualdome.sim.build import build_vehicle
from dualdome.sim.events import FUEL_STARVATION, GROUND_IMPACT, Event, events_from_log
from dualdome.sim.recorder import Recorder, is_complete, n_frames, open_log
from dualdome.sim.scenario import ScenarioError, parse_scenario
from dualdome.sim.simulator import Simulator

FT, IN, LB = 0.3048, 0.0254, 0.45359237

SPLIT_S = """
mode = "noncooperative"
duration_s = 20.0
[vehicles.A]
kind = "jsbsim"
initial = {altitude_ft = 3000.0, mach = 0.6}
pilot = {kind = "maneuver", sequence = ["split_s"]}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {altitude_ft = 10000.0, north_ft = -3000.0, mach = 0.6}
"""

DIVE = """
mode = "noncooperative"
duration_s = {duration}
on_ground_impact = "{policy}"
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {{altitude_ft = 2000.0, mach = 0.9, pitch_deg = -60.0}}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {{altitude_ft = 10000.0, north_ft = -3000.0, mach = 0.6}}
"""


def fly(text, path, *, stations=(), prepare=None):
    """Fly a scenario's two vehicles (no stations: short CI runs) into a log at ``path``."""
    sc = parse_scenario(text)
    vehicles = [build_vehicle(sc, n) for n in sc.vehicles]
    sim = Simulator(vehicles, list(stations), frame_rate_hz=sc.frame_rate_hz, duration_s=sc.duration_s,
                    on_ground_impact=sc.on_ground_impact)
    sim.start()
    if prepare:
        prepare(sim)
    with Recorder(path, sim.channels(), frame_dt=sim.dt) as rec:
        stats = sim.run(rec)
    return sim, stats


def f16_contacts_structural_in():
    """Contact points of JSBSim's F-16, structural frame (x aft, y right, z up), inches."""
    import jsbsim

    root = ET.parse(os.path.join(jsbsim.get_default_root_dir(), "aircraft", "f16", "f16.xml")).getroot()
    pts = []
    for c in root.find("ground_reactions").iter("contact"):
        loc = c.find("location")
        assert loc.get("unit") == "IN"
        pts.append([float(loc.find(a).text) for a in ("x", "y", "z")])
    return np.array(pts)


def test_split_s_from_3000_ft_hits_the_ground_and_stops_the_run(tmp_path):
    sim, stats = fly(SPLIT_S, tmp_path / "log.h5")
    assert stats.stopped_by is not None and stats.stopped_by.kind == GROUND_IMPACT
    assert [e.kind for e in stats.events] == [GROUND_IMPACT] and stats.events[0].source == "A"
    fdm = sim.vehicles[0].fdm._fdm
    cg = np.array([fdm.get_property_value(f"inertia/cg-{a}-in") for a in "xyz"])
    r = f16_contacts_structural_in() - cg
    r_body = np.column_stack([-r[:, 0], r[:, 1], -r[:, 2]]) * IN     # structural -> body axes, m
    with open_log(tmp_path / "log.h5") as log:
        assert is_complete(log)
        n = n_frames(log)
        assert n == stats.frames < 20 * 50 + 1            # stopped early, the impact frame logged
        t = log["time"][:n]
        alt = log["A/vehicle/altitude"][:n]
        q = log["A/vehicle/quat_body_from_ned"][:n]
        (event,) = events_from_log(log)

    def lowest_point(k):     # height of the lowest contact point above the terrain (0 ft ASL), m
        down = (dcm_from_quat(q[k]).T @ r_body.T)[2]
        return alt[k] - down.max()

    # Independent: the aircraft's lowest point crosses the terrain between the last two frames
    # (JSBSim stops at the first contact inside a frame: up to one 1/120 s substep, < 2 m, below).
    assert lowest_point(n - 2) > 0.0
    assert -2.0 < lowest_point(n - 1) <= 0.05
    assert np.all(alt > 0.0)                              # the CG is still above the ground
    assert t[n - 2] < event.t <= t[n - 1] + 1e-9
    assert event.kind == GROUND_IMPACT and event.source == "A" and "ground impact" in event.message
    assert stats.simulated_s == pytest.approx(t[n - 1])


def isa_sound_speed(h):
    return math.sqrt(1.4 * 287.05287 * (288.15 - 0.0065 * h))


@pytest.mark.parametrize("policy", ["stop", "continue"])
def test_prescribed_dive_reaches_the_ellipsoid_within_one_frame(tmp_path, policy):
    sim, stats = fly(DIVE.format(duration=4.0, policy=policy), tmp_path / "log.h5")
    h0 = 2000.0 * FT
    t_hit = h0 / (0.9 * isa_sound_speed(h0) * math.sin(math.radians(60.0)))     # straight line, 2.3 s
    (event,) = stats.events
    assert event.kind == GROUND_IMPACT and event.source == "A"
    assert t_hit <= event.t < t_hit + sim.dt + 1e-9
    with open_log(tmp_path / "log.h5") as log:
        n = n_frames(log)
        t = log["time"][:n]
        pos = log["A/vehicle/position_ecef"][:n]
        alt = log["A/vehicle/altitude"][:n]
        phase = log["A/vehicle/phase"][:n]
        b_alt = log["B/vehicle/altitude"][:n]
        assert [e.t for e in events_from_log(log)] == [event.t]
    k = int(np.argmin(np.abs(t - event.t)))
    assert alt[k] <= 0.0 < alt[k - 1]
    if policy == "stop":
        assert n == k + 1 and stats.stopped_by == event
    else:
        assert n == 4 * 50 + 1 and stats.stopped_by is None
        np.testing.assert_array_equal(pos[k:], np.broadcast_to(pos[k], pos[k:].shape))   # wreck held
        assert {p.decode() for p in phase[k + 1:]} == {"on the ground"}
        assert b_alt[-1] == pytest.approx(b_alt[0], abs=1.0)                                 # B flies on


def test_f16_with_50_lb_at_full_throttle_starves_when_its_fuel_flow_says(tmp_path):
    flows = []

    def full_throttle(sim):
        a = sim.vehicles[0]
        a.pilot = None
        a.fdm.set_controls(throttle=1.0)
        fdm, step = a.fdm._fdm, a.step

        def logged_step(dt, other):      # JSBSim's own fuel flow, read here (lb/s) at each frame
            s = step(dt, other)
            flows.append(fdm.get_property_value("propulsion/engine/fuel-flow-rate-pps"))
            return s

        a.step = logged_step

    text = SPLIT_S.replace('pilot = {kind = "maneuver", sequence = ["split_s"]}', "fuel_lbs = 50.0") \
                  .replace("altitude_ft = 3000.0", "altitude_ft = 20000.0").replace("20.0", "12.0", 1)
    sim, stats = fly(text, tmp_path / "log.h5", prepare=full_throttle)
    starved = [e for e in stats.events if e.kind == FUEL_STARVATION]
    assert len(starved) == 1 and starved[0].source == "A" and stats.stopped_by is None
    with open_log(tmp_path / "log.h5") as log:
        n = n_frames(log)
        fuel = log["A/vehicle/fuel"][:n]
        t = log["time"][:n]
        assert n == 12 * 50 + 1                              # starvation does not stop the run
        assert [e.kind for e in events_from_log(log)] == [FUEL_STARVATION]
        assert "B/vehicle/fuel" not in log                   # prescribed: no fuel model
    assert fuel[0] == pytest.approx(50.0 * LB, rel=1e-9)
    # Independent: the time at which JSBSim's fuel flow, integrated here, has burnt 50 lb.
    used = np.concatenate([[0.0], np.cumsum(np.array(flows) * sim.dt)])      # lb after each frame
    t_empty = t[np.argmax(used >= 50.0)]
    assert abs(starved[0].t - t_empty) <= 2 * sim.dt
    assert np.all(np.diff(fuel) <= 0.0) and fuel[-1] == 0.0


def test_fuel_and_policy_fields_are_checked():
    with pytest.raises(ScenarioError, match=r"vehicles.A.fuel_lbs: must be >= 0"):
        parse_scenario(SPLIT_S.replace('kind = "jsbsim"', 'kind = "jsbsim"\nfuel_lbs = -1.0'))
    with pytest.raises(ScenarioError, match=r"on_ground_impact: must be one of"):
        parse_scenario("on_ground_impact = 'bounce'\n" + SPLIT_S)
    with pytest.raises(ScenarioError, match=r"not a key of this table; fuel_lbs belongs to a jsbsim vehicle"):
        parse_scenario(DIVE.format(duration=1.0, policy="stop").replace(
            'kind = "prescribed"', 'kind = "prescribed"\nfuel_lbs = 10.0', 1))


def test_fuel_above_the_aircrafts_capacity_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(SPLIT_S.replace('kind = "jsbsim"', 'kind = "jsbsim"\nfuel_lbs = 20000.0'))
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "vehicles.A.fuel_lbs: must be <= 12954" in err
    assert not (tmp_path / "run" / "log.h5").exists()


def test_fuel_load_default_capacity_and_distribution_follow_the_aircraft_file():
    import jsbsim

    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    root = ET.parse(os.path.join(jsbsim.get_default_root_dir(), "aircraft", "f16", "f16.xml")).getroot()
    tanks = [(float(t.find("capacity").text), float(t.find("contents").text)) for t in root.iter("tank")]
    v = JSBSimVehicle("f16", "A")
    s = v.initialize(altitude=6000.0, mach=0.8)
    assert s.fuel == pytest.approx(sum(f for _, f in tanks) * LB, rel=1e-9)          # the file's 3,000 lb
    assert v.fuel_capacity == pytest.approx(sum(c for c, _ in tanks) * LB, rel=1e-9)  # 12,954 lb
    assert v.full_internal_fuel == pytest.approx(sum(c for c, f in tanks if f > 0) * LB, rel=1e-9)
    s = v.initialize(altitude=6000.0, speed=200.0, pitch=0.0, trim=False, fuel=123.0 * LB)
    assert s.fuel == pytest.approx(123.0 * LB, rel=1e-9)      # read back from JSBSim, no trim
    # More than the loaded tanks hold: they are full, the rest shared by the others by capacity.
    v.initialize(altitude=6000.0, mach=0.8, fuel=8000.0 * LB)
    contents = [v._fdm.get_property_value(f"propulsion/tank[{i}]/contents-lbs") for i in range(len(tanks))]
    loaded = [c for c, f in tanks if f > 0]
    rest = 8000.0 - sum(loaded)
    others = [c for c, f in tanks if f == 0]
    expected = [c if f > 0 else rest * c / sum(others) for c, f in tanks]
    np.testing.assert_allclose(contents, expected, rtol=1e-9)


KILLED = textwrap.dedent("""
    import os, signal, sys
    from dualdome.sim.events import Event
    from dualdome.sim.recorder import Channel, Recorder
    rec = Recorder(sys.argv[1], [Channel("A/y", (), "s")], frame_dt=0.01, flush_interval_s=0.5)
    for k in range(1000):
        if k in (100, 600, 760):
            rec.add_event(Event(0.01 * k, "A", "ground_impact", f"event at frame {k}"))
        rec.append(0.01 * k, {"A/y": float(k)})
        if k == 777:
            os.kill(os.getpid(), signal.SIGKILL)
""")


def test_events_survive_sigkill_up_to_the_last_flush(tmp_path):
    path = tmp_path / "killed.h5"
    proc = subprocess.run([sys.executable, "-c", KILLED, str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL
    with open_log(path) as log:
        assert n_frames(log) == 750 and not is_complete(log)
        events = events_from_log(log)
    # Frames 750..777 and the event of frame 760 were in memory when the writer was killed.
    assert [e.message for e in events] == ["event at frame 100", "event at frame 600"]
    assert events[1] == Event(6.0, "A", "ground_impact", "event at frame 600")


def test_cli_and_report_show_the_ground_impact(tmp_path, capsys):
    path = tmp_path / "dive.toml"
    path.write_text(DIVE.format(duration=10.0, policy="stop"))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0      # a crash is no failure
    printed = capsys.readouterr().out
    assert "events: 1" in printed
    line = next(ln for ln in printed.splitlines() if "A: ground impact" in ln)
    assert line.strip().startswith("t = 2.3")
    assert "run stopped at t = 2.3" in printed and "ground impact of A" in printed
    page = (out / "report.html").read_text()
    assert "<h2>Events</h2>" in page and "ground_impact" in page and "ground impact at" in page
    with open_log(out / "log.h5") as log:
        assert is_complete(log) and n_frames(log) < 10 * 50 + 1


def test_report_lists_events_escaped_or_says_none(tmp_path):
    from dualdome.errors import DualdomeInputError
    from dualdome.sim.channels import vehicle_channels
    from dualdome.sim.recorder import Channel
    from dualdome.outputs.report import write_report

    with pytest.raises(DualdomeInputError, match="invalid channel path 'events'"):
        Channel("events")
    sc = parse_scenario(DIVE.format(duration=1.0, policy="stop"))       # 1 s: no impact yet
    for name, events in (("none", []), ("one", [Event(0.5, "A", GROUND_IMPACT, "hit <b>&</b>")])):
        sim = Simulator([build_vehicle(sc, n) for n in sc.vehicles], [], frame_rate_hz=50.0,
                        duration_s=1.0)
        path = tmp_path / f"{name}.h5"
        with Recorder(path, sim.channels(), frame_dt=sim.dt) as rec:
            for e in events:
                rec.add_event(e)
            assert sim.run(rec).events == []
        page = write_report(path, tmp_path / f"{name}.html").read_text()
        section = page[page.index("<h2>Events</h2>"):]
        if events:
            assert "<td>0.50</td><td>A</td><td>ground_impact</td><td>hit &lt;b&gt;&amp;&lt;/b&gt;</td>" in section
        else:
            assert section.startswith("<h2>Events</h2><p>none</p>")
    assert [c.path for c in vehicle_channels("A", fuel=True)][-1] == "A/vehicle/fuel"
    assert "A/vehicle/fuel" not in [c.path for c in vehicle_channels("A")]
