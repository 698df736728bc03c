"""Relative geometry on the WGS-84 ellipsoid against an independent computation (issue 9, section 1).

Truth: ``wgs84_oracle`` (numpy and scipy only): NIMA TR8350.2 constants (a = 6378137 m,
1/f = 298.257223563), the standard geodetic -> ECEF formula, the local north/east/down basis
vectors, scipy's Rotation for the 3-2-1 Euler angles. It starts from what the flight model
reports in geodetic terms: JSBSim's ``position/lat-geod-rad``, ``long-gc-rad`` and
``geod-alt-ft``, its Euler angles, ``v-north/east/down`` and Earth-relative ``p, q, r``
(prescribed vehicles: their geodetic position, initial Euler angles, NED velocity and rates).
dualdome's side takes the ECEF states the vehicles carry (JSBSim's own ``position/ecef-*``).

Required (issue 9): pairs 300 to 45,000 ft apart, in trail, abeam and above, at 1,000 to
50,000 ft and latitudes up to 70 deg in both hemispheres: range relative error <= 1e-9, line
of sight in the own body axes <= 1e-8 rad, range rate <= 1e-4 m/s; the target's attitude relative
to the own body (what the model gimbals show) to 1e-12. And the old flat mapping's errors have
the size the issue states, so these tests can fail.
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wgs84_oracle import (A, E2, INV_F, ecef, euler_from_body_from_ned, geodetic, ned_axes,  # noqa: E402
                          ned_from_body, radii, transport_rate)

from dualdome.frames import dcm_from_quat  # noqa: E402
from dualdome.geometry import GEOMETRY, dcm_target_from_own_body_nb, relative_geometry, relative_geometry_nb  # noqa: E402
from dualdome.units import FOOT  # noqa: E402
from dualdome.vehicle.earth import (WGS84_A, WGS84_E2, dcm_ned_from_ecef_nb, ecef_from_geodetic_nb,  # noqa: E402
                                    geodetic_from_ecef_nb)
from dualdome.vehicle.prescribed import LaggedConstantRates, PrescribedVehicle  # noqa: E402

RANGE_REL_TOL = 1e-9
LOS_TOL = 1e-8          # rad
RANGE_RATE_TOL = 1e-4   # m/s

LATITUDES_DEG = (-70.0, -45.0, 0.0, 37.1, 70.0)
ALTITUDES_FT = (1000.0, 10000.0, 30000.0, 50000.0)
SEPARATIONS_FT = (300.0, 3000.0, 45000.0)
CONFIGURATIONS = ("trail", "abeam", "above")


def angle(u, v):
    u = np.asarray(u) / np.linalg.norm(u)
    v = np.asarray(v) / np.linalg.norm(v)
    return math.atan2(np.linalg.norm(np.cross(u, v)), u @ v)


def oracle(own, tgt):
    """(range m, unit LOS in own body axes, range rate m/s) from geodetic data and Euler angles.

    ``own`` and ``tgt``: dicts with lat, lon, h (above the ellipsoid), euler (phi, theta, psi),
    v_ned, omega_earth (body rates relative to the Earth), eye (body axes).
    """
    l_own, l_tgt = ned_axes(own["lat"], own["lon"]), ned_axes(tgt["lat"], tgt["lon"])
    ned_from_body_own = ned_from_body(own["euler"])
    ecef_from_body = l_own.T @ ned_from_body_own
    eye = own["eye"]
    r = ecef(tgt["lat"], tgt["lon"], tgt["h"]) - ecef(own["lat"], own["lon"], own["h"]) - ecef_from_body @ eye
    rng = np.linalg.norm(r)
    los_body = ecef_from_body.T @ r / rng
    v_eye = l_own.T @ own["v_ned"] + ecef_from_body @ np.cross(own["omega_earth"], eye)
    range_rate = (r / rng) @ (l_tgt.T @ tgt["v_ned"] - v_eye)
    return rng, los_body, range_rate


def target_from_own_body(own, tgt):
    """Passive DCM own body -> target body, each attitude relative to its own local NED."""
    c_own = ned_from_body(own["euler"]).T @ ned_axes(own["lat"], own["lon"])      # body from ECEF
    c_tgt = ned_from_body(tgt["euler"]).T @ ned_axes(tgt["lat"], tgt["lon"])
    return c_tgt @ c_own.T


def check(own_state, tgt_state, own, tgt, worst):
    g = relative_geometry(own_state, tgt_state)
    rng, los_body, range_rate = oracle(own, tgt)
    e = (abs(g.range - rng) / rng, angle(g.los_body, los_body), abs(g.range_rate - range_rate))
    for k in range(3):
        worst[k] = max(worst[k], e[k])
    # The target attitude the model gimbals show (the station's dcm_target_from_own_body_nb).
    geo = GEOMETRY.empty()
    relative_geometry_nb(own_state.position_ecef, own_state.velocity_ecef, own_state.quat_body_from_ned,
                         own_state.omega_body, own_state.eye_body, tgt_state.position_ecef,
                         tgt_state.velocity_ecef, tgt_state.quat_body_from_ned, geo)
    d = dcm_target_from_own_body_nb(geo) @ target_from_own_body(own, tgt).T
    assert math.acos(min(1.0, 0.5 * (np.trace(d) - 1.0))) < 1e-7      # (acos near 1: 1e-8 resolution)
    np.testing.assert_allclose(d, np.eye(3), atol=1e-12)
    return g, rng


def placement(config, sep, heading):
    """(north, east, extra height) of B relative to A: ahead along A's heading, to its right, or above."""
    if config == "trail":
        return sep * math.cos(heading), sep * math.sin(heading), 0.0
    if config == "abeam":
        return -sep * math.sin(heading), sep * math.cos(heading), 0.0
    return 0.0, 0.0, sep


