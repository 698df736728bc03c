"""Target projector interface computing (paper Sec. 2.3, 4.2): mirror angles with parallax
correction, continuous branch and its discontinuity, rate commands, zoom and focus over
300-45,000 ft, image derotation and the model gimbal.

Truths: the optics twin's exact plane-mirror ray trace (it never sees the closed-form
mirror solution), the true angle 2 atan(b / 2 R) a 49-ft target subtends, the target's
own body axes seen from the eye, Eq. (1) reassembled, finite differences.
"""

import math

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.frames import dcm_from_euler321
from dualdome.gimbal.kinematics import four_gimbal_dcm_nb
from dualdome.facility.projectors import TargetProjectorGeometry
from dualdome.hardware.optics import trace_target_ray_nb
from dualdome.facility.sphere import Sphere, direction_from_azimuth_elevation_nb
from dualdome.facility.lenses import TargetImageChain
from dualdome.interface.target import TargetInterface
from dualdome.units import DEG, FOOT

SPHERE = Sphere.from_data()
FOV = SPHERE.field_of_view_grid(34, 15)


@pytest.fixture(scope="module")
def ti():
    return TargetInterface()


def seen(ti, cmd, tan_right=0.0, tan_down=0.0):
    g = ti.geometry
    a, e = cmd.mirror_angles
    return trace_target_ray_nb(a, e, tan_right, tan_down, np.zeros(3), g.mirror_centre, g.dcm_sphere_from_q,
                               g.lens_to_mirror, g.screen_radius)[1]


