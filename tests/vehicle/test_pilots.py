"""Pilots: outer loops and steering against closed forms; the maneuvers flown in JSBSim's F-16.

Truths used:
* lift-vector steering against the coordinated-turn relations (bank = atan(a_lat / g),
  n = 1 / cos(bank)) and plain vector algebra;
* the in-plane roll angle against the Euler roll angle of an attitude built from
  3-2-1 angles (it must equal phi at every pitch, including the vertical);
* the flown maneuvers against their geometry: a loop turns the body 360 deg about its
  pitch axis (the integral of q) and comes back to its heading, a split S reverses the
  heading and loses height, a spiral turns the stated heading change and descends;
  the peak normal load factor against the paper's 4 g (Section 8.4) and twice it;
* the saved profiles against an independent replay: the recorded body rates integrated
  by the prescribed-motion vehicle must give back JSBSim's own attitude.
"""

import inspect
import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_euler321, dcm_from_quat, quat_from_euler321
from dualdome.units import FOOT, G0
from dualdome.vehicle import pilots as P
from dualdome.vehicle.state import VehicleState
from dualdome.studies import maneuvers as M

TOL_G = 0.5   # the brief's tolerance on the peak load factor, g


def make_state(phi=0.0, theta=0.0, psi=0.0, speed=300.0, gamma=None, nz=1.0, t=0.0):
    """A VehicleState with the given attitude; velocity along the nose unless gamma is given."""
    c = dcm_from_euler321(phi, theta, psi)
    if gamma is None:
        v_ned = c.T @ np.array([speed, 0.0, 0.0])
    else:
        v_ned = speed * np.array([math.cos(gamma) * math.cos(psi), math.cos(gamma) * math.sin(psi),
                                  -math.sin(gamma)])
    return VehicleState(t=t, position_ned=np.zeros(3), latitude=0.0, longitude=0.0, altitude=5000.0,
                        velocity_ned=v_ned, velocity_body=c @ v_ned,
                        quat_body_from_ned=quat_from_euler321(phi, theta, psi),
                        omega_body=np.zeros(3), omega_dot_body=np.zeros(3), load_factor_normal=nz,
                        load_factor_lateral=0.0, mach=0.9, true_airspeed=speed, angle_of_attack=0.0,
                        sideslip=0.0, rate_of_climb=float(-v_ned[2]))


def angle_between(a, b):
    a = np.asarray(a) / np.linalg.norm(a)
    b = np.asarray(b) / np.linalg.norm(b)
    return math.acos(float(np.clip(a @ b, -1.0, 1.0)))


# ============================================================================ outer loops
def test_controls_keywords_are_those_of_the_jsbsim_vehicle():
    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    params = set(inspect.signature(JSBSimVehicle.set_controls).parameters) - {"self"}
    assert set(P.Controls().as_kwargs()) == params


def test_load_factor_loop_pulls_for_more_g_and_pushes_for_less():
    gains, mem = P.LoopGains(), P.LoopMemory()
    low = make_state(nz=1.0)
    pull, mem_pull = P.elevator_for_load_factor(3.0, low, mem, 0.01, gains)
    push, _ = P.elevator_for_load_factor(0.0, make_state(nz=1.0), mem, 0.01, gains)
    assert pull < 0.0 < push                       # JSBSim sign: stick aft is negative
    assert mem_pull.nz_integral > mem.nz_integral  # integrates the positive error
    assert mem.nz_integral == 0.0                  # the input memory is left alone


def test_load_factor_loop_respects_the_fcs_stick_limits_without_windup():
    gains = P.LoopGains()
    lo, hi = P.ELEVATOR_LIMITS
    mem = P.LoopMemory(nz_integral=2.0)            # already asking far beyond full aft stick
    elevator, new = P.elevator_for_load_factor(9.0, make_state(nz=5.0), mem, 0.1, gains)
    assert elevator == lo
    assert new.nz_integral == mem.nz_integral      # saturated and pushing further: frozen
    mem = P.LoopMemory(nz_integral=-2.0)
    elevator, new = P.elevator_for_load_factor(-3.0, make_state(nz=1.0), mem, 0.1, gains)
    assert elevator == hi
    assert new.nz_integral == mem.nz_integral


