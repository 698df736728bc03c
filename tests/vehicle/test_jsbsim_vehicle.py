"""JSBSim adapter: initial conditions, trim, SI state, frames, independence of two aircraft.

Truths used: JSBSim's own independent outputs (body and NED velocities are computed separately
by JSBSim, so ``v_body = C_body_from_ned v_ned`` tests the attitude quaternion and its
convention), finite differences of the state history, and the F-16 data file's EYEPOINT and CG.
"""

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_euler321, dcm_from_quat
from dualdome.units import FOOT, INCH
from dualdome.vehicle.earth import geodetic_from_ned, ned_from_geodetic_nb
from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle, available_aircraft

ALT = 25000 * FOOT


@pytest.fixture(scope="module")
def trimmed():
    v = JSBSimVehicle("f16", "A")
    s0 = v.initialize(altitude=ALT, mach=1.0, heading=math.radians(30))
    return v, s0


def fresh(name="A", **kw):
    v = JSBSimVehicle("f16", name)
    v.initialize(altitude=ALT, mach=0.9, **kw)
    return v


def test_trimmed_state_is_level_flight_at_the_requested_condition(trimmed):
    _, s = trimmed
    assert s.t == 0.0
    assert s.mach == pytest.approx(1.0, abs=1e-6)
    assert s.altitude == pytest.approx(ALT, abs=0.01)
    np.testing.assert_allclose(s.position_ned, [0.0, 0.0, -ALT], atol=1e-3)
    assert s.load_factor_normal == pytest.approx(1.0, abs=0.01)
    assert abs(s.rate_of_climb) < 0.01
    # JSBSim trims with zero rates relative to the Earth; relative to the local NED (omega_body)
    # the body then turns at minus the transport rate: v_E / R, -v_N / R, -v_E tan(lat) / R
    # (a sphere of radius R + h is good to 1 % here).
    v = trimmed[0]
    assert np.linalg.norm([v._fdm[f"velocities/{c}-rad_sec"] for c in "pqr"]) < 1e-6
    r = 6.371e6 + ALT
    vn, ve, _ = s.velocity_ned
    w_ne = np.array([ve / r, -vn / r, -ve * math.tan(s.latitude) / r])
    np.testing.assert_allclose(s.omega_body, -dcm_from_quat(s.quat_body_from_ned) @ w_ne, rtol=0.01, atol=5e-7)
    # Heading 30 deg: the NED velocity points 30 deg east of north.
    assert math.atan2(s.velocity_ned[1], s.velocity_ned[0]) == pytest.approx(math.radians(30), abs=1e-3)
    assert np.linalg.norm(s.velocity_ned) == pytest.approx(s.true_airspeed, rel=1e-6)  # still air


def test_trim_stays_steady_for_a_second(trimmed):
    v, s0 = trimmed
    for _ in range(int(round(1.0 / v.dt))):
        s = v.step()
    assert s.t == pytest.approx(1.0, abs=1e-9)
    assert s.mach == pytest.approx(s0.mach, abs=2e-3)
    assert s.altitude == pytest.approx(s0.altitude, abs=1.0)
    assert s.load_factor_normal == pytest.approx(1.0, abs=0.02)


def maneuver(v, n):
    """Pull and roll: an attitude and rates far from level flight."""
    states = []
    v.set_controls(elevator=-0.4, aileron=0.3)
    for _ in range(n):
        states.append(v.step())
    return states


def test_quaternion_agrees_with_jsbsim_body_and_ned_velocities():
    v = fresh()
    states = maneuver(v, 240)
    s = states[-1]
    # JSBSim computes u, v, w and v_north, v_east, v_down separately: the attitude links them.
    c = dcm_from_quat(s.quat_body_from_ned)
    np.testing.assert_allclose(c @ s.velocity_ned, s.velocity_body, atol=1e-6 * s.true_airspeed)
    assert np.linalg.norm(s.quat_body_from_ned) == pytest.approx(1.0, abs=1e-12)
    assert abs(s.omega_body[0]) > 0.3          # really rolling
    assert s.load_factor_normal > 1.5          # really pulling


