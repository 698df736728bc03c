"""Names of the standard channels of a run log, and the vehicle channels.

The report, the exporters and the Tacview writer find what they need by these names;
a station or vehicle may record more channels than these.

Per vehicle ``v`` (group ``<v>/vehicle``): see :func:`vehicle_channels`; ``<v>/vehicle/controls`` are
the stick, pedal and throttle commands it was flown with (dimensionless, JSBSim's signs).
Per station ``s`` (the sphere of vehicle ``s``):

* ``<s>/ses/angles``, ``rates``, ``accels``, ``torques``: actual sky-Earth gimbal angles
  (rad), rates (rad/s), accelerations (rad/s^2) and drive torques (N m), ordered
  (alpha, phi, theta, psi); ``commanded_angles`` and ``commanded_rates`` beside them.
* ``<s>/display/delta_components``: the paper's Delta X, Delta Y, Delta Z (Sec. 8.3, Fig. 10),
  "the differences of the X, Y, and Z components" of the unit target-image ray B and the
  unit horizon ray V0, ``B - V0``, sphere axes; dimensionless, an angle in rad to first
  order (a component difference of unit vectors is the arc its tip moves along that axis).
* ``<s>/display/delta_rotation``: the rotation vector of the smallest rotation taking V0
  into B (rad, sphere axes): exact, its norm the total separation. To first order
  ``delta_components = delta_rotation x V0``. (Logs of dualdome 0.1 called it ``display/delta_xyz``.)
* ``<s>/geometry/los_body`` (unit vector to the other aircraft, body axes), ``range``
  (m), ``range_rate`` (m/s).
"""

from __future__ import annotations

import numpy as np

from ..paper_tables import TABLE1_LIMITS
from ..units import G0
from ..vehicle.state import CONTROLS, VEHICLE, VehicleState
from .recorder import Channel

GIMBALS = ("alpha", "phi", "theta", "psi")
DELTA_COMPONENTS = ("dX", "dY", "dZ")

SES_ANGLES = "ses/angles"
SES_RATES = "ses/rates"
SES_ACCELS = "ses/accels"
SES_TORQUES = "ses/torques"
SES_COMMANDED_ANGLES = "ses/commanded_angles"
SES_COMMANDED_RATES = "ses/commanded_rates"
DELTA_DIFFERENCES = "display/delta_components"   # B - V0, the paper's Delta X, Y, Z
DELTA_ROTATION = "display/delta_rotation"        # rotation vector V0 -> B, rad
DRIVE_TIEBREAK = "ses/drive_tiebreak"            # 1 on a frame where the alpha law's phi = 0 tie-break decided
LOS_BODY = "geometry/los_body"
RANGE = "geometry/range"
RANGE_RATE = "geometry/range_rate"

PHASE = "vehicle/phase"
PHASE_DTYPE = "S48"   # fixed-length ASCII (longer names are cut): phase names are only known as the pilot flies

# Paper Table 1, "Maximum vehicle performance" (dualdome.paper_tables), as the report uses it.
TABLE1_SOURCE = "paper Table 1"
TABLE1_BODY_RATES = tuple(TABLE1_LIMITS[k][1] for k in ("p", "q", "r"))              # rad/s
TABLE1_BODY_ACCELS = tuple(TABLE1_LIMITS[k][1] for k in ("p_dot", "q_dot", "r_dot"))  # rad/s^2
TABLE1_RANGE_RATE = TABLE1_LIMITS["range_rate"][1]                                   # m/s
TABLE1_RATE_OF_CLIMB = TABLE1_LIMITS["rate_of_climb"][1]                             # individual, m/s
TABLE1_RELATIVE_RATE_OF_CLIMB = TABLE1_LIMITS["relative_rate_of_climb"][1]           # m/s
TABLE1_LATERAL_LOAD = TABLE1_LIMITS["load_factor_lateral"][1]                        # |n_y|, g
TABLE1_NORMAL_LOAD = TABLE1_LIMITS["load_factor_normal"]            # n_z, g (the report checks the larger magnitude)
TABLE1_RANGE = TABLE1_LIMITS["range"]                                                # m


def station_path(station: str, name: str) -> str:
    """Full log path of standard channel ``name`` of station ``station``."""
    return f"{station}/{name}"


def table1_bounds(*quantities: str) -> dict:
    """Dataset attributes with the signed Table 1 bounds of ``quantities`` (one per component).

    The report checks a channel's minimum against ``limit_lower`` and its maximum against
    ``limit_upper``: Table 1's limits are not all symmetric (n_z from -3 to +10 g).
    """
    lower = np.array([TABLE1_LIMITS[q][0] for q in quantities])
    upper = np.array([TABLE1_LIMITS[q][1] for q in quantities])
    return {"limit_lower": lower, "limit_upper": upper}


