"""The embedded default scenario end to end (two F-16s, A: loop / split S / spiral, B in
pursuit, Eq. (4)): with perfect servos Delta X, Y, Z stay at numerical zero through the
whole run; with the servo model they are nonzero and reported."""

import math

import numpy as np
import pytest

from dualdome.job import run_scenario
from dualdome.sim.recorder import open_log
from dualdome.outputs.report import read_report_peaks
from dualdome.sim.scenario import load_scenario


@pytest.fixture(scope="module")
def default_runs(tmp_path_factory):
    scenario = load_scenario()
    runs = {}
    for servos in ("perfect", "model"):
        out = tmp_path_factory.mktemp(servos)
        runs[servos] = (out, run_scenario(scenario, out, force=True, servos=servos))
    return runs


def test_perfect_servos_keep_the_errors_at_numerical_zero(default_runs):
    out, summary = default_runs["perfect"]
    with open_log(out / "log.h5") as log:
        assert log["time"].shape[0] == load_scenario().n_frames + 1
        for s in ("A", "B"):
            assert np.abs(log[f"{s}/display/delta_rotation"][:]).max() < 1e-12
            # The run exercised the fourth gimbal (alpha moved) and the maneuvers pulled g.
            # From the default start (alpha minimising |theta|, theta = 0) Eq. (4) moves alpha
            # only where |theta| passes the 60 deg cone: about 0.4 deg in this run (from
            # alpha0 = 0 it was several degrees).
        alpha = log["A/ses/angles"][:, 0]
        assert np.ptp(alpha) > math.radians(0.1)
        assert np.count_nonzero(log["A/ses/commanded_rates"][:, 0]) > 10
        assert log["A/vehicle/load_factor_normal"][:].max() > 3.0
        phases = {p.decode() for p in log["A/vehicle/phase"][:]}
    assert {"loop", "split S", "spiral"} <= {p.split(":")[0] for p in phases if p}


def test_servo_model_errors_are_nonzero_and_reported(default_runs):
    out, summary = default_runs["model"]
    reported = {p["label"]: p["peak"] for p in read_report_peaks(out / "report.html")}
    with open_log(out / "log.h5") as log:
        for s in ("A", "B"):
            delta = np.abs(log[f"{s}/display/delta_rotation"][:]).max(axis=0)
            diff = np.abs(log[f"{s}/display/b"][:] - log[f"{s}/display/v0"][:]).max(axis=0)
            assert np.all(delta > 1e-6)
            for i, c in enumerate("XYZ"):
                assert reported[f"station {s} error (rotation V0 -> B) d{c}"] == delta[i]
                # the paper's Delta X, Y, Z: B - V0, recomputed here from the logged rays
                assert reported[f"station {s} error (component difference B - V0) d{c}"] == \
                    pytest.approx(diff[i], rel=1e-12, abs=1e-15)
    assert (out / "replay.txt.acmi").stat().st_size > 10_000


def test_steady_turn_error_is_the_line_of_sight_turn_over_the_common_lag(default_runs):
    # With every servo matched to 25 rad/s, zeta 0.7 (Section 7), both images show the scene
    # about 2 zeta / omega_n = 56 ms late; Delta compares them with the target's present inertial
    # direction, so in a steady turn |Delta| is the inertial line-of-sight rate times that lag
    # (docs/user-guide.md, "Reading Delta"). Checked over A's steady spiral.
    from dualdome.frames import dcm_from_quat

    out, _ = default_runs["model"]
    lag = 2 * 0.7 / 25.0
    with open_log(out / "log.h5") as log:
        t = log["time"][:]
        phase = np.array([p.decode() for p in log["A/vehicle/phase"][: t.size]])
        los_body = log["A/geometry/los_body"][: t.size]
        q = log["A/vehicle/quat_body_from_ned"][: t.size]
        delta = log["A/display/delta_rotation"][: t.size]
    los_ned = np.array([dcm_from_quat(q[k]).T @ los_body[k] for k in range(t.size)])
    los_rate = np.linalg.norm(np.gradient(los_ned, t, axis=0), axis=1)
    steady = phase == "spiral: spiral"
    steady &= t > t[steady][0] + 5.0          # past the roll-in transient
    assert steady.sum() > 500
    ratio = np.linalg.norm(delta[steady], axis=1) / (los_rate[steady] * lag)
    print(f"\n|Delta| / (|omega_LOS| x {lag * 1e3:.0f} ms) over A's spiral: median {np.median(ratio):.2f}, "
          f"5-95 % {np.percentile(ratio, 5):.2f}-{np.percentile(ratio, 95):.2f}")
    assert 0.8 < np.median(ratio) < 1.3
