"""The bad-input corpus: every class of user mistake met so far, through the real CLI.

Each case runs ``python -m dualdome ...`` in a subprocess, as a user would, and asserts what
a user must get: exit status 2, no traceback, exactly one line on stderr that names the field,
option or file at fault, nothing written, and an existing run folder left as it was.

The cases are a table (one row per class found by hand: encodings, nesting, out-of-range and
nonsense values, wrong types, forged strings, bad options) plus a property-based part
(hypothesis) that puts random out-of-range numbers into every bounded scenario field and
random bytes into a scenario file, through the same CLI entry point.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dualdome.cli import main
from dualdome.sim.scenario import (InitialConditions, ManeuverPilot, Outputs, PrescribedVehicleConfig,
                                   Scenario, StationConfig, default_scenario_text)

# A valid scenario of two prescribed vehicles (no JSBSim, so each case is fast).
GOOD = """
title = "corpus"
mode = "noncooperative"
duration_s = 1.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.0, 1.0, 0.0]
initial = {pitch_deg = 10.0, mach = 0.9}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0, mach = 0.9}
"""

JSBSIM_A = GOOD.replace('''kind = "prescribed"
body_rates_rad_s = [0.0, 1.0, 0.0]
initial = {pitch_deg = 10.0, mach = 0.9}''', '''kind = "jsbsim"
initial = {mach = 0.9}''', 1)

SERVO = 'servo_file = "servos.toml"'


def _sub(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


# (id, scenario bytes or None, extra files {name: bytes}, argv after "run SCENARIO", expected in the line)
RUN_CASES = [
    # --- encodings and file kinds
    ("latin-1", GOOD.replace("corpus", "corpus été").encode("latin-1"), {}, [], "not UTF-8 text"),
    ("utf-16", GOOD.encode("utf-16"), {}, [], "UTF-16"),
    ("utf-32", GOOD.encode("utf-32"), {}, [], "UTF-32"),
    ("binary", bytes(range(256)) * 4, {}, [], "not a text file"),
    ("bom-then-bad-value", b"\xef\xbb\xbf" + _sub(GOOD, "duration_s = 1.0", "duration_s = -1.0").encode(), {}, [],
     "duration_s: must be > 0"),
    ("empty-file", b"", {}, [], None),    # several required fields: checked below as lines
    ("deep-nesting", (GOOD + "x = " + "[" * 3000 + "]" * 3000 + "\n").encode(), {}, [], "nested too deeply"),
    ("deep-nesting-value", (_sub(GOOD, 'title = "corpus"', "title = " + "[" * 400 + "]" * 400)).encode(), {}, [],
     "title: must be a string"),
    ("toml-syntax", b"mode = = 3\n", {}, [], "not valid TOML"),
    # --- nonsense that used to run
    ("report-yes", (GOOD + '[outputs]\nreport = "yes"\n').encode(), {}, [], "outputs.report: must be true or false"),
    ("tacview-1", (GOOD + "[outputs]\ntacview = 1\n").encode(), {}, [], "outputs.tacview: must be true or false"),
    ("pitch-on-jsbsim", _sub(JSBSIM_A, "initial = {mach = 0.9}", "initial = {mach = 0.9, pitch_deg = 5.0}").encode(),
     {}, [], "vehicles.A.initial.pitch_deg"),
    ("roll-90-jsbsim", _sub(JSBSIM_A, "initial = {mach = 0.9}", "initial = {mach = 0.9, roll_deg = 90.0}").encode(),
     {}, [], "vehicles.A.initial.roll_deg: must be <= 80"),
    ("same-point", _sub(GOOD, "initial = {north_ft = 3000.0, mach = 0.9}", "initial = {mach = 0.9}").encode(), {}, [],
     "vehicles.B.initial: must start at least 50 ft"),
    ("rates-1e9", _sub(GOOD, "[0.0, 1.0, 0.0]", "[1e9, 0.0, 0.0]").encode(), {}, [],
     "vehicles.A.body_rates_rad_s.0: must be <= 20"),
    ("zero-formation-offset", _sub(JSBSIM_A, "initial = {mach = 0.9}",
                                   'initial = {mach = 0.9}\npilot = {kind = "formation", leader = "B", '
                                   'offset_ft = [0.0, 0.0, 0.0]}').encode(), {}, [],
     "vehicles.A.pilot.offset_ft: must put the wingman at least 50 ft"),
    ("duration-1e9", _sub(GOOD, "duration_s = 1.0", "duration_s = 1e9").encode(), {}, [], "duration_s: must be <= 36000"),
    ("duration-below-a-frame", _sub(GOOD, "duration_s = 1.0", "duration_s = 1e-9").encode(), {}, [],
     "duration_s: must hold at least one frame"),
    ("frame-rate-0", _sub(GOOD, "duration_s = 1.0", "duration_s = 1.0\nframe_rate_hz = 0").encode(), {}, [],
     "frame_rate_hz: must be > 0"),
    ("substeps-float", _sub(GOOD, "duration_s = 1.0", "duration_s = 1.0\nhardware_substeps = 2.5").encode(), {}, [],
     "hardware_substeps: must be an integer"),
    ("title-number", _sub(GOOD, 'title = "corpus"', "title = 5").encode(), {}, [], "title: must be a string"),
    ("title-too-long", _sub(GOOD, 'title = "corpus"', f'title = "{"x" * 500}"').encode(), {}, [], "title"),
    ("beta-0", (GOOD + "[stations.A]\nbeta_deg = 0.0\n").encode(), {}, [], "stations.A.beta_deg: must be > 0"),
    ("gain-negative", (GOOD + "[stations.A]\ndrive_gain_per_s = -1.0\n").encode(), {}, [],
     "stations.A.drive_gain_per_s: must be >= 0"),
    ("unknown-law", (GOOD + '[stations.A]\ndrive_law = "eq9"\n').encode(), {}, [], "stations.A.drive_law"),
    ("station-without-vehicle", (GOOD + "[stations.C]\n").encode(), {}, [], "stations.C: no vehicle"),
    ("nan-number", _sub(GOOD, "duration_s = 1.0", "duration_s = nan").encode(), {}, [], "duration_s: must be finite"),
    ("inf-mach", _sub(GOOD, "mach = 0.9}", "mach = inf}").encode(), {}, [], "vehicles.A.initial.mach"),
    ("string-number", _sub(GOOD, "duration_s = 1.0", 'duration_s = "1.0"').encode(), {}, [],
     "duration_s: must be a number"),
    ("bool-number", _sub(GOOD, "duration_s = 1.0", "duration_s = true").encode(), {}, [],
     "duration_s: must be a number"),
    ("mode", _sub(GOOD, '"noncooperative"', '"friendly"').encode(), {}, [], "mode: must be one of"),
    ("one-vehicle", GOOD[:GOOD.index("[vehicles.B]")].encode(), {}, [], "vehicles: a run flies at least two vehicles"),
    ("vehicle-kind", _sub(GOOD, 'kind = "prescribed"', 'kind = "glider"').encode(), {}, [], "vehicles.A: kind must be"),
    ("both-rate-sources", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]",
                               'body_rates_rad_s = [0.0, 1.0, 0.0]\nrates_file = "r.csv"').encode(), {}, [],
     "vehicles.A: give exactly one of body_rates_rad_s and rates_file"),
    ("pursue-self", _sub(JSBSIM_A, "initial = {mach = 0.9}",
                         'initial = {mach = 0.9}\npilot = {kind = "pursuit", target = "A"}').encode(), {}, [],
     "vehicles.A.pilot.target: must name the other vehicle"),
    ("g-times-amplitude", _sub(JSBSIM_A, "initial = {mach = 0.9}",
                               'initial = {mach = 0.9}\npilot = {kind = "maneuver", max_load_factor_g = 6.0, '
                               'amplitude_scale = 2.0}').encode(), {}, [],
     "vehicles.A.pilot.max_load_factor_g: times amplitude_scale"),
    # --- messages that confused
    ("key-of-another-table", _sub(JSBSIM_A, "initial = {mach = 0.9}",
                                  'initial = {mach = 0.9}\npilot = {kind = "maneuver", target = "B"}').encode(), {}, [],
     "vehicles.A.pilot.target: not a key of this table; target belongs to a pursuit pilot"),
    ("misspelt-key", _sub(GOOD, "duration_s = 1.0", "duration_s = 1.0\nframe_rate = 50").encode(), {}, [],
     "frame_rate: unknown key (did you mean frame_rate_hz?)"),
    ("unknown-aircraft", _sub(JSBSIM_A, 'kind = "jsbsim"', 'kind = "jsbsim"\naircraft = "f22x"').encode(), {}, [],
     "vehicles.A.aircraft: unknown 'f22x'"),
    # --- files a scenario names
    ("rates-file-missing", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "none.csv"').encode(), {},
     [], "vehicles.A.rates_file"),
    ("rates-file-nan", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "r.csv"').encode(),
     {"r.csv": b"t_s,p_rad_s,q_rad_s,r_rad_s\n" + b"".join(
         f"{i * 0.1:g},0,{'nan' if i == 17 else '1'},0\n".encode() for i in range(40))}, [],
     "r.csv: row 19, column q_rad_s: must be finite"),
    ("rates-file-text", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "r.csv"').encode(),
     {"r.csv": b"t_s,p_rad_s,q_rad_s,r_rad_s\n0,0,1,0\n1,0,fast,0\n"}, [], "row 3, column q_rad_s: not a number"),
    ("rates-file-latin-1", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "r.csv"').encode(),
     {"r.csv": "t_s,p_rad_s,q_rad_s,r_rad_s # vitesse angulaire été\n0,0,1,0\n".encode("latin-1")}, [],
     "not UTF-8 text"),
    ("rates-file-too-fast", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "r.csv"').encode(),
     {"r.csv": b"t_s,p_rad_s,q_rad_s,r_rad_s\n0,0,1,0\n1,0,500,0\n"}, [], "body rates must stay within 20 rad/s"),
    ("rates-file-npz-garbage", _sub(GOOD, "body_rates_rad_s = [0.0, 1.0, 0.0]", 'rates_file = "r.npz"').encode(),
     {"r.npz": b"PK\x03\x04 not really a zip"}, [], "not a readable NPZ file"),
    ("servo-file-missing", (GOOD + f"[stations.A]\n{SERVO}\n").encode(), {}, [], "stations.A.servo_file"),
    ("servo-file-latin-1", (GOOD + f"[stations.A]\n{SERVO}\n").encode(),
     {"servos.toml": "# servos d'été\n[drives]\n".encode("latin-1")}, [], "not UTF-8 text"),
    ("servo-file-utf-16", (GOOD + f"[stations.A]\n{SERVO}\n").encode(), {"servos.toml": "[drives]\n".encode("utf-16")},
     [], "UTF-16"),
    ("servo-file-not-toml", (GOOD + f"[stations.A]\n{SERVO}\n").encode(), {"servos.toml": b"drives = = 1\n"}, [],
     "not valid TOML"),
    ("inertia-file-binary", (GOOD + '[stations.A]\ninertia_file = "i.toml"\n').encode(), {"i.toml": bytes(range(256))},
     [], "not a text file"),
    ("projection-file-deep", (GOOD + '[stations.A]\nprojection_file = "p.toml"\n').encode(),
     {"p.toml": b"a = " + b"[" * 3000 + b"]" * 3000 + b"\n"}, [], "nested too deeply"),
    # --- command-line options of run
    ("opt-duration-1e9", GOOD.encode(), {}, ["--duration", "1e9"], "--duration: must be <= 36000"),
    ("opt-duration-tiny", GOOD.encode(), {}, ["--duration", "1e-9"], "--duration: must hold at least one frame"),
    ("opt-duration-negative", GOOD.encode(), {}, ["--duration=-1"], "--duration: must be > 0"),
    ("opt-duration-nan", GOOD.encode(), {}, ["--duration", "nan"], "--duration: must be finite"),
    ("opt-duration-text", GOOD.encode(), {}, ["--duration", "long"], "--duration"),
    ("opt-servos", GOOD.encode(), {}, ["--servos", "ideal"], "--servos"),
    ("opt-unknown", GOOD.encode(), {}, ["--fast"], "unrecognized arguments: --fast"),
    ("scenario-is-folder", None, {}, [], "is a folder"),
]


def _dualdome(args, cwd):
    env = dict(os.environ)
    env.pop("CI", None)
    return subprocess.run([sys.executable, "-m", "dualdome", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120, env=env)


def _check_one_line(proc, expected):
    err = proc.stderr.strip()
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr[-2000:]
    if expected is not None:
        assert len(err.splitlines()) == 1, err
        assert expected in err, err
        assert len(err) < 400, err
    return err


def _snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture()
def old_run(tmp_path):
    """An existing run folder with outputs that a refused run must leave alone."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "log.h5").write_bytes(b"the earlier run's log")
    (out / "report.html").write_text("<p>the earlier run's report</p>")
    return out