# ----------------------------------------------------------------------------
# The Earth functions themselves
# ----------------------------------------------------------------------------

def test_earth_functions_match_the_oracle():
    assert WGS84_A == A and WGS84_E2 == pytest.approx(E2, rel=1e-12)
    rng = np.random.default_rng(3)
    for _ in range(300):
        lat, lon, h = rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi), rng.uniform(-500.0, 30000.0)
        r = ecef_from_geodetic_nb(lat, lon, h)
        np.testing.assert_allclose(r, ecef(lat, lon, h), rtol=0, atol=1e-8)     # a few ulp of 6.4e6 m
        back = geodetic_from_ecef_nb(r)
        ref = geodetic(r)
        assert back[0] == pytest.approx(ref[0], abs=1e-15) and back[1] == pytest.approx(ref[1], abs=1e-15)
        assert back[2] == pytest.approx(h, abs=1e-8)
        np.testing.assert_allclose(dcm_ned_from_ecef_nb(lat, lon), ned_axes(lat, lon), atol=1e-15)
    # On the polar axis: latitude +-90 deg, height above the semi-minor axis b = a (1 - f).
    for sign in (1.0, -1.0):
        lat, lon, h = geodetic_from_ecef_nb(np.array([0.0, 0.0, sign * (A * (1.0 - 1.0 / INV_F) + 5000.0)]))
        assert lat == pytest.approx(sign * math.pi / 2, abs=1e-15) and lon == 0.0
        assert h == pytest.approx(5000.0, abs=1e-8)


# ----------------------------------------------------------------------------
# Prescribed vehicles: the bulk of the grid
# ----------------------------------------------------------------------------

def prescribed_state(name, lat0, lon0, alt, rng, position_ned=(0.0, 0.0), eye=(0.0, 0.0, 0.0), rate_scale=1.0):
    euler = (rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-math.pi, math.pi))
    omega = rng.normal(size=3) * rate_scale
    v = PrescribedVehicle(LaggedConstantRates(omega, lag=0.0), name, origin_lat=lat0, origin_lon=lon0,
                          eye_body=eye, angle_of_attack=rng.uniform(-0.2, 0.3), sideslip=rng.uniform(-0.1, 0.1))
    s = v.initialize(altitude=alt, speed=rng.uniform(100.0, 500.0), heading=euler[2], pitch=euler[1],
                     roll=euler[0], position_ned=position_ned, trim=False)
    # The prescribed rates are relative to the local NED: relative to the Earth add the transport rate.
    omega_earth = s.omega_body + ned_from_body(euler).T @ transport_rate(s.latitude, s.altitude, s.velocity_ned)
    truth = {"lat": s.latitude, "lon": s.longitude, "h": s.altitude, "euler": euler, "v_ned": s.velocity_ned,
             "omega_earth": omega_earth, "eye": np.asarray(eye, float)}
    return v, s, truth


