"""Earth models shared by every vehicle: the WGS-84 ellipsoid, the scenario NED mapping, the standard atmosphere.

WGS-84 ellipsoid (ECEF and each vehicle's own local NED)
--------------------------------------------------------
The true position of a vehicle is its Earth-centred, Earth-fixed (ECEF) position, the
geodetic (latitude, longitude, height above the ellipsoid) coordinates of which are the standard
formulas on the WGS-84 ellipsoid (NIMA TR8350.2: a = 6378137 m, e^2 = 6.69437999014e-3):

* :func:`ecef_from_geodetic_nb`: ``x = (N + h) cos(lat) cos(lon)``, ``y = (N + h) cos(lat) sin(lon)``,
  ``z = (N (1 - e^2) + h) sin(lat)``, ``N = a / sqrt(1 - e^2 sin^2 lat)``;
* :func:`geodetic_from_ecef_nb`: its inverse (Bowring's iteration, to rounding;
  :func:`geodetic_sincos_from_ecef_nb` gives the sines and cosines without trigonometric calls);
* :func:`dcm_ned_from_ecef_nb`: the passive DCM ECEF -> the local NED at (lat, lon): rows the
  north, east and down unit vectors in ECEF components.

Each vehicle's attitude and NED velocity are relative to its *own* local NED (what JSBSim's
Euler angles and ``v-north`` etc. are). The relative geometry (:mod:`dualdome.geometry`) differences
the ECEF positions and velocities and turns them into the own pilot's local NED and body axes.

Scenario NED (display only)
---------------------------
``position_ned`` of a :class:`~dualdome.vehicle.state.VehicleState` is a curvilinear flat-Earth
mapping of the geodetic position about the scenario origin (``lat0``, ``lon0``, mean sea level):

* north = (lat - lat0) (R_M(lat0) + h)
* east  = (lon - lon0) (R_N(lat0) + h) cos(lat)
* down  = -h

with R_M and R_N the WGS-84 meridian and prime-vertical radii of curvature. The altitude stays
exact, and the time derivative of the mapped position equals the local NED velocity to a
relative error of the order of (distance from the origin) / (Earth radius): 0.2 % at the
paper's 45,000 ft maximum range. It places the start positions of a scenario, and serves the
pilots' guidance, plots and reports; it is not a Cartesian frame (differencing two mapped
positions is off by the Earth's curvature, d / 2R in direction at range d), so nothing that
feeds the target projector or the logged geometry uses it.

Standard atmosphere
-------------------
The 1976 U.S. Standard Atmosphere (identical to ICAO/ISA below 32 km), geopotential layers
to 32 km (the Table 1 envelope stays well inside), for the prescribed vehicle's Mach number and
the cockpit's calibrated airspeed. Source: U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562),
Table 4 layer constants.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import DualdomeInputError

WGS84_A = 6378137.0                 # m, semi-major axis (NIMA TR8350.2)
WGS84_E2 = 6.69437999014e-3         # first eccentricity squared (NIMA TR8350.2)

# U.S. Standard Atmosphere 1976 (sea level and layers to 32 km geopotential).
R_AIR = 287.05287                   # J/(kg K), specific gas constant of air
GAMMA_AIR = 1.4                     # ratio of specific heats
T0 = 288.15                         # K, sea-level temperature
P0 = 101325.0                       # Pa, sea-level pressure
RHO0 = 1.225                        # kg/m^3, sea-level density
A0 = math.sqrt(GAMMA_AIR * R_AIR * T0)   # m/s, sea-level speed of sound (340.294)
EARTH_RADIUS_GEOPOTENTIAL = 6356766.0    # m, for geometric -> geopotential height
G0_ATM = 9.80665                    # m/s^2
TROPOPAUSE = 11000.0                # m geopotential, end of the -6.5 K/km layer
STRATOPAUSE_1 = 20000.0             # m geopotential, end of the isothermal layer
ATMOSPHERE_TOP = 32000.0            # m geopotential, end of the +1 K/km layer (model limit)
T_11 = 216.65                       # K
P_11 = 22632.06                     # Pa
P_20 = 5474.889                     # Pa


@njit(cache=True)
def meridian_radii_nb(lat: float) -> tuple:
    """WGS-84 meridian and prime-vertical radii of curvature (m) at geodetic latitude ``lat`` (rad)."""
    s = math.sin(lat)
    w = 1.0 - WGS84_E2 * s * s
    r_meridian = WGS84_A * (1.0 - WGS84_E2) / (w * math.sqrt(w))
    r_prime = WGS84_A / math.sqrt(w)
    return r_meridian, r_prime


@njit(cache=True)
def ned_from_geodetic_nb(lat: float, lon: float, alt: float, lat0: float, lon0: float) -> np.ndarray:
    """Scenario NED position (m) of the geodetic point ``lat``, ``lon`` (rad), ``alt`` (m above mean
    sea level) about the scenario origin ``lat0``, ``lon0`` (rad)."""
    r_m0, r_n0 = meridian_radii_nb(lat0)
    # Wrap the longitude difference so that a scenario across the antimeridian stays local.
    dlon = (lon - lon0 + math.pi) % (2.0 * math.pi) - math.pi
    out = np.empty(3)
    out[0] = (lat - lat0) * (r_m0 + alt)
    out[1] = dlon * (r_n0 + alt) * math.cos(lat)
    out[2] = -alt
    return out


def geodetic_from_ned(position_ned, lat0: float, lon0: float) -> tuple[float, float, float]:
    """Inverse of :func:`ned_from_geodetic_nb`: (lat, lon, alt) in rad, rad, m of the scenario NED
    position ``position_ned`` (m) about the origin ``lat0``, ``lon0`` (rad)."""
    north, east, down = (float(x) for x in position_ned)
    alt = -down
    r_m0, r_n0 = meridian_radii_nb(lat0)
    lat = lat0 + north / (r_m0 + alt)
    lon = lon0 + east / ((r_n0 + alt) * math.cos(lat))
    return lat, lon, alt


@njit(cache=True)
def ecef_from_geodetic_nb(lat: float, lon: float, h: float) -> np.ndarray:
    """ECEF position (m) of the geodetic point ``lat``, ``lon`` (rad), ``h`` (m above the WGS-84 ellipsoid)."""
    s, c = math.sin(lat), math.cos(lat)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    out = np.empty(3)
    out[0] = (n + h) * c * math.cos(lon)
    out[1] = (n + h) * c * math.sin(lon)
    out[2] = (n * (1.0 - WGS84_E2) + h) * s
    return out


@njit(cache=True)
def geodetic_sincos_from_ecef_nb(r: np.ndarray) -> tuple:
    """(sin lat, cos lat, sin lon, cos lon, h) of the ECEF position ``r`` (m), geodetic on WGS-84.

    Bowring's method (B. R. Bowring, Survey Review 23 (1976) 323-327) iterated twice from the
    reduced latitude beta (tan beta = (b / a) tan lat): one iteration leaves 2e-12 rad between
    -1 and 40 km, the second reaches rounding (2e-16 rad, 3e-9 m). Written with square roots only
    (no trigonometric calls: the per-frame geometry needs it twice). The height uses the formula
    that loses no digits near the poles. On the polar axis the longitude is taken as 0.
    """
    x, y, z = r[0], r[1], r[2]
    p = math.sqrt(x * x + y * y)
    if p > 0.0:
        so, co = y / p, x / p
    else:
        so, co = 0.0, 1.0
    k = math.sqrt(1.0 - WGS84_E2)             # b / a
    b = WGS84_A * k
    ep2 = WGS84_E2 / (1.0 - WGS84_E2)          # second eccentricity squared
    # Reduced latitude, first guess: tan beta = a z / (b p).
    m = math.hypot(b * p, WGS84_A * z)
    cb, sb = b * p / m, WGS84_A * z / m
    sl, cl = sb, cb
    for _ in range(2):
        num = z + ep2 * b * sb * sb * sb
        den = p - WGS84_E2 * WGS84_A * cb * cb * cb
        m = math.hypot(num, den)
        sl, cl = num / m, den / m
        m = math.hypot(k * sl, cl)
        sb, cb = k * sl / m, cl / m
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * sl * sl)
    h = p * cl + z * sl - WGS84_A * WGS84_A / n
    return sl, cl, so, co, h


@njit(cache=True)
def geodetic_from_ecef_nb(r: np.ndarray) -> tuple:
    """(lat rad, lon rad, h m above the WGS-84 ellipsoid) of the ECEF position ``r`` (m).

    See :func:`geodetic_sincos_from_ecef_nb` (exact to rounding).
    """
    sl, cl, so, co, h = geodetic_sincos_from_ecef_nb(r)
    return math.atan2(sl, cl), math.atan2(so, co), h


@njit(cache=True)
def dcm_ned_from_sincos_nb(sl: float, cl: float, so: float, co: float) -> np.ndarray:
    """Passive DCM ECEF -> local NED from sines and cosines (dimensionless): ``sl``, ``cl`` (1) of the
    geodetic latitude and ``so``, ``co`` (1) of the longitude."""
    out = np.empty((3, 3))
    out[0, 0] = -sl * co
    out[0, 1] = -sl * so
    out[0, 2] = cl
    out[1, 0] = -so
    out[1, 1] = co
    out[1, 2] = 0.0
    out[2, 0] = -cl * co
    out[2, 1] = -cl * so
    out[2, 2] = -sl
    return out


@njit(cache=True)
def dcm_ned_from_ecef_nb(lat: float, lon: float) -> np.ndarray:
    """Passive DCM ECEF -> local NED at geodetic ``lat``, ``lon`` (rad): rows north, east, down in ECEF."""
    return dcm_ned_from_sincos_nb(math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon))


@njit(cache=True)
def geodetic_rates_nb(lat: float, h: float, v_ned: np.ndarray) -> tuple:
    """(lat_dot, lon_dot, h_dot) in rad/s, rad/s, m/s of a point at geodetic latitude ``lat`` (rad)
    and height ``h`` (m) moving at ``v_ned`` (m/s, local NED).

    lat_dot = v_N / (R_M + h), lon_dot = v_E / ((R_N + h) cos lat), h_dot = -v_D.
    """
    r_m, r_n = meridian_radii_nb(lat)
    return v_ned[0] / (r_m + h), v_ned[1] / ((r_n + h) * math.cos(lat)), -v_ned[2]


@njit(cache=True)
def transport_rate_ned_nb(lat: float, h: float, v_ned: np.ndarray) -> np.ndarray:
    """Angular velocity of the local NED frame relative to the Earth (rad/s, NED components).

    For a point moving at ``v_ned`` (m/s) at geodetic latitude ``lat`` (rad) and height ``h`` (m):
    ``(v_E / (R_N + h), -v_N / (R_M + h), -v_E tan(lat) / (R_N + h))`` (about 5e-5 rad/s at Mach 1).
    """
    r_m, r_n = meridian_radii_nb(lat)
    out = np.empty(3)
    out[0] = v_ned[1] / (r_n + h)
    out[1] = -v_ned[0] / (r_m + h)
    out[2] = -v_ned[1] * math.tan(lat) / (r_n + h)
    return out


@njit(cache=True)
def atmosphere_nb(altitude: float) -> tuple:
    """(temperature K, pressure Pa, density kg/m^3, speed of sound m/s) at geometric ``altitude`` (m).

    Valid from -1 km to 32 km geopotential; the caller checks the range.
    """
    h = EARTH_RADIUS_GEOPOTENTIAL * altitude / (EARTH_RADIUS_GEOPOTENTIAL + altitude)
    if h <= TROPOPAUSE:
        temp = T0 - 0.0065 * h
        p = P0 * (temp / T0) ** (G0_ATM / (R_AIR * 0.0065))
    elif h <= STRATOPAUSE_1:
        temp = T_11
        p = P_11 * math.exp(-G0_ATM * (h - TROPOPAUSE) / (R_AIR * T_11))
    else:
        temp = T_11 + 0.001 * (h - STRATOPAUSE_1)
        p = P_20 * (temp / T_11) ** (-G0_ATM / (R_AIR * 0.001))
    rho = p / (R_AIR * temp)
    return temp, p, rho, math.sqrt(GAMMA_AIR * R_AIR * temp)


def atmosphere(altitude: float) -> tuple[float, float, float, float]:
    """Checked :func:`atmosphere_nb`: (T K, p Pa, rho kg/m^3, a m/s) at geometric ``altitude`` (m)."""
    h = float(altitude)
    if not (-1000.0 <= h <= 32000.0):
        raise DualdomeInputError(f"altitude: standard atmosphere covers [-1000, 32000] m, got {altitude!r}")
    return atmosphere_nb(h)
