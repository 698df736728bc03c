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

The projectors' fixed geometry (where they sit, lamp mapping, the mirror's beam direction) is
part of the facility's description, :mod:`dualdome.facility.projectors`.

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
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite
from ..frames import dot3, mat_mul_t3, mat_vec3
from ..gimbal.kinematics import four_gimbal_dcm_nb
from ..units import DEG, INCH
from ..facility.projectors import SkyEarthGeometry, TargetProjectorGeometry, beam_direction_nb, lamp_offsets_nb
from ..facility.sphere import direction_from_eye_nb, require_direction, require_point_inside, screen_point_nb, unit_nb

# ----------------------------------------------------------------------------
# Sky-Earth projector
# ----------------------------------------------------------------------------


@njit(cache=True)
def horizon_ray_nb(angles: np.ndarray, lamp_carriage: np.ndarray, direction_ned: np.ndarray,
                   eye: np.ndarray, gimbal_centre: np.ndarray, dcm_body_from_mount: np.ndarray,
                   dcm_t_from_ned: np.ndarray, beta: float, screen_radius: float,
                   transparency_radius: float, separation: float) -> np.ndarray:
    """Screen point (row 0, m) and direction from ``eye`` (row 1) of a scene direction's light.

    The point belongs to the sky hemisphere (on -z_T) when its z_T component is < 0 (the
    horizon, = 0, to the Earth one: both map it to the same place with a perfect lamp). With
    the default ``dcm_t_from_ned`` (identity) that is the NED down component.

    Parameters
    ----------
    angles : ndarray
        Actual gimbal angles (alpha, phi, theta, psi), rad, shape (4,).
    lamp_carriage : ndarray
        Actual lamp-drive position, transparency axes, m from the gimbal centre, shape (3,).
    direction_ned : ndarray
        Scene direction whose transparency point is traced, a unit vector, NED, shape (3,).
    eye : ndarray
        Eye position, m, sphere axes, from the sphere centre, shape (3,).
    gimbal_centre : ndarray
        Where the four gimbal axes meet, m, sphere axes, from the sphere centre; shape (3,).
    dcm_body_from_mount : ndarray
        Passive DCM gimbal mount -> sphere axes (the mount's fixed orientation in the sphere),
        shape (3, 3).
    dcm_t_from_ned : ndarray
        Passive DCM NED -> transparency axes: which transparency axes stand for NED (identity:
        z_T = down), shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis, rad, in (0, pi/2].
    screen_radius, transparency_radius, separation : float
        Screen radius R, transparency sphere radius r and hemisphere-centre separation s, m.

    Returns
    -------
    ndarray
        Shape (2, 3), sphere axes: row 0 the screen point, m, from the sphere centre; row 1 the
        unit vector from the eye to it.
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


# ----------------------------------------------------------------------------
# Target projector (mirror system)
# ----------------------------------------------------------------------------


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

    Parameters
    ----------
    azimuth, elevation : float
        Beam angles (A, E) of the mirror drives, rad (module docstring).
    tan_right, tan_down : float
        Tangents of the ray's angles off the projector axis, right and down in the image axes,
        dimensionless (0, 0: the image centre).
    eye : ndarray
        Eye position, m, sphere axes, from the sphere centre, shape (3,).
    mirror_centre : ndarray
        The mirror point on both drive axes, m, sphere axes, shape (3,).
    dcm_sphere_from_q : ndarray
        The mirror system's axes: columns x_Q, y_Q and the azimuth axis a (beam into the
        mirror), sphere components; a passive DCM Q -> sphere, shape (3, 3).
    lens_to_mirror : float
        Projector lens exit pupil to mirror centre along a, m.
    screen_radius : float
        Radius of the screen, m.

    Returns
    -------
    ndarray
        Shape (2, 3), sphere axes: row 0 the screen point, m, from the sphere centre; row 1 the
        unit vector from the eye to it.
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


# ----------------------------------------------------------------------------
# Synchronization error (Sec. 8.3, Fig. 10)
# ----------------------------------------------------------------------------


@njit(cache=True)
def rotation_vector_between_nb(v_from: np.ndarray, v_to: np.ndarray) -> np.ndarray:
    """Rotation vector (rad) of the smallest rotation taking ``v_from`` into ``v_to`` (unit vectors, shape (3,)).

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

    Parameters
    ----------
    ses_angles : ndarray
        Actual sky-Earth gimbal angles (alpha, phi, theta, psi), rad, shape (4,).
    lamp_carriage : ndarray
        Actual lamp-drive position, transparency axes, m from the gimbal centre, shape (3,).
    mirror_angles : ndarray
        Actual target-mirror beam angles (A, E), rad, shape (2,).
    target_direction_ned : ndarray
        The target's true direction from the eye, a unit vector, NED, shape (3,).
    eye : ndarray
        Eye position, m, sphere axes, from the sphere centre, shape (3,).
    gimbal_centre : ndarray
        Where the four gimbal axes meet, m, sphere axes, from the sphere centre; shape (3,).
    dcm_body_from_mount : ndarray
        Passive DCM gimbal mount -> sphere axes (the mount's fixed orientation in the sphere),
        shape (3, 3).
    dcm_t_from_ned : ndarray
        Passive DCM NED -> transparency axes: which transparency axes stand for NED (identity:
        z_T = down), shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis, rad, in (0, pi/2].
    transparency_radius, separation : float
        Transparency sphere radius r and hemisphere-centre separation s, m.
    mirror_centre : ndarray
        The target mirror point on both drive axes, m, sphere axes, shape (3,).
    dcm_sphere_from_q : ndarray
        The mirror system's axes (columns x_Q, y_Q, a), a passive DCM Q -> sphere, shape (3, 3).
    lens_to_mirror : float
        Target projector lens exit pupil to mirror centre, m.
    screen_radius : float
        Radius of the screen, m.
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

    Attributes
    ----------
    ses_angles : ndarray
        Sky-Earth gimbal angles (alpha, phi, theta, psi), rad, shape (4,).
    lamp_position : ndarray
        Lamp-drive carriage, transparency axes, m from the gimbal centre, shape (3,).
    mirror_angles : ndarray
        (A, E) beam azimuth and elevation of the target mirror, rad, shape (2,).
    """

    ses_angles: np.ndarray
    lamp_position: np.ndarray
    mirror_angles: np.ndarray


@dataclass(frozen=True)
class ProjectionErrors:
    """V0, B and their separation on sphere axes.

    Attributes
    ----------
    v0 : ndarray
        V0, the horizon ray from the eye through the target's true direction, a unit vector,
        sphere axes, shape (3,).
    b : ndarray
        B, the ray from the eye to the target image centre, a unit vector, sphere axes, shape (3,).
    delta_deg, delta_in : ndarray
        The rotation vector V0 -> B in deg and in inches of screen arc, shape (3,).
    components_deg, components_in : ndarray
        The paper's component differences B - V0 read as angles (first order), deg and inches
        of screen arc, shape (3,).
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
    """The projection optics of one station (both projectors) for the hardware twin.

    Parameters
    ----------
    sky_earth : SkyEarthGeometry, optional
        The sky-Earth projector's geometry (SI, sphere axes); the packaged data by default.
    target : TargetProjectorGeometry, optional
        The target projector's mirror system (SI, sphere axes); the packaged data by default.
        Its screen radius must equal the sky-Earth one.
    """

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
        """V0, B and Delta for the hardware ``state`` and the target's true direction.

        Parameters
        ----------
        state : ProjectionHardwareState
            What the servos reached (rad; lamp carriage in m).
        target_direction_ned : array_like
            The target's true direction from the eye, NED, shape (3,), any unit and any length > 0
            (normalized here).
        eye : array_like, optional
            Eye position, m, sphere axes (default the sphere centre; buffet displaces it).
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
