"""Relative geometry and the Table 1 envelope check.

Truths: an independent computation of range, line of sight, aspect and antenna-train angles with
scipy's rotations (not dualdome.frames); finite differences of range, LOS direction, azimuth and
elevation along two prescribed-motion trajectories; hand-placed configurations (dead ahead,
head-on, abeam); the paper's Table 1 for the envelope limits.

The hand-made states are placed in an Earth-fixed Cartesian tangent plane T (the local NED axes
at Langley, :mod:`wgs84_oracle`, independent WGS-84 formulas): their ECEF positions, velocities
and attitudes relative to their own local NED are exact, so the flat-frame truths computed in T
hold for the round-Earth geometry (directions given in the own local NED are turned from T).
"""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dualdome.errors import DualdomeInputError
from dualdome.frames import quat_from_dcm
from dualdome.geometry import TABLE1_LIMITS, EnvelopeMonitor, geometry_pair, relative_geometry
from dualdome.units import FOOT
from dualdome.vehicle.prescribed import LaggedConstantRates, PrescribedVehicle
from dualdome.vehicle.state import VehicleState
from wgs84_oracle import TangentPlane, ned_axes, transport_rate

PLANE = TangentPlane()


def state(name, pos, vel, euler=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), eye=(0.0, 0.0, 0.0), t=0.0,
          omega_dot=(0.0, 0.0, 0.0), nz=1.0, ny=0.0, roc=None):
    """A state at ``pos``, ``vel``, ``euler``, ``omega`` given relative to the tangent plane T."""
    vel = np.asarray(vel, float)
    p = PLANE.place(pos, vel, euler, omega)
    c = p["dcm_body_from_ned"]
    return VehicleState(
        t=t, position_ned=np.asarray(pos, float), latitude=p["latitude"], longitude=p["longitude"],
        altitude=p["altitude"], velocity_ned=p["velocity_ned"], velocity_body=c @ p["velocity_ned"],
        quat_body_from_ned=quat_from_dcm(c), omega_body=p["omega_body"],
        omega_dot_body=np.asarray(omega_dot, float), load_factor_normal=nz, load_factor_lateral=ny, mach=0.9,
        true_airspeed=float(np.linalg.norm(vel)), angle_of_attack=0.0, sideslip=0.0,
        rate_of_climb=-vel[2] if roc is None else roc, eye_body=np.asarray(eye, float), name=name,
        position_ecef=p["position_ecef"], velocity_ecef=p["velocity_ecef"])


def own_ned_from_t(s):
    """DCM T -> the own local NED of state ``s``."""
    return ned_axes(s.latitude, s.longitude) @ PLANE.t_from_ecef.T


def scipy_dcm_ned_from_body(euler):
    phi, theta, psi = euler
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()   # active body -> NED