def test_quaternion_matches_jsbsim_euler_angles():
    v = fresh()
    maneuver(v, 180)
    s = v.state()
    fdm = v._fdm
    euler = [fdm["attitude/phi-rad"], fdm["attitude/theta-rad"], fdm["attitude/psi-rad"]]
    np.testing.assert_allclose(dcm_from_quat(s.quat_body_from_ned), dcm_from_euler321(*euler), atol=1e-12)


def test_rates_and_positions_match_their_derivatives():
    v = fresh()
    states = maneuver(v, 200)
    dt = v.dt
    omega = np.array([s.omega_body for s in states])
    omega_dot = np.array([s.omega_dot_body for s in states])
    # omega_dot_body[k] is the derivative at state k: JSBSim integrates the body rates with its
    # default rectangular Euler rule, so the sum of omega_dot * dt over the roll onset (p changes
    # by about 0.8 rad/s) gives the change of the rates. A one-step misalignment misses by 3 %.
    for k0, k1 in ((1, 30), (30, 190)):
        integral = omega_dot[k0:k1].sum(axis=0) * dt
        np.testing.assert_allclose(integral, omega[k1] - omega[k0], rtol=1e-5, atol=1e-6)
    assert omega[30, 0] - omega[1, 0] > 0.5
    for k in (20, 60, 120, 180):
        prev, mid, nxt = states[k - 1], states[k], states[k + 1]
        vel_fd = (nxt.position_ned - prev.position_ned) / (2 * dt)
        np.testing.assert_allclose(vel_fd, mid.velocity_ned, atol=1e-3 * mid.true_airspeed)
    # Rate of climb (taken as -v_down) is JSBSim's own h-dot.
    assert v.state().rate_of_climb == pytest.approx(v._fdm["velocities/h-dot-fps"] * FOOT, abs=1e-9)
    assert abs(v.state().rate_of_climb) > 5.0          # climbing: a real check


def test_eye_point_is_the_data_files_eyepoint_relative_to_the_cg(trimmed):
    import jsbsim
    _, s = trimmed
    root = ET.parse(os.path.join(jsbsim.get_default_root_dir(), "aircraft", "f16", "f16.xml")).getroot()
    eye = root.find("metrics/location[@name='EYEPOINT']")
    cg = root.find("mass_balance/location[@name='CG']")
    d = [float(eye.find(a).text) - float(cg.find(a).text) for a in "xyz"]
    # Structural axes (x aft, z up) -> body axes (x forward, z down). The CG moves with fuel:
    # allow a few inches.
    expected = np.array([-d[0], d[1], -d[2]]) * INCH
    np.testing.assert_allclose(s.eye_body, expected, atol=4 * INCH)
    assert s.eye_body[0] > 3.0                 # the F-16 pilot sits well ahead of the CG


def test_fixed_eye_point_is_used_when_given():
    v = JSBSimVehicle("f16", "A", eye_body=[1.0, 0.0, -0.5])
    s = v.initialize(altitude=ALT, mach=0.9)
    np.testing.assert_array_equal(s.eye_body, [1.0, 0.0, -0.5])


def test_two_aircraft_in_one_process_are_independent():
    a, b, c = fresh("A"), fresh("B"), fresh("C")
    b_before = b.state()
    maneuver(a, 120)
    # Stepping A leaves B's state untouched ...
    assert b.state() is b_before
    np.testing.assert_array_equal(b._fdm["velocities/u-fps"] * FOOT, b_before.velocity_body[0])
    # ... and B then evolves exactly as an aircraft (C) that was never near A.
    for _ in range(120):
        sb, sc = b.step(), c.step()
    np.testing.assert_array_equal(sb.position_ned, sc.position_ned)
    np.testing.assert_array_equal(sb.quat_body_from_ned, sc.quat_body_from_ned)
    assert sb.name == "B" and a.state().name == "A"
    assert a.state().load_factor_normal > 1.5 and abs(sb.load_factor_normal - 1.0) < 0.05


def test_start_position_and_ned_mapping_round_trip():
    v = JSBSimVehicle("f16", "B")
    s = v.initialize(altitude=ALT, mach=0.9, position_ned=(3000.0, -2000.0, 0.0), heading=math.pi)
    np.testing.assert_allclose(s.position_ned, [3000.0, -2000.0, -ALT], atol=1e-3)
    lat, lon, alt = geodetic_from_ned((1.2e4, -7.0e3, -5000.0), v.origin_lat, v.origin_lon)
    np.testing.assert_allclose(ned_from_geodetic_nb(lat, lon, alt, v.origin_lat, v.origin_lon),
                               [1.2e4, -7.0e3, -5000.0], atol=1e-6)


