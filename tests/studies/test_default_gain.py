"""The shipped default Eq. (4) gain follows the study's criterion, and the drives fit it (issue 9).

Criterion (studies/drive_sizing.py, docs/dynamics.md "Drives, default gain"): the smallest gain
of the grid at which no maneuver input that moves the fourth gimbal takes |theta| above
70 deg. Checked on fresh full-profile runs: at the shipped K every input stays within the bound
and every drive keeps a margin of at least 2 over its peak rate and torque (limits as the log
records them from data/ses_servos.toml); at the grid gain below it the binding input exceeds
the bound. Measured (50 Hz): peak |theta| 69.0 deg at K = 5, 70.3 deg at K = 4 (split_s_4g_x2);
smallest margin 5.4 (phi rate).
"""

from dualdome.sim.build import station_defaults
from dualdome.studies.drive_sizing import GAINS, MOVING, SIZING_MARGIN, THETA_BOUND_DEG, sweep_eq4


def test_shipped_gain_is_the_smallest_that_keeps_theta_within_the_bound():
    k = float(station_defaults()["drive_gain_per_s"])
    assert k in GAINS
    (row,) = sweep_eq4(MOVING, (k,))
    print(f"\nK = {k:g} rad/s: peak |theta| {row['peak_theta_deg']:.1f} deg, "
          f"margins rate {[round(m, 1) for m in row['margin_rate']]}, torque {[round(m, 1) for m in row['margin_torque']]}")
    assert row["peak_theta_deg"] <= THETA_BOUND_DEG
    assert min(row["margin_rate"]) >= SIZING_MARGIN and min(row["margin_torque"]) >= SIZING_MARGIN
    below = max(g for g in GAINS if g < k)
    (row_below,) = sweep_eq4(("split_s_4g_x2",), (below,))
    print(f"K = {below:g} rad/s: split_s_4g_x2 peak |theta| {row_below['peak_theta_deg']:.1f} deg")
    assert row_below["peak_theta_deg"] > THETA_BOUND_DEG