def vehicle_channels(name: str, fuel: bool = False) -> list[Channel]:
    """The channels recorded for vehicle ``name`` from its :class:`VehicleState`.

    ``fuel``: the vehicle has a fuel model (JSBSim): add ``vehicle/fuel`` (kg).
    """
    g = f"{name}/vehicle"
    ch = [
        Channel(f"{g}/position_ned", (3,), "m", "NED",
                "CG in the flat scenario mapping about the origin (display only)", ("north", "east", "down")),
        Channel(f"{g}/position_ecef", (3,), "m", "ECEF", "CG position, WGS-84 ECEF (the geometry's)",
                ("x", "y", "z")),
        Channel(f"{g}/latitude", (), "rad", "WGS84", "geodetic latitude"),
        Channel(f"{g}/longitude", (), "rad", "WGS84", "geodetic longitude"),
        Channel(f"{g}/altitude", (), "m", "MSL", "height above mean sea level"),
        Channel(f"{g}/velocity_ned", (3,), "m/s", "NED", "CG velocity relative to the Earth, own local NED",
                ("north", "east", "down")),
        Channel(f"{g}/velocity_ecef", (3,), "m/s", "ECEF", "CG velocity relative to the Earth, ECEF axes",
                ("x", "y", "z")),
        Channel(f"{g}/velocity_body", (3,), "m/s", "body", "CG velocity, body axes", ("u", "v", "w")),
        Channel(f"{g}/quat_body_from_ned", (4,), "1", "NED->body",
                "attitude quaternion, scalar first, passive NED -> body", ("w", "x", "y", "z")),
        Channel(f"{g}/omega_body", (3,), "rad/s", "body", "body rates relative to NED",
                ("p", "q", "r"), TABLE1_BODY_RATES, TABLE1_SOURCE, extra=table1_bounds("p", "q", "r")),
        Channel(f"{g}/omega_dot_body", (3,), "rad/s^2", "body", "body angular accelerations",
                ("p_dot", "q_dot", "r_dot"), TABLE1_BODY_ACCELS, TABLE1_SOURCE,
                extra=table1_bounds("p_dot", "q_dot", "r_dot")),
        Channel(f"{g}/load_factor_normal", (), "g", "body", "normal load factor n_z, +1 in level flight",
                (), max(abs(x) for x in TABLE1_NORMAL_LOAD), TABLE1_SOURCE + " (+10 to -3 g)",
                extra=table1_bounds("load_factor_normal")),
        Channel(f"{g}/load_factor_lateral", (), "g", "body", "lateral load factor n_y, + right",
                (), TABLE1_LATERAL_LOAD, TABLE1_SOURCE, extra=table1_bounds("load_factor_lateral")),
        Channel(f"{g}/mach", (), "1", "", "Mach number"),
        Channel(f"{g}/true_airspeed", (), "m/s", "", "true airspeed"),
        Channel(f"{g}/angle_of_attack", (), "rad", "body", "angle of attack"),
        Channel(f"{g}/sideslip", (), "rad", "body", "sideslip angle"),
        Channel(f"{g}/rate_of_climb", (), "m/s", "NED", "vertical speed, + up",
                (), TABLE1_RATE_OF_CLIMB, TABLE1_SOURCE + " (individual)", extra=table1_bounds("rate_of_climb")),
        Channel(f"{g}/phase", (), "1", "", "name of the pilot's maneuver phase (empty: none)",
                dtype=PHASE_DTYPE),
        Channel(f"{g}/controls", (4,), "1", "", "the pilot's commands (JSBSim's signs: elevator > 0 stick "
                "forward, aileron > 0 right, rudder > 0 left pedal; throttle 0..1); zeros: no controls",
                CONTROLS),
    ]
    if fuel:
        ch.append(Channel(f"{g}/fuel", (), "kg", "", "fuel on board (JSBSim's total-fuel-lbs)"))
    return ch


# The VehicleState fields recorded, in the order of vehicle_channels (phase excluded).
_STATE_FIELDS = ("position_ned", "position_ecef", "latitude", "longitude", "altitude", "velocity_ned",
                 "velocity_ecef", "velocity_body", "quat_body_from_ned", "omega_body", "omega_dot_body",
                 "load_factor_normal", "load_factor_lateral", "mach", "true_airspeed",
                 "angle_of_attack", "sideslip", "rate_of_climb", "controls")


def vehicle_values(name: str, state: VehicleState, phase: str, out: dict) -> None:
    """Put the recorded values of ``state`` into ``out`` under the paths of :func:`vehicle_channels`.

    Parameters
    ----------
    name : str
        The vehicle's name (``"A"`` or ``"B"``), the first part of each channel path.
    state : VehicleState
        The vehicle's state at this frame (SI: m, m/s, rad, rad/s; NED and body axes).
    phase : str
        Name of the pilot's current maneuver phase, recorded as text (empty: none).
    out : dict
        Channel path -> value; filled in place.
    """
    g = f"{name}/vehicle/"
    for f in _STATE_FIELDS:
        out[g + f] = getattr(state, f)
    out[g + "phase"] = phase
    out[g + "fuel"] = state.fuel     # recorded only where the vehicle has the channel (JSBSim)


def vehicle_words_map(name: str, fuel: bool = False) -> list[tuple[str, slice]]:
    """Where each recorded value of vehicle ``name`` lies in its state's words: ``(channel path,
    slice of VehicleState.words)`` for the channels of :func:`vehicle_channels` but the phase
    (text, from the pilot), in their order; ``fuel`` as there. A scalar channel's slice is one
    word long (the values in SI units, as the channels say).
    """
    g = f"{name}/vehicle/"
    fields = _STATE_FIELDS + (("fuel",) if fuel else ())
    return [(g + f, VEHICLE.words_of(f)) for f in fields]


def load_factor_g(acceleration: np.ndarray) -> np.ndarray:
    """Specific force ``acceleration`` in m/s^2 (any shape) to load factor in g (same shape)."""
    return np.asarray(acceleration) / G0