def test_prescribed_pairs_over_the_grid_match_the_independent_computation():
    rng = np.random.default_rng(11)
    worst = [0.0, 0.0, 0.0]
    pairs = 0
    for lat_deg in LATITUDES_DEG:
        lat0, lon0 = math.radians(lat_deg), rng.uniform(-math.pi, math.pi)
        for alt_ft in ALTITUDES_FT:
            for sep_ft in SEPARATIONS_FT:
                for config in CONFIGURATIONS:
                    sep = sep_ft * FOOT
                    heading = rng.uniform(-math.pi, math.pi)
                    north, east, up = placement(config, sep, heading)
                    _, sa, ta = prescribed_state("A", lat0, lon0, alt_ft * FOOT, rng, eye=rng.normal(size=3))
                    _, sb, tb = prescribed_state("B", lat0, lon0, alt_ft * FOOT + up, rng, (north, east))
                    _, rng_true = check(sa, sb, ta, tb, worst)
                    check(sb, sa, tb, ta, worst)
                    assert rng_true == pytest.approx(sep, rel=2e-3, abs=3.0)   # the placement is right
                    pairs += 1
    assert pairs == 180
    assert worst[0] <= RANGE_REL_TOL, worst
    assert worst[1] <= LOS_TOL, worst
    assert worst[2] <= RANGE_RATE_TOL, worst


def test_prescribed_pairs_stay_right_as_they_fly():
    # A second of flight at 120 Hz: the integrated positions on the ellipsoid and the attitudes
    # (relative to each vehicle's moving local NED) still give the independent geometry.
    rng = np.random.default_rng(5)
    worst = [0.0, 0.0, 0.0]
    for lat_deg in (-70.0, 37.1, 70.0):
        lat0, lon0 = math.radians(lat_deg), 0.3
        va, sa, _ = prescribed_state("A", lat0, lon0, 3000.0, rng, eye=(4.0, 0.0, -0.8))
        vb, sb, _ = prescribed_state("B", lat0, lon0, 3500.0, rng, (9000.0, -6000.0))
        for _ in range(120):
            sa, sb = va.step(), vb.step()
        truths = []
        for s in (sa, sb):
            euler = euler_from_body_from_ned(dcm_from_quat(s.quat_body_from_ned))
            w_earth = s.omega_body + ned_from_body(euler).T @ transport_rate(s.latitude, s.altitude, s.velocity_ned)
            truths.append({"lat": s.latitude, "lon": s.longitude, "h": s.altitude, "euler": euler,
                           "v_ned": s.velocity_ned, "omega_earth": w_earth, "eye": s.eye_body})
        check(sa, sb, truths[0], truths[1], worst)
        check(sb, sa, truths[1], truths[0], worst)
        # The ECEF state is the geodetic one (one position, however it is written).
        for s in (sa, sb):
            np.testing.assert_allclose(s.position_ecef, ecef(s.latitude, s.longitude, s.altitude), atol=1e-8)
            np.testing.assert_allclose(s.velocity_ecef, ned_axes(s.latitude, s.longitude).T @ s.velocity_ned,
                                       atol=1e-12)
    assert worst[0] <= RANGE_REL_TOL and worst[1] <= LOS_TOL and worst[2] <= RANGE_RATE_TOL, worst


def test_prescribed_velocity_is_the_derivative_of_the_ecef_position():
    # The integration on the ellipsoid: central differences of the ECEF position give the ECEF
    # velocity (gentle rates, 0.1 rad/s: the differences' own error, dt^2 v omega^2 / 6, stays small).
    rng = np.random.default_rng(8)
    v, s, _ = prescribed_state("A", math.radians(65.0), 1.0, 6000.0, rng, rate_scale=0.1)
    states = [s] + [v.step() for _ in range(240)]
    dt = v.dt
    for k in (30, 120, 230):
        fd = (states[k + 1].position_ecef - states[k - 1].position_ecef) / (2 * dt)
        np.testing.assert_allclose(fd, states[k].velocity_ecef, atol=1e-6 * states[k].true_airspeed)


