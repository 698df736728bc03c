"""JSBSim vehicle: one aircraft flown by JSBSim's flight model, seen as a :class:`VehicleState`.

This is the only module in dualdome that knows JSBSim property strings and imperial units.
Everything it hands out is SI and radians, in the frames that :mod:`dualdome.vehicle.state`
names.

Speed
-----
JSBSim steps an F-16 in about 10 us, so the adapter's own cost per step matters. Every
property is resolved once, at start-up, to a property node (``FGPropertyNode``) whose bound
``get_double_value`` is kept; a frame reads only what changes (36 nodes: the design eye point
is read once, the gear forces only within ``_CONTACT_REACH_M`` of the ground) into one array,
and one numba kernel (:func:`_si_state_nb`) converts units, builds the attitude quaternion and
maps geodetic position to scenario NED, writing the state's words (:data:`VEHICLE` of
:mod:`dualdome.vehicle.state`) that :meth:`VehicleState.from_words` wraps without copying.
A pilot's four commands go in through :meth:`JSBSimVehicle.set_control_values` (bound
setters, one range check, no dict). No property string is looked up after start-up.

Property names are checked against JSBSim's catalogue when a vehicle is made: a misspelled
property is otherwise silently created (and reads 0 for ever).

Control signs (JSBSim's, passed through unchanged)
-------------------------------------------------
* ``elevator`` (``fcs/elevator-cmd-norm``) in [-1, 1]: > 0 is stick forward, nose down;
  -1 is full aft stick. On the F-16 the command is added to the trim that JSBSim found
  (``fcs/pitch-trim-cmd-norm``), so 0 holds the trimmed flight; its fly-by-wire clips the sum
  to [-1, 0.44] (9 g up, 4 g down).
* ``aileron`` (``fcs/aileron-cmd-norm``) in [-1, 1]: > 0 rolls right (p > 0).
* ``rudder`` (``fcs/rudder-cmd-norm``) in [-1, 1]: > 0 yaws the nose left (r < 0), JSBSim's
  left-pedal-positive convention.
* ``throttle`` (``fcs/throttle-cmd-norm``) in [0, 1].

Position
--------
``position_ecef`` and ``velocity_ecef`` are JSBSim's own ECEF position (``position/ecef-*-ft``,
the location JSBSim integrates) and Earth-relative velocity in ECEF components
(``velocities/ecef-*-fps``), read as they are: no conversion, so no mismatch of ellipsoid
constants (JSBSim's semi-minor axis differs from WGS-84's by 6e-5 m) or of altitude definitions
(JSBSim's ``h-sl-ft`` differs from its geodetic height ``geod-alt-ft`` by up to 4 cm). JSBSim's
Euler angles and ``v-north/east/down`` are relative to the local NED at its geodetic latitude
(``lat-geod-rad``), which is what :func:`dualdome.vehicle.earth.geodetic_from_ecef_nb` recovers
from the ECEF position (to 1e-11 rad). ``altitude`` is JSBSim's ``h-sl-ft``.
``position_ned`` is the curvilinear flat-Earth mapping of JSBSim's geodetic position about the
scenario origin (``origin_lat``, ``origin_lon``, mean sea level) defined in
:mod:`dualdome.vehicle.earth`, for display and guidance only.

Fuel and the ground
-------------------
``fuel`` is ``propulsion/total-fuel-lbs`` in kg. :meth:`JSBSimVehicle.initialize` loads the fuel it
is given (default: the aircraft file's own load, the F-16's 3,000 lb) into the tanks, the file's
loaded tanks first in proportion to their capacities; the capacities are read from JSBSim at
construction (it clips a tank's contents to its capacity). ``height_agl`` is JSBSim's
``h-agl-ft`` (above its terrain: flat, 0 ft ASL by default); ``on_ground`` is true when any
contact point of the aircraft file (gear or structure: ``forces/fb[xyz]-gear-lbs`` nonzero,
read while the CG is within ``_CONTACT_REACH_M`` plus two frames of travel of the ground:
farther up no contact point can touch) touches the terrain, or the CG is at or below it. Near the ground (CG lower than
``_CONTACT_REACH_M`` plus two frames of travel) a frame's JSBSim steps stop at the first contact:
JSBSim's contact springs at impact speed reach 19 g and NaN within a few steps.

Body rates: JSBSim's ``p, q, r`` are relative to the Earth (ECEF: in trimmed level flight north
they hold ``q - theta_dot = -v_N / (R + h)``); ``omega_body`` is relative to the local NED, as the
attitude is, so the adapter subtracts the transport rate ``w`` (about 5e-5 rad/s at Mach 1,
:func:`dualdome.vehicle.earth.transport_rate_ned_nb`) turned into body axes, and adds
``omega x w`` to JSBSim's angular accelerations (the change of ``w`` itself, ``a / R`` under
2e-5 rad/s^2 at 10 g, is neglected).
"""