def test_against_an_independent_computation():
    rng = np.random.default_rng(7)
    for _ in range(50):
        e_own = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        e_tgt = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        eye = rng.normal(size=3)
        own_pos, own_vel, omega = rng.normal(size=3) * 3000, rng.normal(size=3) * 200, rng.normal(size=3)
        tgt_pos, tgt_vel = rng.normal(size=3) * 3000, rng.normal(size=3) * 200
        own = state("A", own_pos, own_vel, e_own, omega=omega, eye=eye)
        tgt = state("B", tgt_pos, tgt_vel, e_tgt)
        g = relative_geometry(own, tgt)
        r_own = scipy_dcm_ned_from_body(e_own)
        r_tgt = scipy_dcm_ned_from_body(e_tgt)
        r = tgt_pos - (own_pos + r_own @ eye)                  # all in the Earth-fixed T
        los_ned = r / np.linalg.norm(r)
        los_body = r_own.T @ los_ned
        assert g.range == pytest.approx(np.linalg.norm(r), rel=1e-12)
        np.testing.assert_allclose(g.los_ned, own_ned_from_t(own) @ los_ned, atol=1e-12)
        np.testing.assert_allclose(g.los_body, los_body, atol=1e-12)
        assert g.antenna_train == pytest.approx(math.acos(np.clip(los_body[0], -1, 1)), abs=1e-7)
        assert g.aspect == pytest.approx(math.acos(np.clip(r_tgt[:, 0] @ los_ned, -1, 1)), abs=1e-7)
        v_eye = own_vel + r_own @ np.cross(omega, eye)
        assert g.range_rate == pytest.approx(los_ned @ (tgt_vel - v_eye), abs=1e-9)
        # The LOS frame's x axis is the LOS; the target attitude composes back.
        np.testing.assert_allclose(g.dcm_los_from_body @ g.los_body, [1.0, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(g.dcm_target_from_los @ g.dcm_los_from_body @ r_own.T, r_tgt.T, atol=1e-12)


def test_hand_placed_configurations():
    own = state("A", [0, 0, -7000], [300, 0, 0])
    ahead_same_way = relative_geometry(own, state("B", [1000, 0, -7000], [300, 0, 0]))
    assert ahead_same_way.range == pytest.approx(1000.0)
    assert ahead_same_way.range_rate == pytest.approx(0.0, abs=1e-12)
    assert ahead_same_way.antenna_train == pytest.approx(0.0, abs=1e-12)
    assert ahead_same_way.aspect == pytest.approx(0.0, abs=1e-12)       # looking at its tail
    np.testing.assert_allclose(ahead_same_way.dcm_target_from_los, np.eye(3), atol=1e-12)
    head_on = relative_geometry(own, state("B", [1000, 0, -7000], [-300, 0, 0], (0, 0, math.pi)))
    assert head_on.aspect == pytest.approx(math.pi, abs=1e-7)
    assert head_on.range_rate == pytest.approx(-600.0)
    abeam = relative_geometry(own, state("B", [0, 500, -7500], [300, 0, 0]))
    assert abeam.azimuth == pytest.approx(math.pi / 2)
    assert abeam.elevation == pytest.approx(math.pi / 4)                # 500 m up (NED z < 0)
    assert abeam.antenna_train == pytest.approx(math.pi / 2)
    # A target flying beside us, seen at 90 deg azimuth, shows its left side: in the LOS frame
    # (x along the LOS, to the right), its nose points along -y of the LOS frame.
    nose_in_los = abeam.dcm_target_from_los.T @ np.array([1.0, 0.0, 0.0])
    assert nose_in_los[0] == pytest.approx(0.0, abs=1e-12)
    assert nose_in_los[1] == pytest.approx(-1.0)


def prescribed_pair():
    a = PrescribedVehicle(LaggedConstantRates((0.6, 0.25, 0.1), lag=0.5), "A", dt=1 / 200,
                          eye_body=(4.0, 0.0, -0.8))
    b = PrescribedVehicle(LaggedConstantRates((-0.3, 0.15, -0.05), lag=0.3), "B", dt=1 / 200)
    sa = a.initialize(altitude=7000.0, speed=300.0)
    sb = b.initialize(altitude=7600.0, speed=280.0, position_ned=(2500.0, 900.0, 0.0), heading=2.5)
    return a, b, [(sa, sb)] + [(a.step(), b.step()) for _ in range(600)]


def test_rates_match_finite_differences_along_two_trajectories():
    a, _, pairs = prescribed_pair()
    dt = a.dt
    geos = [relative_geometry(sa, sb) for sa, sb in pairs]
    for k in range(50, 590, 60):
        g0, g, g1 = geos[k - 1], geos[k], geos[k + 1]
        fd = lambda attr: (getattr(g1, attr) - getattr(g0, attr)) / (2 * dt)
        assert g.range_rate == pytest.approx(fd("range"), rel=1e-5, abs=1e-3)
        assert g.azimuth_rate == pytest.approx(fd("azimuth"), rel=1e-4, abs=1e-5)
        assert g.elevation_rate == pytest.approx(fd("elevation"), rel=1e-4, abs=1e-5)
        # LOS angular velocity = u x du/dt (the part of the rate that moves the direction).
        np.testing.assert_allclose(g.los_rate_ned, np.cross(g.los_ned, fd("los_ned")), atol=1e-5)
        np.testing.assert_allclose(g.los_rate_body, np.cross(g.los_body, fd("los_body")), atol=1e-4)
    assert max(abs(g.azimuth_rate) for g in geos) > 0.1     # the test really turns the LOS


def test_pair_is_symmetric_in_range():
    _, _, pairs = prescribed_pair()
    sa, sb = pairs[300]
    gab, gba = geometry_pair(sa, sb)
    assert gab.own == "A" and gab.target == "B" and gba.own == "B"
    # Only A has an eye offset: the ranges differ by at most its length, the CG-CG range agrees.
    assert abs(gab.range - gba.range) <= np.linalg.norm(sa.eye_body) + 1e-9
    cg_range = np.linalg.norm(sb.position_ecef - sa.position_ecef)
    assert gba.range == pytest.approx(np.linalg.norm(sa.position_ecef - sb.position_ecef), rel=1e-12)
    assert cg_range == pytest.approx(gba.range, rel=1e-12)


def test_bad_geometry_input():
    own = state("A", [0, 0, -7000], [300, 0, 0])
    with pytest.raises(DualdomeInputError, match="^target:"):
        relative_geometry(own, state("B", [0, 0, -7000], [300, 0, 0]))
    with pytest.raises(DualdomeInputError, match="^target:.*step both"):
        relative_geometry(own, state("B", [100, 0, -7000], [300, 0, 0], t=0.5))


def test_table1_limits_are_the_papers():
    assert TABLE1_LIMITS["p"] == (-8.0, 8.0) and TABLE1_LIMITS["p_dot"] == (-10.0, 10.0)
    assert TABLE1_LIMITS["q"][1] == 3.0 and TABLE1_LIMITS["r_dot"][1] == 3.0
    assert TABLE1_LIMITS["range"] == pytest.approx((91.44, 13716.0))
    assert TABLE1_LIMITS["range_rate"][1] == pytest.approx(1828.8)
    assert TABLE1_LIMITS["load_factor_normal"] == (-3.0, 10.0)
    assert TABLE1_LIMITS["rate_of_climb"][1] == pytest.approx(2000 * FOOT)
    assert TABLE1_LIMITS["relative_rate_of_climb"][1] == pytest.approx(3000 * FOOT)


def test_envelope_records_exceedance_intervals():
    mon = EnvelopeMonitor()
    b = lambda t: state("B", [3000, 0, -7000], [250, 0, 0], t=t)
    # Frames 0-1 inside, 2-4 rolling at 9 then 9.5 then 8.5 rad/s, 5 inside again.
    for k, p in enumerate([1.0, 7.9, 9.0, 9.5, 8.5, 2.0]):
        t = 0.1 * k
        now = mon.check(state("A", [0, 0, -7000], [300, 0, 0], omega=(p, 0, 0), t=t), b(t))
        assert now == (["p"] if p > 8.0 else [])
    (ex,) = mon.exceedances
    assert (ex.quantity, ex.vehicle, ex.frames) == ("p", "A", 3)
    assert ex.t_start == pytest.approx(0.2) and ex.t_end == pytest.approx(0.5)
    assert ex.worst == 9.5 and ex.limit == 8.0
    assert mon.frames_checked == 6 and not mon.within_envelope
    assert "A p:" in mon.summary()


def test_envelope_pair_quantities_and_load_factors():
    mon = EnvelopeMonitor()
    a = state("A", [0, 0, -7000], [300, 0, 0], nz=-3.5, roc=0.0)
    close = state("B", [50, 0, -7000], [300, 0, 0], roc=0.0)             # 164 ft: inside 300 ft
    assert set(mon.check(a, close)) == {"load_factor_normal", "range"}
    climbing = state("B", [5000, 0, -7000], [300, 0, 0], roc=950.0)    # 3117 ft/s climb
    assert set(mon.check(a, climbing)) == {"load_factor_normal", "rate_of_climb", "relative_rate_of_climb"}
    open_ex = [e for e in mon.exceedances if e.t_end is None]
    assert {(e.quantity, e.vehicle) for e in open_ex} >= {("load_factor_normal", "A"), ("rate_of_climb", "B")}
    nominal = EnvelopeMonitor()
    nominal.check(state("A", [0, 0, -7000], [300, 0, 0]), state("B", [3000, 0, -7000], [250, 0, 0]))
    assert nominal.within_envelope and "respected" in nominal.summary()


def test_envelope_rejects_bad_limits():
    with pytest.raises(DualdomeInputError, match="^limits:"):
        EnvelopeMonitor(limits={"speed": (0, 1)})
    with pytest.raises(DualdomeInputError, match="^limits:"):
        EnvelopeMonitor(limits={"p": (8.0, -8.0)})


def test_envelope_refuses_a_non_finite_value():
    mon = EnvelopeMonitor()
    bad = state("A", [0, 0, -7000], [300, 0, 0], omega=(float("nan"), 0, 0))
    b = state("B", [3000, 0, -7000], [250, 0, 0])
    with pytest.raises(DualdomeInputError, match="^target: non-finite"):
        relative_geometry(bad, b)
    g = relative_geometry(state("A", [0, 0, -7000], [300, 0, 0]), b)
    with pytest.raises(DualdomeInputError, match="^p: non-finite"):
        mon.check(bad, b, g)


def test_straight_line_fly_by_matches_the_closed_form():
    # Target passing abeam at miss distance d and relative speed v (classical fly-by):
    # range = sqrt(d^2 + (v t)^2), range rate = v^2 t / range, LOS rate = v d / range^2 about down.
    d, v = 1500.0, 400.0
    for t in (-5.0, -1.0, 0.0, 0.7, 3.0):
        own = state("A", [250.0 * t, 0.0, -7000.0], [250.0, 0.0, 0.0], t=t)
        tgt = state("B", [250.0 * t + v * t, d, -7000.0], [250.0 + v, 0.0, 0.0], t=t)
        g = relative_geometry(own, tgt)
        rng = math.hypot(d, v * t)
        assert g.range == pytest.approx(rng, rel=1e-12)
        assert g.range_rate == pytest.approx(v * v * t / rng, abs=1e-9)
        # The closed form is relative to the Earth-fixed T; los_rate_ned is relative to the own
        # local NED, which turns at the transport rate w_ne: less w_ne's part normal to the LOS.
        w_ne = transport_rate(own.latitude, own.altitude, own.velocity_ned)
        u = g.los_ned
        expected = own_ned_from_t(own) @ np.array([0.0, 0.0, -v * d / rng**2]) - (w_ne - (w_ne @ u) * u)
        np.testing.assert_allclose(g.los_rate_ned, expected, atol=1e-12)
        assert g.azimuth == pytest.approx(math.atan2(d, v * t), abs=1e-12)
        assert g.azimuth_rate == pytest.approx(-v * d / rng**2, rel=1e-9)
