"""From a validated :class:`~dualdome.sim.scenario.Scenario` to a ready :class:`Simulator`.

The one place that picks the vehicle and station of each scenario table: the vehicles from
the adapters of :mod:`dualdome.vehicle.adapters` (given the scenario's frame period, origin
and folder), one :class:`DomeStation` per sphere with the data files' defaults, and each
station's target (:meth:`Scenario.station_target`).
"""

from __future__ import annotations

import math

from ..data_files import station_defaults_file
from ..errors import DualdomeInputError
from ..vehicle.adapters import make_vehicle
from .scenario import Scenario, StationConfig, resolve_path
from .simulator import Simulator
from .station import DomeStation


def vehicle_pieces(scenario: Scenario) -> dict:
    """The pieces of ``scenario`` a vehicle adapter needs (:func:`dualdome.vehicle.adapters.make_vehicle`):
    the frame period (s), the geodetic origin (rad) and the folder relative file names are read from."""
    return {"frame_dt": scenario.frame_dt, "origin_lat": math.radians(scenario.origin.latitude_deg),
            "origin_lon": math.radians(scenario.origin.longitude_deg), "base_dir": scenario._base_dir}


def build_vehicle(scenario: Scenario, name: str):
    """The simulator vehicle of the scenario's vehicle ``name`` (a key of ``scenario.vehicles``), built by
    its adapter from the validated ``scenario`` (frame period, origin, folder: :func:`vehicle_pieces`)."""
    return make_vehicle(name, scenario.vehicles[name], **vehicle_pieces(scenario))


def station_defaults() -> dict:
    """The drive-law defaults of ``data/station_defaults.toml``."""
    return station_defaults_file().model_dump()


def station_law_and_gain(scenario: Scenario, name: str) -> tuple[str, float]:
    """Station ``name``'s fourth-gimbal drive law (its registered name) and gain (1/s) in
    ``scenario``, the data files' defaults where the scenario leaves them unset."""
    config = scenario.station(name)
    defaults = station_defaults()
    law = config.drive_law or defaults["drive_law"]
    gain = config.drive_gain_per_s if config.drive_gain_per_s is not None else defaults["drive_gain_per_s"]
    return law, float(gain)


def station_drives(scenario: Scenario, name: str) -> list:
    """The sky-Earth gimbal drives of station ``name`` of ``scenario`` (alpha, phi, theta, psi), from its servo file
    (:class:`~dualdome.hardware.servo.DriveParams`: slew rate rad/s, stall torque N m, ...)."""
    from ..data_files import read_servo_file
    from ..hardware.servo import drives_from_file

    return drives_from_file(read_servo_file(_named(scenario, scenario.station(name).servo_file)))


def make_station(name: str, config: StationConfig, scenario: Scenario):
    """The station (sphere) of vehicle ``name``; unset fields from the data files.

    ``config`` is the scenario's validated table for that station; ``scenario`` the whole validated
    scenario (frame period, hardware substeps, and the folder the station's file names are relative to).

    Every hardware file the station names (``servo_file``, ``inertia_file``,
    ``projection_file``) is read in full and validated by :mod:`dualdome.data_files`:
    the servo file gives the drives AND the loop design (natural frequency, damping) the
    sky-Earth servos are tuned to.
    """
    from ..data_files import read_inertia_file, read_projection_file, read_servo_file
    from ..hardware.servo import drives_from_file
    from ..hardware.ses_gimbals import SesGimbalParams

    defaults = station_defaults()
    law, gain = station_law_and_gain(scenario, name)
    # No alpha0 in the scenario: the station starts alpha at the arg-min of |theta| for the
    # own aircraft's initial attitude (data/station_defaults.toml says so; not a number).
    alpha0 = config.alpha0_deg if config.alpha0_deg is not None else defaults.get("alpha0_deg")
    if alpha0 == "min_theta":
        alpha0 = None
    beta = math.radians(config.beta_deg)
    where = f"stations.{name}"
    projection = None
    try:
        inertias = read_inertia_file(_named(scenario, config.inertia_file)).principal_moments()
        servo = read_servo_file(_named(scenario, config.servo_file))
        if config.projection_file:
            projection = read_projection_file(_named(scenario, config.projection_file))
        params = SesGimbalParams.design(inertias=inertias, beta=beta, drives=drives_from_file(servo),
                                        wn=servo.natural_frequency, zeta=servo.damping_ratio)
        return DomeStation(name, frame_dt=scenario.frame_dt, beta=beta, law=law, gain=gain,
                           servos=config.servos, substeps=scenario.hardware_substeps,
                           alpha0=None if alpha0 is None else math.radians(alpha0), ses_params=params,
                           projection=projection)
    except KeyError as exc:
        raise DualdomeInputError(f"{where}: a data file lacks the key {exc.args[0]!r}") from None
    except DualdomeInputError as exc:
        msg = str(exc)
        top_level = msg.startswith((where, "hardware_substeps"))
        files = ("servo_file", "inertia_file", "projection_file")   # a file's problem names its field path
        raise DualdomeInputError(msg if top_level else
                                 "\n".join(f"{where}.{line}" if line.startswith(files) else f"{where}: {line}"
                                           for line in msg.splitlines())) from None


def _named(scenario: Scenario, name: str | None):
    """The path of a data file the scenario names (relative to the scenario file), or None."""
    return None if not name else resolve_path(scenario, name)


def build_simulator(scenario: Scenario, *, servos: str | None = None, pipeline: str = "auto",
                    pacer=None) -> Simulator:
    """The simulator of ``scenario``; ``servos`` ("perfect"/"model") overrides every station's;
    ``pipeline`` as :class:`~dualdome.sim.simulator.Simulator`'s (where the stations run);
    ``pacer`` (a :class:`~dualdome.sim.realtime.Pacer`, or None) paces it to the wall clock."""
    vehicles = [build_vehicle(scenario, n) for n in scenario.vehicle_names]
    stations = []
    for n in scenario.station_names:
        cfg = scenario.station(n)
        if servos is not None:
            cfg = cfg.model_copy(update={"servos": servos})
        stations.append(make_station(n, cfg, scenario))
    return Simulator(vehicles, stations, frame_rate_hz=scenario.frame_rate_hz,
                     duration_s=scenario.duration_s, on_ground_impact=scenario.on_ground_impact,
                     targets={n: scenario.station_target(n) for n in scenario.station_names}, pipeline=pipeline,
                     pacer=pacer)
