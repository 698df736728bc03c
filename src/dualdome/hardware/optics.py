"""Projection optics of the hardware twin: where the horizon scene and the target image land.

Everything here starts from the HARDWARE state (the gimbal angles, lamp-drive position
and mirror angles the servos actually reached, not the commands) and traces the light
to the screen, so that the synchronization error of the paper's Sec. 8.3 / Fig. 10 can be
computed:

* ``V0``: direction from the eye of the ray from the (actual) lamp through the
  transparency point that stands for the target's true direction;
* ``B``: direction from the eye of the target image centre (the ray leaving the mirror).

Two measures of the separation are computed, both on sphere axes (x forward, y right,
z down), in the one kernel :func:`projection_errors_nb`:

* the **component differences** ``B - V0`` of the unit vectors: the paper's "differences of
  the X, Y, and Z components of B and V0" (Sec. 8.3), its Delta X, Delta Y, Delta Z.
  Dimensionless; to first order in the separation they are angles in rad (each is the
  arc the ray's tip moves along that axis on a unit sphere), so the plots show them in
  degrees and, at the paper's 1 deg = 4 in, in inches on the screen;
* the **rotation vector** of the smallest rotation taking V0 into B,
  ``angle(V0, B) * unit(V0 x B)``, rad: an exact angle whose norm is the total separation.
  A pure rotation about the sphere's x axis (a roll-like slip of the horizon under the
  target) shows in its x component alone.

The two agree to first order through ``B - V0 = rotation x V0`` (a 90 deg turn about the
ray). See docs/projection.md.

The geometry classes of both projectors live here too (the interface computing imports
them: it has to know the hardware it drives).

Target mirror system
--------------------
The beam leaves the projector lens along the fixed azimuth axis ``a`` (tilted 25 deg from
the sphere vertical: the reading dualdome takes of the paper's "mounted at a 25 deg
inclination to the sphere horizontal", Sec. 2.3; docs/projection.md gives both readings) and meets the mirror at ``mirror_centre``; the mirror
turns about ``a`` (azimuth drive, angle A) and about the yoke axis ``a x n(A)``
(elevation drive), so the reflected beam leaves along
``d(A, E) = cos E n(A) + sin E a`` with ``n(A) = cos A x_Q + sin A y_Q``. The mirror
normal is ``unit(a - d)``: the mirror shaft turns by half the beam elevation change.
The drive coordinates are the beam angles (A, E). The system is singular at ``d = +-a``
(E = +-90 deg: mirror edge-on / beam back into the lens).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_in_range, require_positive, require_rotation
from ..frames import dcm_from_euler321, dot3, mat_mul_t3, mat_vec3
from ..gimbal.kinematics import four_gimbal_dcm_nb
from ..paper_tables import OFFSET_BETA
from ..units import DEG, FOOT, INCH
from .sphere import (direction_from_azimuth_elevation_nb, direction_from_eye_nb, load_projection_data,
                     require_direction, require_point_inside, screen_point_nb, unit_nb)

# ----------------------------------------------------------------------------
# Sky-Earth projector
# ----------------------------------------------------------------------------


@njit(cache=True)
def mapping_ratio_nb(screen_radius: float, transparency_radius: float) -> float:
    """Homothety ratio of correct mapping, ``k = R / (R - r)`` (docs/projection.md)."""
    return screen_radius / (screen_radius - transparency_radius)


@njit(cache=True)
def lamp_offsets_nb(screen_radius: float, transparency_radius: float, separation: float) -> np.ndarray:
    """Sky (row 0) and Earth (row 1) lamps on the drive carriage, transparency axes, m.

    The hemisphere centres are at ``-+s/2`` on z_T (sky toward -z_T = up); their lamps
    are rigidly mounted at ``-+k s/2`` so that one carriage serves both.
    """
    k = mapping_ratio_nb(screen_radius, transparency_radius)
    out = np.zeros((2, 3))
    out[0, 2] = -0.5 * k * separation
    out[1, 2] = 0.5 * k * separation
    return out


@njit(cache=True)
def horizon_ray_nb(angles: np.ndarray, lamp_carriage: np.ndarray, direction_ned: np.ndarray,
                   eye: np.ndarray, gimbal_centre: np.ndarray, dcm_body_from_mount: np.ndarray,
                   dcm_t_from_ned: np.ndarray, beta: float, screen_radius: float,
                   transparency_radius: float, separation: float) -> np.ndarray:
    """Screen point (row 0, m) and direction from ``eye`` (row 1) of a scene direction's light.

    ``direction_ned``: unit scene direction (NED) whose transparency point is traced;
    ``angles``: actual gimbal angles (alpha, phi, theta, psi), rad; ``lamp_carriage``:
    actual lamp-drive position, transparency axes, m from the gimbal centre. The point
    belongs to the sky hemisphere (on -z_T) when its z_T component is < 0 (the horizon, = 0,
    to the Earth one: both map it to the same place with a perfect lamp). With the default
    ``dcm_t_from_ned`` (identity) that is the NED down component.
    """
    c = four_gimbal_dcm_nb(angles[0], angles[1], angles[2], angles[3], beta)
    dcm_sphere_from_t = mat_mul_t3(dcm_body_from_mount, c)
    u_t = mat_vec3(dcm_t_from_ned, direction_ned)
    lamps = lamp_offsets_nb(screen_radius, transparency_radius, separation)
    centre_t = np.zeros(3)
    if u_t[2] < 0.0:
        centre_t[2] = -0.5 * separation
        lamp_t = lamp_carriage + lamps[0]
    else:
        centre_t[2] = 0.5 * separation
        lamp_t = lamp_carriage + lamps[1]
    point = gimbal_centre + mat_vec3(dcm_sphere_from_t, centre_t + transparency_radius * u_t)
    lamp = gimbal_centre + mat_vec3(dcm_sphere_from_t, lamp_t)
    screen = screen_point_nb(lamp, unit_nb(point - lamp), screen_radius)
    out = np.empty((2, 3))
    out[0] = screen
    out[1] = direction_from_eye_nb(eye, screen)
    return out


@dataclass(frozen=True)
class SkyEarthGeometry:
    """Geometry of the sky-Earth-sun projector (checked).

    Parameters
    ----------
    gimbal_centre : (3,) m, sphere axes, from the sphere centre (where all four gimbal axes meet).
    dcm_body_from_mount : (3, 3) fixed orientation of the gimbal mount in the sphere.
    dcm_t_from_ned : (3, 3) which transparency axes stand for NED (identity: z_T = down).
    beta : rad, offset of the roll axis from the fourth axis, in (0, pi/2].
    screen_radius, transparency_radius, separation : m (R; r; s, hemisphere-centre separation).
    sun_disk_diameter : rad, angular diameter of the sun spot seen from the eye.
    """

    gimbal_centre: np.ndarray = field(default_factory=lambda: np.array([-2.0, 0.0, -4.5]) * FOOT)
    dcm_body_from_mount: np.ndarray = field(default_factory=lambda: np.eye(3))
    dcm_t_from_ned: np.ndarray = field(default_factory=lambda: np.eye(3))
    beta: float = OFFSET_BETA
    screen_radius: float = 20.0 * FOOT
    transparency_radius: float = 9.0 * INCH
    separation: float = 5.0 * INCH
    sun_disk_diameter: float = 0.5 * DEG

    def __post_init__(self):
        R = require_positive("screen_radius", self.screen_radius)
        r = require_positive("transparency_radius", self.transparency_radius)
        s = require_positive("separation", self.separation, allow_zero=True)
        if r >= R:
            raise DualdomeInputError(f"transparency_radius: must be below the screen radius, got {r:g} m >= {R:g} m")
        require_in_range("beta", self.beta, 0.0, 0.5 * math.pi, lo_open=True)
        require_in_range("sun_disk_diameter", self.sun_disk_diameter, 0.0, 0.1, lo_open=True)
        object.__setattr__(self, "gimbal_centre",
                           require_point_inside("gimbal_centre", self.gimbal_centre, R, margin=r + 0.5 * s))
        object.__setattr__(self, "dcm_body_from_mount",
                           require_rotation("dcm_body_from_mount", self.dcm_body_from_mount))
        object.__setattr__(self, "dcm_t_from_ned", require_rotation("dcm_t_from_ned", self.dcm_t_from_ned))
        # Each lamp must stay on its own side of the gap between the hemispheres, or the
        # other transparency would stand in its light.
        travel = self.lamp_travel
        if s <= 2.0 * travel:
            raise DualdomeInputError(
                f"separation: {s / INCH:.3f} in is not more than twice the lamp travel "
                f"{travel / INCH:.3f} in; a lamp would cross into the other hemisphere")

    @classmethod
    def from_data(cls, data: dict | None = None, **overrides) -> "SkyEarthGeometry":
        """The geometry in ``data`` (default: the packaged projection.toml); keywords override fields."""
        d = data or load_projection_data()
        se = d["sky_earth"]
        e = np.radians(se["mount_euler321_deg"])
        kw = dict(gimbal_centre=np.asarray(se["gimbal_centre_ft"], float) * FOOT,
                  dcm_body_from_mount=dcm_from_euler321(e[0], e[1], e[2]).T,
                  beta=se["beta_deg"] * DEG,
                  screen_radius=0.5 * d["sphere"]["diameter_ft"] * FOOT,
                  transparency_radius=0.5 * se["transparency_diameter_in"] * INCH,
                  separation=se["hemisphere_separation_in"] * INCH,
                  sun_disk_diameter=se["sun_disk_diameter_deg"] * DEG)
        kw.update(overrides)
        return cls(**kw)

    @property
    def mapping_ratio(self) -> float:
        """``k = R / (R - r)``: lamp distance from the eye over hemisphere-centre distance."""
        return mapping_ratio_nb(self.screen_radius, self.transparency_radius)

    @property
    def lamp_travel(self) -> float:
        """Largest carriage displacement from the gimbal centre over all attitudes, ``(k - 1)|g|``, m."""
        return (self.mapping_ratio - 1.0) * float(np.linalg.norm(self.gimbal_centre))

    @property
    def lamp_offsets(self) -> np.ndarray:
        """(2, 3) sky and Earth lamps on the carriage, transparency axes, m."""
        return lamp_offsets_nb(self.screen_radius, self.transparency_radius, self.separation)


# ----------------------------------------------------------------------------
# Target projector (mirror system)
# ----------------------------------------------------------------------------


def mirror_axes_from_tilt(tilt: float, tilt_azimuth: float) -> np.ndarray:
    """``dcm_sphere_from_q``: columns ``x_Q, y_Q, z_Q = a`` of the mirror system (sphere axes).

    ``a`` (the beam, going up into the mirror) leans ``tilt`` (rad) from the sphere's up
    direction toward azimuth ``tilt_azimuth`` (rad): its elevation is ``pi/2 - tilt``.
    ``x_Q`` is horizontal (``a x down``), so A = 0 points the beam across the lean.
    """
    a = direction_from_azimuth_elevation_nb(tilt_azimuth, 0.5 * math.pi - tilt)
    x = np.cross(a, np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(x) < 1e-9:           # no lean: any horizontal x will do
        x = np.array([0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(a, x)
    return np.column_stack([x, y, a])


@njit(cache=True)
def beam_direction_nb(azimuth: float, elevation: float, dcm_sphere_from_q: np.ndarray) -> np.ndarray:
    """Unit beam direction after the mirror, ``cos E n(A) + sin E a``, sphere axes."""
    ce = math.cos(elevation)
    out = np.empty(3)
    for i in range(3):
        out[i] = (ce * (math.cos(azimuth) * dcm_sphere_from_q[i, 0] + math.sin(azimuth) * dcm_sphere_from_q[i, 1])
                  + math.sin(elevation) * dcm_sphere_from_q[i, 2])
    return out


@njit(cache=True)
def trace_target_ray_nb(azimuth: float, elevation: float, tan_right: float, tan_down: float,
                        eye: np.ndarray, mirror_centre: np.ndarray, dcm_sphere_from_q: np.ndarray,
                        lens_to_mirror: float, screen_radius: float) -> np.ndarray:
    """Exact plane-mirror trace of one image ray; screen point (row 0, m) and direction from ``eye`` (row 1).

    The ray leaves the lens centre (``lens_to_mirror`` before the mirror on the axis) at
    ``(tan_right, tan_down)`` off the axis in the projector's image axes. One reflection
    mirrors the image, so the CRT shows it reversed: the image's right axis before the
    mirror is ``-x_Q`` and its down axis ``y_Q``, which the mirror turns into a
    right-handed (beam, right, down) triad on the screen.
    """
    a = dcm_sphere_from_q[:, 2]
    d = beam_direction_nb(azimuth, elevation, dcm_sphere_from_q)
    m = unit_nb(a - d)
    lens = mirror_centre - lens_to_mirror * a
    u = unit_nb(a - tan_right * dcm_sphere_from_q[:, 0] + tan_down * dcm_sphere_from_q[:, 1])
    t = dot3(mirror_centre - lens, m) / dot3(u, m)
    hit = lens + t * u
    v = u - 2.0 * dot3(u, m) * m
    screen = screen_point_nb(hit, v, screen_radius)
    out = np.empty((2, 3))
    out[0] = screen
    out[1] = direction_from_eye_nb(eye, screen)
    return out


@dataclass(frozen=True)
class TargetProjectorGeometry:
    """Geometry of the target projector's mirror system (checked).

    Parameters
    ----------
    mirror_centre : (3,) m, sphere axes: the mirror point on both drive axes.
    dcm_sphere_from_q : (3, 3) columns x_Q, y_Q and the azimuth axis a (beam into the mirror).
    lens_to_mirror : m, projector lens exit pupil to mirror centre along a.
    screen_radius : m.
    """

    mirror_centre: np.ndarray = field(default_factory=lambda: np.array([-2.5, 0.0, 1.0]) * FOOT)
    dcm_sphere_from_q: np.ndarray = field(default_factory=lambda: mirror_axes_from_tilt(25.0 * DEG, math.pi))
    lens_to_mirror: float = 24.0 * INCH
    screen_radius: float = 20.0 * FOOT

    def __post_init__(self):
        R = require_positive("screen_radius", self.screen_radius)
        require_positive("lens_to_mirror", self.lens_to_mirror)
        object.__setattr__(self, "mirror_centre", require_point_inside("mirror_centre", self.mirror_centre, R))
        object.__setattr__(self, "dcm_sphere_from_q", require_rotation("dcm_sphere_from_q", self.dcm_sphere_from_q))
        require_point_inside("lens_to_mirror", self.lens_position, R)

    @classmethod
    def from_data(cls, data: dict | None = None, **overrides) -> "TargetProjectorGeometry":
        """The geometry in ``data`` (default: the packaged projection.toml); keywords override fields."""
        d = data or load_projection_data()
        t = d["target"]
        kw = dict(mirror_centre=np.asarray(t["mirror_centre_ft"], float) * FOOT,
                  dcm_sphere_from_q=mirror_axes_from_tilt(t["tilt_deg"] * DEG, t["tilt_azimuth_deg"] * DEG),
                  lens_to_mirror=t["lens_to_mirror_in"] * INCH,
                  screen_radius=0.5 * d["sphere"]["diameter_ft"] * FOOT)
        kw.update(overrides)
        return cls(**kw)

    @property
    def axis(self) -> np.ndarray:
        """Unit azimuth axis a (the beam into the mirror), sphere axes."""
        return self.dcm_sphere_from_q[:, 2].copy()

    @property
    def lens_position(self) -> np.ndarray:
        """Projector lens exit pupil, m, sphere axes."""
        return self.mirror_centre - self.lens_to_mirror * self.axis

    def discontinuity_points(self) -> np.ndarray:
        """(2, 3) screen points (m) where the mirror system is singular: the azimuth axis line
        through the mirror meets the screen. Row 0 along +a (mirror edge-on), row 1 along -a
        (beam back into the lens)."""
        a = self.axis
        out = np.empty((2, 3))
        out[0] = screen_point_nb(self.mirror_centre, a, self.screen_radius)
        out[1] = screen_point_nb(self.mirror_centre, -a, self.screen_radius)
        return out


# ----------------------------------------------------------------------------
# Synchronization error (Sec. 8.3, Fig. 10)
# ----------------------------------------------------------------------------


@njit(cache=True)
def rotation_vector_between_nb(v_from: np.ndarray, v_to: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of the smallest rotation taking unit ``v_from`` into unit ``v_to``.

    Equal vectors give zeros; non-finite inputs give NaN (never a finite "no error").
    """
    cx = v_from[1] * v_to[2] - v_from[2] * v_to[1]
    cy = v_from[2] * v_to[0] - v_from[0] * v_to[2]
    cz = v_from[0] * v_to[1] - v_from[1] * v_to[0]
    s = math.sqrt(cx * cx + cy * cy + cz * cz)
    c = v_from[0] * v_to[0] + v_from[1] * v_to[1] + v_from[2] * v_to[2]
    angle = math.atan2(s, c)
    out = np.zeros(3)
    if not (math.isfinite(s) and math.isfinite(c)):
        out[:] = math.nan
    elif s > 0.0:
        out[0] = angle * cx / s
        out[1] = angle * cy / s
        out[2] = angle * cz / s
    return out