@pytest.mark.parametrize("case", RUN_CASES, ids=[c[0] for c in RUN_CASES])
def test_bad_run_input_is_one_line_and_writes_nothing(case, tmp_path, old_run):
    name, scenario, files, argv, expected = case
    for fname, data in files.items():
        (tmp_path / fname).write_bytes(data)
    if scenario is None:
        (tmp_path / "scenario.toml").mkdir()
    else:
        (tmp_path / "scenario.toml").write_bytes(scenario)
    before = _snapshot(tmp_path)
    proc = _dualdome(["run", "scenario.toml", "--out", str(old_run), "--force", "--no-progress", *argv], tmp_path)
    if name == "empty-file":
        # Every missing required field, one line each, each naming it.
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert any("mode: required value missing" in x for x in lines), lines
        assert any("duration_s: required value missing" in x for x in lines), lines
        assert any("vehicles: required value missing" in x for x in lines), lines
    else:
        _check_one_line(proc, expected)
    assert _snapshot(tmp_path) == before, "a refused run changed files"


GIMBAL_CASES = [
    (["--dt", "5"], "--dt: must be in [1e-05, 0.01]"),
    (["--dt", "0"], "--dt"),
    (["--alpha0", "1e30"], "--alpha0: must be in [-360, 360]"),
    (["--rates", "1e9", "0", "0"], "--rates: must be in [-20, 20]"),
    (["--rates", "nan", "0", "0"], "--rates"),
    (["--duration", "1e7"], "--duration: must be in (0, 600]"),
    (["--duration", "100", "--dt", "1e-5"], "--duration: 100 s at --dt 1e-05 s is 1e+07 steps"),
    (["--gain", "-1"], "--gain: must be in [0, 1000]"),
    (["--gain", "inf"], "--gain"),
    (["--beta", "0"], "--beta: must be in (0, 90)"),
    (["--beta", "91"], "--beta"),
    (["--lag", "-1"], "--lag: must be in [0, 60]"),
    (["--pitch0", "100"], "--pitch0: must be in [-90, 90]"),
    (["--preset", "pitch9"], "--preset: invalid choice"),
    (["--law", "eq9"], "--law: invalid choice"),
    (["--rates", "1", "2"], "--rates: expected 3 arguments"),
]


