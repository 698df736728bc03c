"""The drive law's sin(phi) = 0 tie-break is counted in the log (`ses/drive_tiebreak`, issue 9).

d theta / d alpha = -sin(beta) sin(phi) vanishes at phi = 0, so the sign law cannot see which way
lowers |theta| there; it takes sin(phi) = 0 as +0 when |sin phi| <= 1e-12. "Decides": a frame on
which the law commands a nonzero alpha rate and that holds. Truths: the flag recomputed with
numpy from the logged commanded angles and alpha rate; and a wings-level pure pitch from
alpha = 0 keeps phi exactly 0 until the law first acts, so the tie-break decides on exactly that
frame, after which alpha's motion takes phi off 0.
"""

import math

import numpy as np

from dualdome.gimbal.drive_laws import TIEBREAK_SIN_PHI, count_tiebreaks_nb
from dualdome.sim.recorder import open_log
from dualdome.sim.scenario import Scenario
from dualdome.studies.maneuver_errors import fly


def pure_pitch(tmp_path):
    vehicle = {"kind": "prescribed", "body_rates_rad_s": [0.0, 1.0, 0.0], "onset_lag_s": 0.1,
               "initial": {"altitude_ft": 20000, "mach": 0.8}}
    sc = Scenario.model_validate({
        "title": "pure pitch", "mode": "cooperative", "duration_s": 3.0, "frame_rate_hz": 50.0,
        "vehicles": {"A": vehicle, "B": dict(vehicle, initial=dict(vehicle["initial"], north_ft=2000, east_ft=500))},
        "stations": {"A": {"drive_law": "eq4", "drive_gain_per_s": 5.0, "alpha0_deg": 0.0}},
        "outputs": {"report": False, "tacview": False}})
    fly(sc, tmp_path / "pitch.h5")
    return tmp_path / "pitch.h5"


def test_tiebreak_flag_decides_once_in_a_pure_pitch(tmp_path):
    with open_log(pure_pitch(tmp_path)) as log:
        flag = log["A/ses/drive_tiebreak"][:].astype(bool)
        angles = log["A/ses/commanded_angles"][:]
        alpha_rate = log["A/ses/commanded_rates"][:, 0]
    expected = (alpha_rate != 0.0) & (np.abs(np.sin(angles[:, 1])) <= 1e-12) & (np.sin(angles[:, 2]) != 0.0)
    np.testing.assert_array_equal(flag, expected)
    first = int(np.argmax(alpha_rate != 0.0))
    assert alpha_rate[first] != 0.0 and abs(angles[first, 2]) >= math.radians(60.0)
    assert np.nonzero(flag)[0].tolist() == [first]
    assert angles[first, 1] == 0.0 and np.all(angles[:first, 1] == 0.0)
    assert np.abs(angles[first + 1:, 1]).min() > 1e-6          # phi has left 0 for good
    # the same count from the tracker-side counter on the logged histories
    assert count_tiebreaks_nb(np.ascontiguousarray(angles), np.ascontiguousarray(alpha_rate)) == 1


def test_count_tiebreaks_nb_definition():
    angles = np.zeros((5, 4))
    angles[:, 2] = math.radians(65.0)
    angles[:, 1] = [0.0, 0.5 * TIEBREAK_SIN_PHI, 2.0 * TIEBREAK_SIN_PHI, 0.1, 0.0]
    rate = np.array([1.0, -1.0, 1.0, 1.0, 0.0])        # last: law off, nothing decided
    assert count_tiebreaks_nb(angles, rate) == 2
    angles[:, 2] = 0.0                                  # theta = 0: no direction at all
    assert count_tiebreaks_nb(angles, rate) == 0
