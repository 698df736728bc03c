"""From a validated :class:`~dualdome.sim.scenario.Scenario` to a ready :class:`Simulator`.

The one place that turns the scenario's unit-suffixed numbers into SI and picks the
vehicle, pilot and station classes.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DualdomeInputError
from ..units import FOOT, POUND_MASS
from ..vehicle.state import VehicleState
from .scenario import (MAX_BODY_RATE_RAD_S, FormationPilot, HoldPilot, JSBSimVehicleConfig, ManoeuvrePilot,
                       PrescribedVehicleConfig, PursuitPilot, Scenario, StationConfig,
                       resolve_path)
from .simulator import Simulator
from .station import DomeStation

JSBSIM_MAX_DT = 1.0 / 120.0     # s: JSBSim's usual step; a frame holds a whole number of them

_MANOEUVRES = {"loop": "Loop", "split_s": "SplitS", "spiral": "Spiral"}
_LABELS = {"loop": "loop", "split_s": "split S", "spiral": "spiral", "level": "level"}


class PilotedJSBSim:
    """A JSBSim aircraft and its pilot, stepped as one vehicle of the simulator.

    Each frame holds ``substeps`` JSBSim steps (JSBSim at ``frame_dt / substeps`` <= 1/120 s);
    the pilot sets the controls once per frame, from the own state and the other aircraft's
    state at the start of the frame, and they are held over the frame (the F-16's own
    flight-control system runs inside JSBSim at the finer step).
    """

    def __init__(self, name: str, config: JSBSimVehicleConfig, scenario: Scenario):
        from ..vehicle.jsbsim_vehicle import JSBSimVehicle

        self.name = name
        self.config = config
        self.substeps = max(1, math.ceil(scenario.frame_dt / JSBSIM_MAX_DT - 1e-9))
        try:
            self.fdm = JSBSimVehicle(config.aircraft, name, dt=scenario.frame_dt, substeps=self.substeps,
                                     origin_lat=math.radians(scenario.origin.latitude_deg),
                                     origin_lon=math.radians(scenario.origin.longitude_deg))
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"vehicles.{name}.{exc}") from None
        self.pilot = None
        self.state: VehicleState | None = None
        self.fuel = None if config.fuel_lbs is None else config.fuel_lbs * POUND_MASS   # kg
        if self.fuel is not None and self.fuel > self.fdm.fuel_capacity * (1.0 + 1e-9):
            raise DualdomeInputError(f"vehicles.{name}.fuel_lbs: must be <= {self.fdm.fuel_capacity / POUND_MASS:.0f} "
                                     f"(the {config.aircraft}'s tank capacity), got {config.fuel_lbs:g}")

    has_fuel = True       # logs vehicle/fuel

    def initialize(self) -> VehicleState:
        ic = self.config.initial
        try:
            self.state = self.fdm.initialize(
                altitude=ic.altitude_ft * FOOT, mach=ic.mach, heading=math.radians(ic.heading_deg),
                position_ned=(ic.north_ft * FOOT, ic.east_ft * FOOT), roll=math.radians(ic.roll_deg),
                fuel=self.fuel)
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"vehicles.{self.name}.initial: {exc}") from None
        self.pilot = make_pilot(self.config.pilot, self.fdm.controls().get("throttle", 0.7))
        return self.state

    def step(self, dt: float, other: VehicleState) -> VehicleState:
        if self.pilot is not None:
            self.fdm.set_controls(**self.pilot.controls(self.state, other).as_kwargs())
        self.state = self.fdm.step()
        return self.state

    @property
    def phase(self) -> str:
        return (self.pilot.phase or "") if self.pilot is not None else ""


def make_pilot(config, throttle_trim: float):
    """The pilot object of a pilot table (None: fly the trimmed controls unchanged)."""
    from ..vehicle import pilots

    trim = float(np.clip(throttle_trim, 0.0, 1.0))
    if isinstance(config, ManoeuvrePilot):
        amp = config.amplitude_scale
        legs, labels = [], []
        for name in config.sequence:
            if name == "level":
                legs.append(pilots.Cruise(throttle_trim=trim, duration=config.level_leg_s))
            else:
                cls = getattr(pilots, _MANOEUVRES[name])
                legs.append(cls(load_factor=config.max_load_factor_g * amp,
                                roll_rate=cls.BASE_ROLL_RATE * amp, onset=cls.BASE_ONSET * amp,
                                throttle_trim=trim))
            labels.append(_LABELS[name])
        return pilots.Sequence(legs, labels=labels)
    if isinstance(config, PursuitPilot):
        return pilots.Pursuit(mode=config.law, nz_max=config.max_load_factor_g,
                              throttle_trim=trim)
    if isinstance(config, FormationPilot):
        return pilots.Formation(offset=np.asarray(config.offset_ft) * FOOT,
                                nz_max=config.max_load_factor_g, throttle_trim=trim)
    if isinstance(config, HoldPilot):
        return pilots.Cruise(throttle_trim=trim)
    raise DualdomeInputError(f"pilot: unknown pilot {config!r}")


def make_vehicle(name: str, config, scenario: Scenario):
    """The simulator vehicle of a vehicle table."""
    if isinstance(config, JSBSimVehicleConfig):
        return PilotedJSBSim(name, config, scenario)
    if isinstance(config, PrescribedVehicleConfig):
        return make_prescribed(name, config, scenario)
    raise DualdomeInputError(f"vehicles.{name}: unknown vehicle kind")


class PrescribedMotion:
    """A prescribed-motion vehicle (body rates as functions of time), stepped as one vehicle.

    Each frame holds ``substeps`` steps of :class:`dualdome.vehicle.prescribed.PrescribedVehicle`.
    """

    def __init__(self, name: str, config: PrescribedVehicleConfig, scenario: Scenario):
        from ..vehicle.prescribed import LaggedConstantRates, PrescribedVehicle, RecordedRates

        self.name = name
        self.config = config
        if config.rates_file is not None:
            path = resolve_path(scenario, config.rates_file)
            try:
                rates = RecordedRates.from_file(path)
            except DualdomeInputError as exc:
                raise DualdomeInputError(f"vehicles.{name}.rates_file: {str(exc).removeprefix('path: ')}") from None
            peak = float(np.max(np.abs(rates.omega)))
            if peak > MAX_BODY_RATE_RAD_S:
                raise DualdomeInputError(f"vehicles.{name}.rates_file: {path}: body rates must stay within "
                                         f"{MAX_BODY_RATE_RAD_S:g} rad/s, got {peak:.4g}")
        else:
            rates = LaggedConstantRates(config.body_rates_rad_s, config.onset_lag_s)
        self.substeps = max(1, math.ceil(scenario.frame_dt / JSBSIM_MAX_DT - 1e-9))
        self.vehicle = PrescribedVehicle(rates, name, dt=scenario.frame_dt / self.substeps,
                                         origin_lat=math.radians(scenario.origin.latitude_deg),
                                         origin_lon=math.radians(scenario.origin.longitude_deg))
        self.state: VehicleState | None = None

    def initialize(self) -> VehicleState:
        ic = self.config.initial
        try:
            self.state = self.vehicle.initialize(
                altitude=ic.altitude_ft * FOOT, mach=ic.mach, heading=math.radians(ic.heading_deg),
                position_ned=(ic.north_ft * FOOT, ic.east_ft * FOOT), pitch=math.radians(ic.pitch_deg),
                roll=math.radians(ic.roll_deg), trim=False)
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"vehicles.{self.name}.initial: {exc}") from None
        return self.state

    def step(self, dt: float, other: VehicleState) -> VehicleState:
        for _ in range(self.substeps):
            self.state = self.vehicle.step()
        return self.state

    phase = ""


def make_prescribed(name: str, config: PrescribedVehicleConfig, scenario: Scenario):
    """A prescribed-motion vehicle."""
    return PrescribedMotion(name, config, scenario)


def station_defaults() -> dict:
    """The drive-law defaults of ``data/station_defaults.toml``."""
    import tomllib
    from importlib import resources

    text = (resources.files("dualdome") / "data" / "station_defaults.toml").read_text("utf-8")
    return tomllib.loads(text)


def make_station(name: str, config: StationConfig, scenario: Scenario):
    """The station (sphere) of vehicle ``name``; unset fields from the data files.

    Every hardware file the station names (``servo_file``, ``inertia_file``,
    ``projection_file``) is read in full and validated by :mod:`dualdome.data_files`:
    the servo file gives the drives AND the loop design (natural frequency, damping) the
    sky-Earth servos are tuned to.
    """
    from ..data_files import read_inertia_file, read_projection_file, read_servo_file
    from ..hardware.servo import drives_from_file
    from ..hardware.ses_gimbals import SesGimbalParams

    defaults = station_defaults()
    law = config.drive_law or defaults["drive_law"]
    gain = config.drive_gain_per_s if config.drive_gain_per_s is not None else defaults["drive_gain_per_s"]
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


def build_simulator(scenario: Scenario, *, servos: str | None = None) -> Simulator:
    """The simulator of ``scenario``; ``servos`` ("perfect"/"model") overrides every station's."""
    vehicles = [make_vehicle(n, c, scenario) for n, c in scenario.vehicles.items()]
    stations = []
    for n in scenario.vehicle_names:
        cfg = scenario.station(n)
        if servos is not None:
            cfg = cfg.model_copy(update={"servos": servos})
        stations.append(make_station(n, cfg, scenario))
    return Simulator(vehicles, stations, frame_rate_hz=scenario.frame_rate_hz,
                     duration_s=scenario.duration_s, on_ground_impact=scenario.on_ground_impact)