@pytest.mark.parametrize("argv,expected", GIMBAL_CASES, ids=[" ".join(a) for a, _ in GIMBAL_CASES])
def test_bad_gimbal_options_are_one_line(argv, expected, tmp_path):
    proc = _dualdome(["gimbal", *argv, "--out", "g"], tmp_path)
    _check_one_line(proc, expected)
    assert not (tmp_path / "g").exists()


def test_bad_export_targets_are_one_line(tmp_path):
    import h5py

    (tmp_path / "notalog.h5").write_text("hello")
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = [1.0]
    for target, expected in [("notalog.h5", "not an HDF5 file"), ("other.h5", "not a dualdome run log"),
                             ("missing", "no run log")]:
        proc = _dualdome(["export", target, "--csv"], tmp_path)
        _check_one_line(proc, expected)
    assert not (tmp_path / "csv").exists()


def test_unknown_subcommands_and_studies_are_one_line(tmp_path):
    for argv, expected in [(["fly"], "invalid choice"), (["study", "wind"], "invalid choice"), ([], "required")]:
        _check_one_line(_dualdome(argv, tmp_path), expected)


# ------------------------------------------------------------------ property-based

def _bounded_fields():
    """(TOML table path, field, lower, upper, open ends) of every bounded number of a scenario."""
    tables = [("", Scenario), ("stations.A", StationConfig), ("outputs", Outputs),
              ("vehicles.A.initial", PrescribedVehicleConfig.model_fields["initial"].annotation),
              ("vehicles.A", PrescribedVehicleConfig)]
    out = []
    for prefix, cls in tables:
        for name, info in cls.model_fields.items():
            lo = hi = None
            lo_open = hi_open = False
            for m in info.metadata:
                for attr, is_open in (("gt", True), ("ge", False)):
                    if getattr(m, attr, None) is not None:
                        lo, lo_open = getattr(m, attr), is_open
                for attr, is_open in (("lt", True), ("le", False)):
                    if getattr(m, attr, None) is not None:
                        hi, hi_open = getattr(m, attr), is_open
            if lo is not None and hi is not None:
                out.append((prefix, name, lo, hi, lo_open, hi_open))
    return out