def test_throttle_loop_stays_in_range_and_integrates_toward_the_error():
    gains = P.LoopGains()
    thr, mem = P.throttle_for_speed(350.0, 300.0, P.LoopMemory(throttle_integral=0.95), 10.0, gains)
    assert thr == 1.0 and mem.throttle_integral == 1.0
    thr, mem = P.throttle_for_speed(250.0, 300.0, P.LoopMemory(throttle_integral=0.5), 0.1, gains)
    assert 0.0 <= thr < 0.5 and mem.throttle_integral < 0.5


def test_aileron_for_roll_rate_inverts_the_fcs_roll_gain():
    assert P.aileron_for_roll_rate(math.radians(60)) == pytest.approx(math.radians(60) * 0.31821)
    assert P.aileron_for_roll_rate(100.0) == 1.0 and P.aileron_for_roll_rate(-100.0) == -1.0


def test_roll_rate_for_bank_takes_the_short_way_round():
    gains = P.LoopGains()
    p = P.roll_rate_for_bank(math.radians(-170), math.radians(170), 10.0, gains)
    assert p == pytest.approx(gains.roll_kp * math.radians(20))


# ============================================================================ steering
def test_steering_with_no_demand_flies_one_g_wings_level():
    nz, p = P.lift_vector_steering(np.zeros(3), make_state(), 9.0, 3.0, P.LoopGains())
    assert nz == pytest.approx(1.0) and p == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bank_deg", [20.0, 45.0, 70.0])
def test_steering_in_a_coordinated_turn_asks_for_one_over_cos_bank(bank_deg):
    # Level turn to the right at bank b: horizontal acceleration g tan(b) to the right.
    b = math.radians(bank_deg)
    psi = math.radians(30.0)
    right = np.array([-math.sin(psi), math.cos(psi), 0.0])
    accel = G0 * math.tan(b) * right
    banked = make_state(phi=b, psi=psi)
    nz, p = P.lift_vector_steering(accel, banked, 9.0, 3.0, P.LoopGains())
    assert nz == pytest.approx(1.0 / math.cos(b), rel=1e-9)
    assert p == pytest.approx(0.0, abs=1e-9)
    # From wings level the same demand is a roll to the right by the bank angle.
    nz0, p0 = P.lift_vector_steering(accel, make_state(psi=psi), 9.0, 10.0, P.LoopGains())
    assert p0 == pytest.approx(P.LoopGains().roll_kp * b, rel=1e-9)
    assert nz0 == pytest.approx(1.0, rel=1e-9)     # the part of f along today's lift: g


def test_steering_limits_load_factor_and_never_asks_for_negative_g():
    up = np.array([0.0, 0.0, -20 * G0])
    nz, _ = P.lift_vector_steering(up, make_state(), 6.0, 3.0, P.LoopGains())
    assert nz == 6.0
    down = np.array([0.0, 0.0, 3 * G0])
    nz, _ = P.lift_vector_steering(down, make_state(), 6.0, 3.0, P.LoopGains())
    assert nz == 0.0


def test_level_flight_accel_returns_gamma_at_the_bandwidth():
    s = make_state(theta=0.1, gamma=0.1, speed=250.0)
    a = P.level_flight_accel(s, 0.0, bandwidth=0.5)
    assert a[2] == pytest.approx(250.0 * 0.5 * 0.1)   # downward, V * bw * gamma
    assert np.hypot(a[0], a[1]) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("theta_deg", [0.0, 40.0, 89.0, 90.0, 120.0])
@pytest.mark.parametrize("phi_deg", [-30.0, 0.0, 25.0])
def test_roll_in_plane_equals_the_euler_roll_at_any_pitch(theta_deg, phi_deg):
    psi = math.radians(35.0)
    phi, theta = math.radians(phi_deg), math.radians(theta_deg)
    s = make_state(phi=phi, theta=theta, psi=psi)
    right_of_heading = np.array([-math.sin(psi), math.cos(psi), 0.0])
    assert P.roll_angle_in_plane(s, right_of_heading) == pytest.approx(phi, abs=1e-9)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 90.0, 150.0, -60.0])
def test_angle_in_plane_measures_the_turn_of_the_velocity(angle_deg):
    e1 = np.array([1.0, 0.0, 0.0])
    n = np.array([0.0, 1.0, 0.0])      # pitch axis to the right: positive turn is up
    a = math.radians(angle_deg)
    v = 250.0 * np.array([math.cos(a), 0.0, -math.sin(a)])
    assert P.angle_in_plane(v, e1, n) == pytest.approx(a, abs=1e-12)


