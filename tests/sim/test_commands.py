"""``dualdome run`` and ``dualdome export``: a short JSBSim run writes its folder and
summary; bad input gets one line per problem, exit status 2 and writes nothing; an
existing run folder is kept unless --force."""

import numpy as np
import pytest

from dualdome.cli import main
from dualdome.sim.recorder import is_complete, n_frames, open_log

SHORT = """
title = "short"
mode = "noncooperative"
duration_s = 3.0
frame_rate_hz = 50.0
hardware_substeps = 5
[vehicles.A]
kind = "jsbsim"
initial = {altitude_ft = 25000.0, mach = 0.95}
pilot = {kind = "maneuver", sequence = ["loop"]}
[vehicles.B]
kind = "jsbsim"
initial = {altitude_ft = 25000.0, mach = 0.95, north_ft = -3000.0}
pilot = {kind = "pursuit", target = "A"}
"""


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    scenario = folder / "short.toml"
    scenario.write_text(SHORT)
    out = folder / "run"
    return scenario, out


def test_run_writes_log_report_and_replay(short_run, capsys):
    scenario, out = short_run
    assert main(["run", str(scenario), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == ["log.h5", "replay.txt.acmi", "report.html"]
    assert "x real time" in printed and "limit exceedances:" in printed
    assert "station A: peak component difference B - V0 |ΔX|" in printed
    assert "station B: peak component difference B - V0 |ΔX|" in printed
    with open_log(out / "log.h5") as log:
        assert is_complete(log) and n_frames(log) == 151
        assert log.attrs["scenario_toml"] == SHORT
        assert np.all(np.isfinite(log["A/display/delta_rotation"][:]))
        phases = {p.decode() for p in log["A/vehicle/phase"][:]}
        assert any(p.startswith("loop") for p in phases)

    # Run again: the folder exists, so nothing is touched without --force.
    before = (out / "log.h5").stat().st_mtime_ns
    assert main(["run", str(scenario), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("dualdome run: error: --out: folder") and "--force" in err
    assert (out / "log.h5").stat().st_mtime_ns == before

    assert main(["export", str(out), "--csv"]) == 0
    assert sorted(p.name for p in (out / "csv").iterdir()) == ["A.csv", "B.csv"]


def test_bad_scenario_one_line_per_problem_and_nothing_written(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("mach = 0.95, north_ft", "mach = -0.5, north_ft")
                   .replace('duration_s = 3.0', 'duration_s = 3.0\nspeed_kt = 400'))
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["dualdome run: error: vehicles.B.initial.mach: must be > 0, got -0.5",
                   "speed_kt: unknown key"]
    assert not out.exists()


def test_unknown_aircraft_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace('kind = "jsbsim"\ninitial = {altitude_ft = 25000.0, mach = 0.95}\n',
                                 'kind = "jsbsim"\naircraft = "f99"\n'
                                 'initial = {altitude_ft = 25000.0, mach = 0.95}\n', 1))
    out = tmp_path / "out"
    out.mkdir()
    assert main(["run", str(bad), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "aircraft: unknown 'f99'" in err and "\n" not in err
    assert list(out.iterdir()) == []


def test_export_of_a_missing_run(tmp_path, capsys):
    assert main(["export", str(tmp_path / "nothing"), "--csv"]) == 2
    assert "RUN: no run log" in capsys.readouterr().err


def test_too_few_hardware_substeps_is_refused_with_the_bound(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("hardware_substeps = 5", "hardware_substeps = 2"))
    out = tmp_path / "out"
    assert main(["run", str(bad), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("dualdome run: error: hardware_substeps: 2 per 0.02 s frame")
    assert "must be <=" in err and not out.exists()


PRESCRIBED = """
mode = "noncooperative"
duration_s = 4.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [6.0, 3.0, 0.0]
onset_lag_s = 0.5
initial = {pitch_deg = 30.0, mach = 0.9}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0, mach = 0.9}
"""


def test_prescribed_run_uses_the_default_drive_law_and_gain(tmp_path):
    import math

    from dualdome.sim.build import station_defaults
    from dualdome.job import run_scenario
    from dualdome.sim.scenario import parse_scenario

    run_scenario(parse_scenario(PRESCRIBED), tmp_path / "run", servos="perfect")
    d = station_defaults()
    assert d["drive_law"] == "eq4"
    cone = math.radians(60.0)
    with open_log(tmp_path / "run" / "log.h5") as log:
        cmd = log["A/ses/commanded_angles"][:]
        alpha_rate = log["A/ses/commanded_rates"][:, 0]
        assert np.abs(log["A/display/delta_rotation"][:]).max() < 1e-12
    theta = np.abs(cmd[:, 2])
    outside = theta > cone
    assert outside.sum() > 10                  # (6, 3, 0) rad/s drives theta past the cone
    # Eq. (4): |alpha_dot| = K sin(|theta| - 60 deg) outside the cone, 0 inside.
    np.testing.assert_allclose(np.abs(alpha_rate[outside]),
                               d["drive_gain_per_s"] * np.sin(theta[outside] - cone), rtol=1e-12)
    assert np.all(alpha_rate[~outside] == 0.0)
