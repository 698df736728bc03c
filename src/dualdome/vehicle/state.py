"""``VehicleState``: one record of a vehicle at one instant, whatever flies it (JSBSim or prescribed).

SI units and radians; every vector names its frame. The true position is ECEF (WGS-84,
:mod:`dualdome.vehicle.earth`); "NED" for the attitude and the velocity is the vehicle's own
local NED at its geodetic position; ``position_ned`` is the flat scenario mapping about the
scenario origin, for display and guidance only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from ..frames import dcm_from_quat
from ..records import Field, Record
from .earth import dcm_ned_from_ecef_nb, ecef_from_geodetic_nb

XYZ = ("x", "y", "z")
NED = ("north", "east", "down")
# The four pilot commands a vehicle was flown with, dimensionless, JSBSim's signs and ranges
# (dualdome.vehicle.jsbsim_vehicle): elevator [-1, 1] > 0 stick forward, aileron [-1, 1] > 0 stick
# right, rudder [-1, 1] > 0 left pedal (nose left), throttle [0, 1].
CONTROLS = ("elevator", "aileron", "rudder", "throttle")

# A vehicle's state as one flat float64 array (``VehicleState.words``), what the JSBSim
# adapter's kernel writes and the pilots' kernels read: every field a float64 word, in this
# order (``VEHICLE.words_of(name)`` gives a field's slice). ``on_ground`` is 1.0 or 0.0;
# ``valid`` is 1.0 when every value the vehicle model returned was finite; ``controls`` (last,
# so the words before it keep their places) are the commands the frame was flown with.
VEHICLE = Record("vehicle_state", [
    Field("t", (), "s", "", "simulation time"),
    Field("position_ned", (3,), "m", "NED", "CG in the flat scenario mapping (display only)", NED),
    Field("latitude", (), "rad", "WGS84", "geodetic latitude"),
    Field("longitude", (), "rad", "WGS84", "geodetic longitude"),
    Field("altitude", (), "m", "MSL", "height above mean sea level"),
    Field("velocity_ned", (3,), "m/s", "NED", "CG velocity relative to the Earth, own local NED", NED),
    Field("velocity_body", (3,), "m/s", "body", "CG velocity, body axes", ("u", "v", "w")),
    Field("quat_body_from_ned", (4,), "1", "NED->body", "attitude, scalar first", ("w", "x", "y", "z")),
    Field("omega_body", (3,), "rad/s", "body", "body rates relative to NED", ("p", "q", "r")),
    Field("omega_dot_body", (3,), "rad/s^2", "body", "body angular accelerations", ("p_dot", "q_dot", "r_dot")),
    Field("load_factor_normal", (), "g", "body", "normal load factor, +1 in level flight"),
    Field("load_factor_lateral", (), "g", "body", "lateral load factor, + right"),
    Field("mach", (), "1", "", "Mach number"),
    Field("true_airspeed", (), "m/s", "", "true airspeed"),
    Field("angle_of_attack", (), "rad", "body", "angle of attack"),
    Field("sideslip", (), "rad", "body", "sideslip angle"),
    Field("rate_of_climb", (), "m/s", "NED", "vertical speed, + up"),
    Field("eye_body", (3,), "m", "body", "design eye point relative to the CG", XYZ),
    Field("position_ecef", (3,), "m", "ECEF", "CG position, WGS-84 ECEF", XYZ),
    Field("velocity_ecef", (3,), "m/s", "ECEF", "CG velocity relative to the Earth, ECEF axes", XYZ),
    Field("height_agl", (), "m", "", "CG above the ground below it"),
    Field("fuel", (), "kg", "", "fuel on board (inf: no fuel model)"),
    Field("on_ground", (), "1", "", "1.0 when the vehicle touches the ground, else 0.0"),
    Field("valid", (), "1", "", "1.0 when every value the model returned was finite"),
    Field("controls", (4,), "1", "", "the pilot's commands this frame (JSBSim's signs)",
          CONTROLS),
])
# Word indices of VEHICLE's fields, for kernels (a vector field: its first word).
W = {f.name: VEHICLE.offsets[f.name] // 8 for f in VEHICLE.fields}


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
    controls : ndarray (4,)
        The pilot's commands the vehicle was flown with over the frame that ended at ``t``
        (elevator, aileron, rudder, throttle; dimensionless, JSBSim's signs and ranges: see
        :data:`CONTROLS`); zeros for a vehicle without controls (prescribed motion). The
        cockpit's control loader reads the stick and pedal positions from them.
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
    controls: np.ndarray = field(default_factory=lambda: np.zeros(4))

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

    @classmethod
    def from_words(cls, words: np.ndarray, name: str) -> "VehicleState":
        """The state of vehicle ``name`` whose fields are ``words`` (a float64 array of :data:`VEHICLE`'s
        layout, SI units: s, m, rad, m/s, rad/s, g, kg as its fields say): the vector fields are
        views of it, the scalars Python floats; ``words`` is kept as :attr:`words` (no copy)."""
        s, v = words.tolist(), words
        # The dataclass's own __init__, positional (its fast attribute stores), then the class
        # that forgets the words when a field is assigned.
        self = VehicleState(s[0], v[1:4], s[4], s[5], s[6], v[7:10], v[10:13], v[13:17], v[17:20], v[20:23],
                            s[23], s[24], s[25], s[26], s[27], s[28], s[29], v[30:33], name, v[33:36], v[36:39],
                            s[39], s[40], s[41] != 0.0, v[43:47])
        self._words = words
        self.__class__ = _WordsState
        return self

    @property
    def words(self) -> np.ndarray:
        """The state as one float64 array of :data:`VEHICLE`'s layout (SI units, the fields' frames).

        A state made by :meth:`from_words` returns the array it was made from (do not change it);
        any other state returns a fresh array built from its present fields."""
        w = self.__dict__.get("_words")
        if w is not None:
            return w
        return np.concatenate((
            [self.t], self.position_ned, [self.latitude, self.longitude, self.altitude], self.velocity_ned,
            self.velocity_body, self.quat_body_from_ned, self.omega_body, self.omega_dot_body,
            [self.load_factor_normal, self.load_factor_lateral, self.mach, self.true_airspeed,
             self.angle_of_attack, self.sideslip, self.rate_of_climb], self.eye_body, self.position_ecef,
            self.velocity_ecef, [self.height_agl, self.fuel, 1.0 if self.on_ground else 0.0, 1.0], self.controls),
            dtype=np.float64, casting="unsafe")

    @property
    def dcm_body_from_ned(self) -> np.ndarray:
        """Passive DCM NED -> body from the attitude quaternion."""
        return dcm_from_quat(np.asarray(self.quat_body_from_ned, dtype=float))

    @property
    def eye_position_ned(self) -> np.ndarray:
        """Pilot's eye point in the flat scenario mapping (display only), m."""
        return self.position_ned + self.dcm_body_from_ned.T @ self.eye_body


class _WordsState(VehicleState):
    """A :class:`VehicleState` made by :meth:`VehicleState.from_words`: assigning a field
    forgets the words it was made from (:attr:`VehicleState.words` then rebuilds them)."""

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)
        self.__dict__.pop("_words", None)


_WordsState.__qualname__ = _WordsState.__name__ = "VehicleState"    # repr and messages as the parent's


# from_words passes the fields by position: make sure the dataclass still has them in this order.
_FIELD_ORDER = ("t", "position_ned", "latitude", "longitude", "altitude", "velocity_ned",
                "velocity_body", "quat_body_from_ned", "omega_body", "omega_dot_body",
                "load_factor_normal", "load_factor_lateral", "mach", "true_airspeed",
                "angle_of_attack", "sideslip", "rate_of_climb", "eye_body", "name",
                "position_ecef", "velocity_ecef", "height_agl", "fuel", "on_ground", "controls")
if tuple(f.name for f in fields(VehicleState)) != _FIELD_ORDER or W["controls"] != 43 or VEHICLE.words != 47:
    raise ImportError("VehicleState's field order changed: update VehicleState.from_words")
