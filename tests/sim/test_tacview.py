"""The Tacview replay parses with a third-party ACMI reader (pyacmi, test-only) and
round-trips both aircraft's positions and attitudes."""

import math

import numpy as np
import pytest

from dualdome.frames import quat_to_scipy
from dualdome.outputs.tacview import write_acmi
from dualdome.sim.recorder import open_log

# pyacmi (test extra) is the independent, third-party ACMI reader. pyacmi 1.2.4 imports
# the package "constantly" without declaring it: the test extra must list both.
import pyacmi  # noqa: E402


def test_round_trip_with_pyacmi(standin_log, tmp_path):
    path = write_acmi(standin_log, tmp_path / "replay.txt.acmi", rate_hz=10.0)
    acmi = pyacmi.Acmi()
    acmi.load_acmi(str(path))
    assert acmi.file_type == "text/acmi/tacview" and acmi.file_version == 2.2
    assert len(acmi.objects) == 2
    assert len(acmi.timeframes) == 61                  # 6 s at 10 Hz, both ends
    with open_log(standin_log) as log:
        t = log["time"][:]
        for obj_id, name in (("101", "A"), ("102", "B")):
            obj = acmi.objects[obj_id]
            assert obj.get_value("Pilot") == name and obj.tags == "Air+FixedWing"
            assert obj.get_value("LockedTarget") == ("102" if name == "A" else "101")
            for tf in acmi.timeframes[::7]:
                k = int(np.argmin(np.abs(t - tf)))
                lat = math.degrees(log[f"{name}/vehicle/latitude"][k])
                lon = math.degrees(log[f"{name}/vehicle/longitude"][k])
                assert obj.latitude(tf) == pytest.approx(lat, abs=2e-7)
                assert obj.longitude(tf) == pytest.approx(lon, abs=2e-7)
                assert obj.altitude(tf) == pytest.approx(log[f"{name}/vehicle/altitude"][k], abs=0.01)
                # Independent attitude: scipy's intrinsic z-y'-x'' angles of body -> NED (active).
                q = log[f"{name}/vehicle/quat_body_from_ned"][k]
                yaw, pitch, roll = quat_to_scipy(q).as_euler("ZYX", degrees=True)
                assert obj.roll(tf) == pytest.approx(roll, abs=2e-3)
                assert obj.pitch(tf) == pytest.approx(pitch, abs=2e-3)
                assert (obj.yaw(tf) - yaw + 180.0) % 360.0 - 180.0 == pytest.approx(0.0, abs=2e-3)
                assert "LOS az" in obj.get_value("Label", tf)


def test_phase_changes_become_events(standin_log, tmp_path):
    text = write_acmi(standin_log, tmp_path / "r.txt.acmi").read_text(encoding="utf-8-sig")
    events = [line for line in text.splitlines() if line.startswith("0,Event=")]
    assert events[:3] == ["0,Event=Message|101|A: entry", "0,Event=Message|102|B: straight",
                          "0,Event=Message|101|A: roll"]
