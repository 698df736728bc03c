"""Table 1 limits are checked in both directions with their sign (the paper: n_z from +10 to
-3 g; simulated range 300 to 45,000 ft), and reported in the paper's units, by the CLI and the
report alike."""

import math

import numpy as np

from dualdome.paper_tables import TABLE1_LIMITS
from dualdome.job import format_summary, run_scenario
from dualdome.sim.recorder import open_log
from dualdome.sim.scenario import parse_scenario
from dualdome.units import FOOT, G0

PUSHOVER = """
title = "pushover"
mode = "noncooperative"
duration_s = 1.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.0, -0.2, 0.0]
onset_lag_s = 0.0
initial = {mach = 0.9, altitude_ft = 20000.0}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 200.0, mach = 0.9, altitude_ft = 20000.0}
[outputs]
report = true
tacview = false
"""


def test_negative_g_and_short_range_are_exceedances_with_their_sign(tmp_path):
    summary = run_scenario(parse_scenario(PUSHOVER), tmp_path / "run")
    text = format_summary(summary)
    with open_log(tmp_path / "run" / "log.h5") as log:
        nz = log["A/vehicle/load_factor_normal"][:]
        tas = log["A/vehicle/true_airspeed"][:]
        rng = log["B/geometry/range"][:]
    # Independent estimate of the pushover: n_z = cos(theta) + q V / g with q = -0.2 rad/s, level start.
    assert math.isclose(nz[1], math.cos(0.2 * 0.02) + (-0.2) * tas[1] / G0, abs_tol=0.05)
    lower = TABLE1_LIMITS["load_factor_normal"][0]
    assert lower == -3.0 and nz.min() < lower < 0.0 < np.abs(nz).max() < 10.0   # |n_z| alone would pass
    lines = [x.strip() for x in text.splitlines()]
    nz_line = [x for x in lines if x.startswith("vehicle A normal load factor:")]
    assert nz_line and f"{nz.min():.4g} < -3 g" in nz_line[0], text
    # Range below Table 1's 300 ft, in feet, with its sign of crossing.
    assert rng.min() < 300.0 * FOOT
    r_line = [x for x in lines if x.startswith("vehicle A range:") or x.startswith("vehicle B range:")]
    assert r_line and all(" < 300 ft" in x for x in r_line), text
    # The report lists the same crossings.
    page = (tmp_path / "run" / "report.html").read_text()
    assert f"{nz.min():.4g} &lt; -3 g" in page


def test_symmetric_limits_still_report_the_side_crossed(tmp_path):
    # A roll at -9 rad/s crosses Table 1's p limit on the negative side: "-9 < -8 rad/s", in the
    # paper's unit (Table 1 gives rad/sec), as the report shows it.
    text = PUSHOVER.replace("[0.0, -0.2, 0.0]", "[-9.0, 0.0, 0.0]").replace("north_ft = 200.0", "north_ft = 3000.0")
    summary = run_scenario(parse_scenario(text), tmp_path / "run")
    out = format_summary(summary)
    p_line = [x.strip() for x in out.splitlines() if x.strip().startswith("vehicle A body rate p:")]
    assert p_line and "-9 < -8 rad/s at" in p_line[0], out
    page = (tmp_path / "run" / "report.html").read_text()
    assert "vehicle A body rate p: -9 &lt; -8 rad/s at" in page
