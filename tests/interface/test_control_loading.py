"""The control loader (dualdome.interface.cockpit.ControlLoader, data/control_loading.toml).

Truths: the data file re-read here with tomllib and the force worked out by hand in its own
units (lbf, in, lbf/ft^2): the dynamic pressure 0.7 p M^2 with p the standard atmosphere's
defining pressures (U.S. Standard Atmosphere 1976: 101325 Pa at sea level, 22632.06 Pa at the
tropopause, 11 km geopotential, 11019 m geometric with its 6356766 m radius), the gradient interpolated by hand between the file's two neighbouring points, then
F = breakout sign(x) + gradient x travel. The frame kernel's stick_force against the same hand
computation through a whole CockpitDrives frame on a state carrying controls.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from dualdome import data_files as df
from dualdome.errors import DualdomeInputError
from dualdome.frames import quat_from_euler321
from dualdome.interface.cockpit import COCKPIT, CockpitDrives, ControlLoader, dynamic_pressure_nb
from dualdome.units import FOOT, INCH, POUND_FORCE
from dualdome.vehicle.state import VehicleState

FILE = tomllib.loads(df.packaged_path("control_loading.toml").read_text())
PSF_PA = POUND_FORCE / FOOT ** 2
AXES = ("pitch", "roll", "yaw")


def by_hand_lbf(x, q_psf):
    """Loader forces, lbf, worked out from the file's numbers: linear interpolation by hand."""
    g = FILE["gradient"]
    qs = g["dynamic_pressure_psf"]
    out = []
    for axis, xi in zip(AXES, x):
        table = g[f"{axis}_lbf_per_in"]
        if q_psf <= qs[0]:
            grad = table[0]
        elif q_psf >= qs[-1]:
            grad = table[-1]
        else:
            j = next(i for i in range(len(qs) - 1) if qs[i] <= q_psf <= qs[i + 1])
            w = (q_psf - qs[j]) / (qs[j + 1] - qs[j])
            grad = table[j] + w * (table[j + 1] - table[j])
        side = (xi > 0) - (xi < 0)
        out.append(FILE["breakout"][f"{axis}_lbf"] * side + grad * xi * FILE["travel"][f"{axis}_in"])
    return np.array(out)


# The tropopause of the U.S. Standard Atmosphere 1976: 11 km geopotential, as a geometric altitude.
TROPOPAUSE_M = 6356766.0 * 11000.0 / (6356766.0 - 11000.0)
TROPOPAUSE_PA = 22632.06


def test_dynamic_pressure_against_the_standard_atmosphere():
    assert dynamic_pressure_nb(0.5, 0.0) == pytest.approx(0.7 * 101325.0 * 0.25, rel=1e-12)
    assert dynamic_pressure_nb(0.8, TROPOPAUSE_M) == pytest.approx(0.7 * TROPOPAUSE_PA * 0.64, rel=1e-6)


@pytest.mark.parametrize("x", [(0.5, -0.25, 1.0), (-1.0, 1.0, -0.3), (0.02, -0.01, 0.0)])
def test_force_by_hand_at_sea_level(x):
    loader = ControlLoader.from_file()
    q_pa = 0.7 * 101325.0 * 0.25                        # Mach 0.5, sea level
    want = by_hand_lbf(x, q_pa / PSF_PA) * POUND_FORCE
    assert loader.force(x, q_pa) == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_pitch_force_at_mach_1_2_at_the_tropopause_by_hand():
    # q = 0.7 * 22632.06 Pa * 1.44 = 476.5 lbf/ft^2: between the 300 (6 lbf/in) and 600 (8 lbf/in) points.
    q_psf = 0.7 * TROPOPAUSE_PA * 1.44 / PSF_PA
    grad = 6.0 + (8.0 - 6.0) * (q_psf - 300.0) / 300.0
    want = (1.5 + grad * 0.5 * 4.0) * POUND_FORCE
    q_pa = dynamic_pressure_nb(1.2, TROPOPAUSE_M)
    assert ControlLoader.from_file().force((0.5, 0.0, 0.0), q_pa)[0] == pytest.approx(want, rel=1e-6)


