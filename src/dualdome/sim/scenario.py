"""Scenarios: what one run of the simulator flies, read from TOML and validated.

A scenario names its vehicles (two to ``MAX_VEHICLES``), how each one is flown (a JSBSim
aircraft with a pilot, or prescribed body-rate motion), the mode (cooperative or
noncooperative), its stations (spheres: the hardware of each, defaults from the data files,
and the vehicle each shows, its ``target``), the run's duration, frame rate and hardware
substeps, and what to write.

Which vehicles have a station: with two vehicles (the dual facility) both do, each showing
the other, and ``[stations.NAME]`` only sets a station's hardware (or its target). With three
or more, the stations are the vehicles named under ``[stations]``, and each names its
``target``.

Units live in the field names (``altitude_ft``, ``duration_s``); the models turn
them into SI when the simulator is built (see :mod:`dualdome.sim.build`).

Every problem in a scenario is reported, one line each, with its field path::

    vehicles.B.initial.mach: must be > 0, got -0.5
    vehicles.A.initial.altitude_m: unknown key (did you mean altitude_ft?)

:func:`load_scenario` raises :class:`ScenarioError` (a ``DualdomeInputError``) whose
``problems`` list holds those lines and whose message is them joined by newlines.
"""

from __future__ import annotations

import difflib
import math
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import (BaseModel, BeforeValidator, ConfigDict, Field, PrivateAttr, StrictBool,
                      StrictStr, ValidationError, field_validator, model_validator)

from ..errors import DualdomeInputError
from ..gimbal.drive_laws import LAWS
from ..hardware.servo_models import SERVO_MODEL_NAMES
from ..schema import Count, Number, describe
from ..textio import parse_toml, read_text_file
from ..vehicle.adapters import MAX_BODY_RATE_RAD_S

DEFAULT_SCENARIO_NAME = "default.toml"

# Two aircraft closer than this at the start would overlap (an F-16 is 49.3 ft long, 32.7 ft
# across); a formation offset shorter than this puts the wingman inside the leader.
MIN_SEPARATION_FT = 50.0
# Vehicles of one run: two spheres' aircraft and their targets; beyond a few dozen the
# simulator would not run in real time (about 1.5 ms of JSBSim per F-16 and frame).
MAX_VEHICLES = 16
# Prescribed body rates: MAX_BODY_RATE_RAD_S (dualdome.vehicle.adapters, which checks a rates file).
# A trimmed JSBSim start with a bank is a steady coordinated turn at n = 1 / cos(roll):
# 80 deg is 5.8 g, inside every pilot's 9 g; steeper banks are not steady flight.
MAX_TRIM_ROLL_DEG = 80.0
# Fuel of any one JSBSim vehicle, lb: above the largest tankage JSBSim bundles (the J246
# launcher's 4.2 million lb; the 787-8 holds 224,000 lb); each aircraft's own capacity is
# checked against its file when the vehicle is built.
MAX_FUEL_LBS = 5.0e6