from __future__ import annotations

import math
import operator
import os
import sys
from contextlib import contextmanager

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_number, require_positive
from ..frames import cross3, dcm_from_quat, mat_vec3, quat_from_euler321
from ..units import FOOT, INCH, POUND_MASS
from .earth import geodetic_from_ned, ned_from_geodetic_nb, transport_rate_ned_nb
from .state import CONTROLS, VEHICLE, W, VehicleState

# ----------------------------------------------------------------------------
# Properties read every step, in the order _si_state_nb expects them.
# ----------------------------------------------------------------------------
_STATE_PROPERTIES = (
    "simulation/sim-time-sec",          # 0
    "position/lat-geod-rad",            # 1
    "position/long-gc-rad",             # 2
    "position/h-sl-ft",                 # 3
    "velocities/v-north-fps",           # 4
    "velocities/v-east-fps",            # 5
    "velocities/v-down-fps",            # 6
    "velocities/u-fps",                 # 7
    "velocities/v-fps",                 # 8
    "velocities/w-fps",                 # 9
    "attitude/phi-rad",                 # 10
    "attitude/theta-rad",               # 11
    "attitude/psi-rad",                 # 12
    "velocities/p-rad_sec",             # 13
    "velocities/q-rad_sec",             # 14
    "velocities/r-rad_sec",             # 15
    "accelerations/pdot-rad_sec2",      # 16
    "accelerations/qdot-rad_sec2",      # 17
    "accelerations/rdot-rad_sec2",      # 18
    "accelerations/Nz",                 # 19  +1 in level flight (at the CG)
    "accelerations/Ny",                 # 20  specific force along body +y, in g
    "velocities/mach",                  # 21
    "velocities/vtrue-fps",             # 22
    "aero/alpha-rad",                   # 23
    "aero/beta-rad",                    # 24
    "inertia/cg-x-in",                  # 25  structural frame: x aft, y right, z up
    "inertia/cg-y-in",                  # 26
    "inertia/cg-z-in",                  # 27
    "position/ecef-x-ft",               # 28  JSBSim's own ECEF position (its integrated state)
    "position/ecef-y-ft",               # 29
    "position/ecef-z-ft",               # 30
    "velocities/ecef-x-fps",            # 31  velocity relative to the Earth, ECEF components
    "velocities/ecef-y-fps",            # 32
    "velocities/ecef-z-fps",            # 33
    "position/h-agl-ft",                # 34  CG above JSBSim's terrain (flat, 0 ft ASL unless set)
    "propulsion/total-fuel-lbs",        # 35
)
_N_RAW = len(_STATE_PROPERTIES)
# Ground reactions of every contact point (gear and structure) in body axes, lb: nonzero when
# any of them touches the terrain. Read (after the state, raw[36:39]) only within
# _CONTACT_REACH_M of the ground: farther up no contact point can touch, and they are 0.
_GEAR_PROPERTIES = ("forces/fbx-gear-lbs", "forces/fby-gear-lbs", "forces/fbz-gear-lbs")
# The aircraft file's design eye point (structural frame, in), fixed: read once.
_EYEPOINT_PROPERTIES = ("metrics/eyepoint-x-in", "metrics/eyepoint-y-in", "metrics/eyepoint-z-in")

_CONTROL_PROPERTIES = {
    "elevator": "fcs/elevator-cmd-norm",
    "aileron": "fcs/aileron-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
    "throttle": "fcs/throttle-cmd-norm",
}
_CONTROL_ORDER = CONTROLS      # elevator, aileron, rudder, throttle: set_control_values' order
_CONTROL_RANGES = {"elevator": (-1.0, 1.0), "aileron": (-1.0, 1.0),
                   "rudder": (-1.0, 1.0), "throttle": (0.0, 1.0)}

