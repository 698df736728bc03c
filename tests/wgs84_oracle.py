"""An independent WGS-84 toolkit for the geometry tests (numpy and scipy only, no dualdome code).

Sources: NIMA TR8350.2, "Department of Defense World Geodetic System 1984" (3rd ed., 2000),
Table 3.1: a = 6378137 m, 1/f = 298.257223563 (e^2 = f (2 - f)); the standard geodetic <-> ECEF
formulas and local north-east-down basis vectors (TR8350.2 Ch. 4; B. Hofmann-Wellenhof et al.,
GNSS, Springer 2008, Sec. 10.2), the meridian and prime-vertical radii, and the transport rate
of the local NED frame (B. L. Stevens, F. L. Lewis, "Aircraft Control and Simulation", 2nd ed.,
eq. 1.4-5). Euler angles 3-2-1 through scipy's Rotation.

``TangentPlane`` places vehicles in an Earth-fixed Cartesian frame: the local NED axes at a
reference point, origin on the ellipsoid there. Positions, velocities and attitudes given in
it are exact (no flat-Earth approximation): a state built from it carries the true ECEF
position and velocity, the geodetic position, and the attitude and body rates relative to
the vehicle's own local NED.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

A = 6378137.0
INV_F = 298.257223563
F = 1.0 / INV_F
E2 = F * (2.0 - F)


def ecef(lat, lon, h):
    """ECEF position (m) of a geodetic point (rad, rad, m above the ellipsoid)."""
    n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    return np.array([(n + h) * math.cos(lat) * math.cos(lon), (n + h) * math.cos(lat) * math.sin(lon),
                     (n * (1.0 - E2) + h) * math.sin(lat)])


def geodetic(r):
    """(lat, lon, h) of an ECEF position, by the fixed-point iteration lat = atan2(z + e^2 N sin lat, p)."""
    x, y, z = (float(c) for c in r)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - E2))
    for _ in range(30):
        n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
        lat = math.atan2(z + E2 * n * math.sin(lat), p)
    n = A / math.sqrt(1.0 - E2 * math.sin(lat) ** 2)
    h = p / math.cos(lat) - n if abs(lat) < 0.8 else z / math.sin(lat) - n * (1.0 - E2)
    return lat, math.atan2(y, x), h


def ned_axes(lat, lon):
    """Rows: the local north, east and down unit vectors in ECEF components (a passive ECEF -> NED DCM)."""
    north = np.array([-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)])
    east = np.array([-math.sin(lon), math.cos(lon), 0.0])
    down = -np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    return np.vstack([north, east, down])


def radii(lat):
    """(meridian, prime vertical) radii of curvature, m."""
    w = 1.0 - E2 * math.sin(lat) ** 2
    return A * (1.0 - E2) / w**1.5, A / math.sqrt(w)


def transport_rate(lat, h, v_ned):
    """Angular velocity of the local NED frame relative to the Earth, NED components, rad/s."""
    r_m, r_n = radii(lat)
    v_n, v_e = v_ned[0], v_ned[1]
    return np.array([v_e / (r_n + h), -v_n / (r_m + h), -v_e * math.tan(lat) / (r_n + h)])


def ned_from_body(euler):
    """Active body -> NED rotation matrix of 3-2-1 Euler angles (phi, theta, psi), via scipy."""
    phi, theta, psi = euler
    return Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()


def euler_from_body_from_ned(c_body_from_ned):
    """(phi, theta, psi) of a passive NED -> body DCM, via scipy."""
    psi, theta, phi = Rotation.from_matrix(c_body_from_ned.T).as_euler("ZYX")
    return phi, theta, psi


class TangentPlane:
    """Earth-fixed Cartesian frame T: the local NED axes at (lat0, lon0), origin on the ellipsoid there."""

    def __init__(self, lat0=math.radians(37.1), lon0=math.radians(-76.4), h0=0.0):
        self.origin = ecef(lat0, lon0, h0)
        self.t_from_ecef = ned_axes(lat0, lon0)

    def place(self, pos, vel, euler=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), dcm_body_from_t=None):
        """True state of a CG at ``pos`` (m) moving at ``vel`` (m/s), body axes at 3-2-1 ``euler`` (or
        the passive DCM ``dcm_body_from_t``) and turning at ``omega`` (body axes, rad/s), all relative to T.

        Returns a dict: position_ecef, velocity_ecef, latitude, longitude, altitude (above the
        ellipsoid), velocity_ned (own local NED), dcm_body_from_ned (own local NED), omega_body
        (relative to the own local NED: omega less the transport rate).
        """
        r = self.origin + self.t_from_ecef.T @ np.asarray(pos, float)
        v = self.t_from_ecef.T @ np.asarray(vel, float)
        lat, lon, h = geodetic(r)
        local = ned_axes(lat, lon)
        c_body_from_t = ned_from_body(euler).T if dcm_body_from_t is None else np.asarray(dcm_body_from_t, float)
        c_body_from_ned = c_body_from_t @ self.t_from_ecef @ local.T
        v_ned = local @ v
        w_ne = transport_rate(lat, h, v_ned)
        return {"position_ecef": r, "velocity_ecef": v, "latitude": lat, "longitude": lon, "altitude": h,
                "velocity_ned": v_ned, "dcm_body_from_ned": c_body_from_ned,
                "omega_body": np.asarray(omega, float) - c_body_from_ned @ w_ne}

    def to_t(self, vector_ecef):
        """ECEF components -> T components (a direction or a difference of positions)."""
        return self.t_from_ecef @ vector_ecef