BOUNDED = _bounded_fields()


def test_the_property_test_sees_the_bounded_fields():
    names = {f"{p}.{n}".strip(".") for p, n, *_ in BOUNDED}
    assert {"duration_s", "frame_rate_hz", "stations.A.beta_deg", "vehicles.A.initial.mach",
            "outputs.tacview_rate_hz"} <= names


def _with_value(prefix, name, value):
    lines = GOOD.strip("\n").split("\n")
    literal = repr(float(value)) if not math.isnan(value) else "nan"
    literal = {"inf": "inf", "-inf": "-inf"}.get(literal, literal)
    if prefix == "":
        lines.insert(3, f"{name} = {literal}")
        lines = [x for i, x in enumerate(lines) if not (x.startswith(f"{name} = ") and i != 3)]
        return "\n".join(lines) + "\n"
    if prefix == "vehicles.A.initial":
        return GOOD.replace("initial = {pitch_deg = 10.0, mach = 0.9}",
                            "initial = {pitch_deg = 10.0, mach = 0.9, " + f"{name} = {literal}" + "}"
                            if name not in ("pitch_deg", "mach") else
                            f"initial = {{{name} = {literal}}}", 1)
    if prefix == "vehicles.A":
        return GOOD.replace("body_rates_rad_s = [0.0, 1.0, 0.0]",
                            f"body_rates_rad_s = [0.0, 1.0, 0.0]\n{name} = {literal}", 1)
    return GOOD + f"[{prefix}]\n{name} = {literal}\n"