def test_heading_frame_offset_round_trips():
    s = make_state(psi=math.radians(-120.0))
    off = np.array([-150.0, 80.0, -20.0])
    ned = P.heading_frame_offset(s, off)
    assert np.linalg.norm(ned) == pytest.approx(np.linalg.norm(off))
    assert P._ned_to_heading(ned, P.track_angle(s)) == pytest.approx(off)


# ============================================================================ pilot contract
def test_law_is_pure_and_controls_keeps_the_memory():
    pilot = P.Loop()
    s = make_state(t=0.0)
    m0 = pilot.initial_memory(s)
    before = repr(m0)                              # arrays and NaN included
    c1, m1 = pilot.law(s, None, m0)
    c2, m2 = pilot.law(s, None, m0)
    assert c1 == c2 and repr(m1) == repr(m2)
    assert repr(m0) == before                      # law left its input alone
    assert pilot.memory is None and pilot.phases == []
    pilot.controls(s)
    assert pilot.memory is not None and pilot.phase == "level entry"
    assert [p.name for p in pilot.phases] == ["level entry"]
    pilot.reset()
    assert pilot.memory is None and pilot.phases == []


def test_cruise_initial_memory_does_not_change_the_pilot():
    pilot = P.Cruise()
    pilot.initial_memory(make_state(psi=1.0))
    assert pilot.altitude is None and pilot.track is None and pilot.speed is None


def test_scaled_doubles_load_factor_roll_rate_and_onset():
    for cls in (P.Loop, P.SplitS, P.Spiral):
        one, two = cls.scaled(1.0), cls.scaled(2.0)
        assert two.load_factor == 2 * one.load_factor == 8.0
        assert two.roll_rate == pytest.approx(2 * one.roll_rate)
        assert two.onset == pytest.approx(2 * one.onset)


@pytest.mark.parametrize("make, field", [
    (lambda: P.Loop(load_factor=0.5), "load_factor"),
    (lambda: P.Loop(load_factor=12.0), "load_factor"),
    (lambda: P.SplitS(roll_rate=-1.0), "roll_rate"),
    (lambda: P.Spiral(direction=0), "direction"),
    (lambda: P.Spiral(descent_angle=0.3), "descent_angle"),
    (lambda: P.Loop.scaled(0.0), "amplitude"),
    (lambda: P.Pursuit(mode="sideways"), "mode"),
    (lambda: P.Pursuit(tracking_range=-5.0), "tracking_range"),
    (lambda: P.Formation(offset=(1.0, 2.0)), "offset"),
    (lambda: P.Formation(offset=(1.0, float("nan"), 0.0)), "offset"),
    (lambda: P.Cruise(bank=2.0), "bank"),
    (lambda: P.Cruise(duration=0.0), "duration"),
    (lambda: P.Sequence([]), "maneuvers"),
    (lambda: P.Sequence([P.Loop()], labels=["a", "b"]), "labels"),
])
def test_bad_arguments_name_the_field(make, field):
    with pytest.raises(DualdomeInputError, match=f"^{field}:"):
        make()


def test_two_aircraft_pilots_need_the_other_state():
    s = make_state()
    for pilot in (P.Pursuit(), P.Formation()):
        with pytest.raises(DualdomeInputError, match="^other_state:"):
            pilot.controls(s)


# ============================================================================ flown maneuvers
@pytest.fixture(scope="module")
def flown():
    """Each of the six single-maneuver cases flown once in JSBSim (about 5 s in all)."""
    return {name: M.fly_case(name) for name in M.SHIPPED}


CASE_PHASES = {"loop": P.Loop.PHASES, "split_s": P.SplitS.PHASES, "spiral": P.Spiral.PHASES}


@pytest.mark.parametrize("name", M.SHIPPED)
def test_maneuver_completes_its_phases_in_order(flown, name):
    rec = flown[name]
    assert rec.completed
    assert tuple(rec.phase_names()) == CASE_PHASES[M.CASES[name].kind]
    for a, b in zip(rec.phases, rec.phases[1:]):
        assert a.t_end == b.t_start and a.t_end > a.t_start
    assert rec.phases[0].t_start == 0.0
    assert rec.phases[-1].t_end == pytest.approx(rec.t[-1], abs=1.01 * (rec.t[1] - rec.t[0]))