def test_gradient_at_the_points_between_them_and_beyond():
    loader = ControlLoader.from_file()
    g = FILE["gradient"]
    qs = g["dynamic_pressure_psf"]
    per_in = POUND_FORCE / INCH
    for j, q in enumerate(qs):
        want = [g[f"{a}_lbf_per_in"][j] * per_in for a in AXES]
        assert loader.gradient(q * PSF_PA) == pytest.approx(want, rel=1e-12)
    for j in range(len(qs) - 1):
        mid = 0.5 * (qs[j] + qs[j + 1])
        want = [0.5 * (g[f"{a}_lbf_per_in"][j] + g[f"{a}_lbf_per_in"][j + 1]) * per_in for a in AXES]
        assert loader.gradient(mid * PSF_PA) == pytest.approx(want, rel=1e-12)
    beyond = [g[f"{a}_lbf_per_in"][-1] * per_in for a in AXES]
    assert loader.gradient(10 * qs[-1] * PSF_PA) == pytest.approx(beyond, rel=1e-12)


def test_breakout_and_odd_symmetry():
    loader = ControlLoader.from_file()
    assert loader.force((0.0, 0.0, 0.0), 20000.0).tolist() == [0.0, 0.0, 0.0]
    tiny = loader.force((1e-9, -1e-9, 1e-9), 20000.0)
    want = np.array([FILE["breakout"][f"{a}_lbf"] for a in AXES]) * POUND_FORCE * np.array([1, -1, 1])
    assert tiny == pytest.approx(want, rel=1e-6)
    x = np.array([0.3, -0.7, 0.9])
    assert loader.force(-x, 20000.0) == pytest.approx(-loader.force(x, 20000.0), rel=1e-15)


def _state(controls, mach=1.2, altitude=TROPOPAUSE_M):
    return VehicleState(t=0.0, position_ned=np.zeros(3), latitude=0.6, longitude=-1.3, altitude=altitude,
                        velocity_ned=np.array([250.0, 0.0, 0.0]), velocity_body=np.array([250.0, 0.0, 0.0]),
                        quat_body_from_ned=quat_from_euler321(0.1, 0.05, 0.0), omega_body=np.zeros(3),
                        omega_dot_body=np.zeros(3), load_factor_normal=1.0, load_factor_lateral=0.0, mach=mach,
                        true_airspeed=250.0, angle_of_attack=0.03, sideslip=0.0, rate_of_climb=0.0,
                        controls=np.asarray(controls, dtype=float))


def test_cockpit_frame_logs_the_stick_force_by_hand():
    drives = CockpitDrives(0.02)
    controls = (-0.4, 0.6, -0.2, 0.8)                  # elevator, aileron, rudder, throttle
    words = drives.step_words(_state(controls))
    force = words[COCKPIT.words_of("stick_force")]
    want = by_hand_lbf(controls[:3], 0.7 * TROPOPAUSE_PA * 1.44 / PSF_PA) * POUND_FORCE
    assert force == pytest.approx(want, rel=1e-6)
    assert drives.step(_state(controls)).stick_force == pytest.approx(want, rel=1e-6)
    assert COCKPIT["stick_force"].path == "cockpit/stick_force" and COCKPIT["stick_force"].unit == "N"


def test_no_controls_no_force():
    words = CockpitDrives(0.02).step_words(_state((0.0, 0.0, 0.0, 0.0)))
    assert words[COCKPIT.words_of("stick_force")].tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("x, q, field", [((1.5, 0.0, 0.0), 1000.0, "deflection"),
                                          ((math.nan, 0.0, 0.0), 1000.0, "deflection"),
                                          ((0.1, 0.0), 1000.0, "deflection"),
                                          ((0.1, 0.0, 0.0), -1.0, "dynamic_pressure")])
def test_bad_arguments_refused_naming_them(x, q, field):
    with pytest.raises(DualdomeInputError, match=rf"^{field}: "):
        ControlLoader.from_file().force(x, q)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["gradient"].update(dynamic_pressure_psf=[0.0, 100.0, 100.0, 600.0, 1000.0, 1500.0, 2500.0]),
     "gradient: dynamic_pressure_psf: must increase"),
    (lambda d: d["gradient"].update(roll_lbf_per_in=[1.0, 2.0]), "gradient: roll_lbf_per_in: must have one value"),
    (lambda d: d["breakout"].update(yaw_lbf=-1.0), "breakout.yaw_lbf: "),
    (lambda d: d["travel"].pop("pitch_in"), "travel.pitch_in: "),
])
def test_bad_file_refused_naming_the_field(change, message):
    data = tomllib.loads(df.packaged_path("control_loading.toml").read_text())
    change(data)
    with pytest.raises(DualdomeInputError) as info:
        df.validate_data(df.ControlLoadingFile, data, "control_loading.toml")
    assert message in str(info.value)
