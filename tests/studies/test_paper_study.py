"""``dualdome study paper --quick``: runs end to end and checks its own headline (Section 8.4).

The headline compares Eq. (4)'s peak projection error during fourth-gimbal motion with Eq. (3)'s;
the paper found Eq. (4) "a very definite improvement". The test asserts the statement the study
makes agrees with its own numbers, and that with perfect servos the errors vanish.
"""

import html
import json
import subprocess
import sys

import pytest

from dualdome.studies.maneuver_errors import error_statistics, fly, motion_periods, scenario_for


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    proc = subprocess.run([sys.executable, "-m", "dualdome", "study", "paper", "--quick", "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out, proc.stdout, json.loads((out / "summary.json").read_text())


def test_quick_study_writes_page_and_states_its_headline(study):
    out, stdout, summary = study
    page = (out / "index.html").read_text()
    assert "data:image/png;base64," in page and (out / "gain_sweep.png").exists()
    m = summary["maneuvers"]
    peak3, peak4 = m["peak_motion_deg"]["eq3"], m["peak_motion_deg"]["eq4"]
    print(f"\nquick study: peak during fourth-gimbal motion Eq. (3) {peak3:.3f} deg, Eq. (4) {peak4:.3f} deg")
    assert m["eq4_better"] == (peak4 < peak3)
    assert ("reproduces" in m["headline"]) == (peak4 < peak3)
    assert m["headline"] in stdout and html.escape(m["headline"]) in page
    # the headline's numbers are the per-profile statistics
    per_profile = [p["eq3"]["peak_motion_deg"] for p in m["profiles"].values()]
    assert peak3 == pytest.approx(max(max(p) for p in per_profile))


def test_perfect_servos_give_zero_projection_error(tmp_path):
    # 16 s: from the default min-|theta| start the split S first moves the fourth gimbal at 14 s
    sc = scenario_for("split_s_4g", "eq3", 10.0, duration=16.0, servos="perfect")
    fly(sc, tmp_path / "perfect.h5")
    stats = error_statistics(tmp_path / "perfect.h5")
    assert stats["intervals"], "the fourth gimbal must move in this window"
    assert max(stats["peak_all_deg"]) < 1e-9


def test_motion_periods_join_pulses_and_add_settling():
    pulses = [(1.0, 1.1), (1.5, 1.6), (4.0, 4.2)]
    assert motion_periods(pulses, 10.0) == [(1.0, 2.1), (4.0, 4.7)]
    assert motion_periods([(9.8, 10.0)], 10.0) == [(9.8, 10.0)]