# ----------------------------------------------------------------------------
# JSBSim pairs
# ----------------------------------------------------------------------------

def jsbsim_truth(vehicle, state):
    f = vehicle._fdm
    return {"lat": f["position/lat-geod-rad"], "lon": f["position/long-gc-rad"],
            "h": f["position/geod-alt-ft"] * FOOT,
            "euler": (f["attitude/phi-rad"], f["attitude/theta-rad"], f["attitude/psi-rad"]),
            "v_ned": np.array([f["velocities/v-north-fps"], f["velocities/v-east-fps"],
                               f["velocities/v-down-fps"]]) * FOOT,
            "omega_earth": np.array([f["velocities/p-rad_sec"], f["velocities/q-rad_sec"],
                                     f["velocities/r-rad_sec"]]),
            "eye": state.eye_body}


def test_jsbsim_pairs_match_the_independent_computation():
    pytest.importorskip("jsbsim")
    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    rng = np.random.default_rng(2)
    worst = [0.0, 0.0, 0.0]
    pairs = 0
    for lat_deg in (-70.0, 0.0, 37.1, 70.0):
        lat0, lon0 = math.radians(lat_deg), math.radians(rng.uniform(-180.0, 180.0))
        a = JSBSimVehicle("f16", "A", origin_lat=lat0, origin_lon=lon0)
        b = JSBSimVehicle("f16", "B", origin_lat=lat0, origin_lon=lon0)
        for sep_ft in (300.0, 45000.0):
            for config in CONFIGURATIONS:
                alt_ft = 1000.0 if config == "above" else float(rng.choice([1000.0, 25000.0, 50000.0]))
                sep = sep_ft * FOOT
                heading = rng.uniform(-math.pi, math.pi)
                north, east, up = placement(config, sep, heading)
                kw = dict(mach=0.8, trim=False)
                a.initialize(altitude=alt_ft * FOOT, heading=heading, pitch=rng.uniform(-0.5, 0.5),
                             roll=rng.uniform(-1.0, 1.0), **kw)
                b.initialize(altitude=alt_ft * FOOT + up, heading=rng.uniform(-math.pi, math.pi),
                             pitch=rng.uniform(-0.5, 0.5), roll=rng.uniform(-1.0, 1.0),
                             position_ned=(north, east), **kw)
                a.set_controls(aileron=0.5, elevator=-0.3, throttle=0.8)
                b.set_controls(aileron=-0.4, elevator=-0.5, throttle=0.8)
                for _ in range(30):                            # a quarter second: rates build up
                    sa, sb = a.step(), b.step()
                assert np.linalg.norm(sa.omega_body) > 0.05
                ta, tb = jsbsim_truth(a, sa), jsbsim_truth(b, sb)
                _, rng_true = check(sa, sb, ta, tb, worst)
                check(sb, sa, tb, ta, worst)
                # (Each has flown about 70 m in its own direction in the quarter second.)
                assert rng_true == pytest.approx(sep, rel=0.02, abs=160.0)
                pairs += 1
    assert pairs == 24
    assert worst[0] <= RANGE_REL_TOL, worst
    assert worst[1] <= LOS_TOL, worst
    assert worst[2] <= RANGE_RATE_TOL, worst


# ----------------------------------------------------------------------------
# The old flat mapping's errors (what the ellipsoid removes)
# ----------------------------------------------------------------------------

