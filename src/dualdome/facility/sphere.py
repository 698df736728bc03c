"""The 40-ft projection sphere: screen geometry, field of view, angles <-> inches on the screen.

Sphere frame: fixed to the cockpit, origin at the sphere centre (the pilot's design eye
point), axes parallel to the aircraft body axes (x forward, y right, z down). Directions
are unit 3-vectors in sphere axes. Azimuth is ``atan2(y, x)`` (positive to the right),
elevation ``asin(-z)`` (positive up).

The field of view (paper Sec. 2.1) is 340 deg horizontal (a 20 deg blind wedge centred
straight behind) from directly overhead to 60 deg below the horizon. The zenith itself
(azimuth undefined) counts as inside.

The eye may be displaced from the centre (buffet); every screen point <-> direction
function takes the eye position explicitly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_in_range, require_positive
from ..units import DEG, FOOT, INCH

# Below this length a direction is "zero" (a user error, never normalised to NaN).
MIN_DIRECTION_NORM = 1e-12


@njit(cache=True)
def ray_exit_distance_nb(origin: np.ndarray, direction: np.ndarray, radius: float) -> float:
    """Distance (m) along the unit ``direction`` from ``origin`` (m, inside) to the sphere of ``radius`` (m).

    Solves ``|o + t d| = R`` for the positive root; ``o`` must be inside (``|o| < R``).
    """
    b = origin[0] * direction[0] + origin[1] * direction[1] + origin[2] * direction[2]
    c = origin[0] ** 2 + origin[1] ** 2 + origin[2] ** 2 - radius * radius
    # c < 0 inside, so the root is real and the '+' root is the forward exit; written
    # as -c/(b - sqrt) when b < 0 would lose digits, so pick the stable form.
    disc = math.sqrt(b * b - c)
    if b > 0.0:
        return -c / (b + disc)
    return disc - b


@njit(cache=True)
def screen_point_nb(origin: np.ndarray, direction: np.ndarray, radius: float) -> np.ndarray:
    """Screen point (m, sphere axes) hit by the ray from ``origin`` (m) along ``direction`` (a unit
    vector) on the screen of ``radius`` (m)."""
    t = ray_exit_distance_nb(origin, direction, radius)
    return origin + t * direction


@njit(cache=True)
def unit_nb(v: np.ndarray) -> np.ndarray:
    """``v`` / |``v``| (any unit; the caller guarantees |v| > 0)."""
    return v / math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)


@njit(cache=True)
def direction_from_eye_nb(eye: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Unit direction (sphere axes) from ``eye`` to ``point`` (m, sphere axes)."""
    return unit_nb(point - eye)


@njit(cache=True)
def azimuth_elevation_nb(direction: np.ndarray) -> np.ndarray:
    """``(azimuth, elevation)`` (rad) of ``direction`` (a unit vector, sphere axes): atan2(y, x), asin(-z)."""
    out = np.empty(2)
    out[0] = math.atan2(direction[1], direction[0])
    z = -direction[2]
    # clamped for rounding, written so that a NaN stays NaN (max/min would return the bound)
    out[1] = math.asin(-1.0 if z < -1.0 else (1.0 if z > 1.0 else z))
    return out


@njit(cache=True)
def direction_from_azimuth_elevation_nb(azimuth: float, elevation: float) -> np.ndarray:
    """Unit direction (sphere axes) at ``azimuth``, ``elevation`` (rad)."""
    out = np.empty(3)
    ce = math.cos(elevation)
    out[0] = ce * math.cos(azimuth)
    out[1] = ce * math.sin(azimuth)
    out[2] = -math.sin(elevation)
    return out


@njit(cache=True)
def in_field_of_view_nb(direction: np.ndarray, azimuth_half_width: float, elevation_min: float) -> bool:
    """True when ``direction`` (a unit vector, sphere axes) lies in the field of view: |azimuth| at
    most ``azimuth_half_width`` (rad), elevation at least ``elevation_min`` (rad)."""
    ae = azimuth_elevation_nb(direction)
    if ae[1] < elevation_min:
        return False
    if direction[0] == 0.0 and direction[1] == 0.0:
        return True  # the zenith: "from directly overhead"
    return abs(ae[0]) <= azimuth_half_width


@njit(cache=True)
def field_of_view_grid_nb(n_az: int, n_el: int, azimuth_half_width: float, elevation_min: float,
                          elevation_max: float) -> np.ndarray:
    """Directions (N, 3) on an equal-area grid over the field of view, rows are unit vectors.

    ``n_az`` azimuths (a count) across +-``azimuth_half_width`` (rad) and ``n_el`` elevations (a
    count) from ``elevation_min`` to ``elevation_max`` (rad), N = n_az n_el. Elevation is sampled
    uniformly in sin(el) so every row stands for the same solid angle.
    """
    out = np.empty((n_az * n_el, 3))
    s_lo = math.sin(elevation_min)
    s_hi = math.sin(elevation_max)
    k = 0
    for j in range(n_el):
        s = s_lo + (j + 0.5) * (s_hi - s_lo) / n_el
        el = math.asin(s)
        for i in range(n_az):
            az = -azimuth_half_width + (i + 0.5) * 2.0 * azimuth_half_width / n_az
            out[k] = direction_from_azimuth_elevation_nb(az, el)
            k += 1
    return out