def angle_between(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


def compute(ti, los, range_ft=2000.0, c_t=np.eye(3), c_o=np.eye(3), **kw):
    return ti.compute(los, range_ft * FOOT, c_t, c_o, **kw)


def test_image_centre_lands_on_the_line_of_sight_from_the_eye(ti):
    worst = 0.0
    for los in FOV:
        ti.reset()
        worst = max(worst, angle_between(seen(ti, compute(ti, los)), los))
    assert worst < 1e-9


def test_without_parallax_correction_the_error_is_large(ti):
    # Aiming the beam along the LOS from the mirror (ignoring its offset) misses by degrees.
    g = ti.geometry
    los = np.array([1.0, 0.0, 0.0])
    w = g.dcm_sphere_from_q.T @ los
    naive = trace_target_ray_nb(math.atan2(w[1], w[0]), math.atan2(w[2], math.hypot(w[0], w[1])), 0.0, 0.0,
                                np.zeros(3), g.mirror_centre, g.dcm_sphere_from_q, g.lens_to_mirror,
                                g.screen_radius)[1]
    assert angle_between(naive, los) > 2 * DEG


@pytest.mark.parametrize("elevation_deg", [-50.0, -20.0, 0.0, 20.0, 45.0, 80.0])
def test_branch_is_continuous_along_a_full_azimuth_sweep(ti, elevation_deg):
    ti.reset()
    steps = 720
    angles = []
    for k in range(steps + 1):
        los = direction_from_azimuth_elevation_nb(2 * math.pi * k / steps, elevation_deg * DEG)
        angles.append(compute(ti, los).mirror_angles)
    angles = np.array(angles)
    jumps = np.abs(np.diff(angles, axis=0))
    assert jumps[:, 0].max() < 10 * DEG and jumps[:, 1].max() < 5 * DEG
    # Back at the start the azimuth has wound a whole number of turns: no branch switch.
    turns = (angles[-1, 0] - angles[0, 0]) / (2 * math.pi)
    assert abs(turns - round(turns)) < 1e-9
    assert abs(angles[-1, 1] - angles[0, 1]) < 1e-12


def test_discontinuity_lies_outside_the_normal_field_of_view(ti):
    dirs = ti.discontinuity_directions()
    for d in dirs:
        assert not SPHERE.in_field_of_view(d)
        # It really is the singular point: the beam would go along the azimuth axis.
        ti.reset()
        assert abs(abs(compute(ti, d).mirror_angles[1]) - 0.5 * math.pi) < 1e-6
    # Exactly on the azimuth axis line: finite commands, no division by zero.
    ti.reset()
    cmd = compute(ti, dirs[0], los_dot=np.array([0.0, 0.1, 0.0]))
    assert np.all(np.isfinite(cmd.mirror_angles)) and np.all(np.isfinite(cmd.mirror_rates))
    # and every direction in the field of view keeps clear of it
    a = ti.geometry.axis
    g = ti.geometry
    w = SPHERE.radius * FOV - g.mirror_centre
    off_axis = np.linalg.norm(np.cross(w / np.linalg.norm(w, axis=1)[:, None], a), axis=1)
    assert off_axis.min() > math.sin(2 * DEG)


def test_mirror_rate_commands_match_finite_differences(ti):
    rng = np.random.default_rng(1)
    dt = 1e-6
    for _ in range(20):
        los = FOV[rng.integers(len(FOV))]
        los_dot = np.cross(rng.normal(size=3) * 0.5, los)
        ti.reset()
        c0 = compute(ti, los, los_dot=los_dot)
        l1 = los + los_dot * dt
        c1 = compute(ti, l1 / np.linalg.norm(l1), los_dot=los_dot)
        assert np.allclose((c1.mirror_angles - c0.mirror_angles) / dt, c0.mirror_rates, rtol=1e-4, atol=1e-6)


def visual_angles(ti, cmd):
    """Angles (rad) at the eye across the traced image of the target, along image right and down."""
    c = ti.chain
    t = ti.crt_image_tan(cmd, 0.5 * c.target_size / c.perspective_range)
    out = []
    for r, d in ((1.0, 0.0), (0.0, 1.0)):
        out.append(angle_between(seen(ti, cmd, t * r, t * d), seen(ti, cmd, -t * r, -t * d)))
    return out


def test_visual_angle_within_one_percent_and_zooms_move_together(ti):
    c = ti.chain
    ranges_ft = np.geomspace(300.0, 45000.0, 25)
    worst = 0.0
    for los in FOV[::9]:
        ti.reset()
        zooms = []
        for r_ft in ranges_ft:
            cmd = compute(ti, los, r_ft)
            assert not cmd.range_clamped and not cmd.zoom_limited
            truth = c.true_visual_angle(r_ft * FOOT)
            worst = max(worst, *(abs(v / truth - 1.0) for v in visual_angles(ti, cmd)))
            zooms.append((cmd.camera_zoom, cmd.projector_zoom))
        zooms = np.array(zooms)
        assert np.all((1.0 <= zooms[:, 0]) & (zooms[:, 0] <= c.camera_zoom_ratio * (1 + 1e-12)))
        assert np.all((1.0 - 1e-12 <= zooms[:, 1]) & (zooms[:, 1] <= c.projector_zoom_ratio * c.projector_zoom_margin))
        # Both lenses move at every step, monotonically, over the whole range: no switch-over.
        assert np.all(np.diff(zooms[:, 0]) < 0) and np.all(np.diff(zooms[:, 1]) > 0)
    print(f"\nworst visual-angle error over the range and field of view: {100 * worst:.3f} %")
    assert worst < 0.01


def test_focus_drive_puts_the_crt_image_in_focus_at_the_throw(ti):
    for los in FOV[::50]:
        cmd = compute(ti, los)
        s_o = cmd.projector_focal + cmd.focus_extension
        assert 1.0 / s_o + 1.0 / cmd.throw == pytest.approx(1.0 / cmd.projector_focal, rel=1e-12)
        assert cmd.throw / s_o == pytest.approx(cmd.projector_magnification, rel=1e-12)
        assert cmd.throw == pytest.approx(ti.geometry.lens_to_mirror
                                          + np.linalg.norm(SPHERE.radius * los - ti.geometry.mirror_centre))


def test_range_outside_the_span_is_clamped_and_flagged(ti):
    los = np.array([1.0, 0.0, 0.0])
    near = compute(ti, los, 200.0)
    far = compute(ti, los, 60000.0)
    inside = compute(ti, los, 300.0)
    assert near.range_clamped and near.range_used == pytest.approx(300.0 * FOOT)
    assert far.range_clamped and far.range_used == pytest.approx(45000.0 * FOOT)
    assert not inside.range_clamped
    assert near.camera_zoom == pytest.approx(inside.camera_zoom)


def test_derotation_gives_the_target_its_true_roll_seen_from_the_eye(ti):
    rng = np.random.default_rng(7)
    eps = 1e-5
    worst = 0.0
    for _ in range(200):
        los = FOV[rng.integers(len(FOV))]
        c_t = dcm_from_euler321(*rng.uniform(-math.pi, math.pi, 3))
        c_o = dcm_from_euler321(*rng.uniform(-math.pi, math.pi, 3))
        ti.reset()
        cmd = compute(ti, los, 1000.0, c_t, c_o)
        # The camera sees the model's up axis (-z_model) along (right, down) = its (y_K, z_K) parts.
        model_from_k = four_gimbal_dcm_nb(*cmd.model_angles, ti.chain.model_gimbal_beta) \
            @ ti.chain.dcm_k_from_model_mount.T
        up_k = model_from_k.T @ np.array([0.0, 0.0, -1.0])
        v = up_k[1:] / np.linalg.norm(up_k[1:])
        img_up = seen(ti, cmd, eps * v[0], eps * v[1]) - seen(ti, cmd, -eps * v[0], -eps * v[1])
        img_up -= (img_up @ los) * los
        # Truth: the target's own up axis, seen from the eye (projected across the LOS).
        true_up = (c_t @ c_o.T).T @ np.array([0.0, 0.0, -1.0])
        true_up -= (true_up @ los) * los
        worst = max(worst, angle_between(img_up, true_up))
    assert worst < 1e-6


def test_model_gimbal_angles_reproduce_the_model_attitude(ti):
    rng = np.random.default_rng(9)
    for _ in range(30):
        los = FOV[rng.integers(len(FOV))]
        c_t = dcm_from_euler321(*rng.uniform(-3, 3, 3))
        c_o = dcm_from_euler321(*rng.uniform(-3, 3, 3))
        ti.reset()
        cmd = compute(ti, los, 1000.0, c_t, c_o, model_alpha=0.4)
        expected = (c_t @ c_o.T) @ cmd.dcm_image_from_sphere.T @ ti.chain.dcm_k_from_model_mount
        assert cmd.model_angles[0] == 0.4
        assert np.allclose(four_gimbal_dcm_nb(*cmd.model_angles, ti.chain.model_gimbal_beta), expected,
                           atol=1e-12)


def test_bad_input_names_the_field(ti):
    with pytest.raises(DualdomeInputError, match="^los"):
        compute(ti, [0.0, 0.0, 0.0])
    with pytest.raises(DualdomeInputError, match="^los"):
        compute(ti, [np.nan, 1.0, 0.0])
    with pytest.raises(DualdomeInputError, match="^range_m"):
        ti.compute([1.0, 0, 0], -5.0, np.eye(3), np.eye(3))
    with pytest.raises(DualdomeInputError, match="^range_m"):
        ti.compute([1.0, 0, 0], np.nan, np.eye(3), np.eye(3))
    with pytest.raises(DualdomeInputError, match="^mirror_centre"):
        TargetProjectorGeometry.from_data(mirror_centre=np.array([0.0, 20.5, 0.0]) * FOOT)
    with pytest.raises(DualdomeInputError, match="^lens_to_mirror"):
        TargetProjectorGeometry.from_data(mirror_centre=np.array([0.0, 0.0, 18.8]) * FOOT)
    with pytest.raises(DualdomeInputError, match="^projector_zoom_margin"):
        TargetInterface(chain=TargetImageChain.from_data(projector_zoom_margin=1.0))


def state(t, pos, vel, q, omega, eye=(0.0, 0.0, 0.0)):
    """A state at ``pos``, ``vel``, attitude ``q`` and rates ``omega`` relative to an Earth-fixed
    tangent plane (tests/wgs84_oracle.py: exact ECEF states, attitude relative to the own local NED)."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from wgs84_oracle import TangentPlane

    from dualdome.frames import dcm_from_quat, quat_from_dcm
    from dualdome.vehicle.state import VehicleState
    p = TangentPlane().place(pos, vel, omega=omega, dcm_body_from_t=dcm_from_quat(np.asarray(q, float)))
    return VehicleState(t=t, position_ned=np.asarray(pos, float), latitude=p["latitude"], longitude=p["longitude"],
                        altitude=p["altitude"], velocity_ned=p["velocity_ned"], velocity_body=np.zeros(3),
                        quat_body_from_ned=quat_from_dcm(p["dcm_body_from_ned"]), omega_body=p["omega_body"],
                        omega_dot_body=np.zeros(3), load_factor_normal=1.0, load_factor_lateral=0.0, mach=0.8,
                        true_airspeed=250.0, angle_of_attack=0.0, sideslip=0.0, rate_of_climb=0.0,
                        eye_body=np.asarray(eye, float), position_ecef=p["position_ecef"],
                        velocity_ecef=p["velocity_ecef"])


def test_commands_from_vehicle_states_match_finite_differences(ti):
    # Two aircraft in straight flight, the own one turning: the LOS in sphere axes and its
    # rate come from the states; the mirror rate command must match the angle change.
    from dualdome.frames import dcm_from_quat, quat_exp_step
    q0 = np.array([0.95, 0.1, 0.2, -0.2])
    q0 /= np.linalg.norm(q0)
    omega = np.array([0.5, 0.2, -0.1])
    eye = np.array([4.0, 0.0, -1.0])
    own_v, other_v = np.array([250.0, 10.0, -5.0]), np.array([-150.0, 80.0, 20.0])
    other_p = np.array([900.0, 300.0, -200.0])
    dt = 1e-5
    ti.reset()
    c0 = ti.compute_from_states(state(0, [0, 0, 0], own_v, q0, omega, eye), state(0, other_p, other_v, q0, omega))
    q1 = quat_exp_step(q0, omega, dt)
    c1 = ti.compute_from_states(state(dt, own_v * dt, own_v, q1, omega, eye),
                                state(dt, other_p + other_v * dt, other_v, q1, omega))
    assert np.allclose((c1.mirror_angles - c0.mirror_angles) / dt, c0.mirror_rates, rtol=1e-3, atol=1e-6)
    # and the LOS itself: from the eye point (CG + eye offset) to the other aircraft
    rel = other_p - dcm_from_quat(q0).T @ eye
    los = dcm_from_quat(q0) @ rel / np.linalg.norm(rel)
    assert angle_between(seen(ti, c0), los) < 1e-9
    assert c0.range_used == pytest.approx(np.linalg.norm(rel))