@pytest.mark.parametrize("name", M.SHIPPED)
def test_maneuver_starts_trimmed_at_mach_one(flown, name):
    rec = flown[name]
    assert rec.mach[0] == pytest.approx(1.0, abs=1e-6)
    assert rec.load_factor[0] == pytest.approx(1.0, abs=0.02)
    assert np.abs(rec.omega_body[0]).max() < 1e-3


@pytest.mark.parametrize("name", M.SHIPPED)
def test_peak_load_factor_is_four_g_or_twice_it(flown, name):
    """Section 8.4: "normal acceleration did not exceed 4g", and twice the amplitude."""
    target = 4.0 * M.CASES[name].amplitude
    assert flown[name].peak_load_factor() == pytest.approx(target, abs=TOL_G)


@pytest.mark.parametrize("name", ["loop_4g", "loop_8g"])
def test_loop_turns_the_body_once_round_its_pitch_axis(flown, name):
    rec = flown[name]
    pull = rec.phase_mask("pull-up") | rec.phase_mask("over the top") | rec.phase_mask("pull-out")
    turned = np.trapezoid(rec.omega_body[pull, 1], rec.t[pull])
    assert turned == pytest.approx(2 * math.pi, abs=math.radians(30))   # the exit margin is < 30 deg
    assert turned < 2 * math.pi
    whole = np.trapezoid(rec.omega_body[:, 1], rec.t)
    assert whole == pytest.approx(2 * math.pi, abs=math.radians(3))
    euler = rec.euler
    assert abs(P.wrap_angle(euler[-1, 2] - euler[0, 2])) < math.radians(2)   # same heading
    assert abs(euler[-1, 0]) < math.radians(2)                               # wings level
    assert euler[:, 1].max() > math.radians(85)                              # nose through the vertical
    top = np.argmax(rec.altitude)
    assert abs(euler[top, 0]) > math.radians(170)                            # inverted at the top


@pytest.mark.parametrize("name", ["split_s_4g", "split_s_8g"])
def test_split_s_reverses_heading_and_loses_height(flown, name):
    rec = flown[name]
    euler = rec.euler
    assert abs(P.wrap_angle(euler[-1, 2] - euler[0, 2] - math.pi)) < math.radians(5)
    assert abs(euler[-1, 0]) < math.radians(3) and abs(euler[-1, 1]) < math.radians(5)
    roll_end = rec.phases[1].t_end
    assert abs(euler[np.searchsorted(rec.t, roll_end), 0]) > math.radians(165)   # inverted
    assert rec.altitude[-1] < rec.altitude[0] - 1000.0


@pytest.mark.parametrize("name", ["spiral_4g", "spiral_8g"])
def test_spiral_turns_a_full_circle_descending(flown, name):
    rec = flown[name]
    euler = rec.euler
    spiral = rec.phase_mask("spiral")
    psi = np.unwrap(euler[:, 2])
    assert psi[-1] - psi[0] == pytest.approx(2 * math.pi, abs=math.radians(20))  # turn + roll-out
    sink_rate = -np.gradient(rec.altitude, rec.t)[spiral]
    assert np.median(sink_rate) > 0.0
    assert rec.altitude[-1] < rec.altitude[0] - 1000.0
    assert np.median(np.abs(euler[spiral, 0])) > math.radians(70)   # steep bank


@pytest.mark.parametrize("name", ["loop_4g", "split_s_8g", "spiral_4g"])
def test_saved_profile_replays_to_jsbsims_attitude(flown, name, tmp_path):
    from dualdome.vehicle.prescribed import PrescribedVehicle, RecordedRates

    rec = flown[name]
    path = rec.save(tmp_path / f"{name}.csv", digits=17)
    rates = RecordedRates.from_file(path)
    np.testing.assert_array_equal(rates.t, rec.t)
    np.testing.assert_array_equal(rates.omega, rec.omega_body)
    phi, theta, psi = rec.euler[0]
    replay = PrescribedVehicle(rates, dt=rec.t[1] - rec.t[0])
    replay.initialize(altitude=rec.altitude[0], mach=1.0, heading=psi, pitch=theta, roll=phi)
    for _ in range(rec.t.size - 1):
        s = replay.step()
    c_replay = dcm_from_quat(s.quat_body_from_ned)
    c_jsbsim = dcm_from_quat(rec.quat_body_from_ned[-1])
    err = math.acos(float(np.clip((np.trace(c_replay @ c_jsbsim.T) - 1) / 2, -1, 1)))
    # JSBSim's p, q, r are relative to the Earth, the attitude to the local level: the
    # transport rate (V / R, ~5e-5 rad/s) and the step's sampling leave well under a degree.
    assert err < math.radians(1.0)