class ScenarioError(DualdomeInputError):
    """A scenario with one or more problems; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))




class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=True,
                              frozen=True)


# --------------------------------------------------------------------------- vehicles


class InitialConditions(_Model):
    """Initial state of a JSBSim aircraft, relative to the scenario origin.

    JSBSim trims the aircraft (engines running, steady flight): the trim finds the pitch
    attitude, so there is no ``pitch_deg`` here; a nonzero ``roll_deg`` is trimmed as a
    steady coordinated turn (``MAX_TRIM_ROLL_DEG``).

    Attributes
    ----------
    north_ft, east_ft : float
        Start position north and east of the origin (NED), ft, within +-1e6.
    altitude_ft : float
        Start altitude, ft, > 0 and <= 100000.
    mach : float
        Start Mach number (dimensionless), > 0 and <= 3.
    heading_deg : float
        Start heading, deg from north, within +-360.
    roll_deg : float
        Start bank, deg, within +-``MAX_TRIM_ROLL_DEG`` (a trimmed coordinated turn).
    """

    north_ft: Number = Field(0.0, ge=-1.0e6, le=1.0e6)
    east_ft: Number = Field(0.0, ge=-1.0e6, le=1.0e6)
    altitude_ft: Number = Field(20000.0, gt=0.0, le=100000.0)
    mach: Number = Field(0.9, gt=0.0, le=3.0)
    heading_deg: Number = Field(0.0, ge=-360.0, le=360.0)
    roll_deg: Number = Field(0.0, ge=-MAX_TRIM_ROLL_DEG, le=MAX_TRIM_ROLL_DEG)


class PrescribedInitialConditions(InitialConditions):
    """Initial state of a prescribed-motion vehicle: any attitude (nothing is trimmed).

    Attributes
    ----------
    north_ft, east_ft, altitude_ft, mach, heading_deg : float
        As in :class:`InitialConditions`: ft, ft, ft, Mach number (dimensionless), deg.
    pitch_deg : float
        Start pitch, deg, within +-90.
    roll_deg : float
        Start roll, deg, within +-180 (no trim: any bank).
    """

    pitch_deg: Number = Field(0.0, ge=-90.0, le=90.0)
    roll_deg: Number = Field(0.0, ge=-180.0, le=180.0)


Maneuver = Literal["loop", "split_s", "spiral", "level"]


class ManeuverPilot(_Model):
    """Flies a sequence of the paper's maneuvers (Section 8.4), each with named phases.

    Attributes
    ----------
    kind : "maneuver"
        The pilot table's tag.
    sequence : list of str
        Maneuver names, flown in order: "loop", "split_s", "spiral", "level" (at least one).
    max_load_factor_g : float
        Largest normal load factor of each maneuver, g (> 1, <= 9; times ``amplitude_scale``
        at most 9 g).
    amplitude_scale : float
        Ratio scaling the maneuvers' load factor, roll rate and onset (dimensionless, > 0, <= 3).
    level_leg_s : float
        Duration of each "level" leg of the sequence, s.
    """

    kind: Literal["maneuver"]
    sequence: list[Maneuver] = Field(default_factory=lambda: ["loop", "split_s", "spiral"],
                                      min_length=1)
    max_load_factor_g: Number = Field(4.0, gt=1.0, le=9.0)
    amplitude_scale: Number = Field(1.0, gt=0.0, le=3.0)
    level_leg_s: Number = Field(10.0, gt=0.0, le=600.0)   # duration of each "level" leg of the sequence


class PursuitPilot(_Model):
    """Chases another vehicle (noncooperative mode): pure or lead pursuit.

    Attributes
    ----------
    kind : "pursuit"
        The pilot table's tag.
    target : str
        Name of the vehicle chased (another vehicle of the scenario).
    law : "pure" or "lead"
        Pursuit law: aim at the target, or ahead of it.
    max_load_factor_g : float
        Largest normal load factor the pilot pulls, g (> 1, <= 9).
    """

    kind: Literal["pursuit"]
    target: StrictStr
    law: Literal["pure", "lead"] = "lead"
    max_load_factor_g: Number = Field(6.0, gt=1.0, le=9.0)


class FormationPilot(_Model):
    """Holds a position relative to a leader (cooperative mode).

    ``offset_ft`` is in the leader's heading frame: x along its track, y to the right, z down.

    Attributes
    ----------
    kind : "formation"
        The pilot table's tag.
    leader : str
        Name of the vehicle followed (another vehicle of the scenario).
    offset_ft : list of 3 float
        Station relative to the leader, leader's heading frame, ft (at least
        ``MIN_SEPARATION_FT`` long).
    max_load_factor_g : float
        Largest normal load factor the pilot pulls, g (> 1, <= 9).
    """

    kind: Literal["formation"]
    leader: StrictStr
    offset_ft: list[Annotated[Number, Field(ge=-45000.0, le=45000.0)]] = \
        Field(default_factory=lambda: [-300.0, 300.0, 0.0], min_length=3, max_length=3)
    max_load_factor_g: Number = Field(4.0, gt=1.0, le=9.0)

    @field_validator("offset_ft")
    @classmethod
    def _apart(cls, offset):
        if math.hypot(*offset) < MIN_SEPARATION_FT:
            raise ValueError(f"must put the wingman at least {MIN_SEPARATION_FT:g} ft from the "
                             f"leader, got {math.hypot(*offset):.3g} ft")
        return offset


class HoldPilot(_Model):
    """Holds the trimmed flight condition (no maneuver).

    Attributes
    ----------
    kind : "hold"
        The pilot table's tag (its only field).
    """

    kind: Literal["hold"]


class HumanPilot(_Model):
    """A person flies it from the console (stick, pedals, throttle); attitude hold without input.

    The raw axes: pitch > 0 stick aft (nose up), roll > 0 stick right, yaw > 0 right pedal, each in
    [-1, 1]; throttle in [0, 1] (:mod:`dualdome.vehicle.human`). A run without a console (``dualdome
    run``) gets no input and flies on attitude hold from the trimmed start.

    Attributes
    ----------
    kind : "human"
        The pilot table's tag.
    hold_after_s : float
        Simulated time without input after which the aircraft holds the bank, pitch attitude and
        airspeed it has then, s (> 0, <= 60).
    dead_zone : float
        Dead zone of the stick and pedal axes, fraction of full deflection, [0, 0.5).
    expo : float
        Expo weight of the stick and pedal axes, ``y = (1 - e) x + e x^3`` after the dead zone, [0, 1]
        (0: linear).
    invert_pitch : bool
        Flip the pitch axis (pitch > 0 then pushes the stick forward).
    hold_max_load_factor_g : float
        Largest normal load factor the attitude hold commands, g (> 1, <= 9).
    """

    kind: Literal["human"]
    hold_after_s: Number = Field(1.0, gt=0.0, le=60.0)
    dead_zone: Number = Field(0.05, ge=0.0, lt=0.5)
    expo: Number = Field(0.3, ge=0.0, le=1.0)
    invert_pitch: StrictBool = False
    hold_max_load_factor_g: Number = Field(4.0, gt=1.0, le=9.0)


Pilot = Annotated[Union[ManeuverPilot, PursuitPilot, FormationPilot, HoldPilot, HumanPilot],
                  Field(discriminator="kind")]


class JSBSimVehicleConfig(_Model):
    """An aircraft flown by JSBSim (any bundled aircraft by name), with a pilot.

    Attributes
    ----------
    kind : "jsbsim"
        The vehicle table's tag.
    aircraft : str
        JSBSim aircraft name ("f16" by default).
    initial : InitialConditions
        Start state (trimmed).
    pilot : ManeuverPilot, PursuitPilot, FormationPilot, HoldPilot or HumanPilot
        Who flies it, by the pilot table's ``kind`` (hold by default).
    fuel_lbs : float or None
        Fuel on board at the start, lb (None: the aircraft file's load).
    """

    kind: Literal["jsbsim"]
    aircraft: StrictStr = Field("f16", min_length=1, max_length=64)
    initial: InitialConditions = Field(default_factory=InitialConditions)
    pilot: Pilot = Field(default_factory=lambda: HoldPilot(kind="hold"))
    # Fuel on board at the start, lb; None: the aircraft file's load (the F-16: 3,000 lb; its
    # internal tanks hold 6,972 lb). The aircraft's own capacity (F-16: 12,954 lb with its two
    # external tanks) is checked when the vehicle is built.
    fuel_lbs: Number | None = Field(None, ge=0.0, le=MAX_FUEL_LBS)


class PrescribedVehicleConfig(_Model):
    """Prescribed motion: constant body rates reached through a first-order lag (Table 2),
    or a recorded body-rate history (``rates_file``: CSV or NPZ of
    :class:`dualdome.vehicle.prescribed.RecordedRates`, relative to the scenario file).

    Attributes
    ----------
    kind : "prescribed"
        The vehicle table's tag.
    initial : PrescribedInitialConditions
        Start state (any attitude).
    body_rates_rad_s : list of 3 float or None
        Final constant body rates (p, q, r), body axes, rad/s (exactly one of this and
        ``rates_file``).
    onset_lag_s : float
        Time constant of the first-order onset of ``body_rates_rad_s``, s (0: a step).
    rates_file : str or None
        File name of a recorded body-rate history (CSV or NPZ).
    """

    kind: Literal["prescribed"]
    initial: PrescribedInitialConditions = Field(default_factory=PrescribedInitialConditions)
    body_rates_rad_s: list[Annotated[Number, Field(ge=-MAX_BODY_RATE_RAD_S, le=MAX_BODY_RATE_RAD_S)]] | None = \
        Field(None, min_length=3, max_length=3)
    onset_lag_s: Number = Field(0.1, ge=0.0, le=60.0)
    rates_file: StrictStr | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _one_source(self):
        if (self.body_rates_rad_s is None) == (self.rates_file is None):
            raise ValueError("give exactly one of body_rates_rad_s and rates_file")
        return self


VehicleConfig = Annotated[Union[JSBSimVehicleConfig, PrescribedVehicleConfig],
                          Field(discriminator="kind")]

# --------------------------------------------------------------------------- stations

DriveLaw = Literal[tuple(LAWS)]   # the names of the registered drive laws (dualdome.gimbal.laws)


def _below_ninety(value):
    """beta_deg must stay below 90 deg: the reason is in the message."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value >= 90.0:
        raise ValueError(f"must be < 90 deg, got {value!r}: at 90 deg the cone of the drive laws "
                         "(90 deg - beta) is 0, where Eqs. (3) and (4) are not defined (Eq. (3) would "
                         "drive alpha at the full gain for every theta)")
    return value


class StationConfig(_Model):
    """Hardware of one sphere. ``None`` means "the default from the data files"
    (``data/station_defaults.toml`` for the drive, ``data/ses_servos.toml``,
    ``data/ses_inertias.toml`` and ``data/projection.toml`` for the hardware).

    Attributes
    ----------
    beta_deg : float
        The fixed offset angle beta between the fourth (alpha) gimbal and the inner three of the
        sky-Earth gimbals (Eq. (1); the paper's 30), deg (> 0, < 90: Eqs. (3) and (4) need
        90 deg - beta > 0).
    drive_law : str or None
        Name of the fourth-gimbal drive law (a registered law of :mod:`dualdome.gimbal.drive_laws`).
    drive_gain_per_s : float or None
        Gain of the drive law, 1/s.
    alpha0_deg : float or None
        Initial fourth-gimbal angle alpha, deg (None: the data files' default).
    servos : str
        Servo model name: "model" (servos integrated, the default) or "perfect" (every drive
        exactly on its command).
    servo_file, inertia_file, projection_file : str or None
        File names of the station's hardware data (relative to the scenario file).
    target : str or None
        Name of the vehicle this sphere shows; None: the other vehicle of a two-vehicle scenario.
    """

    beta_deg: Annotated[Number, BeforeValidator(_below_ninety)] = Field(30.0, gt=0.0, lt=90.0)
    drive_law: DriveLaw | None = None
    drive_gain_per_s: Number | None = Field(None, ge=0.0, le=1000.0)
    alpha0_deg: Number | None = Field(None, ge=-360.0, le=360.0)
    servos: Literal[SERVO_MODEL_NAMES] = "model"
    servo_file: StrictStr | None = Field(None, min_length=1)
    inertia_file: StrictStr | None = Field(None, min_length=1)
    projection_file: StrictStr | None = Field(None, min_length=1)
    # The vehicle this sphere shows; None: the other vehicle of a two-vehicle scenario.
    target: StrictStr | None = Field(None, min_length=1)


class Origin(_Model):
    """Geodetic position of the NED origin of the scenario.

    Attributes
    ----------
    latitude_deg : float
        Geodetic latitude, deg (within +-89).
    longitude_deg : float
        Longitude, deg east (within +-180).
    """

    # NASA Langley Research Center, Hampton, Virginia: a fitting default.
    latitude_deg: Number = Field(37.0862, ge=-89.0, le=89.0)
    longitude_deg: Number = Field(-76.3809, ge=-180.0, le=180.0)


class Outputs(_Model):
    """What a run writes into its folder (the HDF5 log always).

    Attributes
    ----------
    report : bool
        Write the HTML report.
    tacview : bool
        Write the Tacview ACMI file.
    tacview_rate_hz : float
        Sample rate of the Tacview file, Hz.
    flush_interval_s : float
        Simulated time between two writes of the recorder to the log, s (<= 1).
    """

    report: StrictBool = True
    tacview: StrictBool = True
    tacview_rate_hz: Number = Field(10.0, gt=0.0, le=1000.0)
    flush_interval_s: Number = Field(1.0, gt=0.0, le=1.0)


class Scenario(_Model):
    """One run of the simulator.

    Attributes
    ----------
    title : str
        A title a person reads.
    mode : "cooperative" or "noncooperative"
        The paper's two modes (formation, or one aircraft chasing the other).
    duration_s : float
        Simulated time of the run, s (at least one frame).
    frame_rate_hz : float
        Frames per simulated second, Hz.
    hardware_substeps : int
        Number of hardware (servo) steps per frame (a count, >= 1).
    on_ground_impact : "stop" or "continue"
        What a ground impact does (see :mod:`dualdome.sim.simulator`).
    origin : Origin
        Geodetic position of the NED origin.
    vehicles : dict of str to JSBSimVehicleConfig or PrescribedVehicleConfig
        The vehicles by name (2 to ``MAX_VEHICLES``, plain identifiers).
    stations : dict of str to StationConfig
        Station (sphere) tables by their own vehicle's name.
    outputs : Outputs
        What the run writes.
    """

    title: StrictStr = Field("dualdome scenario", max_length=200)
    mode: Literal["cooperative", "noncooperative"]
    duration_s: Number = Field(gt=0.0, le=36000.0)
    frame_rate_hz: Number = Field(50.0, gt=0.0, le=2000.0)
    hardware_substeps: Count = Field(4, ge=1, le=1000)
    on_ground_impact: Literal["stop", "continue"] = "stop"     # what a ground impact does (simulator)
    origin: Origin = Field(default_factory=Origin)
    vehicles: dict[str, VehicleConfig]
    stations: dict[str, StationConfig] = Field(default_factory=dict)
    outputs: Outputs = Field(default_factory=Outputs)
    _source_toml: str = PrivateAttr("")
    _base_dir: str = PrivateAttr(".")

    @model_validator(mode="after")
    def _cross_checks(self):
        problems = []
        names = list(self.vehicles)
        if len(names) < 2:
            problems.append(f"vehicles: a run flies at least two vehicles (a station shows another "
                            f"vehicle), got {len(names)} ({', '.join(names) or 'none'})")
        if len(names) > MAX_VEHICLES:
            problems.append(f"vehicles: at most {MAX_VEHICLES} vehicles, got {len(names)}")
        for name in names:
            if not name.isidentifier() or len(name) > 32:
                problems.append(f"vehicles.{name[:40]}: a vehicle name must be a plain identifier of at most "
                                "32 characters")
        if self.duration_s * self.frame_rate_hz < 1.0 - 1e-9:
            problems.append(f"duration_s: must hold at least one frame (1 / frame_rate_hz = "
                            f"{1.0 / self.frame_rate_hz:g} s), got {self.duration_s:g}")
        problems += self._separation_problems()
        problems += self._station_problems()
        for name, vehicle in self.vehicles.items():
            pilot = getattr(vehicle, "pilot", None)
            if isinstance(pilot, ManeuverPilot) and pilot.max_load_factor_g * pilot.amplitude_scale > 9.0:
                problems.append(f"vehicles.{name}.pilot.max_load_factor_g: times amplitude_scale must be "
                                f"<= 9 g (the pilots' limit), got {pilot.max_load_factor_g:g} x "
                                f"{pilot.amplitude_scale:g}")
            other = getattr(pilot, "target", None) or getattr(pilot, "leader", None)
            if other is not None:
                key = "target" if isinstance(pilot, PursuitPilot) else "leader"
                if other not in self.vehicles or other == name:
                    problems.append(f"vehicles.{name}.pilot.{key}: must name {self._others(name)}, "
                                    f"got {other!r}")
        if problems:
            raise ScenarioError(problems)
        return self

    def _others(self, name: str) -> str:
        """"the other vehicle (B)" or "another vehicle (B, C)": what a reference to a vehicle may name."""
        others = [n for n in self.vehicles if n != name]
        return f"{'the other' if len(others) == 1 else 'another'} vehicle ({', '.join(others)})"

    def _separation_problems(self) -> list[str]:
        """Every pair of vehicles must start MIN_SEPARATION_FT apart (the later one is named)."""
        problems = []
        items = list(self.vehicles.items())
        for j, (nb, b) in enumerate(items):
            for na, a in items[:j]:
                gap = math.dist((a.initial.north_ft, a.initial.east_ft, a.initial.altitude_ft),
                                (b.initial.north_ft, b.initial.east_ft, b.initial.altitude_ft))
                if gap < MIN_SEPARATION_FT:
                    problems.append(f"vehicles.{nb}.initial: must start at least {MIN_SEPARATION_FT:g} ft from "
                                    f"vehicle {na}, got {gap:.3g} ft")
        return problems

    def _station_problems(self) -> list[str]:
        """Each station belongs to a vehicle and shows another; with 3+ vehicles each names its target."""
        problems = []
        names = list(self.vehicles)
        for name, station in self.stations.items():
            if name not in self.vehicles:
                problems.append(f"stations.{name}: no vehicle of that name "
                                f"(vehicles: {', '.join(names)})")
            elif station.target is not None:
                if station.target not in self.vehicles or station.target == name:
                    problems.append(f"stations.{name}.target: must name {self._others(name)}, "
                                    f"got {station.target!r}")
            elif len(names) > 2:
                problems.append(f"stations.{name}.target: required with {len(names)} vehicles "
                                f"(the vehicle this sphere shows: one of "
                                f"{', '.join(n for n in names if n != name)})")
        if len(names) > 2 and not self.stations:
            problems.append(f"stations: with {len(names)} vehicles, name each sphere's vehicle "
                            "([stations.NAME] with its target = \"...\")")
        return problems

    # ---- derived quantities the simulator needs

    @property
    def frame_dt(self) -> float:
        """Frame period, s."""
        return 1.0 / self.frame_rate_hz

    @property
    def n_frames(self) -> int:
        """Number of frames after the initial one (the log holds ``n_frames + 1`` rows)."""
        return int(math.floor(self.duration_s * self.frame_rate_hz + 1e-9))

    def station(self, name: str) -> StationConfig:
        """The station of vehicle ``name``, with defaults where the scenario gives none."""
        return self.stations.get(name, StationConfig())

    @property
    def vehicle_names(self) -> list[str]:
        """Every vehicle's name, in the scenario's order."""
        return list(self.vehicles)

    @property
    def station_names(self) -> list[str]:
        """The vehicles that have a station (sphere), in the scenario's order: both of a
        two-vehicle scenario, else those named under ``[stations]``."""
        if len(self.vehicles) == 2:
            return list(self.vehicles)
        return [n for n in self.vehicles if n in self.stations]

    def station_target(self, name: str) -> str:
        """The vehicle station ``name`` shows: its ``target``, else the other of two vehicles."""
        target = self.station(name).target
        if target is None:
            (other,) = (n for n in self.vehicles if n != name)
            return other
        return target


# --------------------------------------------------------------------------- loading

_TAGS = {"jsbsim", "prescribed", "maneuver", "pursuit", "formation", "hold", "human"}


# Where each key of a scenario may stand, for the hints of an unknown-key message.
_TABLE_NAMES = {
    "InitialConditions": "a JSBSim vehicle's initial table", "PrescribedInitialConditions":
    "a prescribed vehicle's initial table", "ManeuverPilot": "a maneuver pilot", "PursuitPilot":
    "a pursuit pilot", "FormationPilot": "a formation pilot", "HoldPilot": "a hold pilot",
    "HumanPilot": "a human pilot",
    "JSBSimVehicleConfig": "a jsbsim vehicle", "PrescribedVehicleConfig": "a prescribed vehicle",
    "StationConfig": "a station table", "Origin": "the origin table", "Outputs": "the outputs table",
    "Scenario": "the top level"}


def _field_owners() -> dict[str, list[str]]:
    """Every key of every scenario table -> the tables it belongs to."""
    owners: dict[str, list[str]] = {}
    for cls in (InitialConditions, PrescribedInitialConditions, ManeuverPilot, PursuitPilot, FormationPilot,
                HoldPilot, HumanPilot, JSBSimVehicleConfig, PrescribedVehicleConfig, StationConfig, Origin, Outputs,
                Scenario):
        for key in cls.model_fields:
            if key != "kind":
                owners.setdefault(key, []).append(_TABLE_NAMES[cls.__name__])
    return {k: sorted(set(v)) for k, v in owners.items()}


def _format_error(err: dict) -> str:
    loc = [str(p) for p in err["loc"]]
    # A discriminated union puts the chosen tag into the path; the user never wrote it.
    loc = [p for i, p in enumerate(loc)
           if not (p in _TAGS and i > 0 and (loc[i - 1] == "pilot" or (i >= 2 and loc[i - 2] == "vehicles")))]
    path = ".".join(loc) or "scenario"
    kind = err["type"]
    if kind == "extra_forbidden":
        key = loc[-1] if loc else ""
        owners = _field_owners().get(key)
        if owners:
            # A real key, but of another table (``target`` on a maneuver pilot, say).
            return f"{path}: not a key of this table; {key} belongs to {' or '.join(owners)}"
        close = difflib.get_close_matches(key, list(_field_owners()), n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]}?)" if close else ""
        return f"{path}: unknown key{hint}"
    return f"{path}: {describe(err)}"


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Validate scenario TOML ``text``; raise :class:`ScenarioError` listing every problem.

    Parameters
    ----------
    text : str
        The scenario as TOML.
    source : str
        Where it came from (a file name), used in the message of a TOML syntax error.
    """
    try:
        data = parse_toml(text, source)
    except DualdomeInputError as exc:
        raise ScenarioError([str(exc)]) from None
    scenario = _validate(data)
    scenario._source_toml = text
    return scenario


def _validate(data: dict, renames: dict[str, str] | None = None) -> Scenario:
    """``Scenario.model_validate(data)`` with every problem as one line; ``renames`` maps a field
    path to the name the user gave it (a command-line option)."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors(include_url=False):
            cause = err.get("ctx", {}).get("error")
            if isinstance(cause, ScenarioError):
                problems.extend(cause.problems)
            else:
                problems.append(_format_error(err))
        for field, name in (renames or {}).items():
            problems = [name + p[len(field):] if p.startswith(field + ":") else p for p in problems]
        raise ScenarioError(problems) from None


