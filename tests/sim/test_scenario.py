"""Scenario validation: the embedded default loads; every kind of bad input gets one
line per problem naming its field path."""

import math

import pytest

from dualdome.errors import DualdomeInputError
from dualdome.sim.scenario import (ScenarioError, default_scenario_text, load_scenario,
                                   parse_scenario, source_toml)

MINIMAL = """
mode = "noncooperative"
duration_s = 2.0
[vehicles.A]
kind = "jsbsim"
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 3.0, 0.0]
initial = {north_ft = -3000.0}
"""


def problems(text):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text)
    assert isinstance(info.value, DualdomeInputError)
    assert str(info.value) == "\n".join(info.value.problems)
    return info.value.problems


def test_default_scenario_is_the_papers_case():
    s = load_scenario()
    assert s.mode == "noncooperative"
    a, b = s.vehicles["A"], s.vehicles["B"]
    assert a.kind == b.kind == "jsbsim" and a.aircraft == b.aircraft == "f16"
    assert a.pilot.kind == "maneuver" and a.pilot.sequence == ["loop", "split_s", "spiral"]
    assert a.pilot.max_load_factor_g == 4.0
    assert b.pilot.kind == "pursuit" and b.pilot.target == "A"
    assert 0.9 <= a.initial.mach <= 1.1 and 0.9 <= b.initial.mach <= 1.1
    assert s.station("A").drive_law == s.station("B").drive_law == "eq4"
    assert source_toml(s) == default_scenario_text()


def test_minimal_scenario_takes_defaults():
    s = parse_scenario(MINIMAL)
    assert s.frame_rate_hz == 50.0 and s.n_frames == 100
    assert math.isclose(s.frame_dt, 0.02)
    assert s.station("B").servos == "model" and s.station("B").beta_deg == 30.0
    assert s.vehicles["B"].body_rates_rad_s == [0.0, 3.0, 0.0]


def test_impossible_value_names_its_path():
    text = MINIMAL.replace('kind = "jsbsim"', 'kind = "jsbsim"\ninitial = {mach = -0.5}')
    assert problems(text) == ["vehicles.A.initial.mach: must be > 0, got -0.5"]


def test_every_problem_reported_one_line_each():
    text = MINIMAL.replace("duration_s = 2.0", 'duration_s = "2"\nframe_rate_hz = 0\ncolour = 1')
    text = text.replace('kind = "jsbsim"', 'kind = "jsbsim"\ninitial = {altitude_m = 3000}')
    got = problems(text)
    assert sorted(got) == sorted([
        "duration_s: must be a number, got '2'",
        "frame_rate_hz: must be > 0, got 0",
        "colour: unknown key",
        "vehicles.A.initial.altitude_m: unknown key (did you mean altitude_ft?)",
    ])
    assert all("\n" not in line for line in got)


def test_missing_required_values():
    got = problems('[vehicles.A]\nkind = "jsbsim"\n[vehicles.B]\nkind = "prescribed"\n')
    assert "mode: required value missing" in got
    assert "duration_s: required value missing" in got
    assert "vehicles.B: give exactly one of body_rates_rad_s and rates_file" in got


def test_pilot_problem_path_has_no_kind_tag():
    got = problems(MINIMAL.replace('kind = "jsbsim"', 'kind = "jsbsim"\npilot = {kind = "maneuver", '
                                   'sequence = ["loop", "barrel"], max_load_factor_g = 12}'))
    assert "vehicles.A.pilot.max_load_factor_g: must be <= 9, got 12" in got
    assert any(line.startswith("vehicles.A.pilot.sequence.1: must be one of") for line in got)


def test_wrong_kind_and_choice():
    got = problems(MINIMAL.replace('kind = "jsbsim"', 'kind = "glider"').replace(
        'mode = "noncooperative"', 'mode = "friendly"'))
    assert any(line.startswith("vehicles.A: kind must be one of") for line in got)
    assert any(line.startswith("mode: must be one of 'cooperative' or 'noncooperative'") for line in got)


def test_non_finite_and_bool_are_not_numbers():
    got = problems(MINIMAL.replace("duration_s = 2.0", "duration_s = inf\nhardware_substeps = true"))
    assert got[0].startswith("duration_s: must be finite")
    assert got[1] == "hardware_substeps: must be a number, got True"


def test_cross_checks_vehicle_names():
    text = MINIMAL + '\n[stations.C]\n'
    text = text.replace('kind = "jsbsim"', 'kind = "jsbsim"\npilot = {kind = "pursuit", target = "Z"}')
    got = problems(text)
    assert "stations.C: no vehicle of that name (vehicles: A, B)" in got
    assert "vehicles.A.pilot.target: must name the other vehicle (B), got 'Z'" in got


def test_at_least_two_vehicles():
    # Was "exactly two" before N vehicles; one vehicle is still refused: a station shows another.
    got = problems('mode = "cooperative"\nduration_s = 1\n[vehicles.A]\nkind = "jsbsim"\n')
    assert got == ["vehicles: a run flies at least two vehicles (a station shows another vehicle), got 1 (A)"]


def test_syntax_error_and_missing_file(tmp_path):
    assert problems("mode = = 3")[0].startswith("scenario: not valid TOML")
    with pytest.raises(ScenarioError, match="^scenario: cannot read"):
        load_scenario(tmp_path / "nope.toml")


def test_load_from_file_keeps_its_text(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(MINIMAL)
    assert source_toml(load_scenario(path)) == MINIMAL


def test_maneuver_load_factor_times_amplitude_is_checked_against_the_pilots_limit():
    text = MINIMAL.replace('kind = "jsbsim"', 'kind = "jsbsim"\npilot = {kind = "maneuver", '
                           'max_load_factor_g = 5.0, amplitude_scale = 2.0}')
    assert problems(text) == ["vehicles.A.pilot.max_load_factor_g: times amplitude_scale must be <= 9 g "
                              "(the pilots' limit), got 5 x 2"]
    ok = parse_scenario(text.replace("5.0", "4.0"))
    assert ok.vehicles["A"].pilot.max_load_factor_g * ok.vehicles["A"].pilot.amplitude_scale == 8.0


def test_level_leg_of_a_sequence_ends():
    from dualdome.vehicle.adapters import make_pilot

    text = MINIMAL.replace('kind = "jsbsim"', 'kind = "jsbsim"\npilot = {kind = "maneuver", '
                           'sequence = ["level", "loop"], level_leg_s = 3.0}')
    pilot = make_pilot(parse_scenario(text).vehicles["A"].pilot, throttle_trim=0.6)
    assert pilot.maneuvers[0].duration == 3.0
