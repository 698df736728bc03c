"""The one loader of dualdome's data files: every file read in full and validated by a pydantic model.

Every data file (packaged defaults in ``dualdome/data``; a scenario may name its own hardware
files) is a TOML file with a unit in the name of every number (``drive_gain_per_s``,
``max_psi``) and its source beside it (``[paper]``, ``[estimate]``, ... : checked by
``tests/test_data_citations.py``). :func:`load_data_file` reads one (UTF-8 text and TOML, or
one line naming the file: :mod:`dualdome.textio`) and validates it against its model; a
problem is raised as a :class:`~dualdome.errors.DualdomeInputError` naming the file and the
field, one line per problem::

    servo_file /x/y.toml: psi.stall_torque_ft_lb: must be > 0, got -1.0

This module is layer 0 so that every layer reads its files the same way. The models of the
files read by the layers above live here too, except the hardware files' models
(:mod:`dualdome.hardware.data_files`), whose conversions build hardware classes:

=====================================  ==================================  =============================
file                                   model                               read by
=====================================  ==================================  =============================
``station_defaults.toml``              :class:`StationDefaultsFile`        gimbal drive laws, sim.build
``buffet.toml``                        :class:`BuffetFile`                 interface.cockpit, hardware.buffet_motion
``gsuit.toml``                         :class:`GSuitFile`                  interface.cockpit
``aircraft/f16.toml``                  :class:`AircraftFile`               vehicle.pilots
``ses_servos.toml`` and the others     :mod:`dualdome.hardware.data_files` sim.build
=====================================  ==================================  =============================
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, RootModel, ValidationError, model_validator

from .errors import DualdomeInputError
from .schema import Number, describe
from .textio import load_toml_file

Positive = Annotated[Number, Field(gt=0.0)]
NonNegative = Annotated[Number, Field(ge=0.0)]
Vector3 = Annotated[list[Number], Field(min_length=3, max_length=3)]

Model = TypeVar("Model", bound=BaseModel)


class DataTable(BaseModel):
    """A table of a data file: no unknown key, no NaN or infinity, immutable once read."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


# --------------------------------------------------------------------------- loading


def packaged_path(name: str) -> Path:
    """Path of a packaged data file (``dualdome/data/<name>``, ``name`` may hold a sub-folder)."""
    return Path(str(resources.files("dualdome") / "data" / name))


def _problem(err: dict) -> str:
    path = ".".join(str(p) for p in err["loc"]) or "file"
    return f"{path}: {describe(err)}"


def validate_data(model: type[Model], data: dict, where: str) -> Model:
    """``data`` (a parsed file) validated as ``model``; problems raised one a line, each
    ``"<where>: <field>: <problem>"``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        problems = [_problem(e) for e in exc.errors(include_url=False)]
        raise DualdomeInputError("\n".join(f"{where}: {q}" for q in problems)) from None


def load_data_file(model: type[Model], path: str | Path, what: str) -> Model:
    """Read the TOML file ``path`` and validate it as ``model``.

    ``what`` names the file in messages (the field that named it, e.g. ``"servo_file"``, or
    the file's role). Raises :class:`DualdomeInputError` ``"<what> <path>: <field>: <problem>"``.
    """
    p = Path(path)
    data = load_toml_file(p, what)       # UTF-8 text and TOML, or one line naming the file
    return validate_data(model, data, f"{what} {p}")


@lru_cache(maxsize=None)
def load_packaged(model: type[Model], name: str) -> Model:
    """The packaged data file ``dualdome/data/<name>`` validated as ``model`` (read once a process:
    the models are immutable)."""
    return load_data_file(model, packaged_path(name), name)


# --------------------------------------------------------------------------- station defaults


class StationDefaultsFile(DataTable):
    """``station_defaults.toml``: a station's fourth-axis drive where a scenario gives none."""

    drive_law: str
    drive_gain_per_s: NonNegative
    alpha0_deg: Literal["min_theta"] | Number


def station_defaults_file() -> StationDefaultsFile:
    """The packaged ``station_defaults.toml``."""
    return load_packaged(StationDefaultsFile, "station_defaults.toml")


# --------------------------------------------------------------------------- cockpit: buffet and g suit


class BuffetServoTable(DataTable):
    max_accel_g: Positive
    max_frequency_hz: Positive


class BuffetBoundaryTable(DataTable):
    mach: Annotated[list[NonNegative], Field(min_length=2)]
    onset_alpha_deg: Annotated[list[Number], Field(min_length=2)]
    heavy_delta_deg: Positive

    @model_validator(mode="after")
    def _table(self):
        if len(self.mach) != len(self.onset_alpha_deg):
            raise ValueError("onset_alpha_deg: must have one value per mach")
        if any(b <= a for a, b in zip(self.mach, self.mach[1:])):
            raise ValueError("mach: must increase")
        return self


class BuffetSpectrumTable(DataTable):
    centre_frequency_hz: Positive
    damping_ratio: Positive
    peak_factor: Positive


class BuffetMechanismTable(DataTable):
    pivot_azimuth_deg: Number
    pivot_elevation_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]
    centring_frequency_hz: Positive
    centring_damping_ratio: Positive


