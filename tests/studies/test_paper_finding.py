"""The paper's finding (Sec. 8.4, Figs. 11-12): Eq. (4) is "a very definite improvement" over Eq. (3).

Asserted on the twin itself: in every maneuver input in which the fourth gimbal moves (loop
and split S flown at 4 g and at 8 g, and the 4 g loop, split S and spiral with p, q, r x 2
replayed as prescribed motion; the shipped spirals never move it, tests/studies/
test_spiral_cone.py), Eq. (4)'s peak and RMS projection error are below Eq. (3)'s, at two
gains and two frame rates. The error is the paper's Delta X, Y, Z, the component differences
B - V0, compared on the same samples: those where either law moves the fourth gimbal. Each
run stops about a second after the first period of fourth-gimbal motion ends (the shortest
run that shows it).

Measured (this code; ``pytest -s`` prints each): in these short runs Eq. (3) / Eq. (4) is 2.8-136
in peak and 1.8-29 in RMS (smallest: split_s_4g_x2, K = 5 rad/s, 100 Hz); over the full profiles,
K = 2.5-40 rad/s at 50 and 100 Hz, 4.8-230 in peak and 2.0-84 in RMS. Asserted: peak factor > 2,
RMS factor > 1.3, below the smallest measured.
"""

import pytest

from dualdome.studies.maneuver_errors import compare_laws, error_statistics, fly, scenario_for

# Case -> run length, s: about 1 s past the end of Eq. (4)'s first fourth-gimbal motion period
# (loop and split S at 4 g: 4-5 s into it, which starts at 7.4-7.9 s).
RUNS = {"loop_4g": 12.0, "split_s_4g": 12.0, "loop_8g": 11.0, "split_s_8g": 11.0,
        "loop_4g_x2": 12.0, "split_s_4g_x2": 11.0, "spiral_4g_x2": 10.0}
GAINS = (5.0, 20.0)                        # rad/s, both laws
FRAME_RATES = ((50.0, 8), (100.0, 4))      # Hz, hardware substeps (2.5 ms steps either way)
PEAK_FACTOR = 2.0
RMS_FACTOR = 1.3


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("finding")
    out = {}
    for (rate, substeps) in FRAME_RATES:
        for gain in GAINS:
            for case, duration in RUNS.items():
                stats = {}
                for law in ("eq3", "eq4"):
                    log = tmp / f"{case}_{law}_{gain:g}_{rate:g}.h5"
                    fly(scenario_for(case, law, gain, duration=duration, frame_rate_hz=rate, substeps=substeps,
                                     work_dir=tmp), log)
                    stats[law] = error_statistics(log)
                common = compare_laws(stats)
                out[(case, gain, rate)] = (common, stats)
    return out


def test_eq4_beats_eq3_wherever_the_fourth_gimbal_moves(results):
    worst_peak, worst_rms = float("inf"), float("inf")
    for (case, gain, rate), (common, stats) in results.items():
        # every one of these inputs moves the fourth gimbal (so the comparison is not empty)
        assert common["moved"] and common["motion_s"] > 1.0, (case, gain, rate)
        e3, e4 = stats["eq3"], stats["eq4"]
        peak, rms = e3["peak_deg"] / e4["peak_deg"], e3["rms_deg"] / e4["rms_deg"]
        print(f"\n{case:14s} K = {gain:4g} rad/s {rate:5g} Hz: peak {e3['peak_deg']:.3f} vs {e4['peak_deg']:.3f} deg "
              f"(x{peak:.1f}), RMS {e3['rms_deg']:.3f} vs {e4['rms_deg']:.3f} deg (x{rms:.1f})", end="")
        assert e4["peak_deg"] * PEAK_FACTOR < e3["peak_deg"], (case, gain, rate)
        assert e4["rms_deg"] * RMS_FACTOR < e3["rms_deg"], (case, gain, rate)
        worst_peak, worst_rms = min(worst_peak, peak), min(worst_rms, rms)
    print(f"\nsmallest factor Eq. (3) / Eq. (4): peak {worst_peak:.2f}, RMS {worst_rms:.2f}")


def test_the_comparison_uses_the_papers_component_differences(results):
    # The statistics are of B - V0, not of the rotation vector: for unit rays the length of
    # B - V0 is exactly the chord 2 sin(angle / 2) of the rotation's angle.
    import numpy as np

    common, stats = results[("split_s_4g", GAINS[0], FRAME_RATES[0][0])]
    for law in ("eq3", "eq4"):
        chord = np.radians(np.linalg.norm(stats[law]["delta_deg"], axis=1))
        angle = np.radians(np.linalg.norm(stats[law]["rotation_deg"], axis=1))
        np.testing.assert_allclose(chord, 2.0 * np.sin(0.5 * angle), rtol=1e-9, atol=1e-15)
        assert angle.max() > np.radians(0.05)           # the run has errors to compare
