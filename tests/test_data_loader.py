"""The one loader of the data files (dualdome.data_files): every packaged file has a model and loads.

Independent truths: the files re-read with tomllib; the aircraft file's flight-control numbers
read out of JSBSim's own F-16 (f16.xml, beside the jsbsim package); the pilots' former constants
(1/7 stick per g, 1/0.31821 rad/s per unit aileron) written out here; the profile CSVs on disk.
"""

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from dualdome import data_files as df
from dualdome.errors import DualdomeInputError

DATA = df.packaged_path("")

# Every packaged TOML file and how it is read (a new file needs a line here: its model).
READERS = {
    "station_defaults.toml": df.station_defaults_file,
    "buffet.toml": df.buffet_file,
    "gsuit.toml": df.gsuit_file,
    "control_loading.toml": df.control_loading_file,
    "profiles/index.toml": df.profile_index,
    "aircraft/f16.toml": df.aircraft_file,
    "ses_servos.toml": df.read_servo_file,
    "ses_inertias.toml": df.read_inertia_file,
    "projection.toml": df.read_projection_file,
}


def test_every_packaged_data_file_has_a_reader_and_loads():
    shipped = {p.relative_to(DATA).as_posix() for p in DATA.rglob("*.toml")}
    assert shipped == set(READERS)
    for reader in READERS.values():
        assert reader()


def test_the_models_hold_the_files_numbers():
    raw = tomllib.loads((DATA / "buffet.toml").read_text())
    assert df.buffet_file().model_dump() == raw
    raw = tomllib.loads((DATA / "gsuit.toml").read_text())
    assert df.gsuit_file().model_dump() == raw
    raw = tomllib.loads((DATA / "control_loading.toml").read_text())
    assert df.control_loading_file().model_dump() == raw
    raw = tomllib.loads((DATA / "station_defaults.toml").read_text())
    assert df.station_defaults_file().model_dump() == raw
    raw = tomllib.loads((DATA / "profiles" / "index.toml").read_text())
    assert {k: v.model_dump(exclude_none=True) for k, v in df.profile_index().items()} == raw


def test_the_profile_index_names_exactly_the_shipped_csvs():
    index = df.profile_index()
    assert {e.file for e in index.values()} == {p.name for p in (DATA / "profiles").glob("*.csv")}


def _f16_xml():
    jsbsim = pytest.importorskip("jsbsim")
    path = Path(jsbsim.__file__).parent / "aircraft" / "f16" / "f16.xml"
    if not path.is_file():
        pytest.skip("JSBSim's F-16 is not beside the jsbsim package")
    return ET.parse(path).getroot()


def test_the_aircraft_file_is_jsbsims_f16():
    root = _f16_xml()
    fcs = df.aircraft_file("f16").fcs
    gain = root.find(".//pure_gain[@name='fcs/roll-rate-norm']/gain")
    assert float(gain.text) == fcs.roll_rate_norm_per_rad_s
    clip = root.find(".//summer[@name='fcs/elevator-cmd-limiter']/clipto")
    assert (float(clip.find("min").text), float(clip.find("max").text)) == (fcs.elevator_min, fcs.elevator_max)


def test_the_pilots_fly_with_the_aircraft_files_numbers():
    from dualdome.vehicle import pilots as P

    assert P.LoopGains().nz_feedforward == 1.0 / 7.0          # full aft stick, 8 g: 1/(8 - 1) per g
    assert P.ROLL_RATE_PER_AILERON == 1.0 / 0.31821
    assert P.ELEVATOR_LIMITS == (-1.0, 0.44)
    assert (P.LoopGains().nz_kp, P.LoopGains().roll_kp, P.Maneuver.RESPONSE_LAG) == (0.03, 2.5, 0.5)


def test_a_bad_file_is_one_line_per_problem_naming_file_and_field(tmp_path):
    text = (DATA / "gsuit.toml").read_text().replace("max_psi = 10.0", "max_psi = -2.0")
    bad = tmp_path / "gsuit.toml"
    bad.write_text(text + "\n[extra]\nx = 1\n")
    with pytest.raises(DualdomeInputError) as err:
        df.load_data_file(df.GSuitFile, bad, "gsuit_file")
    assert str(err.value).splitlines() == [f"gsuit_file {bad}: schedule.max_psi: must be > 0, got -2.0",
                                           f"gsuit_file {bad}: extra: unknown key"]
    with pytest.raises(DualdomeInputError, match="^aircraft: no data file for 'f22'; shipped: \\['f16'\\]$"):
        df.aircraft_file("f22")


def test_the_profile_index_refuses_a_file_not_named_as_its_profile():
    raw = tomllib.loads((DATA / "profiles" / "index.toml").read_text())
    raw["loop_4g"]["file"] = "loop_8g.csv"
    with pytest.raises(DualdomeInputError, match="loop_4g.file: must be the profile's name with .csv"):
        df.validate_data(df.ProfileIndexFile, raw, "index")
