"""The console's system test: its figures against independent truths, the default twin passes, faults fail.

Independent truths: the closed-form step response of the second order ``wn^2 / (s^2 + 2 zeta wn s +
wn^2)`` (e.g. Ogata, Modern Control Engineering, Sec. 5-3): overshoot ``exp(-pi zeta / sqrt(1 - zeta^2))``
(4.60 % at zeta 0.7), rise time 10-90 % from the closed form solved by root finding, gain and phase at
``w`` from ``|H(jw)|`` and ``atan2(-2 zeta wn w, wn^2 - w^2)``. The twin's ideal servo is exact for any
step and the sweep's command ramps at its rate within a 5 ms step, so its figures meet the formulas to
sampling accuracy: rise time 1 %, overshoot 0.05 points, phase 0.3 deg, gain 0.05 dB (the ramp's
second-order error at 4 Hz is (w dt)^2 / 6 = 0.3 %). The coupled design of the pitch gimbal (theta) at
zero angles decouples from the others (its mass-matrix row is diagonal there), so its transfer function
must equal the single-axis design's.
"""

import dataclasses
import json
import math
import os

import numpy as np
import pytest
from scipy import optimize, signal

from dualdome.errors import DualdomeInputError
from dualdome.hardware import system_test as st
from dualdome.hardware.servo import REFERENCE_WN, REFERENCE_ZETA, closed_loop_transfer_function
from dualdome.hardware.ses_gimbals import SesGimbalParams


@pytest.fixture(scope="module")
def params():
    return SesGimbalParams.design()


@pytest.fixture(scope="module")
def design(params):
    return st.TwinConfig(params, frame_dt=0.02, substeps=4)


@pytest.fixture(scope="module")
def default_result(design):
    return st.system_test(design, station="A")


def _record(result, name):
    return next(d for d in result.drives if d["drive"] == name)


def _failed(result):
    return {(c["metric"], c["test"]) for d in result.drives for c in d["checks"] if not c["passed"]}


def _analytic_step(t, wn=REFERENCE_WN, zeta=REFERENCE_ZETA):
    wd = wn * math.sqrt(1 - zeta ** 2)
    return 1 - math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * math.sin(wd * t))


def test_ideal_drive_meets_the_closed_form_second_order(default_result):
    wn, zeta = REFERENCE_WN, REFERENCE_ZETA
    t10 = optimize.brentq(lambda t: _analytic_step(t) - 0.1, 1e-6, 0.1)
    t90 = optimize.brentq(lambda t: _analytic_step(t) - 0.9, t10, 0.2)
    overshoot_pct = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert overshoot_pct == pytest.approx(4.60, abs=0.01)
    for name in st.LAMP + st.MIRROR:
        rec = _record(default_result, name)
        tests = rec["single_axis"]
        assert rec["status"] == "tested" and rec["passed"]
        assert tests["step"]["rise_time_s"] == pytest.approx(t90 - t10, rel=0.01)
        assert tests["step"]["overshoot_pct"] == pytest.approx(overshoot_pct, abs=0.05)
        assert tests["design_step"]["overshoot_pct"] == pytest.approx(overshoot_pct, abs=0.05)
        for f, gain_db, phase in zip(tests["sweep"]["freqs_hz"], tests["sweep"]["gain_db"],
                                     tests["sweep"]["phase_deg"]):
            w = 2 * math.pi * f
            assert phase == pytest.approx(math.degrees(math.atan2(-2 * zeta * wn * w, wn ** 2 - w ** 2)), abs=0.3)
            assert gain_db == pytest.approx(20 * math.log10(wn ** 2 / math.hypot(wn ** 2 - w ** 2, 2 * zeta * wn * w)),
                                            abs=0.05)


def test_default_twin_passes_every_check(default_result):
    assert default_result.passed is True and default_result.failures() == []
    assert [d["drive"] for d in default_result.drives] == list(st.DRIVES)
    for name in st.GIMBALS:
        rec = _record(default_result, name)
        tests = {c["test"] for c in rec["checks"]}
        assert {"single axis step", "large step", "coupled step", "coupled sweep 4 Hz"} <= tests
        assert rec["large_step"]["step"]["slew_samples"] > 0       # the large step does reach the limit
        assert rec["single_axis"]["limit_samples"] == 0            # the linear tests do not
    for name in st.NOT_MODELLED:
        rec = _record(default_result, name)
        assert rec["status"] == "not modelled" and rec["passed"] is None
        assert rec["note"].startswith("not modelled: commanded = actual")


def test_table_has_one_line_per_drive_and_the_verdict(default_result):
    lines = default_result.table().splitlines()
    for name in st.DRIVES:
        assert sum(line.split()[0] == name for line in lines if line.strip()) == 1
    assert lines[-1].startswith("station A: PASS")
    assert "4 Hz dB/deg" in lines[1]


def _with_drive(params, axis, **changes):
    drives = list(params.drives)
    drives[axis] = dataclasses.replace(drives[axis], **changes)
    return dataclasses.replace(params, drives=tuple(drives))


def test_halved_stall_torque_fails_the_torque_capability(params, design):
    faulty = _with_drive(params, 0, stall_torque=0.5 * params.drives[0].stall_torque)
    result = st.system_test(dataclasses.replace(design, ses_params=faulty), design=design, drives=["alpha"],
                            coupled=False)
    assert result.passed is False
    assert ("peak_torque_fraction", "large step") in _failed(result)
    peak = _record(result, "alpha")["large_step"]["step"]["peak_torque_fraction"]
    assert peak <= 0.5 + 1e-9                # it cannot exceed the halved stall torque