def test_flat_mapping_line_of_sight_error_is_the_earths_curvature():
    # In trail due north at 45,000 ft, both at 25,000 ft: differencing the flat scenario positions
    # puts B on A's horizon, while it is below it by the angle d / 2R (R = R_M + h). The issue:
    # 1.1e-3 rad, a quarter of an inch on the screen. The ellipsoid geometry is exact.
    lat0, d, h = math.radians(37.1), 45000.0 * FOOT, 25000.0 * FOOT
    a = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)), "A", origin_lat=lat0, origin_lon=0.2)
    b = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)), "B", origin_lat=lat0, origin_lon=0.2)
    sa = a.initialize(altitude=h, speed=250.0)
    sb = b.initialize(altitude=h, speed=250.0, position_ned=(d, 0.0))
    zero = {"euler": (0.0, 0.0, 0.0), "omega_earth": np.zeros(3), "eye": np.zeros(3)}
    ta = dict(lat=sa.latitude, lon=sa.longitude, h=h, v_ned=sa.velocity_ned, **zero)
    tb = dict(lat=sb.latitude, lon=sb.longitude, h=h, v_ned=sb.velocity_ned, **zero)
    _, los_true, _ = oracle(ta, tb)
    flat = sb.position_ned - sa.position_ned
    flat_error = angle(flat, los_true)
    r_m = radii(lat0)[0]
    assert flat_error == pytest.approx(d / (2.0 * (r_m + h)), rel=0.01)
    assert 1.0e-3 < flat_error < 1.2e-3
    assert los_true[2] > 0.0                     # truly below the horizon
    g = relative_geometry(sa, sb)
    assert angle(g.los_body, los_true) <= LOS_TOL
    # Both level, heading north: flat, B's attitude equals A's; truly B's local NED is pitched
    # down from A's by the angle the separation subtends at the centre, d / (R_M + h) (2.1e-3 rad).
    flat_relative = dcm_from_quat(sb.quat_body_from_ned) @ dcm_from_quat(sa.quat_body_from_ned).T
    np.testing.assert_allclose(flat_relative, np.eye(3), atol=1e-15)
    true_relative = target_from_own_body(ta, tb)
    tilt = math.acos(min(1.0, 0.5 * (np.trace(true_relative) - 1.0)))
    assert tilt == pytest.approx(d / (r_m + h), rel=0.01)
    geo = GEOMETRY.empty()
    relative_geometry_nb(sa.position_ecef, sa.velocity_ecef, sa.quat_body_from_ned, sa.omega_body,
                         sa.eye_body, sb.position_ecef, sb.velocity_ecef, sb.quat_body_from_ned, geo)
    np.testing.assert_allclose(dcm_target_from_own_body_nb(geo), true_relative, atol=1e-12)


def test_flat_mapping_misses_the_meridian_convergence_in_the_range_rate():
    # Abeam (B due east of A) at 45,000 ft, both flying due north at 300 m/s: in the flat mapping the
    # two velocities are equal and the range does not change; on the Earth the meridians converge
    # and the range closes at V d tan(lat) / (R_N + h) (opens in the south, flying away from the pole).
    for lat_deg in (37.1, -60.0, 70.0):
        lat0, d, h, speed = math.radians(lat_deg), 45000.0 * FOOT, 10000.0 * FOOT, 300.0
        a = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)), "A", origin_lat=lat0, origin_lon=-1.0)
        b = PrescribedVehicle(LaggedConstantRates((0.0, 0.0, 0.0)), "B", origin_lat=lat0, origin_lon=-1.0)
        sa = a.initialize(altitude=h, speed=speed)
        sb = b.initialize(altitude=h, speed=speed, position_ned=(0.0, d))
        flat_rate = (sb.position_ned - sa.position_ned) @ (sb.velocity_ned - sa.velocity_ned)
        assert flat_rate == 0.0
        r_n = radii(lat0)[1]
        closing = -speed * d * math.tan(lat0) / (r_n + h)
        g = relative_geometry(sa, sb)
        assert g.range_rate == pytest.approx(closing, rel=2e-3)
        zero = {"euler": (0.0, 0.0, 0.0), "omega_earth": np.zeros(3), "eye": np.zeros(3)}
        ta = dict(lat=sa.latitude, lon=sa.longitude, h=h, v_ned=sa.velocity_ned, **zero)
        tb = dict(lat=sb.latitude, lon=sb.longitude, h=h, v_ned=sb.velocity_ned, **zero)
        assert abs(g.range_rate - oracle(ta, tb)[2]) <= RANGE_RATE_TOL
        assert abs(closing) > 0.4                 # 0.49 m/s at 37.1 deg, 1.8 m/s at 70 deg
