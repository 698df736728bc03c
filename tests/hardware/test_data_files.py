"""The one loader of the hardware data files: full validation, errors naming file and field,
physical inertias.

Independent truths: the packaged files' own numbers re-read with tomllib; the alpha gimbal's
moments by summing volume elements of its ring and point-mass hubs (not the closed forms of
``inertias_from_geometry``); the triangle inequality of a rigid body written out here.
"""

import math
import tomllib

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome import data_files as df
from dualdome.hardware.servo import drives_from_file
from dualdome.hardware import ses_gimbals as ses
from dualdome.units import FOOT_POUND, INCH, POUND_MASS


def raw(name):
    return tomllib.loads(df.packaged_path(name).read_text())


def test_packaged_servo_file_in_si():
    servo = df.read_servo_file()
    data = raw("ses_servos.toml")
    assert servo.natural_frequency == data["loop"]["natural_frequency_rad_s"] == 25.0
    assert servo.damping_ratio == data["loop"]["damping_ratio"] == 0.7
    for drive, g in zip(drives_from_file(servo), ("alpha", "phi", "theta", "psi")):
        assert drive.kind == data[g]["kind"]
        assert drive.stall_torque == pytest.approx(data[g]["stall_torque_ft_lb"] * 1.3558179483314004)
        assert drive.viscous_friction == pytest.approx(data[g]["viscous_friction_ft_lb_s"] * FOOT_POUND)


def test_packaged_inertias_are_strictly_physical():
    moments = df.read_inertia_file().principal_moments()
    for row in moments:
        a, b, c = row
        # a rigid body: each moment at most the sum of the others (no flat gimbal)
        assert a < b + c and b < a + c and c < a + b


def test_alpha_ring_moments_against_volume_integration():
    """The ring (annulus of rectangular section, normal y) plus two hubs at +-x, summed."""
    geom = raw("ses_inertias.toml")
    g = geom["alpha_gimbal"]
    rho = geom["materials"]["aluminium_density_kg_m3"]
    r0, w, h = g["ring_mean_radius_in"] * INCH, g["ring_radial_width_in"] * INCH, g["ring_axial_height_in"] * INCH
    k, n = 30, 720
    rr = r0 - 0.5 * w + (np.arange(k) + 0.5) * w / k
    yy = -0.5 * h + (np.arange(k) + 0.5) * h / k
    th = (np.arange(n) + 0.5) * 2 * math.pi / n
    R, Y, T = np.meshgrid(rr, yy, th, indexing="ij")
    dm = rho * R * (w / k) * (h / k) * (2 * math.pi / n)
    x, z = R * np.cos(T), R * np.sin(T)
    hub = g["hub_mass_lb"] * POUND_MASS            # each, at (+-r0, 0, 0)
    ix = np.sum(dm * (Y ** 2 + z ** 2))
    iy = np.sum(dm * (x ** 2 + z ** 2)) + 2 * hub * r0 ** 2
    iz = np.sum(dm * (x ** 2 + Y ** 2)) + 2 * hub * r0 ** 2
    est = ses.inertias_from_geometry(geom)[0]
    np.testing.assert_allclose(est, [ix, iy, iz], rtol=1e-5)
    # and the file's rounded values are those, inside the triangle inequality
    np.testing.assert_allclose(df.read_inertia_file().principal_moments()[0], est, rtol=5e-4)
    assert ix + iz - iy > 5e-4 * iy        # = m h^2 / 6: the ring's height keeps it off the boundary


def write(tmp_path, name, old, new):
    text = df.packaged_path(name).read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def test_servo_field_error_names_file_and_field(tmp_path):
    path = write(tmp_path, "ses_servos.toml", "torque_lag_s = 0.004 ", "torque_lag_s = 0.0 ")
    with pytest.raises(DualdomeInputError, match=r"^servo_file .*ses_servos.toml: theta.torque_lag_s: must be > 0"):
        df.read_servo_file(path)
    path = write(tmp_path, "ses_servos.toml", "damping_ratio = 0.7 ", 'damping_ratio = "0.7" ')
    with pytest.raises(DualdomeInputError, match=r"loop.damping_ratio: must be a number"):
        df.read_servo_file(path)
    path = write(tmp_path, "ses_servos.toml", 'kind = "hydraulic" ', 'kind = "pneumatic" ')
    with pytest.raises(DualdomeInputError, match=r"alpha.kind: must be one of"):
        df.read_servo_file(path)


def test_missing_and_unknown_keys_are_named(tmp_path):
    path = write(tmp_path, "ses_servos.toml", "slew_rate_rad_s = 8.0 ", "slew_rate_rad_sec = 8.0 ")
    with pytest.raises(DualdomeInputError) as err:
        df.read_servo_file(path)
    lines = str(err.value).splitlines()
    assert any(line.endswith("alpha.slew_rate_rad_s: required value missing") for line in lines)
    assert any(line.endswith("alpha.slew_rate_rad_sec: unknown key") for line in lines)
    assert all(line.startswith(f"servo_file {path}: ") for line in lines)


def test_unphysical_inertias_refused_naming_the_body(tmp_path):
    # the pre-fix alpha value: 0.8466 + 1.178 = 2.0246 < 2.025
    path = write(tmp_path, "ses_inertias.toml", "alpha_slug_ft2 = [0.8527, 2.035, 1.184]",
                 "alpha_slug_ft2 = [0.8466, 2.025, 1.178]")
    with pytest.raises(DualdomeInputError, match=r"inertias: alpha_slug_ft2: .*triangle inequality: Iy = 2.025"):
        df.read_inertia_file(path)
    with pytest.raises(DualdomeInputError, match="alpha_slug_ft2"):
        ses.load_default_inertias(path)


def test_projection_file_checked(tmp_path):
    assert df.read_projection_file() == raw("projection.toml")
    path = write(tmp_path, "projection.toml", "range_min_ft = 300.0 ", "range_min_ft = 50000.0 ")
    with pytest.raises(DualdomeInputError, match=r"target.image: range_min_ft: must be below range_max_ft"):
        df.read_projection_file(path)
    path = write(tmp_path, "projection.toml", "gimbal_centre_ft = [-2.0, 0.0, -4.5]", "gimbal_centre_ft = [-2.0, 0.0]")
    with pytest.raises(DualdomeInputError, match=r"sky_earth.gimbal_centre_ft: must have at least 3 items"):
        df.read_projection_file(path)


def test_unreadable_and_bad_toml(tmp_path):
    with pytest.raises(DualdomeInputError, match=r"^servo_file: cannot read .*nope.toml"):
        df.read_servo_file(tmp_path / "nope.toml")
    (tmp_path / "x.toml").write_text("[loop\n")
    with pytest.raises(DualdomeInputError, match=r"^inertia_file: .*x.toml: not valid TOML"):
        df.read_inertia_file(tmp_path / "x.toml")


def test_design_takes_loop_and_drives_from_the_file(tmp_path):
    path = write(tmp_path, "ses_servos.toml", "natural_frequency_rad_s = 25.0", "natural_frequency_rad_s = 12.0")
    params = ses.SesGimbalParams.design(servo_file=path)
    assert all(g.wn == 12.0 and g.zeta == 0.7 for g in params.gains)
    assert all(g.wn == 25.0 for g in ses.SesGimbalParams.design().gains)
