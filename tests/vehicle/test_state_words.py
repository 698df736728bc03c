"""VehicleState.words: the flat float64 layout (VEHICLE record) the kernels and the recorder use.

Truths: a state built field by field and one built from words give each other back (round trip);
the words map of the logged channels picks the same values as vehicle_values (a second route).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dualdome.frames import quat_from_euler321
from dualdome.sim.channels import vehicle_channels, vehicle_values, vehicle_words_map
from dualdome.vehicle.state import VEHICLE, W, VehicleState


def _state(**kw) -> VehicleState:
    rng = np.random.default_rng(7)
    v = lambda: rng.normal(size=3)          # noqa: E731
    args = dict(t=1.25, position_ned=v(), latitude=0.6, longitude=-1.3, altitude=9000.0, velocity_ned=v(),
                velocity_body=v(), quat_body_from_ned=quat_from_euler321(0.1, 0.2, 0.3), omega_body=v(),
                omega_dot_body=v(), load_factor_normal=1.5, load_factor_lateral=0.1, mach=0.9,
                true_airspeed=280.0, angle_of_attack=0.05, sideslip=0.01, rate_of_climb=3.0, eye_body=v(),
                name="A", position_ecef=v() * 1e6, velocity_ecef=v(), height_agl=8990.0, fuel=1200.0,
                on_ground=False)
    args.update(kw)
    return VehicleState(**args)


def test_words_round_trip_every_field():
    s = _state()
    back = VehicleState.from_words(s.words, "A")
    for f in dataclasses.fields(VehicleState):
        assert np.array_equal(np.asarray(getattr(back, f.name)), np.asarray(getattr(s, f.name))), f.name
    assert back.words.shape == (VEHICLE.words,)
    assert back.words[W["valid"]] == 1.0


def test_words_layout_follows_the_record():
    s = _state()
    w = s.words
    for f in VEHICLE.fields:
        if f.name in ("valid",):
            continue
        value = np.asarray(getattr(s, f.name), dtype=float).reshape(-1)
        assert np.array_equal(w[VEHICLE.words_of(f.name)], value), f.name


def test_assigning_a_field_of_a_words_state_updates_its_words():
    s = VehicleState.from_words(_state().words, "A")
    s.position_ned = np.array([1.0, 2.0, 3.0])
    assert np.array_equal(s.words[VEHICLE.words_of("position_ned")], [1.0, 2.0, 3.0])
    s2 = dataclasses.replace(s, t=9.0)
    assert s2.words[W["t"]] == 9.0 and s2.on_ground is False


def test_on_ground_and_fuel_travel_as_words():
    s = VehicleState.from_words(_state(on_ground=True, fuel=math.inf).words, "B")
    assert s.on_ground is True and s.fuel == math.inf and s.name == "B"


@pytest.mark.parametrize("fuel", [False, True])
def test_words_map_gives_the_values_of_vehicle_values(fuel):
    s = _state()
    values: dict = {}
    vehicle_values("A", s, "loop", values)
    mapped = vehicle_words_map("A", fuel=fuel)
    paths = [c.path for c in vehicle_channels("A", fuel=fuel) if not c.path.endswith("/phase")]
    assert [p for p, _ in mapped] == paths
    for path, sl in mapped:
        assert np.array_equal(s.words[sl], np.asarray(values[path], dtype=float).reshape(-1)), path


def test_controls_round_trip_through_the_words():
    controls = np.array([-0.3, 0.25, -0.125, 0.875])
    s = _state(controls=controls)
    w = s.words
    assert w.shape == (VEHICLE.words,) and np.array_equal(w[VEHICLE.words_of("controls")], controls)
    back = VehicleState.from_words(w, "A")
    assert np.array_equal(back.controls, controls) and np.array_equal(back.words, w)
    # The words before the controls kept their places (the 43 of the record before them).
    assert VEHICLE.words_of("controls") == slice(43, 47) and W["valid"] == 42
    assert np.array_equal(_state().controls, np.zeros(4))         # no controls: zeros


def test_controls_are_logged_as_vehicle_controls():
    ch = {c.path: c for c in vehicle_channels("A")}["A/vehicle/controls"]
    assert ch.shape == (4,) and ch.components == ("elevator", "aileron", "rudder", "throttle") and ch.unit == "1"
    values: dict = {}
    vehicle_values("A", _state(controls=np.array([0.1, 0.2, 0.3, 0.4])), "", values)
    assert np.array_equal(values["A/vehicle/controls"], [0.1, 0.2, 0.3, 0.4])