_IC_PROPERTIES = {
    "lat": "ic/lat-geod-rad",
    "lon": "ic/long-gc-rad",
    "altitude": "ic/h-sl-ft",
    "mach": "ic/mach",
    "speed": "ic/vt-fps",
    "heading": "ic/psi-true-rad",
    "pitch": "ic/theta-rad",
    "roll": "ic/phi-rad",
    "alpha": "ic/alpha-rad",
    "beta": "ic/beta-rad",
    "p": "ic/p-rad_sec",
    "q": "ic/q-rad_sec",
    "r": "ic/r-rad_sec",
    "engines_running": "propulsion/set-running",
}

# JSBSim trim modes (FGTrim::TrimMode).
_TRIM_FULL = 1
_TRIM_TURN = 5

# Layout of the SI state vector made by _si_state_nb: 39 state values, height above ground
# (39), fuel (40, kg), on-ground flag (41), a flag that is 1.0 when every raw value was finite
# (42), then the four commands the frame was flown with (43-46: elevator, aileron, rudder,
# throttle; kept in the kernel's params at _P_CONTROLS, written by the setters).
_N_SI = 47
_FINITE_FLAG = 42
_CONTROLS_AT = 43
_P_CONTROLS = 9
# A tank's capacity is read by asking JSBSim for more than any tank holds (it clips the contents
# to the capacity), lb.
_TANK_PROBE_LBS = 1.0e12
# Below this height of the CG above the ground (plus two frames of travel) a frame's JSBSim steps
# look for ground contact one by one, m: farther than any contact point of a bundled aircraft
# lies from its CG (the 747 is 71 m long).
_CONTACT_REACH_M = 100.0


def available_aircraft(root_dir: str | None = None) -> list[str]:
    """Names of the aircraft bundled with JSBSim (``<root>/aircraft/<name>/<name>.xml``), ``<root>``
    being ``root_dir`` (None: JSBSim's own root folder)."""
    import jsbsim

    root = root_dir or jsbsim.get_default_root_dir()
    folder = os.path.join(root, "aircraft")
    names = [n for n in os.listdir(folder) if os.path.isfile(os.path.join(folder, n, n + ".xml"))]
    return sorted(names)