def test_fourfold_torque_lag_fails_overshoot_and_phase(params, design):
    faulty = _with_drive(params, 2, torque_lag=4 * params.drives[2].torque_lag)
    result = st.system_test(dataclasses.replace(design, ses_params=faulty), design=design, drives=["theta"],
                            coupled=False)
    failed = _failed(result)
    assert ("overshoot_pct", "single axis step") in failed
    assert ("gain_db", "single axis sweep 4 Hz") in failed
    rec = _record(result, "theta")
    assert rec["single_axis"]["step"]["overshoot_pct"] > rec["single_axis"]["design_step"]["overshoot_pct"] + 3


def test_mis_set_natural_frequency_fails_rise_time_and_phase(params, design):
    # The psi servo tuned to 20 rad/s where the design says 25: slower, more phase lag.
    slow_gains = SesGimbalParams.design(wn=20.0).gains
    faulty = dataclasses.replace(params, gains=params.gains[:3] + (slow_gains[3],))
    result = st.system_test(dataclasses.replace(design, ses_params=faulty), design=design, drives=["psi"],
                            coupled=True)
    failed = _failed(result)
    assert {("rise_time_s", "single axis step"), ("phase_deg", "single axis sweep 2 Hz"),
            ("rise_time_s", "coupled step")} <= failed
    # The lamp servo at 20 rad/s: the closed form gives its rise time 25 % longer than the design's.
    result = st.system_test(dataclasses.replace(design, ideal_wn=20.0), design=design, drives=["lamp_x"])
    assert ("rise_time_s", "ideal servo step") in _failed(result)
    rec = _record(result, "lamp_x")["single_axis"]
    assert rec["step"]["rise_time_s"] / rec["design_step"]["rise_time_s"] == pytest.approx(25 / 20, rel=0.01)


def test_coupled_design_of_the_decoupled_axis_is_the_single_axis_design(params):
    (num_p, den), num_r = st.coupled_transfer_functions(params, 2)
    num = np.polyadd(num_p, np.polymul([1.0, 0.0], num_r))
    w = 2 * np.pi * np.array([0.5, 1.0, 2.0, 4.0, 8.0])
    _, h_coupled = signal.freqresp((num, den), w)
    _, h_single = signal.freqresp(closed_loop_transfer_function(params.drives[2], params.gains[2]), w)
    np.testing.assert_allclose(h_coupled, h_single, rtol=1e-6)


def test_perfect_servos_test_nothing(design):
    result = st.system_test(dataclasses.replace(design, servos="perfect"))
    assert result.passed is None
    assert all(d["status"] == "not modelled" and "perfect" in d["note"] for d in result.drives)
    assert "NOT TESTED" in result.table()


def test_json_round_trip(default_result, tmp_path):
    path = default_result.save(tmp_path / "systest.json")
    back = st.load_results(path)
    assert len(back) == 1 and back[0].to_dict() == default_result.to_dict()
    json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert back[0].config["tolerances"]["phase_deg"]["value"] == 5.0


def test_save_is_atomic(default_result, tmp_path, monkeypatch):
    path = tmp_path / "systest.json"
    path.write_text("the earlier result")

    def fail(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(DualdomeInputError, match="out"):
        default_result.save(path)
    assert path.read_text() == "the earlier result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["systest.json"]


def test_an_unstable_twin_fails_and_still_saves_strict_json(params, design, tmp_path):
    faulty = _with_drive(params, 3, torque_lag=20 * params.drives[3].torque_lag)
    result = st.system_test(dataclasses.replace(design, ses_params=faulty), design=design, drives=["psi"],
                            coupled=False)
    assert result.passed is False
    st.load_results(result.save(tmp_path / "r.json"))


@pytest.mark.parametrize("kwargs, field", [
    ({"drives": ["rudder"]}, "drives"),
    ({"drives": []}, "drives"),
    ({"freqs_hz": [0.0]}, "freqs_hz"),
    ({"freqs_hz": ["x"]}, "freqs_hz"),
])
def test_bad_arguments_name_the_field(design, kwargs, field):
    with pytest.raises(DualdomeInputError, match=field):
        st.system_test(design, **kwargs)


def test_bad_twin_and_bad_file_name_the_problem(params, tmp_path):
    with pytest.raises(DualdomeInputError, match="substeps"):
        st.TwinConfig(params, frame_dt=0.02, substeps=0)
    with pytest.raises(DualdomeInputError, match="servos"):
        st.TwinConfig(params, frame_dt=0.02, servos="ideal")
    with pytest.raises(DualdomeInputError, match="dt"):
        st.system_test(st.TwinConfig(params, frame_dt=0.1, substeps=1), drives=["alpha"])
    other = tmp_path / "other.json"
    other.write_text('{"a": 1}')
    with pytest.raises(DualdomeInputError, match="not a dualdome-systest"):
        st.load_results(other)


def test_frequencies_are_configurable(design):
    result = st.system_test(design, drives=["mirror_elevation"], freqs_hz=[0.5, 6.0])
    rec = _record(result, "mirror_elevation")["single_axis"]
    assert rec["sweep"]["freqs_hz"] == [0.5, 6.0] and result.passed
    w = 2 * math.pi * 6.0
    wn, zeta = REFERENCE_WN, REFERENCE_ZETA
    # Above wn the closed form's atan2 is in (-180, -90) deg, as the unwrapped design phase.
    assert rec["design_sweep"]["phase_deg"][1] == pytest.approx(
        math.degrees(math.atan2(-2 * zeta * wn * w, wn ** 2 - w ** 2)), abs=1e-6)
    assert rec["sweep"]["phase_deg"][1] == pytest.approx(rec["design_sweep"]["phase_deg"][1], abs=0.5)