def with_overrides(scenario: Scenario, options: dict[str, tuple[str, object]]) -> Scenario:
    """A copy of ``scenario`` with top-level fields replaced and validated like the file's own.

    ``options`` maps a field to ``(option name, value)``, e.g. ``{"duration_s": ("--duration", 60.0)}``:
    a value out of the field's range is refused naming the option. The source TOML kept for the
    log gets a comment line naming the options.
    """
    data = scenario.model_dump()
    data.update({field: value for field, (_, value) in options.items()})
    new = _validate(data, {field: name for field, (name, _) in options.items()})
    said = " ".join(f"{name} {value:g}" if isinstance(value, float) else f"{name} {value}"
                    for name, value in options.values())
    new._source_toml = source_toml(scenario) + f"\n# overridden on the command line: {said}\n"
    new._base_dir = scenario._base_dir
    return new


def with_station_settings(scenario: Scenario, station: str, settings: dict, said: str) -> Scenario:
    """A copy of ``scenario`` with fields of station ``station``'s table replaced (``settings``:
    field -> value, e.g. ``{"drive_law": "eq3"}``), validated like the file's own; ``said`` (who
    changed them: "the console") goes into the comment line added to the source TOML kept for the log."""
    if station not in scenario.station_names:
        raise DualdomeInputError(f"station: no station {station!r} in the scenario "
                                 f"(stations: {', '.join(scenario.station_names) or 'none'})")
    data = scenario.model_dump(exclude_unset=True)
    # A station the file leaves out gets its table now (the defaults it would have had, plus these).
    data.setdefault("stations", {}).setdefault(station, {}).update(settings)
    new = _validate(data, {field: f"stations.{station}.{field}" for field in settings})
    text = " ".join(f"{k} = {v!r}" for k, v in settings.items())
    new._source_toml = source_toml(scenario) + f"\n# stations.{station} set by {said}: {text}\n"
    new._base_dir = scenario._base_dir
    return new


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and validate the scenario file at ``path`` (str or Path); ``None`` loads the embedded default."""
    if path is None:
        return parse_scenario(default_scenario_text(), source=DEFAULT_SCENARIO_NAME)
    path = Path(path)
    try:
        text = read_text_file(path, "scenario")
    except DualdomeInputError as exc:
        raise ScenarioError([str(exc)]) from None
    scenario = parse_scenario(text, source=str(path))
    scenario._base_dir = str(path.resolve().parent)
    return scenario


def resolve_path(scenario: Scenario, name: str) -> Path:
    """The file ``name`` that ``scenario`` names: absolute as given, else relative to the scenario file."""
    p = Path(name)
    return p if p.is_absolute() else Path(scenario._base_dir) / p


def source_toml(scenario: Scenario) -> str:
    """The TOML text ``scenario`` was read from (what the run log stores)."""
    return scenario._source_toml or _dump_fallback(scenario)


def _dump_fallback(scenario: Scenario) -> str:
    # A scenario built in code has no source text; JSON is valid enough to read back by eye.
    return "# built in code, not read from TOML\n# " + scenario.model_dump_json()


def default_scenario_text() -> str:
    """The embedded default scenario (two F-16s near Mach 1, A maneuvers, B pursues)."""
    return (resources.files("dualdome") / "scenarios" / DEFAULT_SCENARIO_NAME).read_text("utf-8")