class BuffetFile(DataTable):
    """``buffet.toml``: the buffet servo, onset boundary, spectrum and the eye's mechanism."""

    servo: BuffetServoTable
    boundary: BuffetBoundaryTable
    spectrum: BuffetSpectrumTable
    mechanism: BuffetMechanismTable


class GSuitScheduleTable(DataTable):
    onset_g: Number
    slope_psi_per_g: Positive
    max_psi: Positive


class GSuitFile(DataTable):
    """``gsuit.toml``: the anti-g valve schedule."""

    schedule: GSuitScheduleTable


def buffet_file() -> BuffetFile:
    """The packaged ``buffet.toml``."""
    return load_packaged(BuffetFile, "buffet.toml")


def gsuit_file() -> GSuitFile:
    """The packaged ``gsuit.toml``."""
    return load_packaged(GSuitFile, "gsuit.toml")


# --------------------------------------------------------------------------- manoeuvre profiles


class ProfileEntry(DataTable):
    """One shipped body-rate profile: its CSV file and how it was flown."""

    file: Annotated[str, Field(pattern=r"^[A-Za-z0-9_]+\.csv$")]
    start_altitude_ft: Positive
    start_mach: Positive
    load_factor_command_g: Positive
    roll_rate_command_deg_s: Positive
    g_onset_g_s: Positive
    turn_deg: Positive | None = None
    descent_angle_deg: Annotated[Number, Field(ge=-90.0, le=0.0)] | None = None


class ProfileIndexFile(RootModel[dict[str, ProfileEntry]]):
    """``profiles/index.toml``: one table per shipped profile, named as the profile."""

    model_config = ConfigDict(frozen=True)

    @model_validator(mode="after")
    def _file_named_as_profile(self):
        wrong = [f"{name}.file" for name, entry in self.root.items() if entry.file != f"{name}.csv"]
        if wrong:
            raise ValueError(f"{', '.join(wrong)}: must be the profile's name with .csv")
        return self


def profile_index() -> dict[str, ProfileEntry]:
    """The shipped manoeuvre profiles (``profiles/index.toml``): name -> entry."""
    return load_packaged(ProfileIndexFile, "profiles/index.toml").root


# --------------------------------------------------------------------------- aircraft


class FlightControlTable(DataTable):
    """What the pilots need of the aircraft's flight-control system."""

    roll_rate_norm_per_rad_s: Positive
    elevator_min: Annotated[Number, Field(ge=-1.0, lt=0.0)]
    elevator_max: Annotated[Number, Field(gt=0.0, le=1.0)]
    full_aft_stick_load_factor_g: Annotated[Number, Field(gt=1.0)]


class PilotLoopsTable(DataTable):
    """The pilots' outer-loop gains tuned on the aircraft."""

    nz_kp_per_g: NonNegative
    nz_ki_per_g_s: NonNegative
    roll_kp_per_s: Positive
    speed_kp_per_m_s: NonNegative
    speed_ki_per_m: NonNegative
    response_lag_s: NonNegative


class AircraftFile(DataTable):
    """``aircraft/<name>.toml``: an aircraft's flight-control system and the pilots' gains on it."""

    fcs: FlightControlTable
    loops: PilotLoopsTable


def aircraft_file(name: str = "f16") -> AircraftFile:
    """The packaged aircraft file ``aircraft/<name>.toml``."""
    path = packaged_path(f"aircraft/{name}.toml")
    if not path.is_file():
        shipped = sorted(p.stem for p in path.parent.glob("*.toml"))
        raise DualdomeInputError(f"aircraft: no data file for {name!r}; shipped: {shipped}")
    return load_packaged(AircraftFile, f"aircraft/{name}.toml")
