"""A non-finite value anywhere in a run stops it loudly (issue 9, section 2): the channel, frame
and time are named, the log is marked failed and readable up to the frame before, the report
renders with a banner, ``dualdome run`` exits 1 with one line; and the kernels that used to turn
NaN into a finite value (zero registration error, a drive direction, a clamped asin) return NaN."""

import math
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from dualdome.errors import NonFiniteError
from dualdome.gimbal.drive_laws import LAW_CODES, alpha_rate_nb, drive_direction_nb
from dualdome.gimbal.kinematics import min_theta_nb
from dualdome.hardware.optics import rotation_vector_between_nb
from dualdome.facility.sphere import azimuth_elevation_nb
from dualdome.sim import station as station_module
from dualdome.sim.recorder import Recorder, failure, is_complete, n_frames, open_log
from dualdome.outputs.report import write_report
from standins import SCENARIO_TEXT, ConstantRateVehicle, standin_simulator

NAN = float("nan")
rng = np.random.default_rng(99)


# ---------------------------------------------------------------------- kernels


def test_rotation_vector_between_nan_inputs_is_nan_not_zero():
    v = np.array([1.0, 0.0, 0.0])
    for bad in (np.array([NAN, NAN, NAN]), np.array([0.0, NAN, 1.0]), np.array([math.inf, 0.0, 0.0])):
        assert np.all(np.isnan(rotation_vector_between_nb(bad, v)))
        assert np.all(np.isnan(rotation_vector_between_nb(v, bad)))
    assert np.all(rotation_vector_between_nb(v, v) == 0.0)        # equal rays: truly zero


def test_drive_laws_and_min_theta_return_nan_for_nan():
    assert math.isnan(drive_direction_nb(NAN, 0.3))
    assert math.isnan(drive_direction_nb(0.3, NAN))
    for law in (LAW_CODES["eq2"], LAW_CODES["eq3"], LAW_CODES["eq4"]):
        assert math.isnan(alpha_rate_nb(law, 1.0, math.radians(60.0), NAN, 0.2, 0.0))
    c = np.eye(3)
    c[2, 1] = NAN                     # the row min_theta reads (the yaw axis in mount axes)
    assert np.all(np.isnan(min_theta_nb(c, math.radians(30.0))))


def test_inner_angles_of_a_nan_attitude_are_all_nan():
    from dualdome.gimbal.kinematics import inner_angles_nb

    c = np.full((3, 3), NAN)
    assert np.all(np.isnan(inner_angles_nb(c, 0.1, math.radians(30.0), 0.4, 0.5, True)))


def test_elevation_of_a_nan_direction_is_nan():
    assert np.all(np.isnan(azimuth_elevation_nb(np.array([NAN, 0.0, NAN]))))


# ---------------------------------------------------------------------- the run stops


class NanAfter(ConstantRateVehicle):
    """A stand-in vehicle whose state field ``field`` turns NaN from frame ``frame`` on."""

    def __init__(self, *args, field="omega_body", frame=10, **kw):
        super().__init__(*args, **kw)
        self.bad_field, self.bad_frame = field, frame

    def step(self, dt, other):
        state = super().step(dt, other)
        if self.steps >= self.bad_frame:
            value = getattr(state, self.bad_field)
            if isinstance(value, np.ndarray):
                value = value.copy()
                value[rng.integers(value.size)] = NAN
            else:
                value = NAN
            setattr(state, self.bad_field, value)
        return state


def fly(sim, path):
    with pytest.raises(NonFiniteError) as info:
        with Recorder(path, sim.channels(), frame_dt=sim.dt, flush_interval_s=0.5,
                      attrs={"scenario_toml": SCENARIO_TEXT, "title": "nan run"}) as rec:
            sim.run(rec)
    return info.value


def check_failed_log(path, exc, frame, channel_pattern):
    assert re.fullmatch(channel_pattern, exc.channel), exc.channel
    assert exc.frame == frame
    assert exc.t == pytest.approx(frame * 0.02)
    assert exc.readable_to_t == pytest.approx((frame - 1) * 0.02)
    assert str(exc) == (f"non-finite value in {exc.channel} at frame {frame}, t = {exc.t:g} s; "
                        f"log readable up to t = {exc.readable_to_t:g} s")
    with open_log(path) as log:
        assert not is_complete(log)
        assert failure(log) == str(exc)
        assert log.attrs["run_status"] == "failed"
        assert n_frames(log) == frame                       # frames 0 .. frame-1
        assert log["time"][-1] == pytest.approx((frame - 1) * 0.02)
        for name in ("A/ses/angles", "A/display/delta_rotation", "A/vehicle/omega_body", "B/ses/rates"):
            assert np.all(np.isfinite(log[name][:])), name
    html = write_report(path, path.with_suffix(".html")).read_text()
    assert f"run failed: {exc}" in html
    assert "<img" in html                                   # the plots of what there is