@contextmanager
def _quiet_stdout():
    """Silence JSBSim's C++ chatter (banner, trim report) by pointing fd 1 at /dev/null."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:                      # no fd 1 (embedded interpreter): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


@njit(cache=True)
def _si_state_nb(raw: np.ndarray, params: np.ndarray) -> np.ndarray:
    """JSBSim raw values (order of ``_STATE_PROPERTIES``) -> SI state vector (layout in ``_state_from_si``).

    ``raw`` holds the ``_N_RAW`` state values, then the three gear forces where they were read
    (near the ground; not there: no contact). ``params``: [origin lat, origin lon, 1.0 to use the
    fixed eye point else 0.0, eye x, y, z (m), the aircraft file's eye point x, y, z (in), the
    four commands now set (elevator, aileron, rudder, throttle; dimensionless)].
    (Two array arguments: numba's dispatch cost grows with the argument count.)
    """
    out = np.empty(_N_SI)
    out[_FINITE_FLAG] = 1.0 if np.all(np.isfinite(raw)) else 0.0
    out[0] = raw[0]
    lat, lon, alt = raw[1], raw[2], raw[3] * FOOT
    out[1:4] = ned_from_geodetic_nb(lat, lon, alt, params[0], params[1])
    out[4] = lat
    out[5] = lon
    out[6] = alt
    for i in range(3):
        out[7 + i] = raw[4 + i] * FOOT       # velocity NED
        out[10 + i] = raw[7 + i] * FOOT      # velocity body
    q = quat_from_euler321(raw[10], raw[11], raw[12])
    out[13:17] = q
    # JSBSim's p, q, r are relative to the Earth; relative to the local NED they are less the
    # transport rate w (the NED frame turning as the aircraft moves over the ellipsoid), and
    # their derivative gains omega x w (w fixed in NED, seen from the turning body).
    w_body = mat_vec3(dcm_from_quat(q), transport_rate_ned_nb(lat, alt, out[7:10]))
    for i in range(3):
        out[17 + i] = raw[13 + i] - w_body[i]
    w_turn = cross3(out[17:20], w_body)
    for i in range(3):
        out[20 + i] = raw[16 + i] + w_turn[i]
    out[23] = raw[19]
    out[24] = raw[20]
    out[25] = raw[21]
    out[26] = raw[22] * FOOT
    out[27] = raw[23]
    out[28] = raw[24]
    out[29] = -raw[6] * FOOT                 # rate of climb = -v_down (JSBSim's h-dot is the same)
    if params[2] != 0.0:
        out[30:33] = params[3:6]
    else:
        # Structural frame (x aft, y right, z up) offset -> body frame (x forward, y right, z down).
        out[30] = -(params[6] - raw[25]) * INCH
        out[31] = (params[7] - raw[26]) * INCH
        out[32] = -(params[8] - raw[27]) * INCH
    for i in range(6):
        out[33 + i] = raw[28 + i] * FOOT     # ECEF position, ECEF velocity
    out[39] = raw[34] * FOOT
    out[40] = raw[35] * POUND_MASS
    touching = raw.shape[0] > _N_RAW and (raw[36] != 0.0 or raw[37] != 0.0 or raw[38] != 0.0)
    out[41] = 1.0 if (touching or raw[34] <= 0.0) else 0.0
    for i in range(4):
        out[_CONTROLS_AT + i] = params[_P_CONTROLS + i]
    return out


if (_N_SI != VEHICLE.words or _FINITE_FLAG != W["valid"] or W["on_ground"] != 41 or W["fuel"] != 40
        or W["controls"] != _CONTROLS_AT):
    raise ImportError("VEHICLE's layout changed: update jsbsim_vehicle._si_state_nb")


def _state_from_si(v: np.ndarray, name: str) -> VehicleState:
    """VehicleState made from the SI vector ``v`` (:data:`VEHICLE`'s layout; one fresh vector a step)."""
    if v[_FINITE_FLAG] != 1.0:
        raise FloatingPointError(f"{name}: JSBSim returned a non-finite state at t = {float(v[0])!r} s")
    return VehicleState.from_words(v, name)


class JSBSimVehicle:
    """One aircraft integrated by JSBSim.

    Parameters
    ----------
    aircraft : str
        Name of an aircraft bundled with JSBSim (``"f16"`` by default: its aerodynamic data come
        from NASA TP-1538). An unknown name raises, listing the available ones.
    name : str
        Label carried by every state ("A", "B").
    dt : float
        Frame step of :meth:`step`, s (1/120 s by default).
    substeps : int
        JSBSim steps per frame, a count (1 by default): JSBSim integrates at ``dt / substeps`` while the
        state is built once a frame, which divides the adapter's cost per JSBSim step by
        ``substeps`` (the controls are held over the frame).
    origin_lat, origin_lon : float
        Geodetic latitude and longitude of the scenario origin, rad (Langley by default).
    eye_body : array_like (3,), optional
        Pilot's eye relative to the CG, body axes, m. By default it is JSBSim's EYEPOINT
        relative to the current CG (so it follows the CG as fuel burns).

    Examples
    --------
    >>> a = JSBSimVehicle("f16", "A")
    >>> s0 = a.initialize(altitude=7620.0, mach=1.0)         # 25,000 ft, trimmed level
    >>> a.set_controls(elevator=-0.3)                        # pull
    >>> s1 = a.step()
    """

    def __init__(self, aircraft: str = "f16", name: str = "A", dt: float = 1 / 120, *,
                 substeps: int = 1, origin_lat: float = math.radians(37.1), origin_lon: float = math.radians(-76.4),
                 eye_body=None):
        import jsbsim

        self._dt = require_positive("dt", dt)
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise DualdomeInputError(f"substeps: must be an integer >= 1, got {substeps!r}")
        self.substeps = substeps
        if self._dt / substeps > 0.1:
            raise DualdomeInputError(f"dt: JSBSim's step dt/substeps must be <= 0.1 s, got {self._dt / substeps:g}")
        self.origin_lat = _require_latitude("origin_lat", origin_lat)
        self.origin_lon = require_number("origin_lon", origin_lon)
        if eye_body is None:
            self._eye_fixed = np.zeros(3)
            self._use_fixed_eye = False
        else:
            self._eye_fixed = require_finite("eye_body", eye_body).reshape(-1)
            if self._eye_fixed.shape != (3,):
                raise DualdomeInputError(f"eye_body: must have 3 components, got {self._eye_fixed.shape}")
            self._use_fixed_eye = True
        if not isinstance(aircraft, str):
            raise DualdomeInputError(f"aircraft: must be a name (str), got {aircraft!r}")
        root = jsbsim.get_default_root_dir()
        known = available_aircraft(root)
        if aircraft not in known:
            import difflib

            close = difflib.get_close_matches(aircraft, known, n=3, cutoff=0.5)
            hint = f"closest: {', '.join(close)}" if close else f"e.g. {', '.join(known[:5])}"
            raise DualdomeInputError(f"aircraft: unknown {aircraft[:40]!r}; JSBSim bundles {len(known)} "
                                     f"aircraft ({hint})")
        self.aircraft = aircraft
        self.name = str(name)

        with _quiet_stdout():
            jsbsim.FGJSBBase().debug_lvl = 0
            fdm = jsbsim.FGFDMExec(root)
            fdm.set_debug_level(0)
            if not fdm.load_model(aircraft):
                raise DualdomeInputError(f"aircraft: JSBSim could not load {aircraft!r}")
        fdm.set_dt(self._dt / substeps)
        self._fdm = fdm
        self._run = fdm.run
        self._trim_error = getattr(jsbsim, "TrimFailureError", RuntimeError)   # jsbsim < 1.2: RuntimeError

        catalog = {entry.split(" (")[0] for entry in fdm.get_property_catalog()}
        wanted = (*_STATE_PROPERTIES, *_GEAR_PROPERTIES, *_EYEPOINT_PROPERTIES, *_CONTROL_PROPERTIES.values(),
                  *_IC_PROPERTIES.values())
        missing = [p for p in wanted if p not in catalog]
        if missing:
            raise DualdomeInputError(
                f"aircraft: {aircraft!r} lacks JSBSim properties {missing} that the adapter needs")
        pm = fdm.get_property_manager()
        self._read = tuple(pm.get_node(p, False).get_double_value for p in _STATE_PROPERTIES)
        gear = tuple(pm.get_node(p, False).get_double_value for p in _GEAR_PROPERTIES)
        self._read_near = self._read + gear
        control_nodes = {k: pm.get_node(p, False) for k, p in _CONTROL_PROPERTIES.items()}
        self._set_control = {k: n.set_double_value for k, n in control_nodes.items()}
        self._get_control = {k: n.get_double_value for k, n in control_nodes.items()}
        # The pilot's commands in the order of set_control_values, as bound setters.
        self._set_controls4 = tuple(self._set_control[k] for k in _CONTROL_ORDER)
        self._ic = {k: pm.get_node(p, False) for k, p in _IC_PROPERTIES.items()}
        agl = self._read[_STATE_PROPERTIES.index("position/h-agl-ft")]
        # Substeps stop at the first ground contact: JSBSim's contact springs at impact speed
        # produce non-finite states within a few steps (a split S into the ground: 19 g, then NaN).
        self._touching = lambda: gear[0]() != 0.0 or gear[1]() != 0.0 or gear[2]() != 0.0 or agl() <= 0.0
        self._tanks = [pm.get_node(f"propulsion/tank[{i}]/contents-lbs", False)
                       for i in range(_count_tanks(catalog))]
        self._tank_file_lbs = [t.get_double_value() for t in self._tanks]      # the aircraft file's load
        self._tank_capacity_lbs = []
        for t, lbs in zip(self._tanks, self._tank_file_lbs):
            t.set_double_value(_TANK_PROBE_LBS)
            self._tank_capacity_lbs.append(t.get_double_value())
            t.set_double_value(lbs)
        eyepoint = [pm.get_node(p, False).get_double_value() for p in _EYEPOINT_PROPERTIES]
        # The commands (the last four words) are what the state's ``controls`` report: the setters
        # keep them.
        self._kernel_params = np.array([self.origin_lat, self.origin_lon, float(self._use_fixed_eye),
                                        *self._eye_fixed, *eyepoint, 0.0, 0.0, 0.0, 0.0])
        self._near_ground = True      # read the gear forces (until a state says the ground is far)
        self._state: VehicleState | None = None
        self._initial_conditions: dict | None = None

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Frame step of :meth:`step`, s (JSBSim integrates at ``dt / substeps``)."""
        return self._dt

    @property
    def fuel_capacity(self) -> float:
        """Fuel the aircraft's tanks hold when full, kg (all tanks of its file)."""
        return sum(self._tank_capacity_lbs) * POUND_MASS

    @property
    def default_fuel(self) -> float:
        """Fuel :meth:`initialize` loads when given none, kg: the aircraft file's own load (the
        F-16: 1,500 lb in each of its two internal tanks of 3,486 lb, the two external tanks
        empty: 3,000 lb). Full tanks would make the F-16 19 % heavier than the loading the
        pilots of :mod:`dualdome.vehicle.pilots` were tuned at."""
        return sum(self._tank_file_lbs) * POUND_MASS

    @property
    def full_internal_fuel(self) -> float:
        """Fuel of every tank that the aircraft file loads, filled to capacity, kg (F-16: 6,972 lb)."""
        loaded = [c for c, f in zip(self._tank_capacity_lbs, self._tank_file_lbs) if f > 0.0]
        return sum(loaded or self._tank_capacity_lbs) * POUND_MASS

    @property
    def initial_conditions(self) -> dict | None:
        """The checked arguments of the last :meth:`initialize` (SI, rad), or None."""
        return None if self._initial_conditions is None else dict(self._initial_conditions)

    # ------------------------------------------------------------------ set-up
    def initialize(self, *, altitude: float, mach: float | None = None, speed: float | None = None,
                   heading: float = 0.0, position_ned=(0.0, 0.0, 0.0), pitch: float | None = None,
                   roll: float = 0.0, trim: bool = True, fuel: float | None = None) -> VehicleState:
        """Set the initial conditions, optionally trim, and return the state at t = 0.

        Parameters
        ----------
        altitude : float
            Height above mean sea level, m (>= 0).
        mach, speed : float
            Give exactly one: Mach number (> 0) or true airspeed (m/s, > 0).
        heading : float
            True heading psi, rad.
        position_ned : array_like (2,) or (3,)
            North and east of the CG relative to the scenario origin, m. A third (down)
            component must be 0 or equal ``-altitude``: the height comes from ``altitude``.
        pitch : float, optional
            Pitch attitude theta, rad. Only without trim (the trim finds the attitude);
            0 when left out.
        roll : float
            Bank angle phi, rad. With trim, a nonzero bank is trimmed as a steady coordinated
            turn (JSBSim's turn trim); without trim it is the initial bank.
        trim : bool
            Trim (engines running, steady flight) before returning. A failed trim raises
            :class:`DualdomeInputError` naming ``trim`` and the flight condition. Without trim
            every command starts at 0 (throttle idle): set the controls before stepping.
        fuel : float, optional
            Fuel on board, kg, in [0, :attr:`fuel_capacity`]; :attr:`default_fuel` (the aircraft
            file's load) when left out. It goes first into the tanks the aircraft file loads, in proportion
            to their capacities, and what they cannot hold into the others the same way.

        Returns
        -------
        VehicleState
        """
        ic = self._checked_initial_conditions(altitude, mach, speed, heading, position_ned,
                                              pitch, roll, trim)
        ic["fuel"] = self._checked_fuel(fuel)
        n = self._ic
        # Order matters: JSBSim keeps the airspeed fixed while the position changes, so a
        # latitude set after the Mach number would change the Mach number.
        n["lat"].set_double_value(ic["lat"])
        n["lon"].set_double_value(ic["lon"])
        n["altitude"].set_double_value(ic["altitude"] / FOOT)
        for key in ("alpha", "beta", "p", "q", "r"):
            n[key].set_double_value(0.0)
        n["heading"].set_double_value(ic["heading"])
        n["pitch"].set_double_value(ic["pitch"] if ic["pitch"] is not None else 0.0)
        n["roll"].set_double_value(ic["roll"])
        if ic["mach"] is not None:
            n["mach"].set_double_value(ic["mach"])
        else:
            n["speed"].set_double_value(ic["speed"] / FOOT)
        for k in _CONTROL_PROPERTIES:
            self._set_control[k](0.0)
        with _quiet_stdout():
            if self._state is None:
                self._fdm.run_ic()
            else:
                # Again: reset every model (FCS integrators, engine, clock), then apply the ICs.
                self._fdm.reset_to_initial_conditions(0)
            # After the reset (it restores the file's tank contents); the second run_ic makes
            # JSBSim's mass, CG and total-fuel-lbs take the new contents before the trim.
            self._load_fuel(ic["fuel"])
            self._fdm.run_ic()
            n["engines_running"].set_double_value(-1)       # -1: every engine
            if trim:
                self._trim(ic)
        # What the trim left set (the F-16 keeps its pitch trim apart: elevator 0) is what the
        # initial state reports as its controls.
        for i, key in enumerate(_CONTROL_ORDER):
            self._kernel_params[_P_CONTROLS + i] = self._get_control[key]()
        self._initial_conditions = ic
        self._state = self._read_state()
        return self._state

    def _trim(self, ic: dict) -> None:
        mode = _TRIM_TURN if ic["roll"] != 0.0 else _TRIM_FULL
        try:
            self._fdm.do_trim(mode)
        except self._trim_error:
            speed = f"mach={ic['mach']:g}" if ic["mach"] is not None else f"speed={ic['speed']:g} m/s"
            kind = "turn" if mode == _TRIM_TURN else "level flight"
            raise DualdomeInputError(
                f"trim: JSBSim could not trim {self.aircraft} in {kind} at altitude="
                f"{ic['altitude']:g} m, {speed}, roll={ic['roll']:g} rad; try a lower speed or "
                f"another altitude") from None

    def _checked_fuel(self, fuel) -> float:
        if fuel is None:
            return self.default_fuel
        kg = require_positive("fuel", fuel, allow_zero=True)
        cap = self.fuel_capacity
        if kg > cap * (1.0 + 1e-9):
            raise DualdomeInputError(f"fuel: must be <= {cap / POUND_MASS:.0f} lb ({cap:.0f} kg), the "
                                     f"{self.aircraft}'s tank capacity, got {kg / POUND_MASS:.6g} lb")
        return min(kg, cap)

    def _load_fuel(self, kg: float) -> None:
        """Put ``kg`` of fuel into the tanks: the file's loaded tanks first, by capacity."""
        caps = self._tank_capacity_lbs
        first = [i for i, f in enumerate(self._tank_file_lbs) if f > 0.0] or list(range(len(caps)))
        rest = [i for i in range(len(caps)) if i not in first]
        left = kg / POUND_MASS
        contents = [0.0] * len(caps)
        for group in (first, rest):
            room = sum(caps[i] for i in group)
            if room <= 0.0 or left <= 0.0:
                continue
            share = min(left, room)
            for i in group:
                contents[i] = share * caps[i] / room
            left -= share
        for node, lbs in zip(self._tanks, contents):
            node.set_double_value(lbs)

    def _checked_initial_conditions(self, altitude, mach, speed, heading, position_ned,
                                    pitch, roll, trim) -> dict:
        alt = require_positive("altitude", altitude, allow_zero=True)
        if (mach is None) == (speed is None):
            raise DualdomeInputError("mach: give exactly one of mach and speed")
        m = None if mach is None else require_positive("mach", mach)
        v = None if speed is None else require_positive("speed", speed)
        psi = require_number("heading", heading)
        phi = require_number("roll", roll)
        if abs(phi) >= 0.5 * math.pi:
            raise DualdomeInputError(f"roll: must be in (-pi/2, pi/2) rad, got {phi:g}")
        theta = None
        if pitch is not None:
            if trim:
                raise DualdomeInputError("pitch: leave it None with trim=True; the trim finds it")
            theta = require_number("pitch", pitch)
            if abs(theta) > 0.5 * math.pi:
                raise DualdomeInputError(f"pitch: must be in [-pi/2, pi/2] rad, got {theta:g}")
        pos = require_finite("position_ned", position_ned).reshape(-1)
        if pos.shape not in ((2,), (3,)):
            raise DualdomeInputError(f"position_ned: must have 2 or 3 components, got {pos.shape}")
        if pos.shape == (3,) and pos[2] != 0.0 and abs(pos[2] + alt) > 1e-6 * max(1.0, alt):
            raise DualdomeInputError(
                f"position_ned: down component {pos[2]:g} m contradicts altitude={alt:g} m "
                "(give 0 or -altitude)")
        lat, lon, _ = geodetic_from_ned((pos[0], pos[1], -alt), self.origin_lat, self.origin_lon)
        return {"altitude": alt, "mach": m, "speed": v, "heading": psi, "roll": phi,
                "pitch": theta, "trim": bool(trim), "lat": lat, "lon": lon,
                "position_ned": np.array([pos[0], pos[1], -alt])}

    # ------------------------------------------------------------------ running
    def set_controls(self, *, elevator=None, aileron=None, rudder=None, throttle=None) -> None:
        """Set normalized pilot commands; None leaves a command as it is.

        ``elevator`` in [-1, 1] (> 0 stick forward, nose down), ``aileron`` in [-1, 1]
        (> 0 right roll), ``rudder`` in [-1, 1] (> 0 nose left), ``throttle`` in [0, 1].
        The signs are JSBSim's; see the module docstring.
        """
        for key, value in (("elevator", elevator), ("aileron", aileron),
                           ("rudder", rudder), ("throttle", throttle)):
            if value is None:
                continue
            lo, hi = _CONTROL_RANGES[key]
            # A chained comparison is False for NaN, so NaN is refused here too.
            if not (lo <= value <= hi):
                raise DualdomeInputError(f"{key}: must be in [{lo:g}, {hi:g}], got {value!r}")
            self._set_control[key](value)
            self._kernel_params[_P_CONTROLS + _CONTROL_ORDER.index(key)] = value

    def set_control_values(self, elevator: float, aileron: float, rudder: float, throttle: float) -> None:
        """Set all four normalized commands at once (what a pilot does every frame): the ranges and
        signs of :meth:`set_controls`, checked in one expression, no dict.

        ``elevator``, ``aileron``, ``rudder`` in [-1, 1], ``throttle`` in [0, 1] (dimensionless).
        """
        # Chained comparisons are False for NaN: NaN is refused too.
        if not (-1.0 <= elevator <= 1.0 and -1.0 <= aileron <= 1.0 and -1.0 <= rudder <= 1.0
                and 0.0 <= throttle <= 1.0):
            self.set_controls(elevator=elevator, aileron=aileron, rudder=rudder, throttle=throttle)   # names it
        e, a, r, t = self._set_controls4
        e(elevator)
        a(aileron)
        r(rudder)
        t(throttle)
        p = self._kernel_params           # the next state's controls (p[_P_CONTROLS:], literal indices: cheaper)
        p[9] = elevator
        p[10] = aileron
        p[11] = rudder
        p[12] = throttle

    def controls(self) -> dict[str, float]:
        """The commands now set (after a trim: the trimmed throttle; the F-16 keeps its pitch
        trim apart, so ``elevator`` is 0 in trim)."""
        return {k: g() for k, g in self._get_control.items()}

    def step(self) -> VehicleState:
        """Advance one ``dt`` and return the new state."""
        if self._state is None:
            raise DualdomeInputError("initialize: call initialize() before step()")
        run = self._run
        s = self._state
        # Far from the ground (farther than any contact point reaches, with two frames of travel
        # to spare) no contact point can touch it during this frame.
        far = s.height_agl > _CONTACT_REACH_M + 2.0 * s.true_airspeed * self._dt
        if self.substeps == 1 or far:
            for _ in range(self.substeps):
                run()
        else:                        # near the ground: look for contact after every JSBSim step
            touching = self._touching
            for _ in range(self.substeps):
                run()
                if touching():       # the rest of the frame would integrate the crash
                    break
        self._state = self._read_state(near_ground=not far)
        return self._state

    def state(self) -> VehicleState:
        """The state after the last :meth:`initialize` or :meth:`step`."""
        if self._state is None:
            raise DualdomeInputError("initialize: call initialize() before state()")
        return self._state

    def _read_state(self, near_ground: bool = True) -> VehicleState:
        """The state JSBSim holds now; the gear forces are read only ``near_ground``."""
        if near_ground:
            raw = np.fromiter(map(operator.call, self._read_near), float, _N_RAW + 3)
        else:
            raw = np.fromiter(map(operator.call, self._read), float, _N_RAW)   # 0.5 us less than a list
        return _state_from_si(_si_state_nb(raw, self._kernel_params), self.name)

    def __repr__(self) -> str:
        return (f"JSBSimVehicle(aircraft={self.aircraft!r}, name={self.name!r}, dt={self._dt:g}, "
                f"substeps={self.substeps})")


def _count_tanks(catalog) -> int:
    """Number of tanks in a property catalogue (tank 0 is listed as ``propulsion/tank/...``)."""
    n = 0
    while f"propulsion/tank[{n}]/contents-lbs" in catalog or (n == 0 and "propulsion/tank/contents-lbs" in catalog):
        n += 1
    return n


def _require_latitude(name: str, value) -> float:
    lat = require_number(name, value)
    if abs(lat) >= 0.5 * math.pi:
        raise DualdomeInputError(f"{name}: must be in (-pi/2, pi/2) rad, got {lat:g}")
    return lat
