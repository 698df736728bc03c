"""Adapters: a vehicle's configuration (the scenario's vehicle table) to a vehicle the
simulator can step.

Two kinds, both with the simulator's vehicle interface (:mod:`dualdome.sim.simulator`):
``name``, ``reference`` (the name of the vehicle whose state its pilot needs, or None),
``initialize() -> VehicleState``, ``step(dt, other) -> VehicleState`` (``other``: the
reference vehicle's state at the start of the frame, None when ``reference`` is None) and
``phase``.

* :class:`PilotedJSBSim`: a JSBSim aircraft and its pilot (:mod:`dualdome.vehicle.pilots`, or a
  :class:`~dualdome.vehicle.human.HumanPilot` for a pilot table of kind "human": the console reaches
  its ``set_input`` as ``vehicle.pilot``, set by :meth:`PilotedJSBSim.initialize`).
* :class:`PrescribedMotion`: prescribed body rates (:mod:`dualdome.vehicle.prescribed`).

The adapters take plain configuration objects (anything with the attributes of the
scenario's tables: ``kind``, ``initial``, ``pilot``, ...; dispatched by ``kind``, so this
layer does not know the scenario's classes) and the few pieces of the scenario they need
as arguments: the frame period, the geodetic origin (rad) and the folder that relative
file names are read from. Units: the configuration's numbers carry their unit in their
names (``altitude_ft``); everything handed to the models is SI.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import DualdomeInputError
from ..units import FOOT, POUND_MASS
from .state import VehicleState

JSBSIM_MAX_DT = 1.0 / 120.0     # s: JSBSim's usual step; a frame holds a whole number of them
# Prescribed body rates: 2.5 times Table 1's largest (p, 8 rad/s); the twice-amplitude replays
# of the paper's maneuvers stay below it, and nothing a gimbal servo could follow lies beyond.
MAX_BODY_RATE_RAD_S = 20.0

# Scenario maneuver name -> pilot class (dualdome.vehicle.pilots), and the label of its phases.
MANEUVER_CLASSES = {"loop": "Loop", "split_s": "SplitS", "spiral": "Spiral"}
MANEUVER_LABELS = {"loop": "loop", "split_s": "split S", "spiral": "spiral", "level": "level"}


def substeps_per_frame(frame_dt: float) -> int:
    """Model steps per frame of ``frame_dt`` s, each at most :data:`JSBSIM_MAX_DT`."""
    return max(1, math.ceil(frame_dt / JSBSIM_MAX_DT - 1e-9))


def pilot_reference(pilot_config) -> str | None:
    """The vehicle a pilot table flies against: a pursuit's ``target``, a formation's ``leader``.

    ``pilot_config`` is the vehicle's pilot table (None for none); the result is a vehicle name, or None
    for a pilot that needs nobody."""
    return getattr(pilot_config, "target", None) or getattr(pilot_config, "leader", None)


class PilotedJSBSim:
    """A JSBSim aircraft and its pilot, stepped as one vehicle of the simulator.

    Each frame holds ``substeps`` JSBSim steps (JSBSim at ``frame_dt / substeps`` <= 1/120 s);
    the pilot sets the controls once per frame, from the own state and the reference
    aircraft's state at the start of the frame, and they are held over the frame (the F-16's
    own flight-control system runs inside JSBSim at the finer step).

    Parameters
    ----------
    name : str
        Vehicle name (the scenario's table name).
    config : jsbsim vehicle table
        ``aircraft``, ``initial`` (``*_ft``, ``mach``, ``*_deg``), ``pilot``, ``fuel_lbs``.
    frame_dt : float
        Frame period, s.
    origin_lat, origin_lon : float
        Geodetic origin of the scenario's NED mapping, rad.

    Attributes
    ----------
    pilot : Pilot or HumanPilot or None
        Who flies it, made by :meth:`initialize` (None before): for a pilot table of kind "human" a
        :class:`~dualdome.vehicle.human.HumanPilot`, whose ``set_input`` the console calls between
        frames.
    fdm : JSBSimVehicle
        The aircraft.
    """

    has_fuel = True       # logs vehicle/fuel

    def __init__(self, name: str, config, *, frame_dt: float, origin_lat: float, origin_lon: float):
        from .jsbsim_vehicle import JSBSimVehicle

        self.name = name
        self.config = config
        self.reference = pilot_reference(config.pilot)
        self.substeps = substeps_per_frame(frame_dt)
        try:
            self.fdm = JSBSimVehicle(config.aircraft, name, dt=frame_dt, substeps=self.substeps,
                                     origin_lat=origin_lat, origin_lon=origin_lon)
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"vehicles.{name}.{exc}") from None
        self.pilot = None
        self.state: VehicleState | None = None
        self.fuel = None if config.fuel_lbs is None else config.fuel_lbs * POUND_MASS   # kg
        if self.fuel is not None and self.fuel > self.fdm.fuel_capacity * (1.0 + 1e-9):
            raise DualdomeInputError(f"vehicles.{name}.fuel_lbs: must be <= {self.fdm.fuel_capacity / POUND_MASS:.0f} "
                                     f"(the {config.aircraft}'s tank capacity), got {config.fuel_lbs:g}")

    def initialize(self) -> VehicleState:
        """Trim the aircraft at its initial conditions and seat its pilot; the initial state."""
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

    def step(self, dt: float, other: VehicleState | None) -> VehicleState:
        """One frame: the pilot's controls from the start-of-frame states, then JSBSim's substeps.

        ``dt`` (s) is the frame period, which JSBSim already steps by (``frame_dt`` given at
        construction; not read here); ``other`` is the reference vehicle's state at the start of the
        frame (None when ``reference`` is None)."""
        if self.pilot is not None:
            # The pilot's compiled law writes the four commands into one array; no dict, no record.
            self.fdm.set_control_values(*self.pilot.command(self.state, other).tolist())
        self.state = self.fdm.step()
        return self.state

    @property
    def phase(self) -> str:
        """Name of the pilot's present maneuver phase, "" for none (and before :meth:`initialize`)."""
        return (self.pilot.phase or "") if self.pilot is not None else ""


def make_pilot(config, throttle_trim: float):
    """The pilot object of a pilot table (dispatched by its ``kind``).

    Parameters
    ----------
    config : pilot table
        ``kind`` "maneuver", "pursuit", "formation", "hold" or "human" and that kind's fields
        (``max_load_factor_g`` in g, ``offset_ft`` in ft, ``level_leg_s`` and ``hold_after_s`` in s;
        a human pilot's ``dead_zone``, ``expo``: fractions of full stick).
    throttle_trim : float
        The trimmed throttle setting, dimensionless, 0 to 1 (clipped).
    """
    from . import pilots

    trim = float(np.clip(throttle_trim, 0.0, 1.0))
    kind = getattr(config, "kind", None)
    if kind == "maneuver":
        amp = config.amplitude_scale
        legs, labels = [], []
        for name in config.sequence:
            if name == "level":
                legs.append(pilots.Cruise(throttle_trim=trim, duration=config.level_leg_s))
            else:
                cls = getattr(pilots, MANEUVER_CLASSES[name])
                legs.append(cls(load_factor=config.max_load_factor_g * amp,
                                roll_rate=cls.BASE_ROLL_RATE * amp, onset=cls.BASE_ONSET * amp,
                                throttle_trim=trim))
            labels.append(MANEUVER_LABELS[name])
        return pilots.Sequence(legs, labels=labels)
    if kind == "pursuit":
        return pilots.Pursuit(mode=config.law, nz_max=config.max_load_factor_g,
                              throttle_trim=trim)
    if kind == "formation":
        return pilots.Formation(offset=np.asarray(config.offset_ft) * FOOT,
                                nz_max=config.max_load_factor_g, throttle_trim=trim)
    if kind == "hold":
        return pilots.Cruise(throttle_trim=trim)
    if kind == "human":
        from .human import HumanPilot

        return HumanPilot(hold_after_s=config.hold_after_s, dead_zone=config.dead_zone, expo=config.expo,
                          invert_pitch=config.invert_pitch, hold_max_load_factor_g=config.hold_max_load_factor_g,
                          throttle_trim=trim)
    raise DualdomeInputError(f"pilot: unknown pilot {config!r}")


class PrescribedMotion:
    """A prescribed-motion vehicle (body rates as functions of time), stepped as one vehicle.

    Each frame holds ``substeps`` steps of :class:`dualdome.vehicle.prescribed.PrescribedVehicle`.
    It flies against nobody (``reference`` is None).

    Parameters
    ----------
    name : str
        Vehicle name.
    config : prescribed vehicle table
        ``initial``, and ``body_rates_rad_s`` (rad/s) with ``onset_lag_s`` (s), or ``rates_file``.
    frame_dt : float
        Frame period, s.
    origin_lat, origin_lon : float
        Geodetic origin of the scenario's NED mapping, rad.
    base_dir : path
        Folder a relative ``rates_file`` is read from (the scenario file's).
    """

    phase = ""
    reference = None

    def __init__(self, name: str, config, *, frame_dt: float, origin_lat: float, origin_lon: float,
                 base_dir: str | Path = "."):
        from .prescribed import LaggedConstantRates, PrescribedVehicle, RecordedRates

        self.name = name
        self.config = config
        if config.rates_file is not None:
            path = Path(config.rates_file)
            path = path if path.is_absolute() else Path(base_dir) / path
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
        self.substeps = substeps_per_frame(frame_dt)
        self.vehicle = PrescribedVehicle(rates, name, dt=frame_dt / self.substeps,
                                         origin_lat=origin_lat, origin_lon=origin_lon)
        self.state: VehicleState | None = None

    def initialize(self) -> VehicleState:
        """The initial state (nothing is trimmed: the initial attitude is as given)."""
        ic = self.config.initial
        try:
            self.state = self.vehicle.initialize(
                altitude=ic.altitude_ft * FOOT, mach=ic.mach, heading=math.radians(ic.heading_deg),
                position_ned=(ic.north_ft * FOOT, ic.east_ft * FOOT), pitch=math.radians(ic.pitch_deg),
                roll=math.radians(ic.roll_deg), trim=False)
        except DualdomeInputError as exc:
            raise DualdomeInputError(f"vehicles.{self.name}.initial: {exc}") from None
        return self.state

    def step(self, dt: float, other: VehicleState | None) -> VehicleState:
        """One frame of ``substeps`` model steps (``other`` is not used; ``dt``, s, is the frame period,
        which the model steps already make up: ``frame_dt`` given at construction, not read here)."""
        for _ in range(self.substeps):
            self.state = self.vehicle.step()
        return self.state


def make_prescribed(name: str, config, *, frame_dt: float, origin_lat: float, origin_lon: float,
                    base_dir: str | Path = ".") -> PrescribedMotion:
    """A prescribed-motion vehicle (arguments of :class:`PrescribedMotion`).

    Parameters
    ----------
    name : str
        Vehicle name.
    config : prescribed vehicle table
        ``initial``, and ``body_rates_rad_s`` (rad/s) with ``onset_lag_s`` (s), or ``rates_file``.
    frame_dt : float
        Frame period, s.
    origin_lat, origin_lon : float
        Geodetic origin of the scenario's NED mapping, rad.
    base_dir : path
        Folder a relative ``rates_file`` is read from (the scenario file's).
    """
    return PrescribedMotion(name, config, frame_dt=frame_dt, origin_lat=origin_lat, origin_lon=origin_lon,
                            base_dir=base_dir)


def make_vehicle(name: str, config, *, frame_dt: float, origin_lat: float, origin_lon: float,
                 base_dir: str | Path = "."):
    """The simulator vehicle of a vehicle table, by its ``kind`` ("jsbsim" or "prescribed").

    Parameters
    ----------
    name : str
        Vehicle name.
    config : vehicle table
        See :class:`PilotedJSBSim` and :class:`PrescribedMotion`.
    frame_dt : float
        Frame period, s.
    origin_lat, origin_lon : float
        Geodetic origin of the scenario's NED mapping, rad.
    base_dir : path
        Folder relative file names are read from.
    """
    kind = getattr(config, "kind", None)
    if kind == "jsbsim":
        return PilotedJSBSim(name, config, frame_dt=frame_dt, origin_lat=origin_lat, origin_lon=origin_lon)
    if kind == "prescribed":
        return make_prescribed(name, config, frame_dt=frame_dt, origin_lat=origin_lat, origin_lon=origin_lon,
                               base_dir=base_dir)
    raise DualdomeInputError(f"vehicles.{name}: unknown vehicle kind")