def test_csv_and_npz_round_trip_with_phases(flown, tmp_path):
    rec = flown["split_s_4g"]
    for suffix in (".csv", ".npz"):
        back = M.load_profile(rec.save(tmp_path / f"p{suffix}", digits=17))
        assert back.phase_names() == rec.phase_names()
        np.testing.assert_allclose(back.omega_body, rec.omega_body, rtol=0, atol=0)
        np.testing.assert_allclose(back.load_factor, rec.load_factor, rtol=0, atol=0)
        for a, b in zip(back.phases, rec.phases):
            # CSV phases are rebuilt from per-sample labels: exact at the sample times.
            assert a.t_start == pytest.approx(b.t_start, abs=rec.t[1] - rec.t[0])


def test_scaled_rates_double_p_q_r(flown):
    rec = flown["loop_4g"]
    t, w, wd = rec.scaled_rates(2.0)
    np.testing.assert_array_equal(w, 2 * rec.omega_body)
    np.testing.assert_array_equal(wd, 2 * rec.omega_dot_body)
    with pytest.raises(DualdomeInputError, match="^factor:"):
        rec.scaled_rates(-1.0)


# ============================================================================ shipped data
@pytest.mark.parametrize("name", M.SHIPPED)
def test_shipped_profiles_meet_the_spec_and_replay(name):
    from dualdome.vehicle.prescribed import RecordedRates

    rec = M.load_profile(name)
    case = M.CASES[name]
    assert tuple(rec.phase_names()) == CASE_PHASES[case.kind]
    assert rec.peak_load_factor() == pytest.approx(4.0 * case.amplitude, abs=TOL_G)
    assert rec.altitude[0] == pytest.approx(case.altitude, abs=1.0)
    assert rec.mach[0] == pytest.approx(case.mach, abs=1e-4)
    assert np.allclose(np.linalg.norm(rec.quat_body_from_ned, axis=1), 1.0, atol=1e-6)
    rates = RecordedRates.from_file(M.PROFILE_DIR / f"{name}.csv")
    assert rates.duration == pytest.approx(rec.t[-1])


def test_shipped_index_matches_the_cases():
    import tomllib

    index = tomllib.loads((M.PROFILE_DIR / "index.toml").read_text())
    assert set(index) == set(M.SHIPPED)
    for name, entry in index.items():
        case = M.CASES[name]
        assert entry["start_altitude_ft"] * FOOT == pytest.approx(case.altitude)
        assert entry["start_mach"] == case.mach
        assert entry["load_factor_command_g"] == 4.0 * case.amplitude
        assert (M.PROFILE_DIR / entry["file"]).is_file()


def test_unknown_case_and_profile_are_named():
    with pytest.raises(DualdomeInputError, match="^case:"):
        M.fly_case("barrel_roll")
    with pytest.raises(DualdomeInputError, match="^path:.*loop_4g"):
        M.load_profile("barrel_roll")
    with pytest.raises(DualdomeInputError, match="^kind:"):
        M.ManeuverCase("barrel_roll", 1.0, 3000.0).pilot()


def test_plot_names_every_phase_on_the_abscissa(tmp_path):
    rec = M.load_profile("split_s_4g")
    fig = M.plot_record(rec, tmp_path / "split_s.png")
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert texts == rec.phase_names()
    assert (tmp_path / "split_s.png").stat().st_size > 10_000


def test_sequence_flies_its_legs_back_to_back_with_prefixed_phases():
    from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle

    seq = P.Sequence([P.Cruise(duration=2.0), P.SplitS.scaled(2.0)], labels=["level", "split S"])
    rec = M.fly(seq, altitude=15_000 * FOOT, mach=1.0, t_max=60.0, name="seq",
                vehicle=JSBSimVehicle("f16", "A"))
    assert rec.completed and seq.done
    assert rec.phase_names() == ["level: cruise"] + [f"split S: {p}" for p in P.SplitS.PHASES]
    assert rec.phases[0].t_end == pytest.approx(2.0, abs=0.02)
    assert rec.peak_load_factor() == pytest.approx(8.0, abs=TOL_G)


