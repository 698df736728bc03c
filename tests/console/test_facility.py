"""The facility process of the console (issue 13): a paced run in a second process, commanded
through its pipe, its latest frame shared through a sequence-locked block.

Independent truths: the snapshot's values are checked against the run's own log at the same
frame after the run (a round trip through two writers: the recorder's file and the shared
block); pause must freeze the frame count, one step must add exactly one frame, a reset must
start a new run folder from frame 0, the frames must advance at the pacing's rate (the
schedule's arithmetic: frames = wall time / period), and a prescribed vehicle spinning past
Table 1's roll rate must be reported as an exceedance.
"""

import time

import numpy as np
import pytest

from dualdome.console.facility import Facility
from dualdome.sim.recorder import STATUS_INTERRUPTED, n_frames, open_log

FAST_ROLL = """
title = "facility test: A rolls at 9 rad/s (Table 1's p limit is 8)"
mode = "noncooperative"
duration_s = 60.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [9.0, 0.0, 0.0]
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0}
[outputs]
report = false
tacview = false
"""


class Watch:
    """Every message of a facility, kept in order; :meth:`wait_for` consumes them one by one."""

    def __init__(self, facility):
        self.facility = facility
        self.messages = []
        self.next = 0

    def pump(self):
        self.messages.extend(self.facility.messages())

    def wait_for(self, predicate, timeout=300.0):   # a cold numba cache compiles the first run: minutes
        """The next message (after the last one returned) for which ``predicate`` holds."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.pump()
            while self.next < len(self.messages):
                m = self.messages[self.next]
                self.next += 1
                if predicate(m):
                    return m
            time.sleep(0.01)
        pytest.fail(f"no such message within {timeout} s; seen {[m.get('type') for m in self.messages]}")

    def frame(self):
        self.pump()
        snap = self.facility.snapshot()
        return snap["frame"] if snap else None


@pytest.fixture
def facility(tmp_path):
    scenario = tmp_path / "default.toml"
    scenario.write_text(FAST_ROLL)
    fac = Facility(scenario, out_dir=tmp_path / "console", speed=1.0)
    fac.start_process()
    yield fac
    fac.close()
    assert not fac.alive


def test_a_run_is_paced_paused_stepped_reset_and_stopped(facility, tmp_path):
    w = Watch(facility)
    facility.send({"command": "start"})
    layout = w.wait_for(lambda m: m["type"] == "layout")
    assert layout["run"]["frame_rate_hz"] == 50.0 and [s["name"] for s in layout["stations"]] == ["A", "B"]
    assert "realtime/lateness" in layout["channels"]
    assert {d["name"] for d in layout["servos"]["A"]} >= {"alpha", "phi", "theta", "psi", "lamp x", "mirror azimuth"}
    while w.frame() is None or w.frame() < 10:
        time.sleep(0.05)
    # Paced: the frames gained over 2 s of wall time are 2 s / 20 ms = 100 (+- the reads' moments).
    f0, t0 = w.frame(), time.monotonic()
    time.sleep(2.0)
    f1, t1 = w.frame(), time.monotonic()
    assert abs((f1 - f0) - (t1 - t0) / 0.02) <= 6, (f0, f1, t1 - t0)
    # Table 1's roll rate: A spins at 9 > 8 rad/s.
    exceed = w.wait_for(lambda m: m["type"] == "event" and m["kind"] == "limit_exceeded"
                        and m["message"].startswith("A/vehicle/omega_body p:"))
    assert exceed["source"] == "A" and "limit 8 rad/s" in exceed["message"]
    assert not any(m["type"] == "event" and m["kind"] == "limit_exceeded" and m["source"] == "B"
                   for m in w.messages)                          # B does not move
    # Pause: the frame count stops; one step adds exactly one frame; resume goes on.
    facility.send({"command": "pause"})
    w.wait_for(lambda m: m["type"] == "state" and m["paused"])
    time.sleep(0.2)
    held = w.frame()
    time.sleep(0.5)
    assert w.frame() == held
    facility.send({"command": "step"})
    time.sleep(0.3)
    assert w.frame() == held + 1
    assert facility.status()["paused"] is True
    facility.send({"command": "resume"})
    time.sleep(0.5)
    assert w.frame() > held + 10
    # Reset: a new run folder, from the initial conditions.
    first_dir = facility.status()["run_dir"]
    facility.send({"command": "reset"})
    ended = w.wait_for(lambda m: m["type"] == "run_ended")
    assert ended["reason"] == "reset"
    layout2 = w.wait_for(lambda m: m["type"] == "layout")
    assert layout2["run"]["run_dir"] != first_dir
    time.sleep(0.5)
    assert w.frame() < 60                   # about 0.5 s of frames since the new start
    # Stop: the log is closed, marked interrupted by the operator, and holds the frames shown.
    facility.send({"command": "pause"})
    w.wait_for(lambda m: m["type"] == "state" and m["paused"])
    time.sleep(0.1)
    snap = facility.snapshot()
    facility.send({"command": "stop"})
    ended = w.wait_for(lambda m: m["type"] == "run_ended")
    assert ended["reason"] == "stop"
    with open_log(f"{layout2['run']['run_dir']}/log.h5") as log:
        assert log["status"][0] == STATUS_INTERRUPTED and log.attrs["interrupted_by"] == "operator"
        n = n_frames(log)
        k = snap["frame"]
        assert n == k + 1                            # paused at k: nothing after it was computed
        assert log["time"][k] == pytest.approx(snap["t_s"])
        for path in ("A/ses/angles", "B/display/delta_components", "A/vehicle/omega_body", "realtime/compute"):
            np.testing.assert_array_equal(np.asarray(log[path][k], dtype=float).ravel(),
                                          np.asarray(snap["values"][path], dtype=float).ravel())
        assert snap["values"]["A/vehicle/phase"] == log["A/vehicle/phase"][k].decode()
    with open_log(f"{first_dir}/log.h5") as log:
        assert log.attrs["interruption"].startswith("stopped by the operator (reset)")


def test_commands_refused_with_one_line_and_the_facility_keeps_going(facility):
    w = Watch(facility)
    facility.send({"command": "pause"})                              # no run yet
    err = w.wait_for(lambda m: m["type"] == "error")
    assert "no run" in err["error"]
    facility.send({"command": "configure", "station": "C", "drive_law": "eq4"})
    assert "station" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "configure", "station": "A", "drive_law": "eq9"})
    assert "drive_law" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "speed", "speed": -1.0})
    assert "speed" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "start", "scenario": "nope"})
    assert "scenario" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "configure", "station": "A", "drive_law": "eq3", "gain_rad_s": 2.0})
    assert w.wait_for(lambda m: m["type"] == "configured")["settings"] == {"drive_law": "eq3",
                                                                                 "drive_gain_per_s": 2.0}
    facility.send({"command": "start"})
    layout = w.wait_for(lambda m: m["type"] == "layout")
    a = next(s for s in layout["stations"] if s["name"] == "A")
    assert a["drive_law"] == "eq3" and a["gain_rad_s"] == 2.0             # configured between runs
    facility.send({"command": "input", "vehicle": "A", "pitch": 0.0, "roll": 0.5, "yaw": 0.0, "throttle": 0.5})
    assert "not flown by a human pilot" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "step"})
    assert "pause the run first" in w.wait_for(lambda m: m["type"] == "error")["error"]
    f0 = w.frame()
    time.sleep(0.5)
    assert w.frame() > f0                                         # still flying


def test_the_system_test_runs_between_runs_and_is_refused_while_one_flies(facility, tmp_path):
    from dualdome.hardware.system_test import load_results

    w = Watch(facility)
    facility.send({"command": "systest", "station": "A"})
    got = w.wait_for(lambda m: m["type"] in ("systest", "error"), timeout=120)
    assert got["type"] == "systest", got
    assert got["station"] == "A" and got["result"]["passed"] is True
    saved = load_results(got["path"])                       # the saved file reads back as the same result
    assert saved[0].passed is True and saved[0].station == "A"
    assert {d["drive"] for d in got["result"]["drives"]} >= {"alpha", "phi", "theta", "psi", "lamp_x"}
    facility.send({"command": "systest", "station": "Q"})
    assert "station" in w.wait_for(lambda m: m["type"] == "error")["error"]
    facility.send({"command": "start"})
    w.wait_for(lambda m: m["type"] == "layout")
    facility.send({"command": "systest", "station": "A"})
    assert "pause" in w.wait_for(lambda m: m["type"] == "error")["error"]


HUMAN_A = """
title = "facility test: A flown by a person, B holds"
mode = "noncooperative"
duration_s = 60.0
[vehicles.A]
kind = "jsbsim"
aircraft = "f16"
initial = {altitude_ft = 20000.0, mach = 0.7}
pilot = {kind = "human", hold_after_s = 0.5}
[vehicles.B]
kind = "jsbsim"
aircraft = "f16"
initial = {north_ft = -3000.0, altitude_ft = 20000.0, mach = 0.7}
[outputs]
report = false
tacview = false
"""


def test_a_human_pilots_stick_reaches_the_aircraft(tmp_path):
    """Right stick through the facility's pipe rolls A right (p > 0); released to nothing, A holds."""
    scenario = tmp_path / "default.toml"
    scenario.write_text(HUMAN_A)
    fac = Facility(scenario, out_dir=tmp_path / "console", speed=1.0)
    fac.start_process()
    try:
        w = Watch(fac)
        fac.send({"command": "start"})
        layout = w.wait_for(lambda m: m["type"] == "layout", timeout=300)   # a cold cache compiles first
        assert [v["pilot"] for v in layout["vehicles"]] == ["human", "hold"]
        while (w.frame() or 0) < 50:
            time.sleep(0.05)
        p = []
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:                 # the browser sends its axes at about 30 Hz
            fac.send({"command": "input", "vehicle": "A", "pitch": 0.0, "roll": 1.0, "yaw": 0.0, "throttle": 0.8})
            time.sleep(0.03)
            p.append(fac.snapshot()["values"]["A/vehicle/omega_body"][0])
        assert max(p) > 0.5, p[-10:]                        # rad/s: full right stick on the F-16
        assert fac.snapshot()["values"]["A/vehicle/phase"] == "pilot"
        time.sleep(1.5)                                     # no input for longer than hold_after_s
        assert fac.snapshot()["values"]["A/vehicle/phase"] == "attitude hold"
        assert not any(m["type"] == "error" for m in w.messages), [m for m in w.messages if m["type"] == "error"]
    finally:
        fac.close()