@njit(cache=True)
def projection_errors_nb(ses_angles: np.ndarray, lamp_carriage: np.ndarray, mirror_angles: np.ndarray,
                         target_direction_ned: np.ndarray, eye: np.ndarray,
                         gimbal_centre: np.ndarray, dcm_body_from_mount: np.ndarray, dcm_t_from_ned: np.ndarray,
                         beta: float, transparency_radius: float, separation: float,
                         mirror_centre: np.ndarray, dcm_sphere_from_q: np.ndarray, lens_to_mirror: float,
                         screen_radius: float) -> np.ndarray:
    """``(V0, B, rotation, differences)`` stacked as a (4, 3) array, sphere axes.

    Row 0: unit V0 (horizon ray from the eye); row 1: unit B (target-image ray); row 2: the
    rotation vector taking V0 into B, rad; row 3: the component differences ``B - V0``
    (the paper's Delta X, Y, Z; dimensionless, rad to first order).
    """
    h = horizon_ray_nb(ses_angles, lamp_carriage, target_direction_ned, eye, gimbal_centre,
                       dcm_body_from_mount, dcm_t_from_ned, beta, screen_radius, transparency_radius, separation)
    t = trace_target_ray_nb(mirror_angles[0], mirror_angles[1], 0.0, 0.0, eye, mirror_centre,
                            dcm_sphere_from_q, lens_to_mirror, screen_radius)
    out = np.empty((4, 3))
    out[0] = h[1]
    out[1] = t[1]
    out[2] = rotation_vector_between_nb(h[1], t[1])
    for i in range(3):
        out[3, i] = t[1][i] - h[1][i]
    return out


