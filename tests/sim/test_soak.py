"""Soak: long runs stay sound. Both aircraft spin at Table 1's largest body rates (p, q, r =
8, 3, 3 rad/s) for the soak's length: no non-finite value (a NaN would stop the run), the
attitude quaternions keep their norm to 1e-12, memory stays flat in the run length, and the
per-tenth peaks of Delta stay flat (nothing drifts or accumulates).

CI flies a reduced soak (360 s against 36 s for the memory comparison); set
``DUALDOME_SOAK_S=3600`` for the hour the issue asks for (about 100 s of wall time per
simulated 1,000 s here).
"""

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from dualdome.sim.recorder import open_log

SOAK_S = float(os.environ.get("DUALDOME_SOAK_S", "360"))

# The spin axis (8, 3, 3)/|.| in body axes is horizontal when the aircraft starts pitched up by
# atan(3 / 8) (wings level): then both aircraft circle about a horizontal axis, side by side at
# 3,000 ft, and stay at their altitude for the whole soak instead of climbing or diving along it.
PITCH_DEG = math.degrees(math.atan2(3.0, 8.0))

SCENARIO = f"""
title = "soak: both aircraft at Table 1's largest body rates"
mode = "cooperative"
duration_s = {{duration}}
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [8.0, 3.0, 3.0]
onset_lag_s = 1.0
initial = {{{{altitude_ft = 20000.0, mach = 0.8, pitch_deg = {PITCH_DEG!r}}}}}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [8.0, 3.0, 3.0]
onset_lag_s = 1.0
initial = {{{{altitude_ft = 20000.0, mach = 0.8, pitch_deg = {PITCH_DEG!r}, east_ft = 3000.0}}}}
[outputs]
report = false
tacview = false
"""

DRIVER = textwrap.dedent("""
    import json, resource, sys
    from pathlib import Path
    from dualdome.job import run_scenario
    from dualdome.sim.scenario import parse_scenario
    run_scenario(parse_scenario(Path(sys.argv[1]).read_text()), Path(sys.argv[2]))
    print(json.dumps({"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
""")


def _fly(tmp_path, duration):
    path = tmp_path / f"soak{duration:g}.toml"
    path.write_text(SCENARIO.format(duration=duration))
    out = tmp_path / f"run{duration:g}"
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(path), str(out)], capture_output=True, text=True,
                          timeout=max(600.0, 0.2 * duration + 120))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "log.h5", json.loads(proc.stdout.strip().splitlines()[-1])["maxrss_kb"] / 1024.0


@pytest.fixture(scope="module")
def soak(tmp_path_factory):
    folder = tmp_path_factory.mktemp("soak")
    short_log, short_rss = _fly(folder, SOAK_S / 10.0)
    log, rss = _fly(folder, SOAK_S)
    return log, rss, short_rss


def test_soak_completes_with_unit_quaternions(soak):
    log, _, _ = soak
    with open_log(log) as f:
        assert f["status"][0] == 1                       # complete: no NaN stopped it
        assert f["time"].shape[0] == int(round(SOAK_S * 50)) + 1
        for v in ("A", "B"):
            q = f[f"{v}/vehicle/quat_body_from_ned"][:]
            assert np.all(np.isfinite(q))
            assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) < 1e-12
            alt = f[f"{v}/vehicle/altitude"][:]
            assert np.ptp(alt) < 2000.0                  # it circled in place, as designed


def test_soak_memory_is_flat(soak):
    _, rss, short_rss = soak
    assert rss <= 1.10 * short_rss, (short_rss, rss)


def test_soak_delta_peaks_are_flat_per_tenth(soak):
    log, _, _ = soak
    with open_log(log) as f:
        n = f["time"].shape[0]
        for s in ("A", "B"):
            d = np.linalg.norm(f[f"{s}/display/delta_rotation"][:], axis=1)
            assert np.all(np.isfinite(d))
            tenths = np.array([d[i * n // 10:(i + 1) * n // 10].max() for i in range(10)])
            # The motion is periodic (a constant spin): every tenth after the onset peaks alike.
            assert tenths[1:].max() <= 1.05 * tenths[1:].min(), tenths


# ----------------------------------------------------------------- the default scenario, long

DEFAULT_SOAK_S = float(os.environ.get("DUALDOME_DEFAULT_SOAK_S", "480"))

DEFAULT_DRIVER = textwrap.dedent("""
    import json, resource, sys
    from pathlib import Path
    from dualdome.job import run_scenario
    from dualdome.sim.scenario import default_scenario_text, parse_scenario
    seconds, out = float(sys.argv[1]), Path(sys.argv[2])
    text = default_scenario_text().replace("duration_s = 150.0", f"duration_s = {seconds!r}")
    text = text.replace('on_ground_impact = "stop"', 'on_ground_impact = "continue"')
    summary = run_scenario(parse_scenario(text), out)
    print(json.dumps({"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
""")


def _fly_default(folder, seconds):
    out = folder / f"default{seconds:g}"
    proc = subprocess.run([sys.executable, "-c", DEFAULT_DRIVER, repr(seconds), str(out)], capture_output=True,
                          text=True, timeout=max(900.0, 0.2 * seconds + 300))
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out / "log.h5", json.loads(proc.stdout.strip().splitlines()[-1])["maxrss_kb"] / 1024.0


@pytest.fixture(scope="module")
def default_soak(tmp_path_factory):
    folder = tmp_path_factory.mktemp("default_soak")
    _, short_rss = _fly_default(folder, DEFAULT_SOAK_S / 10.0)
    log, rss = _fly_default(folder, DEFAULT_SOAK_S)
    return log, rss, short_rss


def test_default_scenario_soak_logs_its_events_and_stays_sound(default_soak):
    # The default F-16s carry the file's 3,000 lb: A runs dry near 320 s, B (still pursuing)
    # hits the ground near 430 s; with on_ground_impact = "continue" the run flies on.
    from dualdome.sim.events import events_from_log
    from dualdome.sim.recorder import open_log

    log, rss, short_rss = default_soak
    with open_log(log) as f:
        assert f["status"][0] == 1
        n = f["time"].shape[0]
        assert n == int(round(DEFAULT_SOAK_S * 50)) + 1
        kinds = {(e.source, e.kind) for e in events_from_log(f)}
        if DEFAULT_SOAK_S >= 450.0:
            assert ("A", "fuel_starvation") in kinds and ("B", "ground_impact") in kinds, kinds
        for v in ("A", "B"):
            q = f[f"{v}/vehicle/quat_body_from_ned"][:]
            assert np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0)) < 1e-12
        for s in ("A", "B"):
            d = np.linalg.norm(f[f"{s}/display/delta_rotation"][:], axis=1)
            assert np.all(np.isfinite(d))
            tenths = np.array([d[i * n // 10:(i + 1) * n // 10].max() for i in range(10)])
            # The flight is not stationary (maneuvers, a dive into the ground, whose impact
            # stops the wreck at once and makes the largest step), so the check is that
            # nothing accumulates: once the aircraft are down, the last tenth's error is below
            # the maneuvering first half's.
            assert np.all(tenths < math.pi) and tenths[-1] <= tenths[:5].max(), tenths
    assert rss <= 1.10 * short_rss, (short_rss, rss)
