"""Prescribed-motion vehicle: attitude against the closed form, rate profiles, load factors.

Truths: rotation about a fixed axis has the closed form q(t) = q0 (x) (cos(a/2), sin(a/2) n) with
a(t) the integral of the rate (for the lag onset, |w|(t - lag (1 - exp(-t/lag)))); a rate
history recorded from one run and replayed reproduces that run; classical steady-turn and
pull-up load factors.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_quat, quat_multiply
from dualdome.vehicle.earth import atmosphere
from dualdome.vehicle.prescribed import (
    TABLE2_RATES,
    LaggedConstantRates,
    PrescribedVehicle,
    RecordedRates,
    save_rate_history,
)
from dualdome.vehicle.state import VehicleState

ALT = 7620.0


def closed_form(q0, axis, angle):
    half = 0.5 * angle
    return quat_multiply(q0, np.array([math.cos(half), *(math.sin(half) * axis)]))


def same_rotation(q, q_ref):
    return min(np.max(np.abs(q - q_ref)), np.max(np.abs(q + q_ref)))


@pytest.mark.parametrize("case", sorted(TABLE2_RATES))
def test_table2_attitude_matches_the_fixed_axis_closed_form_over_60_s(case):
    profile = LaggedConstantRates.table2(case, lag=1.0)
    v = PrescribedVehicle(profile, dt=1 / 120)
    s = v.initialize(altitude=ALT, mach=0.9, heading=0.4, roll=0.2, trim=False, pitch=0.1)
    q0 = s.quat_body_from_ned.copy()
    axis = profile.omega_final / np.linalg.norm(profile.omega_final)
    worst_angle, worst_norm = 0.0, 0.0
    for k in range(1, 60 * 120 + 1):
        s = v.step()
        if k % 600 == 0:
            q_ref = closed_form(q0, axis, profile.rotation_angle(s.t))
            worst_angle = max(worst_angle, same_rotation(s.quat_body_from_ned, q_ref))
        worst_norm = max(worst_norm, abs(np.linalg.norm(s.quat_body_from_ned) - 1.0))
    assert s.t == pytest.approx(60.0, abs=1e-12)
    assert worst_angle < 1e-9
    assert worst_norm < 1e-12
    # 8 rad/s for 59 s: hundreds of turns, so the test spans every attitude.
    assert profile.rotation_angle(60.0) > 100.0


def test_non_fixed_axis_converges_at_fourth_order():
    # Rates that turn in body axes: no closed form, so compare step sizes (Richardson).
    def rates(t):       # a plain callable handing back tuples
        w = (4.0 * math.sin(1.3 * t), 2.0 + math.cos(0.7 * t), 1.0 * t)
        wd = (5.2 * math.cos(1.3 * t), -0.7 * math.sin(0.7 * t), 1.0)
        return w, wd

    def final_q(dt):
        v = PrescribedVehicle(rates, dt=dt)
        v.initialize(altitude=ALT, speed=250.0)
        for _ in range(int(round(3.0 / dt))):
            s = v.step()
        return s.quat_body_from_ned

    q1, q2, q3 = final_q(1 / 60), final_q(1 / 120), final_q(1 / 240)
    e12, e23 = same_rotation(q1, q2), same_rotation(q2, q3)
    assert 12.0 < e12 / e23 < 20.0       # 2^4 = 16 for a fourth-order method


def test_lagged_profile_rates_and_accelerations():
    prof = LaggedConstantRates((8.0, 0.0, 0.0), lag=1.0)
    w, wd = prof(0.0)
    np.testing.assert_array_equal(w, 0.0)
    w, wd = prof(1.0)
    assert w[0] == pytest.approx(8.0 * (1 - math.exp(-1.0)), rel=1e-15)
    eps = 1e-6
    fd = (prof(1.0 + eps)[0] - prof(1.0 - eps)[0]) / (2 * eps)
    np.testing.assert_allclose(wd, fd, rtol=1e-8)
    # The largest onset acceleration, p_dot(0+) = 8 rad/s^2, is inside Table 1's 10 rad/s^2.
    assert prof(1e-12)[1][0] == pytest.approx(8.0)


def test_level_flight_and_steady_pull_load_factors():
    level = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)))
    s = level.initialize(altitude=ALT, speed=300.0)
    assert s.load_factor_normal == pytest.approx(1.0, abs=1e-12)
    for _ in range(120):
        s = level.step()
    # 300 m flown due north along the meridian: the meridian arc from the start latitude,
    # integral of (R_M + h) dlat with WGS-84's R_M = a (1 - e^2) / (1 - e^2 sin^2)^1.5 (NIMA TR8350.2).
    # (8-point Gauss-Legendre: exact to rounding over so short an interval.)
    a, e2 = 6378137.0, 6.69437999014e-3
    x, w = np.polynomial.legendre.leggauss(8)
    lat0, lat1 = level.origin_lat, s.latitude
    p = 0.5 * (lat1 - lat0) * x + 0.5 * (lat1 + lat0)
    arc = 0.5 * (lat1 - lat0) * np.sum(w * (a * (1 - e2) / (1 - e2 * np.sin(p) ** 2) ** 1.5 + ALT))
    # (One unit in the last place of the latitude is 0.7 nm on the ground; 120 steps add them up.)
    assert arc == pytest.approx(300.0, abs=1e-8)
    assert s.longitude == level.origin_lon and s.altitude == ALT
    # The flat scenario mapping keeps it to the mapping's accuracy (distance / Earth radius).
    np.testing.assert_allclose(s.position_ned, [300.0, 0.0, -ALT], atol=300.0 * 300.0 / 6.4e6)
    assert s.rate_of_climb == pytest.approx(0.0, abs=1e-12)
    # Pull-up at the bottom of a loop: n = 1 + V q / g (classical).
    q = 0.1
    pull = PrescribedVehicle(LaggedConstantRates((0.0, q, 0.0), lag=0.0))
    s = pull.initialize(altitude=ALT, speed=300.0)
    assert s.load_factor_normal == pytest.approx(1.0 + 300.0 * q / 9.80665, rel=1e-12)


def test_steady_coordinated_turn_load_factor_and_radius():
    # Bank phi, yaw rate about the vertical Omega = g tan(phi) / V: body rates q = Omega sin phi,
    # r = Omega cos phi; the load factor is 1 / cos(phi) and the path a circle of radius V / Omega.
    phi, speed, g = math.radians(60.0), 250.0, 9.80665
    big_omega = g * math.tan(phi) / speed
    rates = LaggedConstantRates((0.0, big_omega * math.sin(phi), big_omega * math.cos(phi)), lag=0.0)
    # At the equator the local north does not turn along the path (no vertical transport rate),
    # so the turn relative to the local NED is the flat-Earth circle to (radius / R)^2.
    v = PrescribedVehicle(rates, dt=1 / 100, origin_lat=0.0)
    s = v.initialize(altitude=ALT, speed=speed, roll=phi, trim=False)
    assert s.load_factor_normal == pytest.approx(1.0 / math.cos(phi), rel=1e-12)
    assert abs(s.load_factor_lateral) < 1e-12
    period = 2 * math.pi / big_omega
    n = int(round(period / 2 / v.dt))
    for _ in range(n):
        s = v.step()
    # After half a circle the aircraft is one diameter to the right (east), heading south.
    radius = speed / big_omega
    assert s.t == pytest.approx(n * v.dt)
    np.testing.assert_allclose(s.position_ned[:2], [radius * math.sin(big_omega * s.t),
                                                    radius * (1 - math.cos(big_omega * s.t))], atol=0.05)
    assert s.altitude == pytest.approx(ALT, abs=1e-6)


def test_mach_uses_the_standard_atmosphere():
    v = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)))
    s = v.initialize(altitude=ALT, mach=1.0)
    assert s.true_airspeed == pytest.approx(atmosphere(ALT)[3], rel=1e-12)
    assert s.mach == pytest.approx(1.0, rel=1e-12)
    # 25,000 ft standard day: a = 1016.1 ft/s (U.S. Standard Atmosphere 1976 table).
    assert s.true_airspeed / 0.3048 == pytest.approx(1016.1, abs=0.1)


def test_recorded_history_replays_the_run_it_came_from(tmp_path):
    # Record the states of a lagged run, replay them from a CSV file: the same attitude.
    source = PrescribedVehicle(LaggedConstantRates((4.0, 2.0, 1.0), lag=0.5), dt=1 / 120)
    states = [source.initialize(altitude=ALT, speed=300.0)]
    states += [source.step() for _ in range(240)]
    rec = RecordedRates.from_states(states)
    path = rec.to_file(tmp_path / "rates.csv")
    back = RecordedRates.from_file(path)
    np.testing.assert_array_equal(back.omega, rec.omega)
    np.testing.assert_array_equal(back.omega_dot, rec.omega_dot)
    replay = PrescribedVehicle(back, dt=1 / 120)
    replay.initialize(altitude=ALT, speed=300.0)
    for _ in range(240):
        s = replay.step()
    # Hermite interpolation with exact derivatives: error O(dt^4) per step on smooth rates.
    assert same_rotation(s.quat_body_from_ned, states[-1].quat_body_from_ned) < 1e-7
    np.testing.assert_allclose(s.position_ned, states[-1].position_ned, atol=1e-6)


def test_recorded_rates_interpolate_values_and_derivatives():
    t = np.linspace(0.0, 2.0, 21)
    w = np.column_stack([np.sin(t), t**2, np.ones_like(t)])
    wd = np.column_stack([np.cos(t), 2 * t, np.zeros_like(t)])
    rec = RecordedRates(t, w, wd)
    for tt in (0.0, 0.55, 1.234, 2.0):
        value, deriv = rec(tt)
        np.testing.assert_allclose(value, [math.sin(tt), tt**2, 1.0], atol=1e-5)
        np.testing.assert_allclose(deriv, [math.cos(tt), 2 * tt, 0.0], atol=1e-3)
    # Without derivatives they are estimated; a quadratic is then reproduced nearly exactly.
    est = RecordedRates(t, w)
    np.testing.assert_allclose(est(1.234)[0][1], 1.234**2, atol=1e-4)
    # Held outside the recording.
    np.testing.assert_array_equal(rec(5.0)[0], w[-1])
    np.testing.assert_array_equal(rec(5.0)[1], 0.0)
    assert rec.duration == 2.0


def test_npz_round_trip(tmp_path):
    t = np.linspace(0, 1, 5)
    w = np.arange(15.0).reshape(5, 3)
    path = save_rate_history(tmp_path / "r.npz", t, w)
    back = RecordedRates.from_file(path)
    np.testing.assert_array_equal(back.omega, w)


def test_states_are_vehicle_states_with_the_eye_point():
    v = PrescribedVehicle(LaggedConstantRates.table2(2), name="B", eye_body=(2.0, 0.0, -0.5))
    s = v.initialize(altitude=ALT, speed=300.0, position_ned=(100.0, 200.0, 0.0))
    assert isinstance(s, VehicleState) and s.name == "B"
    np.testing.assert_allclose(s.position_ned, [100.0, 200.0, -ALT])
    np.testing.assert_allclose(s.eye_position_ned, s.position_ned + [2.0, 0.0, -0.5])
    s = v.step()
    c = dcm_from_quat(s.quat_body_from_ned)
    np.testing.assert_allclose(c @ s.velocity_ned, s.velocity_body, atol=1e-9)
    assert s.t == pytest.approx(v.dt)


@pytest.mark.parametrize("kwargs, field", [
    (dict(altitude=-5.0, speed=100.0), "altitude"),
    (dict(altitude=ALT, mach=0.0), "mach"),
    (dict(altitude=ALT, speed=float("nan")), "speed"),
    (dict(altitude=ALT), "mach"),
    (dict(altitude=ALT, speed=100.0, heading=float("inf")), "heading"),
    (dict(altitude=ALT, speed=100.0, position_ned=(1.0,)), "position_ned"),
])
def test_bad_initial_conditions_name_the_field(kwargs, field):
    v = PrescribedVehicle(LaggedConstantRates.table2(1))
    with pytest.raises(DualdomeInputError, match=rf"^{field}:"):
        v.initialize(**kwargs)


def test_bad_profiles_name_the_field(tmp_path):
    with pytest.raises(DualdomeInputError, match="^case:"):
        LaggedConstantRates.table2(5)
    with pytest.raises(DualdomeInputError, match="^omega_final:"):
        LaggedConstantRates((1.0, float("nan"), 0.0))
    with pytest.raises(DualdomeInputError, match="^lag:"):
        LaggedConstantRates((1.0, 0.0, 0.0), lag=-1.0)
    with pytest.raises(DualdomeInputError, match="^t:"):
        RecordedRates([0.0, 0.0], np.zeros((2, 3)))
    with pytest.raises(DualdomeInputError, match="^omega_body:"):
        RecordedRates([0.0, 1.0], np.zeros((3, 3)))
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,p_rad_s\n0,1\n")
    with pytest.raises(DualdomeInputError, match="^path:.*lacks columns"):
        RecordedRates.from_file(bad)
    with pytest.raises(DualdomeInputError, match="^path:"):
        RecordedRates.from_file(tmp_path / "missing.csv")
    with pytest.raises(DualdomeInputError, match="^rates:"):
        PrescribedVehicle(3.0)
    with pytest.raises(DualdomeInputError, match="^initialize:"):
        PrescribedVehicle(LaggedConstantRates.table2(1)).step()