@pytest.mark.parametrize("field", ["omega_body", "position_ned", "quat_body_from_ned", "mach", "eye_body"])
def test_nan_in_a_vehicle_state_stops_the_run(tmp_path, field):
    frame = int(rng.integers(5, 60))
    sim = standin_simulator(duration=2.0)
    a = sim.vehicles[0]
    sim.vehicles[0] = NanAfter("A", a.omega_final, lag=a.lag, field=field, frame=frame)
    exc = fly(sim, tmp_path / "log.h5")
    check_failed_log(tmp_path / "log.h5", exc, frame, f"A/vehicle/{field}")


def inject(station, frame, what):
    """Wrap ``station.step_words`` (the dict ``step`` and the loop's fast path both call it) to
    corrupt one of its states just before frame ``frame``."""
    step = station.step_words
    count = {"k": 0}

    def wrapped(own, other, dt):
        count["k"] += 1
        if count["k"] == frame:
            what(station)
        return step(own, other, dt)

    station.step_words = wrapped


def _commands(st):
    st._mem[0]["alpha"] = NAN


def _hardware(st):
    st._ses[rng.integers(0, 8)] = NAN


def _lamp_mirror(st):
    st._ideal_state[rng.integers(0, 5), 0] = NAN


@pytest.mark.parametrize("what, pattern", [
    (_commands, r"B/ses/commanded_angles"),
    (_hardware, r"B/ses/(angles|rates)"),
    (_lamp_mirror, r"B/(ses/lamp|target/mirror)"),
])
def test_nan_in_station_commands_or_hardware_state_stops_the_run(tmp_path, what, pattern):
    frame = int(rng.integers(5, 60))
    sim = standin_simulator(duration=2.0)
    inject(sim.stations[1], frame, what)
    exc = fly(sim, tmp_path / "log.h5")
    check_failed_log(tmp_path / "log.h5", exc, frame, pattern)


def test_nan_in_the_optics_output_stops_the_run(tmp_path, monkeypatch):
    # Corrupt the optics' output (Delta) of one frame as the frame kernel returns, then let the
    # station check the frame as the kernel's own final isfinite pass would have.
    frame = int(rng.integers(5, 60))
    real = station_module.station_frame_nb
    calls = {"n": 0}

    def kernel(*args):
        code = real(*args)
        calls["n"] += 1
        if calls["n"] == 2 * frame + 1:                # two stations, one call each per frame
            words = args[-3]
            words[station_module.FRAME.words_of("delta_rotation")] = NAN
            code = station_module.first_nonfinite_nb(words, station_module.FRAME.float_words)
        return code

    monkeypatch.setattr(station_module, "station_frame_nb", kernel)
    sim = standin_simulator(servos="perfect", duration=2.0)
    exc = fly(sim, tmp_path / "log.h5")
    check_failed_log(tmp_path / "log.h5", exc, frame, r"A/display/delta_rotation")


SCENARIO = """
mode = "noncooperative"
duration_s = 3.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.5, 0.2, 0.0]
initial = {pitch_deg = 10.0, mach = 0.9}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0, mach = 0.9}
"""

DRIVER = """
import math, sys
import numpy as np
import dualdome.vehicle.adapters as adapters
from dualdome.cli import main

real = adapters.PrescribedMotion.step
def step(self, dt, other):
    s = real(self, dt, other)
    if self.name == "A" and s.t > {t_bad}:
        s.omega_body = s.omega_body * math.nan
    return s
adapters.PrescribedMotion.step = step
sys.exit(main(["run", sys.argv[1], "--out", sys.argv[2], "--no-progress"]))
"""


def test_cli_run_with_a_nan_exits_1_with_one_line(tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text(SCENARIO)
    driver = tmp_path / "driver.py"
    t_bad = 1.23
    driver.write_text(textwrap.dedent(DRIVER).replace("{t_bad}", repr(t_bad)))
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(driver), str(scenario), str(out)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    frame = math.floor(t_bad / 0.02) + 1          # the first frame with t > t_bad
    assert lines[0] == (f"dualdome run: error: non-finite value in A/vehicle/omega_body at frame {frame}, "
                        f"t = {frame * 0.02:g} s; log readable up to t = {(frame - 1) * 0.02:g} s")
    with open_log(out / "log.h5") as log:
        assert failure(log) is not None and n_frames(log) == frame
    html = (out / "report.html").read_text()
    assert "run failed: non-finite value in A/vehicle/omega_body" in html
