"""The human pilot (dualdome.vehicle.human): stick shaping, signs on the JSBSim F-16, attitude hold.

Truths: the dead-zone and expo curve written out here by hand (values at chosen points); the
signs of the F-16's response (a held aft stick raises the nose, q > 0; right stick p > 0; right
pedal r > 0 with the sideslip negative, nose right of the wind; more throttle, more speed) measured
from JSBSim's states, not from the pilot; the attitude hold judged by the Euler angles of the
states against the ones at the moment the input stopped.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.vehicle.human import HOLD_PHASE, PILOT_PHASE, HumanPilot, shape_axis
from dualdome.vehicle.jsbsim_vehicle import JSBSimVehicle
from dualdome.vehicle.pilots import attitude_angles

DT = 1.0 / 120.0


# ---------------------------------------------------------------- shaping, by hand
@pytest.mark.parametrize("x, d, e, want", [
    (0.0, 0.05, 0.3, 0.0),
    (0.04, 0.05, 0.3, 0.0),                       # inside the dead zone
    (-0.05, 0.05, 0.3, 0.0),                      # its edge
    (1.0, 0.05, 0.3, 1.0),                        # full stick is full
    (-1.0, 0.05, 0.3, -1.0),
    (0.525, 0.05, 0.3, 0.7 * 0.5 + 0.3 * 0.125),  # u = (0.525 - 0.05) / 0.95 = 0.5
    (-0.525, 0.05, 0.3, -(0.7 * 0.5 + 0.3 * 0.125)),
    (0.5, 0.0, 0.0, 0.5),                         # linear, no dead zone
    (0.5, 0.0, 1.0, 0.125),                       # pure cubic
    (0.6, 0.2, 0.5, 0.5 * 0.5 + 0.5 * 0.125),     # u = 0.4 / 0.8 = 0.5
])
def test_dead_zone_and_expo_by_hand(x, d, e, want):
    assert shape_axis(x, d, e) == pytest.approx(want, abs=1e-15)


def test_shaped_axis_is_monotonic_and_odd():
    xs = np.linspace(-1.0, 1.0, 401)
    ys = np.array([shape_axis(x, 0.05, 0.3) for x in xs])
    assert np.all(np.diff(ys) >= 0.0)
    assert np.allclose(ys, -ys[::-1], atol=1e-15)


def _state(t=0.0, v=250.0, phi=0.0, theta=0.0):
    from dualdome.frames import quat_from_euler321
    from dualdome.vehicle.state import VehicleState

    return VehicleState(t=t, position_ned=np.zeros(3), latitude=0.6, longitude=-1.3, altitude=6000.0,
                        velocity_ned=np.array([v, 0.0, 0.0]), velocity_body=np.array([v, 0.0, 0.0]),
                        quat_body_from_ned=quat_from_euler321(phi, theta, 0.0), omega_body=np.zeros(3),
                        omega_dot_body=np.zeros(3), load_factor_normal=1.0, load_factor_lateral=0.0, mach=0.8,
                        true_airspeed=v, angle_of_attack=0.03, sideslip=0.0, rate_of_climb=0.0)


def test_inputs_map_to_jsbsim_signs():
    p = HumanPilot(dead_zone=0.0, expo=0.0)
    p.set_input(0.5, 0.25, 0.75, 0.6, 0.0)
    # Aft stick -> elevator < 0 (JSBSim: > 0 forward); right stick -> aileron > 0; right pedal ->
    # rudder < 0 (JSBSim: > 0 left pedal); throttle as given.
    assert p.command(_state()).tolist() == [-0.5, 0.25, -0.75, 0.6]
    assert p.phase == PILOT_PHASE
    q = HumanPilot(dead_zone=0.0, expo=0.0, invert_pitch=True)
    q.set_input(0.5, 0.0, 0.0, 0.6, 0.0)
    assert q.command(_state())[0] == 0.5


def test_stale_after_hold_after_s_of_simulated_time():
    p = HumanPilot(hold_after_s=1.0)
    assert p.stale(0.0)                                  # no input yet
    p.command(_state(0.0))
    assert p.phase == HOLD_PHASE
    p.set_input(0.0, 0.0, 0.0, 0.5, 0.5)
    p.command(_state(1.0))
    assert p.phase == PILOT_PHASE and not p.stale(1.5)
    p.command(_state(1.52))
    assert p.phase == HOLD_PHASE
    assert [ph.name for ph in p.phases] == [HOLD_PHASE, PILOT_PHASE, HOLD_PHASE]
    assert p.phases[1].t_start == 1.0 and p.phases[1].t_end == 1.52


@pytest.mark.parametrize("args, field", [
    ((1.5, 0.0, 0.0, 0.5, 0.0), "pitch"), ((0.0, -1.01, 0.0, 0.5, 0.0), "roll"),
    ((0.0, 0.0, math.nan, 0.5, 0.0), "yaw"), ((0.0, 0.0, 0.0, -0.1, 0.0), "throttle"),
    ((0.0, 0.0, 0.0, 0.5, math.inf), "t_s"), ((0.0, "up", 0.0, 0.5, 0.0), "roll"),
])
def test_bad_input_refused_naming_the_axis(args, field):
    p = HumanPilot()
    with pytest.raises(DualdomeInputError, match=rf"^{field}: "):
        p.set_input(*args)
    assert p.stale(0.0)                                  # nothing taken


@pytest.mark.parametrize("kw, field", [({"hold_after_s": 0.0}, "hold_after_s"), ({"dead_zone": 0.5}, "dead_zone"),
                                       ({"expo": 1.2}, "expo"), ({"hold_max_load_factor_g": 1.0},
                                                                  "hold_max_load_factor_g"),
                                       ({"invert_pitch": 1}, "invert_pitch")])
def test_bad_settings_refused_naming_them(kw, field):
    with pytest.raises(DualdomeInputError, match=rf"^{field}: "):
        HumanPilot(**kw)


# ---------------------------------------------------------------- the F-16's response
def fly(inputs, t_end, t_stop=math.inf, alt=6096.0, mach=0.8):
    """One F-16 flown by a HumanPilot: ``inputs`` (pitch, roll, yaw, throttle) sent every frame
    before ``t_stop`` (None: never); the states after each step and the pilot."""
    a = JSBSimVehicle("f16", "A", dt=DT)
    s = a.initialize(altitude=alt, mach=mach)
    p = HumanPilot(throttle_trim=a.controls()["throttle"])
    out = [s]
    while s.t < t_end - 1e-9:
        if inputs is not None and s.t < t_stop:
            p.set_input(*inputs, s.t)
        a.set_control_values(*p.command(s).tolist())
        s = a.step()
        out.append(s)
    return out, p


def test_aft_stick_raises_the_nose():
    states, _ = fly((0.5, 0.0, 0.0, 0.7), 1.0)
    q = np.array([s.omega_body[1] for s in states])
    assert q[-1] > 0.05 and np.mean(q) > 0.05                      # rad/s
    assert attitude_angles(states[-1])[1] > attitude_angles(states[0])[1] + math.radians(3)
    push, _ = fly((-0.5, 0.0, 0.0, 0.7), 1.0)
    assert push[-1].omega_body[1] < -0.05


def test_right_stick_rolls_right():
    states, _ = fly((0.0, 0.5, 0.0, 0.7), 1.0)
    assert np.mean([s.omega_body[0] for s in states]) > 0.3          # rad/s
    assert attitude_angles(states[-1])[0] > math.radians(20)


def test_right_pedal_yaws_right():
    states, _ = fly((0.0, 0.0, 0.5, 0.7), 1.0)
    # The nose swings right of the wind: r > 0 at first, the sideslip negative.
    assert np.mean([s.omega_body[2] for s in states[:60]]) > 0.0
    assert states[-1].sideslip < -1e-3


def test_more_throttle_more_speed():
    idle, _ = fly((0.0, 0.0, 0.0, 0.0), 4.0)
    full, _ = fly((0.0, 0.0, 0.0, 1.0), 4.0)
    assert full[-1].true_airspeed > idle[-1].true_airspeed + 5.0       # m/s


def test_the_state_carries_the_commands_flown():
    states, p = fly((0.5, -0.25, 0.0, 0.9), 0.1)
    c = states[-1].controls
    assert c.tolist() == [-shape_axis(0.5, 0.05, 0.3), -shape_axis(0.25, 0.05, 0.3), -0.0, 0.9]


# ---------------------------------------------------------------- attitude hold
def test_no_input_holds_the_trimmed_flight():
    states, p = fly(None, 20.0)
    assert p.phase == HOLD_PHASE and [ph.name for ph in p.phases] == [HOLD_PHASE]
    e0, e1 = attitude_angles(states[0]), attitude_angles(states[-1])
    assert abs(e1[0] - e0[0]) < math.radians(1) and abs(e1[1] - e0[1]) < math.radians(1)
    assert abs(states[-1].altitude - states[0].altitude) < 30.0                      # m
    assert abs(states[-1].true_airspeed - states[0].true_airspeed) < 2.0              # m/s


def test_stale_input_holds_the_bank_and_pitch_it_had():
    # Pull and roll for 1 s, then let go: the last input flies on for hold_after_s, then the
    # aircraft holds the attitude of that moment (a climbing right turn).
    states, p = fly((0.1, 0.15, 0.0, 0.8), 25.0, t_stop=1.0)
    t = np.array([s.t for s in states])
    euler = np.array([attitude_angles(s) for s in states])
    assert [ph.name for ph in p.phases] == [PILOT_PHASE, HOLD_PHASE]
    t_hold = p.phases[1].t_start
    assert t_hold == pytest.approx(1.0 + 1.0, abs=2 * DT)
    k = int(np.searchsorted(t, t_hold))
    phi0, theta0 = euler[k, 0], euler[k, 1]             # the attitude when the input went stale
    assert phi0 > math.radians(20) and theta0 > math.radians(1)
    late = t > t_hold + 8.0
    assert np.max(np.abs(euler[late, 0] - phi0)) < math.radians(1.5)
    assert np.max(np.abs(euler[late, 1] - theta0)) < math.radians(1.0)
    assert abs(states[-1].true_airspeed - states[k].true_airspeed) < 3.0               # m/s


def test_input_after_a_hold_takes_the_controls_back_at_once():
    p = HumanPilot(dead_zone=0.0, expo=0.0)
    p.command(_state(0.0))
    assert p.phase == HOLD_PHASE and p.hold is not None
    p.set_input(0.0, 1.0, 0.0, 0.3, 0.02)
    assert p.command(_state(0.02)).tolist() == [0.0, 1.0, 0.0, 0.3]
    assert p.phase == PILOT_PHASE and p.hold is None


def test_jsbsim_state_reports_the_trimmed_and_the_set_commands():
    a = JSBSimVehicle("f16", "A", dt=DT)
    s0 = a.initialize(altitude=6096.0, mach=0.8)
    set_now = a.controls()
    assert s0.controls.tolist() == [set_now[k] for k in ("elevator", "aileron", "rudder", "throttle")]
    assert 0.0 < s0.controls[3] <= 1.0                                # the trimmed throttle
    a.set_control_values(-0.2, 0.1, -0.05, 0.9)
    assert a.step().controls.tolist() == [-0.2, 0.1, -0.05, 0.9]
    a.set_controls(aileron=-0.3)
    assert a.step().controls.tolist() == [-0.2, -0.3, -0.05, 0.9]
