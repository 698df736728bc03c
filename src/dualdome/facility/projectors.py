"""The projectors' fixed geometry: where the sky-Earth-sun projector and the target projector sit in
the sphere, and the fixed relations of their optics (correct lamp mapping, the mirror's beam direction).

Part of the facility's fixed description (with :mod:`.sphere` and :mod:`.lenses`), below both the
interface computing (:mod:`dualdome.interface`, which aims the projectors) and the hardware twin
(:mod:`dualdome.hardware`, which traces their light from the drives' actual positions). Lengths in m,
angles in rad, sphere axes (x forward, y right, z down) unless a name says otherwise.

Target mirror system: the beam leaves the projector lens along the fixed azimuth axis ``a`` (tilted 25 deg
from the sphere vertical: the reading dualdome takes of the paper's "mounted at a 25 deg inclination to the
sphere horizontal", Sec. 2.3; docs/projection.md gives both readings) and meets the mirror at
``mirror_centre``; the mirror turns about ``a`` (azimuth drive, angle A) and about the yoke axis ``a x n(A)``
(elevation drive), so the reflected beam leaves along ``d(A, E) = cos E n(A) + sin E a`` with
``n(A) = cos A x_Q + sin A y_Q``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_in_range, require_positive, require_rotation
from ..frames import dcm_from_euler321
from ..paper_tables import OFFSET_BETA
from ..records import Field, Record
from ..units import DEG, FOOT, INCH
from .sphere import direction_from_azimuth_elevation_nb, load_projection_data, require_point_inside, screen_point_nb

# ----------------------------------------------------------------------------
# Sky-Earth projector
# ----------------------------------------------------------------------------


@njit(cache=True)
def mapping_ratio_nb(screen_radius: float, transparency_radius: float) -> float:
    """Homothety ratio of correct mapping, ``k = R / (R - r)`` (dimensionless, docs/projection.md), with
    ``R`` = ``screen_radius`` and ``r`` = ``transparency_radius`` (m)."""
    return screen_radius / (screen_radius - transparency_radius)


@njit(cache=True)
def lamp_offsets_nb(screen_radius: float, transparency_radius: float, separation: float) -> np.ndarray:
    """Sky (row 0) and Earth (row 1) lamps on the drive carriage, transparency axes, m.

    The hemisphere centres are at ``-+s/2`` on z_T (sky toward -z_T = up); their lamps
    are rigidly mounted at ``-+k s/2`` so that one carriage serves both. ``screen_radius`` (R),
    ``transparency_radius`` (r) and ``separation`` (s, of the hemisphere centres): m;
    ``k = R / (R - r)``.
    """
    k = mapping_ratio_nb(screen_radius, transparency_radius)
    out = np.zeros((2, 3))
    out[0, 2] = -0.5 * k * separation
    out[1, 2] = 0.5 * k * separation
    return out


@dataclass(frozen=True)
class SkyEarthGeometry:
    """Geometry of the sky-Earth-sun projector (checked).

    Parameters
    ----------
    gimbal_centre : (3,) m, sphere axes, from the sphere centre (where all four gimbal axes meet).
    dcm_body_from_mount : (3, 3) DCM, the fixed orientation of the gimbal mount in the sphere.
    dcm_t_from_ned : (3, 3) DCM, which transparency axes stand for NED (identity: z_T = down).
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
    """Unit beam direction after the mirror, ``cos E n(A) + sin E a``, sphere axes, for the drive
    angles ``azimuth`` (A) and ``elevation`` (E), rad, and the mirror system's axes
    ``dcm_sphere_from_q`` (columns x_Q, y_Q, a; a DCM)."""
    ce = math.cos(elevation)
    out = np.empty(3)
    for i in range(3):
        out[i] = (ce * (math.cos(azimuth) * dcm_sphere_from_q[i, 0] + math.sin(azimuth) * dcm_sphere_from_q[i, 1])
                  + math.sin(elevation) * dcm_sphere_from_q[i, 2])
    return out


@dataclass(frozen=True)
class TargetProjectorGeometry:
    """Geometry of the target projector's mirror system (checked).

    Parameters
    ----------
    mirror_centre : (3,) m, sphere axes: the mirror point on both drive axes.
    dcm_sphere_from_q : (3, 3) DCM, columns x_Q, y_Q and the azimuth axis a (beam into the mirror).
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
# The fixed geometry the per-frame kernels need, as one record
# ----------------------------------------------------------------------------

_XYZ = ("x", "y", "z")

# Where the projectors and the target model's gimbal are mounted: set once per station, read by
# the interface computing (aiming) and the hardware twin (tracing the light) alike.
PROJECTORS = Record("projectors", [
    Field("gimbal_centre", (3,), "m", "sphere", "where the four sky-Earth gimbal axes meet, from the sphere centre",
          _XYZ),
    Field("dcm_body_from_mount", (3, 3), "1", "", "passive DCM sky-Earth gimbal mount -> sphere (body) axes"),
    Field("dcm_t_from_ned", (3, 3), "1", "", "passive DCM NED -> transparency axes (which axes stand for NED)"),
    Field("mirror_centre", (3,), "m", "sphere", "target mirror point on both drive axes, from the sphere centre",
          _XYZ),
    Field("dcm_sphere_from_q", (3, 3), "1", "", "target mirror system's axes: columns x_Q, y_Q, a (passive DCM "
          "Q -> sphere)"),
    Field("dcm_k_from_model_mount", (3, 3), "1", "", "passive DCM target model gimbal mount -> camera axes"),
])


def projectors_record(sky_earth: SkyEarthGeometry, target: TargetProjectorGeometry,
                      dcm_k_from_model_mount: np.ndarray) -> np.ndarray:
    """The :data:`PROJECTORS` record (a one-element array) of one station.

    Parameters
    ----------
    sky_earth : SkyEarthGeometry
        The sky-Earth-sun projector's geometry.
    target : TargetProjectorGeometry
        The target projector's mirror system.
    dcm_k_from_model_mount : ndarray
        Passive DCM target model gimbal mount -> camera axes, shape (3, 3)
        (:class:`dualdome.facility.lenses.TargetImageChain`).
    """
    buf = PROJECTORS.new()
    buf["gimbal_centre"] = sky_earth.gimbal_centre
    buf["dcm_body_from_mount"] = sky_earth.dcm_body_from_mount
    buf["dcm_t_from_ned"] = sky_earth.dcm_t_from_ned
    buf["mirror_centre"] = target.mirror_centre
    buf["dcm_sphere_from_q"] = target.dcm_sphere_from_q
    buf["dcm_k_from_model_mount"] = dcm_k_from_model_mount
    return buf
