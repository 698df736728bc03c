"""``VehicleState``: one record of a vehicle at one instant, whatever flies it (JSBSim or prescribed).

SI units and radians; every vector names its frame. The true position is ECEF (WGS-84,
:mod:`dualdome.vehicle.earth`); "NED" for the attitude and the velocity is the vehicle's own
local NED at its geodetic position; ``position_ned`` is the flat scenario mapping about the
scenario origin, for display and guidance only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..frames import dcm_from_quat
from .earth import dcm_ned_from_ecef_nb, ecef_from_geodetic_nb


@dataclass
class VehicleState:
    """State of one vehicle at time ``t``.

    Attributes
    ----------
    t : float
        Simulation time, s.
    position_ned : ndarray (3,)
        Centre of gravity in the flat scenario mapping about the scenario origin
        (:mod:`dualdome.vehicle.earth`), m: for display, plots and the pilots' guidance, not a
        Cartesian frame (never differenced for the relative geometry).
    latitude, longitude : float
        Geodetic latitude and longitude (WGS-84), rad.
    altitude : float
        Height above mean sea level, m (JSBSim's; a prescribed vehicle's sea level is the ellipsoid).
    velocity_ned : ndarray (3,)
        Velocity of the CG relative to the Earth, own local NED components, m/s.
    velocity_body : ndarray (3,)
        The same velocity in body components (u, v, w), m/s.
    quat_body_from_ned : ndarray (4,)
        Attitude, scalar-first unit quaternion, passive own local NED -> body.
    omega_body : ndarray (3,)
        Body rates (p, q, r) relative to the own local NED, body components, rad/s (relative to
        the Earth they are larger by the transport rate, about 5e-5 rad/s at Mach 1).
    omega_dot_body : ndarray (3,)
        Body angular accelerations (p_dot, q_dot, r_dot), rad/s^2.
    load_factor_normal : float
        Normal load factor n_z in g, positive when the pilot is pressed into the seat (+1 in level flight).
    load_factor_lateral : float
        Lateral load factor n_y in g, positive to the right (body y).
    mach : float
        Mach number.
    true_airspeed : float
        True airspeed, m/s.
    angle_of_attack, sideslip : float
        Aerodynamic angles alpha and beta, rad.
    rate_of_climb : float
        Vertical speed, positive up, m/s.
    eye_body : ndarray (3,)
        Pilot's design eye point relative to the CG, body components, m.
    name : str
        Vehicle label (e.g. "A", "B").
    position_ecef : ndarray (3,)
        Centre of gravity, ECEF (WGS-84), m: what the relative geometry uses. When left out it is
        computed from ``latitude``, ``longitude`` and ``altitude`` (taken as the height above the
        ellipsoid).
    velocity_ecef : ndarray (3,)
        Velocity of the CG relative to the Earth, ECEF components, m/s
        (``C_ecef_from_ned(lat, lon) velocity_ned``; computed so when left out).
    height_agl : float
        Height of the CG above the ground below it, m: JSBSim's ``h-agl`` over its terrain; when
        left out, ``altitude`` (a prescribed vehicle: the ellipsoid is its ground).
    fuel : float
        Fuel on board, kg; ``inf`` for a vehicle without a fuel model (prescribed motion).
    on_ground : bool
        The vehicle touches the ground: a JSBSim aircraft when any contact point of its file
        (gear, wing tips, radome) feels a ground force or ``height_agl <= 0``; when left out,
        ``height_agl <= 0``. The simulator makes the first such frame a ground-impact event.
    """

    t: float
    position_ned: np.ndarray
    latitude: float
    longitude: float
    altitude: float
    velocity_ned: np.ndarray
    velocity_body: np.ndarray
    quat_body_from_ned: np.ndarray
    omega_body: np.ndarray
    omega_dot_body: np.ndarray
    load_factor_normal: float
    load_factor_lateral: float
    mach: float
    true_airspeed: float
    angle_of_attack: float
    sideslip: float
    rate_of_climb: float
    eye_body: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = ""
    position_ecef: np.ndarray | None = None
    velocity_ecef: np.ndarray | None = None
    height_agl: float | None = None
    fuel: float = math.inf
    on_ground: bool | None = None

    def __post_init__(self):
        if self.height_agl is None:
            self.height_agl = self.altitude
        if self.on_ground is None:
            self.on_ground = self.height_agl <= 0.0
        if self.position_ecef is None:
            self.position_ecef = ecef_from_geodetic_nb(float(self.latitude), float(self.longitude),
                                                       float(self.altitude))
        if self.velocity_ecef is None:
            c = dcm_ned_from_ecef_nb(float(self.latitude), float(self.longitude))
            self.velocity_ecef = c.T @ np.asarray(self.velocity_ned, dtype=float)

    @property
    def dcm_body_from_ned(self) -> np.ndarray:
        """Passive DCM NED -> body from the attitude quaternion."""
        return dcm_from_quat(np.asarray(self.quat_body_from_ned, dtype=float))

    @property
    def eye_position_ned(self) -> np.ndarray:
        """Pilot's eye point in the flat scenario mapping (display only), m."""
        return self.position_ned + self.dcm_body_from_ned.T @ self.eye_body