def test_speed_instead_of_mach_and_untrimmed_start():
    v = JSBSimVehicle("f16")
    s = v.initialize(altitude=3000.0, speed=200.0, pitch=0.1, roll=0.2, trim=False)
    assert s.true_airspeed == pytest.approx(200.0, abs=1e-6)
    phi_theta = dcm_from_quat(s.quat_body_from_ned)
    np.testing.assert_allclose(phi_theta, dcm_from_euler321(0.2, 0.1, 0.0), atol=1e-9)


def test_controls_are_set_and_read_back():
    v = fresh()
    v.set_controls(elevator=-0.25, aileron=0.1, rudder=-0.05, throttle=0.9)
    assert v.controls() == pytest.approx({"elevator": -0.25, "aileron": 0.1, "rudder": -0.05, "throttle": 0.9})
    v.set_controls(aileron=0.0)
    assert v.controls()["elevator"] == pytest.approx(-0.25)


def test_unknown_aircraft_names_the_closest_ones_in_one_short_line():
    # Listing all ~60 bundled aircraft made a line of about 1,000 characters: the closest
    # names and the count say what a user needs.
    known = available_aircraft()
    with pytest.raises(DualdomeInputError, match=rf"^aircraft: unknown 'f17'; JSBSim bundles {len(known)} "
                                                 r"aircraft \(closest: f16") as info:
        JSBSimVehicle("f17")
    assert len(str(info.value)) < 120 and "\n" not in str(info.value)
    assert {"f16", "c172p", "f15"} <= set(known)


@pytest.mark.parametrize("kwargs, field", [
    (dict(altitude=-1.0, mach=0.9), "altitude"),
    (dict(altitude=float("nan"), mach=0.9), "altitude"),
    (dict(altitude=ALT, mach=0.0), "mach"),
    (dict(altitude=ALT, mach=-0.5), "mach"),
    (dict(altitude=ALT, mach=float("inf")), "mach"),
    (dict(altitude=ALT), "mach"),
    (dict(altitude=ALT, mach=0.9, speed=250.0), "mach"),
    (dict(altitude=ALT, speed=0.0), "speed"),
    (dict(altitude=ALT, mach=0.9, heading=float("nan")), "heading"),
    (dict(altitude=ALT, mach=0.9, position_ned=(0.0, float("inf"), 0.0)), "position_ned"),
    (dict(altitude=ALT, mach=0.9, position_ned=(0.0, 0.0, -10.0)), "position_ned"),
    (dict(altitude=ALT, mach=0.9, pitch=0.1), "pitch"),
    (dict(altitude=ALT, mach=0.9, roll=2.0), "roll"),
])
def test_bad_initial_conditions_name_the_field(kwargs, field):
    v = JSBSimVehicle("f16")
    with pytest.raises(DualdomeInputError, match=rf"^{field}:"):
        v.initialize(**kwargs)


def test_failed_trim_names_trim():
    v = JSBSimVehicle("f16")
    with pytest.raises(DualdomeInputError, match=r"^trim: .*f16.*mach=1.6"):
        v.initialize(altitude=1500.0, mach=1.6)


@pytest.mark.parametrize("kwargs, field", [
    (dict(elevator=1.5), "elevator"), (dict(aileron=float("nan")), "aileron"),
    (dict(rudder=-1.01), "rudder"), (dict(throttle=-0.1), "throttle"),
])
def test_bad_controls_name_the_field(kwargs, field):
    v = fresh()
    with pytest.raises(DualdomeInputError, match=rf"^{field}:"):
        v.set_controls(**kwargs)


@pytest.mark.parametrize("kwargs, field", [
    (dict(dt=0.0), "dt"), (dict(dt=0.5), "dt"), (dict(origin_lat=2.0), "origin_lat"),
    (dict(eye_body=[1.0, 2.0]), "eye_body"), (dict(aircraft=3), "aircraft"),
])
def test_bad_constructor_arguments_name_the_field(kwargs, field):
    with pytest.raises(DualdomeInputError, match=rf"^{field}:"):
        JSBSimVehicle(**kwargs)