@dataclass(frozen=True)
class ProjectionHardwareState:
    """What the servos actually reached (inputs of :meth:`Optics.observe`).

    ses_angles : (alpha, phi, theta, psi), rad; lamp_position : lamp-drive carriage,
    transparency axes, m from the gimbal centre; mirror_angles : (A, E) beam azimuth and
    elevation of the target mirror, rad.
    """

    ses_angles: np.ndarray
    lamp_position: np.ndarray
    mirror_angles: np.ndarray


@dataclass(frozen=True)
class ProjectionErrors:
    """V0, B and their separation on sphere axes.

    ``delta_deg`` / ``delta_in``: the rotation vector V0 -> B in deg and in inches of screen
    arc; ``components_deg`` / ``components_in``: the paper's component differences B - V0
    read as angles (first order), deg and inches of screen arc.
    """

    v0: np.ndarray
    b: np.ndarray
    delta_deg: np.ndarray
    delta_in: np.ndarray
    components_deg: np.ndarray
    components_in: np.ndarray

    @property
    def separation_deg(self) -> float:
        """Total angular separation of target and horizon point, deg."""
        return float(np.linalg.norm(self.delta_deg))


class Optics:
    """The projection optics of one station (both projectors) for the hardware twin."""

    def __init__(self, sky_earth: SkyEarthGeometry | None = None, target: TargetProjectorGeometry | None = None):
        self.sky_earth = sky_earth or SkyEarthGeometry.from_data()
        self.target = target or TargetProjectorGeometry.from_data()
        if abs(self.sky_earth.screen_radius - self.target.screen_radius) > 1e-12:
            raise DualdomeInputError("target.screen_radius: differs from sky_earth.screen_radius")

    @property
    def inches_per_radian(self) -> float:
        """Screen arc per radian seen from the centre, in."""
        return self.sky_earth.screen_radius / INCH

    def observe(self, state: ProjectionHardwareState, target_direction_ned, eye=None) -> ProjectionErrors:
        """V0, B and Delta for the hardware ``state`` and the target's true direction (NED, any length > 0).

        ``eye``: eye position, m, sphere axes (default the sphere centre; buffet displaces it).
        """
        u = require_direction("target_direction_ned", target_direction_ned)
        se, tp = self.sky_earth, self.target
        e = np.zeros(3) if eye is None else require_point_inside("eye", eye, se.screen_radius)
        ang = _vec("ses_angles", state.ses_angles, 4)
        lamp = _vec("lamp_position", state.lamp_position, 3)
        mir = _vec("mirror_angles", state.mirror_angles, 2)
        out = projection_errors_nb(ang, lamp, mir, u, e, se.gimbal_centre, se.dcm_body_from_mount,
                                   se.dcm_t_from_ned, se.beta, se.transparency_radius, se.separation,
                                   tp.mirror_centre, tp.dcm_sphere_from_q, tp.lens_to_mirror, se.screen_radius)
        k = self.inches_per_radian
        return ProjectionErrors(out[0].copy(), out[1].copy(), out[2] / DEG, out[2] * k, out[3] / DEG, out[3] * k)


def _vec(name: str, v, n: int) -> np.ndarray:
    arr = require_finite(name, v).reshape(-1)
    if arr.size != n:
        raise DualdomeInputError(f"{name}: must hold {n} values, got {arr.size}")
    return arr
