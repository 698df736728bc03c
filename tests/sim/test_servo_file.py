"""A scenario's own servo file is read in full: its loop design reaches the coupled station.

Independent truth: the closed-loop natural frequency and damping are FITTED from the logged
response (least squares of the generic second-order response ``wn^2 / (s^2 + 2 zeta wn s +
wn^2)``, driven by the logged commanded angle through scipy's ``lsim``), not taken from the
design code. The packaged file (25 rad/s, 0.7) is the control.

The case: a yaw-rate step of the own aircraft (prescribed motion, level, heading 0, alpha 0).
With alpha = 0 the transparency's attitude is ``[psi]z [theta]y [phi]x = C [beta]y^-1``, so a
body rotation about z moves psi alone (theta stays at -beta, phi at 0): a single-axis ramp
command inside the full coupled station, on an axis whose inertia does not change with the
angles. What the fit cannot see, and why the tolerance is 4 %: the Coulomb friction of the
packaged drive (0.15 ft-lb) adds, when the gimbal starts to move, a torque step whose own
transient is not second order (static error T_c/Kp = 7 mrad at 10 rad/s against the ramp's
2 zeta r / wn = 0.1 rad lag); with the friction set to zero the same fit gives 9.99 rad/s,
0.500 (measured). The fit at 1 rad/s gave 9.71 rad/s, 0.514 and 24.4 rad/s, 0.696.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy import optimize, signal

from dualdome.errors import DualdomeInputError
from dualdome.data_files import packaged_path
from dualdome.sim.build import build_simulator
from dualdome.sim.recorder import Recorder, open_log
from dualdome.sim.scenario import load_scenario

YAW_RATE = 1.0      # rad/s, stepped at t = 0.1 s
STEP_AT = 0.1       # s

SCENARIO = """
mode = "noncooperative"
duration_s = 1.5
frame_rate_hz = 200.0
hardware_substeps = 2
[vehicles.A]
kind = "prescribed"
rates_file = "rates.csv"
initial = {mach = 0.9}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0, mach = 0.9}
[stations.A]
"""


def servo_file(folder: Path, wn: float | None, zeta: float | None) -> str:
    """The packaged servo file with only its [loop] changed (None: the packaged file itself)."""
    if wn is None:
        return str(packaged_path("ses_servos.toml"))
    text = packaged_path("ses_servos.toml").read_text()
    text = text.replace("natural_frequency_rad_s = 25.0", f"natural_frequency_rad_s = {wn}")
    text = text.replace("damping_ratio = 0.7 ", f"damping_ratio = {zeta} ")
    assert f"natural_frequency_rad_s = {wn}" in text and f"damping_ratio = {zeta} " in text
    (folder / "servo.toml").write_text(text)
    return "servo.toml"


def run_yaw_step(folder: Path, servo: str, extra: str = ""):
    """(t, commanded psi, actual psi) of station A for a yaw-rate step."""
    # Rates and their derivatives given, so the recorded-rate interpolation is a clean step.
    (folder / "rates.csv").write_text(
        "t_s,p_rad_s,q_rad_s,r_rad_s,p_dot_rad_s2,q_dot_rad_s2,r_dot_rad_s2\n"
        f"0,0,0,0,0,0,0\n{STEP_AT},0,0,0,0,0,0\n{STEP_AT + 1e-4},0,0,{YAW_RATE},0,0,0\n"
        f"10,0,0,{YAW_RATE},0,0,0\n")
    (folder / "scenario.toml").write_text(SCENARIO + f'servo_file = "{servo}"\n' + extra)
    scenario = load_scenario(folder / "scenario.toml")
    sim = build_simulator(scenario)
    with Recorder(folder / "log.h5", sim.channels(), frame_dt=scenario.frame_dt) as rec:
        sim.run(rec)
    with open_log(folder / "log.h5") as log:
        cmd = log["A/ses/commanded_angles"][:]
        act = log["A/ses/angles"][:]
    t = np.arange(cmd.shape[0]) * scenario.frame_dt
    return t, cmd, act


def fit_second_order(t, u, y):
    """(wn, zeta) of the second-order response that best takes command u(t) into y(t).

    A constant offset is fitted with them (the Coulomb friction's static error while moving).
    """
    def residual(p):
        wn, zeta, offset = p
        _, model, _ = signal.lsim(signal.lti([wn * wn], [1.0, 2.0 * zeta * wn, wn * wn]), u - u[0], t)
        return model + u[0] - y + offset

    fit = optimize.least_squares(residual, [15.0, 0.6, 0.0], bounds=([1.0, 0.05, -0.1], [100.0, 2.0, 0.1]))
    return fit.x[0], fit.x[1]


@pytest.mark.parametrize("wn, zeta", [(10.0, 0.5), (None, None)], ids=["scenario 10 rad/s 0.5", "packaged"])
def test_closed_loop_response_in_the_station_has_the_servo_files_design(tmp_path, wn, zeta):
    t, cmd, act = run_yaw_step(tmp_path, servo_file(tmp_path, wn, zeta))
    # psi alone moves (the case is single-axis), and it moves well past the friction's static error
    assert np.ptp(cmd[:, 3]) > 1.0
    assert np.ptp(cmd[:, :3], axis=0).max() < 1e-9
    fitted_wn, fitted_zeta = fit_second_order(t, cmd[:, 3], act[:, 3])
    want_wn, want_zeta = (10.0, 0.5) if wn is not None else (25.0, 0.7)
    assert fitted_wn == pytest.approx(want_wn, rel=0.04)
    assert fitted_zeta == pytest.approx(want_zeta, rel=0.04)


def test_a_bad_servo_file_is_refused_naming_the_station_file_and_field(tmp_path):
    text = packaged_path("ses_servos.toml").read_text()
    text = text.replace("stall_torque_ft_lb = 25.0 ", "stall_torque_ft_lb = -25.0 ")
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(DualdomeInputError) as err:
        run_yaw_step(tmp_path, "bad.toml")
    msg = str(err.value)
    assert msg.startswith(f"stations.A.servo_file {tmp_path / 'bad.toml'}: psi.stall_torque_ft_lb: must be > 0")


def test_an_unphysical_inertia_file_is_refused_naming_the_body(tmp_path):
    text = packaged_path("ses_inertias.toml").read_text()
    old = next(line for line in text.splitlines() if line.startswith("theta_slug_ft2"))
    (tmp_path / "inertias.toml").write_text(text.replace(old, "theta_slug_ft2 = [0.1, 0.3, 0.1]"))
    with pytest.raises(DualdomeInputError) as err:
        run_yaw_step(tmp_path, str(packaged_path("ses_servos.toml")), 'inertia_file = "inertias.toml"\n')
    msg = str(err.value)
    assert msg.startswith(f"stations.A.inertia_file {tmp_path / 'inertias.toml'}: inertias: theta_slug_ft2: ")
    assert "triangle inequality" in msg


def test_a_bad_projection_file_is_refused_naming_the_station_file_and_field(tmp_path):
    text = packaged_path("projection.toml").read_text().replace("diameter_ft = 40.0 ", "diameter_ft = 0.0 ")
    (tmp_path / "proj.toml").write_text(text)
    with pytest.raises(DualdomeInputError) as err:
        run_yaw_step(tmp_path, str(packaged_path("ses_servos.toml")), 'projection_file = "proj.toml"\n')
    assert str(err.value).startswith(f"stations.A.projection_file {tmp_path / 'proj.toml'}: sphere.diameter_ft: "
                                     "must be > 0")