def test_step_before_initialize_is_refused():
    with pytest.raises(DualdomeInputError, match="^initialize:"):
        JSBSimVehicle("f16").step()


def test_initialize_again_restarts_the_clock_and_the_flight():
    v = fresh()
    maneuver(v, 120)
    s = v.initialize(altitude=ALT, mach=0.9)
    assert s.t == 0.0
    for _ in range(100):
        s = v.step()
    ref = fresh()
    for _ in range(100):
        r = ref.step()
    assert s.t == r.t
    # Only the fuel burnt in the first flight differs (JSBSim's reset keeps the tanks as they are).
    np.testing.assert_allclose(s.position_ned, r.position_ned, atol=1e-3)
    np.testing.assert_allclose(s.omega_body, r.omega_body, atol=1e-5)


def test_substeps_give_the_same_flight_as_single_steps():
    fine = JSBSimVehicle("f16", dt=1 / 120)
    coarse = JSBSimVehicle("f16", dt=1 / 60, substeps=2)
    for v in (fine, coarse):
        v.initialize(altitude=ALT, mach=0.9)
        v.set_controls(elevator=-0.3, aileron=0.2)
    for _ in range(60):
        s_coarse = coarse.step()
        fine.step()
        s_fine = fine.step()
    assert s_coarse.t == pytest.approx(s_fine.t, abs=1e-12) and s_coarse.t == pytest.approx(1.0)
    np.testing.assert_array_equal(s_coarse.position_ned, s_fine.position_ned)
    np.testing.assert_array_equal(s_coarse.omega_body, s_fine.omega_body)
    with pytest.raises(DualdomeInputError, match="^substeps:"):
        JSBSimVehicle("f16", substeps=0)


def test_another_bundled_aircraft_by_name():
    v = JSBSimVehicle("c172p", "C")
    s = v.initialize(altitude=1000.0, speed=50.0)
    for _ in range(120):
        s = v.step()
    assert s.true_airspeed == pytest.approx(50.0, rel=0.02)
    assert s.altitude == pytest.approx(1000.0, abs=2.0)
    assert s.load_factor_normal == pytest.approx(1.0, abs=0.02)
    assert repr(v).startswith("JSBSimVehicle(aircraft='c172p'")


def test_load_factors_match_the_body_axis_equations_of_motion():
    # Specific force from JSBSim's own body-axis accelerations (udot, vdot, wdot are not read by
    # the adapter): f = (v_dot + omega x v) - g_body; n_z = -f_z / g0, n_y = f_y / g0.
    v = fresh()
    v.set_controls(elevator=-0.4, aileron=0.2, rudder=0.3)
    for _ in range(90):
        s = v.step()
    fdm = v._fdm
    u, vv, w = s.velocity_body
    p, q, r = s.omega_body
    g = fdm["accelerations/gravity-ft_sec2"] * FOOT
    phi, theta = fdm["attitude/phi-rad"], fdm["attitude/theta-rad"]
    vdot = fdm["accelerations/vdot-ft_sec2"] * FOOT
    wdot = fdm["accelerations/wdot-ft_sec2"] * FOOT
    f_y = vdot + r * u - p * w - g * math.cos(theta) * math.sin(phi)
    f_z = wdot + p * vv - q * u - g * math.cos(theta) * math.cos(phi)
    # Earth-rotation terms (about 0.005 g at Mach 0.9) are left out of this check.
    assert s.load_factor_normal == pytest.approx(-f_z / 9.80665, abs=0.015)
    assert s.load_factor_lateral == pytest.approx(f_y / 9.80665, abs=0.015)
    assert s.load_factor_normal > 2.5 and s.load_factor_lateral < -0.05   # a real pull and side force


def test_f16_trim_limit_at_25000_ft_is_as_documented():
    # docs/vehicles.md: the highest Mach the F-16 trims at 25,000 ft is 1.32.
    JSBSimVehicle("f16").initialize(altitude=ALT, mach=1.30)
    with pytest.raises(DualdomeInputError, match="^trim:"):
        JSBSimVehicle("f16").initialize(altitude=ALT, mach=1.34)