@st.composite
def out_of_range(draw):
    prefix, name, lo, hi, lo_open, hi_open = draw(st.sampled_from(BOUNDED))
    side = draw(st.sampled_from(["below", "above", "nan", "inf"]))
    if side == "below":
        value = lo if lo_open else draw(st.floats(max_value=lo, exclude_max=True, allow_nan=False,
                                                   allow_infinity=False, min_value=lo - 1e12))
    elif side == "above":
        value = hi if hi_open else draw(st.floats(min_value=hi, exclude_min=True, allow_nan=False,
                                                   allow_infinity=False, max_value=hi + 1e12))
    else:
        value = math.nan if side == "nan" else draw(st.sampled_from([math.inf, -math.inf]))
    return prefix, name, value


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=out_of_range())
def test_any_out_of_range_number_is_refused_naming_its_field(case, tmp_path_factory, capsys):
    prefix, name, value = case
    folder = tmp_path_factory.mktemp("prop")
    path = folder / "s.toml"
    path.write_text(_with_value(prefix, name, value))
    assert main(["run", str(path), "--out", str(folder / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    field = f"{prefix}.{name}".strip(".")
    assert "Traceback" not in err
    assert err.splitlines()[0].startswith(f"dualdome run: error: {field}"), (field, value, err)
    assert not (folder / "out").exists()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(min_size=1, max_size=400))
def test_random_bytes_as_a_scenario_never_run_or_crash(data, tmp_path_factory, capsys):
    folder = tmp_path_factory.mktemp("bytes")
    path = folder / "s.toml"
    path.write_bytes(data)
    assert main(["run", str(path), "--out", str(folder / "out"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dualdome run: error: ") and "Traceback" not in err
    assert not (folder / "out").exists()


def test_the_default_scenario_is_not_refused_by_the_tighter_schema():
    # The tightened ranges must leave the shipped scenario valid (an independent check that
    # the corpus does not pass by refusing everything).
    from dualdome.sim.scenario import parse_scenario

    assert parse_scenario(default_scenario_text()).duration_s > 0
    assert parse_scenario(GOOD).vehicles["B"].initial.north_ft == 3000.0
    assert InitialConditions().roll_deg == 0.0 and ManeuverPilot(kind="maneuver").amplitude_scale == 1.0


def test_export_of_a_truncated_log_fails_fast(tmp_path):
    # HDF5's SWMR reader retries missing metadata for minutes; a cut-short log must be one line at once.
    (tmp_path / "s.toml").write_text(GOOD.replace("duration_s = 1.0", "duration_s = 4.0") +
                                     "[outputs]\nreport = false\ntacview = false\n")
    proc = _dualdome(["run", "s.toml", "--out", "run", "--no-progress"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = (tmp_path / "run" / "log.h5").read_bytes()
    for fraction in (0.2, 0.5, 0.9):
        cut = tmp_path / f"cut{fraction}.h5"
        cut.write_bytes(data[:int(len(data) * fraction)])
        proc = subprocess.run([sys.executable, "-m", "dualdome", "export", str(cut), "--csv"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=30)
        _check_one_line(proc, "is truncated")
