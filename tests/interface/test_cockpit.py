"""Cockpit drives: instruments, attitude indicator round trip, buffet command limits, g-suit schedule.

Truths: calibrated airspeed equals true airspeed at sea level and agrees with JSBSim's own
calibrated airspeed (an independent implementation); the attitude indicator's angles rebuild the
attitude (round trip) and stay continuous through the vertical of a loop; the buffet command's
bounds and spectrum against the paper's +-1 g / 20 Hz; the g-suit schedule against the NAVEDTRA
14020 numbers (1.5 g onset, 1.5 psi/g, 10 psi). Each drive's kernel (the one the frame kernel
and its class both call) against a readable second version in tests/oracles/cockpit_oracles.py
(the gamma-form pitot relations and a root finder, scipy's filter design and sosfilt, the
table lookup, the valve's three pieces), and the frame record against the classes bit for bit.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_euler321, dcm_from_quat, quat_from_euler321
from dualdome.interface.cockpit import (
    COCKPIT,
    AttitudeIndicator,
    BuffetModel,
    CockpitDrives,
    GMeter,
    GSuitValve,
    airspeed_indicator_nb,
    buffet_sample_nb,
    buffet_severity_nb,
    calibrated_airspeed_nb,
    flight_instruments,
    g_meter_nb,
    gsuit_pressure_nb,
    heading_indicator_nb,
    impact_pressure_nb,
)
from dualdome.units import DEG, FOOT, G0, KNOT, PSI
from dualdome.vehicle.earth import A0, P0, atmosphere_nb
from dualdome.vehicle.prescribed import LaggedConstantRates, PrescribedVehicle

# The readable second versions (tests/oracles/cockpit_oracles.py).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "oracles"))
import cockpit_oracles as oracle  # noqa: E402


def test_calibrated_airspeed_is_true_airspeed_at_sea_level():
    for mach in (0.1, 0.5, 0.9, 1.0, 1.5, 2.0):
        assert calibrated_airspeed_nb(mach, 0.0) == pytest.approx(mach * A0, rel=1e-9)


def test_impact_pressure_is_continuous_at_mach_1():
    p = 30000.0
    assert impact_pressure_nb(1.0 - 1e-9, p) == pytest.approx(impact_pressure_nb(1.0 + 1e-9, p), rel=1e-7)


@pytest.mark.parametrize("mach", [0.6, 0.95, 1.3])
def test_calibrated_airspeed_agrees_with_jsbsim(mach):
    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    v = JSBSimVehicle("f16")
    s = v.initialize(altitude=25000 * FOOT, mach=mach, trim=False)
    jsbsim_cas = v._fdm["velocities/vc-fps"] * FOOT
    assert flight_instruments(s).calibrated_airspeed == pytest.approx(jsbsim_cas, rel=2e-3)


def test_instrument_readings():
    v = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)))
    s = v.initialize(altitude=7620.0, mach=1.0, heading=-0.5)
    inst = flight_instruments(s)
    assert inst.heading == pytest.approx(2 * math.pi - 0.5)
    assert inst.mach == pytest.approx(1.0) and inst.altitude == 7620.0 and inst.load_factor == pytest.approx(1.0)
    # Mach 1 at 25,000 ft standard day: 432 kt calibrated (isentropic-pitot tables).
    assert inst.calibrated_airspeed / KNOT == pytest.approx(432.0, abs=1.0)


def test_attitude_indicator_round_trip_on_random_attitudes():
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = rng.uniform([-math.pi, -math.pi / 2, -math.pi], [math.pi, math.pi / 2, math.pi])
        q = quat_from_euler321(*e)
        adi = AttitudeIndicator()
        angles = adi.update(q)
        np.testing.assert_allclose(dcm_from_euler321(*angles), dcm_from_quat(q), atol=1e-12)


def run_indicator(rates, seconds=15.0, dt=1 / 100):
    v = PrescribedVehicle(LaggedConstantRates(rates, lag=0.0), dt=dt)
    s = v.initialize(altitude=7000.0, speed=250.0)
    adi = AttitudeIndicator()
    history = [adi.update(s.quat_body_from_ned)]
    for _ in range(int(round(seconds / dt))):
        s = v.step()
        history.append(adi.update(s.quat_body_from_ned))
        np.testing.assert_allclose(dcm_from_euler321(*history[-1]), dcm_from_quat(s.quat_body_from_ned),
                                   atol=1e-9)
    history = np.array(history)
    return history, np.max(np.abs(np.diff(history, axis=0)), axis=0)


def test_attitude_indicator_takes_the_pitch_gimbal_over_the_top_of_a_loop():
    # Two full loops at 0.8 rad/s: the pitch gimbal turns through 4 pi, roll and azimuth stay put
    # (the principal Euler solution would flip both by 180 deg at each vertical).
    history, jumps = run_indicator((0.0, 0.8, 0.0))
    assert history[-1, 1] - history[0, 1] == pytest.approx(0.8 * 15.0, abs=1e-6)
    assert jumps[1] == pytest.approx(0.008, abs=1e-6)
    assert jumps[0] < 1e-9 and jumps[2] < 1e-9


def test_attitude_indicator_stays_continuous_through_a_rolling_loop():
    # A slow roll makes the loop pass beside the vertical: roll and azimuth must then swing
    # quickly (the gimbal-lock of any roll-pitch-azimuth set), but without a jump.
    history, jumps = run_indicator((0.05, 0.8, 0.02))
    assert jumps[1] < 0.01
    assert np.max(jumps) < 0.3
    assert np.ptp(history[:, 0]) > math.pi          # the roll gimbal did swing round


def test_attitude_indicator_exactly_vertical():
    adi = AttitudeIndicator()
    adi.update(quat_from_euler321(0.3, 1.5, 0.2))
    vertical = quat_from_euler321(0.0, math.pi / 2, 0.2 - 0.3)
    angles = adi.update(vertical)
    np.testing.assert_allclose(dcm_from_euler321(*angles), dcm_from_quat(vertical), atol=1e-9)
    assert angles[0] == pytest.approx(0.3)     # roll gimbal held


def test_attitude_indicator_rejects_bad_quaternion():
    with pytest.raises(DualdomeInputError, match="^quat_body_from_ned:"):
        AttitudeIndicator().update([1.0, float("nan"), 0.0, 0.0])


def test_buffet_severity_follows_the_onset_boundary():
    b = BuffetModel(1 / 120)
    # At Mach 0.92 the table's onset is 6.5 deg, heavy buffet 8 deg later.
    assert b.boundary.severity(6.4 * DEG, 0.92) == 0.0
    assert b.boundary.severity(10.5 * DEG, 0.92) == pytest.approx(0.5)
    assert b.boundary.severity(-10.5 * DEG, 0.92) == pytest.approx(0.5)
    assert b.boundary.severity(30 * DEG, 0.92) == 1.0
    # The transonic dip: the same angle buffets at Mach 0.9 but not at Mach 0.4.
    assert b.boundary.severity(9.0 * DEG, 0.9) > 0.0 and b.boundary.severity(9.0 * DEG, 0.4) == 0.0


def buffet_series(severity_alpha, dt=1 / 240, seconds=60.0, seed=1):
    b = BuffetModel(dt, seed=seed)
    return np.array([b.step(severity_alpha, 0.92) for _ in range(int(seconds / dt))])


def test_buffet_command_stays_within_1_g_and_20_hz():
    dt = 1 / 240
    a = buffet_series(40 * DEG, dt)            # full severity
    assert np.max(np.abs(a)) <= G0 + 1e-12
    assert np.std(a) == pytest.approx(G0 / 4.0, rel=0.1)     # RMS = 1 g / peak factor 4
    spectrum = np.abs(np.fft.rfft(a - a.mean())) ** 2
    freq = np.fft.rfftfreq(a.size, dt)
    assert np.sum(spectrum[freq > 20.0]) / np.sum(spectrum) < 0.04
    assert np.sum(spectrum[freq > 25.0]) / np.sum(spectrum) < 0.01
    band = spectrum[(freq > 1.0)]
    assert 8.0 < freq[freq > 1.0][np.argmax(np.convolve(band, np.ones(200), "same"))] < 16.0


def test_buffet_scales_with_severity_and_is_zero_below_onset():
    quiet = buffet_series(3 * DEG, seconds=5.0)
    np.testing.assert_array_equal(quiet, 0.0)
    half = buffet_series(10.5 * DEG, seconds=20.0)
    full = buffet_series(40 * DEG, seconds=20.0)
    assert np.std(half) / np.std(full) == pytest.approx(0.5, rel=0.05)   # same seed: same noise
    np.testing.assert_array_equal(buffet_series(40 * DEG, seconds=1.0), buffet_series(40 * DEG, seconds=1.0))


def test_buffet_refuses_a_frame_too_slow_for_20_hz():
    with pytest.raises(DualdomeInputError, match="^dt:"):
        BuffetModel(1 / 30)


def test_gsuit_schedule_is_the_standard_valves():
    valve = GSuitValve.from_toml()
    assert valve.pressure(1.0) == 0.0
    assert valve.pressure(-2.0) == 0.0
    assert valve.pressure(1.5) == 0.0
    assert valve.pressure(4.0) == pytest.approx(1.5 * 2.5 * PSI)          # 3.75 psi
    assert valve.pressure(7.0) == pytest.approx(1.5 * 5.5 * PSI)
    assert valve.pressure(9.0) == pytest.approx(10.0 * PSI)               # relief at 10 psi
    with pytest.raises(DualdomeInputError, match="^load_factor_normal:"):
        valve.pressure(float("nan"))


def test_cockpit_drives_one_station_through_a_pull():
    v = PrescribedVehicle(LaggedConstantRates((0.0, 0.12, 0.0), lag=0.5), dt=1 / 120, angle_of_attack=12 * DEG)
    drives = CockpitDrives(dt=v.dt, seed=2)
    s = v.initialize(altitude=7620.0, mach=0.9)
    out = [drives.step(s)] + [drives.step(v.step()) for _ in range(240)]
    last = out[-1]
    expected_n = 1.0 + v.state().true_airspeed * 0.12 * math.cos(12 * DEG) / G0
    assert last.g_meter_max >= expected_n - 0.3 and last.g_meter_min <= 1.0 + 1e-9
    assert last.gsuit_pressure == pytest.approx(GSuitValve.from_toml().pressure(v.state().load_factor_normal))
    assert last.buffet_severity > 0.5 and max(abs(c.buffet_accel) for c in out) > 0.0
    assert all(abs(c.buffet_accel) <= G0 for c in out)
    np.testing.assert_allclose(dcm_from_euler321(*last.attitude_indicator), v.state().dcm_body_from_ned, atol=1e-9)


# ----------------------------------------------------------------------------
# Each kernel against its readable second version (tests/oracles/cockpit_oracles.py)
# ----------------------------------------------------------------------------


@pytest.mark.parametrize("mach", [0.0, 0.3, 0.8, 0.999, 1.0, 1.2, 2.0, 3.5])
def test_impact_pressure_is_the_pitot_relations(mach):
    # Above Mach 1 the kernel's Rayleigh constant 166.92158 is rounded to 8 digits: 1e-8.
    rel = 1e-12 if mach <= 1.0 else 1e-8
    assert impact_pressure_nb(mach, 40000.0) == pytest.approx(oracle.impact_pressure(mach, 40000.0), rel=rel,
                                                              abs=1e-9)


@pytest.mark.parametrize("altitude", [-3000.0, 0.0, 3000.0, 11000.0, 20000.0, 40000.0])
@pytest.mark.parametrize("mach", [0.2, 0.9, 1.4, 2.5])
def test_airspeed_indicator_inverts_the_pitot_relation(mach, altitude):
    # The kernel: closed form or bisection; the oracle: a root finder on the gamma-form relations.
    static = atmosphere_nb(min(max(altitude, -1000.0), 32000.0))[1]
    expected = oracle.calibrated_airspeed(mach, static, P0, A0)
    # 1e-8: the kernel's rounded Rayleigh constant (above).
    assert airspeed_indicator_nb(mach, altitude) == pytest.approx(expected, rel=1e-8)


def test_heading_indicator_is_the_yaw_of_the_quaternion():
    rng = np.random.default_rng(5)
    for _ in range(300):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        got, expected = heading_indicator_nb(q), oracle.heading(q)
        assert 0.0 <= got < 2 * math.pi
        # Compared on the circle (a heading next to 0 may come out next to 2 pi).
        assert abs(math.remainder(got - expected, 2 * math.pi)) < 1e-12


def test_flight_instruments_read_through_the_kernels():
    v = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)))
    s = v.initialize(altitude=9000.0, mach=0.85, heading=2.0)
    inst = flight_instruments(s)
    assert inst.heading == pytest.approx(oracle.heading(s.quat_body_from_ned), abs=1e-12)
    expected_cas = oracle.calibrated_airspeed(0.85, atmosphere_nb(9000.0)[1], P0, A0)
    assert inst.calibrated_airspeed == pytest.approx(expected_cas, rel=1e-10)


def test_g_meter_keeps_the_running_extremes():
    loads = np.array([1.0, 2.5, 4.0, 3.0, -0.5, 0.2, 6.1, 1.0])
    expected = oracle.g_meter(loads)
    meter, out = GMeter(), np.empty(3)
    g_min = g_max = 1.0
    for n, row in zip(loads, expected):
        assert meter.update(n) == row[0]
        assert (meter.reading, meter.minimum, meter.maximum) == tuple(row)
        g_meter_nb(n, g_min, g_max, out)
        np.testing.assert_array_equal(out, row)
        g_min, g_max = out[1], out[2]
    meter.reset()
    assert meter.minimum == meter.maximum == 1.0


def test_buffet_severity_kernel_is_the_table_lookup():
    b = BuffetModel(1 / 120).boundary
    rng = np.random.default_rng(8)
    for alpha, mach in zip(rng.uniform(-25 * DEG, 25 * DEG, 400), rng.uniform(0.0, 2.5, 400)):
        expected = oracle.buffet_severity(alpha, mach, b.mach, b.onset_alpha, b.heavy_delta)
        assert buffet_severity_nb(alpha, mach, b.mach, b.onset_alpha, b.heavy_delta) == pytest.approx(
            expected, abs=1e-12)
        assert b.severity(alpha, mach) == pytest.approx(expected, abs=1e-12)


def test_buffet_filter_is_scipys_design():
    from dualdome.data_files import buffet_file

    dt = 1 / 240
    model = BuffetModel(dt)
    damping = float(buffet_file().model_dump()["spectrum"]["damping_ratio"])
    sos = oracle.buffet_sos(model.centre_frequency, damping, model.max_frequency, dt)
    np.testing.assert_allclose(np.hstack([model.filter_b, model.filter_a]), sos, rtol=1e-10, atol=1e-13)


@pytest.mark.parametrize("severity", [0.0, 0.35, 1.0])
def test_buffet_sample_kernel_is_scipys_filter(severity):
    dt = 1 / 240
    model = BuffetModel(dt)
    noise = np.random.default_rng(4).standard_normal(4000) * 1.5    # large enough to clip at full severity
    z = np.zeros_like(model.filter_state)
    got = np.array([buffet_sample_nb(x, severity, model.max_accel, model.peak_factor, model.filter_gain,
                                     model.filter_b, model.filter_a, z) for x in noise])
    sos = np.hstack([model.filter_b, model.filter_a])
    expected = oracle.buffet_commands(noise, severity, model.max_accel, model.peak_factor, sos)
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * G0)


def test_gsuit_kernel_is_the_valves_three_pieces():
    valve = GSuitValve.from_toml()
    for n in np.linspace(-3.0, 12.0, 301):
        expected = oracle.gsuit_pressure(n, valve.onset_g, valve.slope_pa_per_g, valve.max_pa)
        assert gsuit_pressure_nb(n, valve.onset_g, valve.slope_pa_per_g, valve.max_pa) == pytest.approx(
            expected, rel=1e-14, abs=1e-9)
        assert valve.pressure(n) == pytest.approx(expected, rel=1e-14, abs=1e-9)


def test_the_frame_kernel_and_the_classes_give_the_same_frame():
    # One implementation per drive: the frame record (CockpitDrives, the run's path) and the
    # classes stepped on their own agree bit for bit.
    v = PrescribedVehicle(LaggedConstantRates((0.1, 0.3, 0.05), lag=0.3), dt=1 / 120, angle_of_attack=11 * DEG)
    drives = CockpitDrives(dt=v.dt, seed=6)
    buffet, valve, adi, meter = BuffetModel(v.dt, seed=6), GSuitValve.from_toml(), AttitudeIndicator(), GMeter()
    s = v.initialize(altitude=6000.0, mach=0.88)
    for _ in range(200):
        rec = drives.step_array(s)[0]
        inst = flight_instruments(s)
        assert rec["calibrated_airspeed"] == inst.calibrated_airspeed and rec["heading"] == inst.heading
        np.testing.assert_array_equal(rec["attitude_indicator"], adi.update(s.quat_body_from_ned))
        meter.update(s.load_factor_normal)
        np.testing.assert_array_equal(rec["g_meter"], [meter.reading, meter.minimum, meter.maximum])
        accel = buffet.step(s.angle_of_attack, s.mach)
        np.testing.assert_array_equal(rec["buffet"], [buffet.severity, accel])
        assert rec["gsuit_pressure"] == valve.pressure(s.load_factor_normal)
        assert rec["status"] == 0.0
        s = v.step()
    assert COCKPIT.words == drives.step_words(s).size