def _moving_state(phi, theta, psi, position, omega=(0.0, 0.0, 0.0), eye=(4.0, 0.0, -0.8)):
    s = make_state(phi=phi, theta=theta, psi=psi, speed=250.0)
    s.position_ned = np.asarray(position, dtype=float)
    s.omega_body = np.asarray(omega, dtype=float)
    s.eye_body = np.asarray(eye, dtype=float)
    return s


def test_pursuit_kernel_agrees_with_the_readable_steps():
    own = _moving_state(0.3, 0.1, 0.2, (0.0, 0.0, -5000.0))
    tgt = _moving_state(-0.2, 0.05, 0.9, (1500.0, 400.0, -5200.0))
    for mode in ("pure", "lead"):
        pilot = P.Pursuit(mode=mode)
        nz, p, rng, v_los, speed = P._pursuit_nb(
            own.quat_body_from_ned, own.position_ned, own.velocity_ned, own.eye_body,
            tgt.position_ned, tgt.velocity_ned, mode == "lead", pilot.projectile_speed,
            pilot.pointing_gain, pilot.nz_max, pilot.p_max, pilot.gains.roll_kp)
        r = tgt.position_ned - own.eye_position_ned
        rel_v = tgt.velocity_ned - own.velocity_ned
        accel = P._pointing_accel(own, pilot.aim_vector(own, tgt),
                                  np.cross(r, rel_v) / (r @ r), pilot.pointing_gain)
        nz_ref, p_ref = P.lift_vector_steering(accel, own, pilot.nz_max, pilot.p_max, pilot.gains)
        assert rng == pytest.approx(np.linalg.norm(r), rel=1e-12)
        assert (nz, p) == pytest.approx((nz_ref, p_ref), rel=1e-9, abs=1e-12)
        assert v_los == pytest.approx(tgt.velocity_ned @ r / np.linalg.norm(r), rel=1e-12)
        assert speed == pytest.approx(250.0)


def test_formation_kernel_agrees_with_the_station_geometry():
    leader = _moving_state(0.5, 0.05, 1.2, (1000.0, -300.0, -6000.0), omega=(0.0, 0.04, 0.06))
    own = _moving_state(0.0, 0.0, 1.1, (900.0, -100.0, -6010.0))
    pilot = P.Formation()
    out = P._formation_nb(own.quat_body_from_ned, own.position_ned, own.velocity_ned,
                          leader.quat_body_from_ned, leader.position_ned, leader.velocity_ned,
                          leader.omega_body, pilot.offset, np.zeros(3), 0.1, True, pilot.bandwidth,
                          pilot.damping, pilot.integral_gain, pilot.INTEGRAL_LIMIT,
                          pilot.ALONG_TRACK_GAIN, pilot.nz_max, pilot.p_max, pilot.gains.roll_kp)
    nz, p, v_cmd, speed, distance, integral = out
    error = pilot.station_error(own, leader)
    assert distance == pytest.approx(np.linalg.norm(error), rel=1e-12)
    # One step of the integral: the error in the leader's heading frame times dt.
    assert integral == pytest.approx(P._ned_to_heading(error, P.track_angle(leader)) * 0.1, rel=1e-12)
    p_st, v_st, a_st = pilot.station(leader)
    wn, zeta = pilot.bandwidth, pilot.damping
    accel = (a_st + wn * wn * error + 2 * zeta * wn * (v_st - own.velocity_ned)
             + pilot.integral_gain * P.heading_frame_offset(leader, integral))
    assert (nz, p) == pytest.approx(P.lift_vector_steering(accel, own, pilot.nz_max, pilot.p_max,
                                                           pilot.gains), rel=1e-9)


def test_compiled_hypot_is_pythons_bit_for_bit():
    # The legs kernel computes the flight-path angle itself: its hypot must be math.hypot's.
    rng = np.random.default_rng(11)
    a = rng.normal(size=20000) * 10.0 ** rng.uniform(-6, 6, size=20000)
    b = rng.normal(size=20000) * 10.0 ** rng.uniform(-6, 6, size=20000)
    assert all(P._hypot_nb(x, y) == math.hypot(x, y) for x, y in zip(a, b))
    for x, y in [(3.0, 4.0), (0.0, 0.0), (0.0, -5.0), (1e-300, 1e-300), (math.inf, 1.0)]:
        assert P._hypot_nb(x, y) == math.hypot(x, y)
    assert math.isnan(P._hypot_nb(math.nan, 1.0))