def require_direction(name: str, v) -> np.ndarray:
    """Return ``v`` as a unit 3-vector; raise naming ``name`` if not finite, not 3 long, or of zero length."""
    arr = require_finite(name, v).reshape(-1)
    if arr.size != 3:
        raise DualdomeInputError(f"{name}: must be a 3-vector, got {arr.size} values")
    norm = float(np.linalg.norm(arr))
    if norm < MIN_DIRECTION_NORM:
        raise DualdomeInputError(f"{name}: zero-length direction (|v| = {norm:.3g})")
    return arr / norm


def require_point_inside(name: str, p, radius: float, margin: float = 0.0) -> np.ndarray:
    """Return ``p`` (m, sphere axes) as a 3-vector; raise naming ``name`` unless |p| + ``margin`` (m)
    stays below ``radius`` (m), the screen's."""
    arr = require_finite(name, p).reshape(-1)
    if arr.size != 3:
        raise DualdomeInputError(f"{name}: must be a 3-vector, got {arr.size} values")
    reach = float(np.linalg.norm(arr)) + margin
    if reach >= radius:
        raise DualdomeInputError(
            f"{name}: puts the part outside the sphere ({reach / FOOT:.3f} ft from the centre, "
            f"screen radius {radius / FOOT:.3f} ft)")
    return arr


def load_projection_data(path=None) -> dict:
    """The projection file ``path`` (None: the packaged ``data/projection.toml``) as a dict (units in
    the key names), read and checked by :func:`dualdome.data_files.read_projection_file`."""
    from ..data_files import read_projection_file

    return read_projection_file(path)


@dataclass(frozen=True)
class Sphere:
    """The projection screen and the pilot's field of view.

    Parameters
    ----------
    radius : float
        Screen radius, m (paper: 20 ft).
    fov_horizontal : float
        Horizontal field of view, rad, centred straight ahead (paper: 340 deg).
    elevation_min : float
        Lowest elevation in view, rad (paper: -60 deg).
    """

    radius: float = 20.0 * FOOT
    fov_horizontal: float = 340.0 * DEG
    elevation_min: float = -60.0 * DEG

    def __post_init__(self):
        require_positive("radius", self.radius)
        require_in_range("fov_horizontal", self.fov_horizontal, 0.0, 2.0 * math.pi, lo_open=True)
        require_in_range("elevation_min", self.elevation_min, -0.5 * math.pi, 0.5 * math.pi)

    @classmethod
    def from_data(cls, data: dict | None = None) -> "Sphere":
        """The sphere of ``data`` (default: the packaged projection.toml)."""
        s = (data or load_projection_data())["sphere"]
        return cls(radius=0.5 * s["diameter_ft"] * FOOT, fov_horizontal=s["fov_horizontal_deg"] * DEG,
                   elevation_min=s["fov_elevation_min_deg"] * DEG)

    @property
    def inches_per_degree(self) -> float:
        """Arc length on the screen per degree seen from the centre, in (paper Sec. 8.4: "One degree of angular
        separation corresponds to 4 in."; 4.19 in on the 40-ft sphere)."""
        return self.radius * DEG / INCH

    def degrees_to_inches(self, angle_deg):
        """Screen arc length (in) subtended by ``angle_deg`` (deg) at the centre."""
        return np.asarray(require_finite("angle_deg", angle_deg)) * self.inches_per_degree

    def inches_to_degrees(self, length_in):
        """Angle (deg) at the centre subtended by the screen arc ``length_in`` (in)."""
        return np.asarray(require_finite("length_in", length_in)) / self.inches_per_degree

    def in_field_of_view(self, direction) -> bool:
        """Whether ``direction`` (sphere axes, any length > 0) is inside the pilot's field of view."""
        d = require_direction("direction", direction)
        return bool(in_field_of_view_nb(d, 0.5 * self.fov_horizontal, self.elevation_min))

    def screen_point(self, direction, eye=None) -> np.ndarray:
        """Screen point (m, sphere axes) seen from ``eye`` (m, default the centre) along ``direction``."""
        d = require_direction("direction", direction)
        e = self._eye(eye)
        return screen_point_nb(e, d, self.radius)

    def direction_to(self, point, eye=None) -> np.ndarray:
        """Unit direction (sphere axes) from ``eye`` (m, default centre) to a screen ``point`` (m)."""
        p = require_finite("point", point).reshape(-1)
        if p.size != 3:
            raise DualdomeInputError(f"point: must be a 3-vector, got {p.size} values")
        e = self._eye(eye)
        return require_direction("point - eye", p - e)

    def field_of_view_grid(self, n_az: int = 68, n_el: int = 30) -> np.ndarray:
        """Equal-area sample directions (N, 3) over the field of view: ``n_az`` azimuths by ``n_el``
        elevations (counts), as :func:`field_of_view_grid_nb`."""
        if int(n_az) < 1 or int(n_el) < 1:
            raise DualdomeInputError(f"n_az, n_el: must be >= 1, got {n_az}, {n_el}")
        return field_of_view_grid_nb(int(n_az), int(n_el), 0.5 * self.fov_horizontal,
                                     self.elevation_min, 0.5 * math.pi)

    def _eye(self, eye) -> np.ndarray:
        if eye is None:
            return np.zeros(3)
        return require_point_inside("eye", eye, self.radius)
