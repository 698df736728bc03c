"""The one loader of dualdome's data files: every file read in full and validated by a pydantic model.

Every data file (packaged defaults in ``dualdome/data``; a scenario may name its own hardware
files, see :class:`dualdome.sim.scenario.StationConfig`) is a TOML file with a unit in the
name of every number (``natural_frequency_rad_s``, ``drive_gain_per_s``, ``max_psi``) and its
source beside it (``[paper]``, ``[estimate]``, ...: ``tests/test_data_citations.py`` checks
the paper's). :func:`load_data_file` reads one (UTF-8 text and TOML, or one line naming the
file: :mod:`dualdome.textio`) and validates it against its model; a problem is raised as a
:class:`~dualdome.errors.DualdomeInputError` naming the file and the field, one line per
problem::

    servo_file /x/y.toml: psi.stall_torque_ft_lb: must be > 0, got -1.0

This module is layer 0 so that every layer reads its files the same way:

=====================================  ==================================  ==========================
file                                   model, reader                       read by
=====================================  ==================================  ==========================
``ses_servos.toml`` (``servo_file``)   :class:`ServoFile`                  sim.build (the loop design
                                                                           ``[loop]`` and the four
                                                                           sky-Earth drives)
``ses_inertias.toml``                  :class:`InertiaFile`                sim.build, hardware
``projection.toml``                    :class:`ProjectionFile`             sim.build, facility
``station_defaults.toml``              :class:`StationDefaultsFile`        gimbal.drive_laws, sim.build
``buffet.toml``                        :class:`BuffetFile`                 interface.cockpit,
                                                                           hardware.buffet_motion
``gsuit.toml``                         :class:`GSuitFile`                  interface.cockpit
``profiles/index.toml``                :class:`ProfileIndexFile`           studies.maneuvers
``aircraft/f16.toml``                  :class:`AircraftFile`               vehicle.pilots
=====================================  ==================================  ==========================

Physical checks beyond single fields (each body's principal moments satisfy the triangle
inequality ``I_a <= I_b + I_c``; a buffet boundary's Mach numbers increase) are made here,
on load, naming the field. The hardware models give their numbers in SI for the layers above
(:meth:`ServoFile.drives_si`, :meth:`InertiaFile.principal_moments`).
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Annotated, Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, RootModel, ValidationError, model_validator

from .errors import DualdomeInputError
from .schema import Number, describe
from .textio import load_toml_file
from .units import FOOT_POUND, SLUG_FT2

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


GIMBALS = ("alpha", "phi", "theta", "psi")   # outer to inner (= dualdome.gimbal.dynamics.GIMBAL_NAMES)


# --------------------------------------------------------------------------- servo file


class LoopDesign(DataTable):
    """The second-order response every sky-Earth servo loop is tuned to."""

    natural_frequency_rad_s: Positive
    damping_ratio: Annotated[Number, Field(gt=0.0, le=2.0)]


class DriveTable(DataTable):
    """One gimbal drive, in the file's units (see :class:`dualdome.hardware.servo.DriveParams`)."""

    kind: Literal["hydraulic", "torque_motor"]
    stall_torque_ft_lb: Positive
    slew_rate_rad_s: Positive
    torque_speed_exponent: Positive
    torque_lag_s: Positive
    coulomb_friction_ft_lb: NonNegative
    viscous_friction_ft_lb_s: NonNegative
    friction_smoothing_rate_rad_s: Positive

    def si(self) -> dict:
        """The drive in SI, as the keywords of :class:`dualdome.hardware.servo.DriveParams`."""
        return dict(kind=self.kind, stall_torque=self.stall_torque_ft_lb * FOOT_POUND,
                    slew_rate=self.slew_rate_rad_s, torque_speed_exponent=self.torque_speed_exponent,
                    torque_lag=self.torque_lag_s, coulomb_friction=self.coulomb_friction_ft_lb * FOOT_POUND,
                    viscous_friction=self.viscous_friction_ft_lb_s * FOOT_POUND,
                    friction_smoothing_rate=self.friction_smoothing_rate_rad_s)


class ServoFile(DataTable):
    """``ses_servos.toml``: the loop design and the four drives."""

    loop: LoopDesign
    alpha: DriveTable
    phi: DriveTable
    theta: DriveTable
    psi: DriveTable

    @property
    def natural_frequency(self) -> float:
        """Design natural frequency, rad/s."""
        return self.loop.natural_frequency_rad_s

    @property
    def damping_ratio(self) -> float:
        """Design damping ratio."""
        return self.loop.damping_ratio

    def drives_si(self) -> list[dict]:
        """The four drives (alpha, phi, theta, psi) in SI (:meth:`DriveTable.si`); the hardware layer
        makes them :class:`~dualdome.hardware.servo.DriveParams` (:func:`~dualdome.hardware.servo.drives_from_file`)."""
        return [getattr(self, g).si() for g in GIMBALS]


# --------------------------------------------------------------------------- inertia file


class Materials(DataTable):
    acrylic_density_kg_m3: Positive
    aluminium_density_kg_m3: Positive


class YawGimbalGeometry(DataTable):
    hemisphere_outer_diameter_in: Positive
    hemisphere_wall_in: Positive
    hemisphere_separation_in: NonNegative
    flange_mean_radius_in: Positive
    flange_radial_width_in: Positive
    flange_axial_height_in: Positive

    @model_validator(mode="after")
    def _wall_inside(self):
        if self.hemisphere_wall_in >= 0.5 * self.hemisphere_outer_diameter_in:
            raise ValueError("hemisphere_wall_in: must be less than the dome's outer radius")
        return self


class RingGimbalGeometry(DataTable):
    ring_mean_radius_in: Positive
    ring_radial_width_in: Positive
    ring_axial_height_in: Positive
    hub_mass_lb: NonNegative

    @model_validator(mode="after")
    def _width_inside(self):
        if self.ring_radial_width_in >= 2.0 * self.ring_mean_radius_in:
            raise ValueError("ring_radial_width_in: must be less than twice ring_mean_radius_in")
        return self


class PrincipalMoments(DataTable):
    """(Ix, Iy, Iz) of each gimbal about its own axes, slug ft^2 (= ft-lb-sec^2, the paper's unit)."""

    alpha_slug_ft2: Annotated[list[Positive], Field(min_length=3, max_length=3)]
    phi_slug_ft2: Annotated[list[Positive], Field(min_length=3, max_length=3)]
    theta_slug_ft2: Annotated[list[Positive], Field(min_length=3, max_length=3)]
    psi_slug_ft2: Annotated[list[Positive], Field(min_length=3, max_length=3)]

    @model_validator(mode="after")
    def _physical(self):
        # Named by body: "alpha_slug_ft2: principal moments (...) break the triangle inequality ..."
        problems = [f"{g}_slug_ft2: {p}" for g in GIMBALS
                    if (p := triangle_problem(getattr(self, f"{g}_slug_ft2"))) is not None]
        if problems:
            raise ValueError("; ".join(problems))
        return self


class InertiaFile(DataTable):
    """``ses_inertias.toml``: the four gimbals' principal moments (and the geometry behind them)."""

    materials: Materials | None = None
    yaw_gimbal: YawGimbalGeometry | None = None
    pitch_gimbal: RingGimbalGeometry | None = None
    roll_gimbal: RingGimbalGeometry | None = None
    alpha_gimbal: RingGimbalGeometry | None = None
    inertias: PrincipalMoments

    def principal_moments(self) -> np.ndarray:
        """(4, 3) principal moments, kg m^2, rows alpha, phi, theta, psi."""
        return np.array([getattr(self.inertias, f"{g}_slug_ft2") for g in GIMBALS]) * SLUG_FT2


def triangle_problem(moments) -> str | None:
    """None, or what is wrong when principal moments break ``I_a <= I_b + I_c``.

    A rigid body's moments obey it (``I_x + I_y - I_z = 2 int z^2 dm >= 0``); only a body with
    no extent along one axis reaches equality, and no real gimbal is one. Only rounding
    (1e-9 relative) is allowed.
    """
    a, b, c = (float(x) for x in moments)
    for name, lhs, rhs in (("Ix", a, b + c), ("Iy", b, a + c), ("Iz", c, a + b)):
        if lhs > rhs * (1.0 + 1e-9):
            return (f"principal moments ({a:.6g}, {b:.6g}, {c:.6g}) break the triangle inequality: "
                    f"{name} = {lhs:.6g} > {rhs:.6g}, the sum of the other two (not a rigid body)")
    return None


# --------------------------------------------------------------------------- projection file


class SphereTable(DataTable):
    diameter_ft: Positive
    fov_horizontal_deg: Annotated[Number, Field(gt=0.0, le=360.0)]
    fov_elevation_max_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]
    fov_elevation_min_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]

    @model_validator(mode="after")
    def _order(self):
        if self.fov_elevation_min_deg >= self.fov_elevation_max_deg:
            raise ValueError("fov_elevation_min_deg: must be below fov_elevation_max_deg")
        return self


class SkyEarthTable(DataTable):
    gimbal_centre_ft: Vector3
    mount_euler321_deg: Vector3
    beta_deg: Annotated[Number, Field(gt=0.0, le=90.0)]
    transparency_diameter_in: Positive
    hemisphere_separation_in: NonNegative
    sun_disk_diameter_deg: Positive
    pitch_hub_radius_in: Positive
    pitch_hub_distance_in: Positive
    head_radius_ft: Positive


class TargetImageTable(DataTable):
    model_scale: Positive
    perspective_range_ft: Positive
    range_min_ft: Positive
    range_max_ft: Positive
    target_size_ft: Positive
    camera_zoom_ratio: Annotated[Number, Field(ge=1.0)]
    camera_focal_max_mm: Positive
    projector_zoom_ratio: Annotated[Number, Field(ge=1.0)]
    projector_zoom_margin: Annotated[Number, Field(ge=1.0)]
    projector_magnification_max: Positive
    model_gimbal_beta_deg: Annotated[Number, Field(gt=0.0, le=90.0)]

    @model_validator(mode="after")
    def _range_order(self):
        if self.range_min_ft >= self.range_max_ft:
            raise ValueError("range_min_ft: must be below range_max_ft")
        return self


class TargetTable(DataTable):
    mirror_centre_ft: Vector3
    tilt_deg: Annotated[Number, Field(ge=0.0, le=90.0)]
    tilt_azimuth_deg: Annotated[Number, Field(ge=-360.0, le=360.0)]
    lens_to_mirror_in: Positive
    projector_body_radius_ft: Positive
    mirror_head_radius_ft: Positive
    image: TargetImageTable


class ProjectionFile(DataTable):
    """``projection.toml``: sphere, sky-Earth projector and target projector geometry."""

    sphere: SphereTable
    sky_earth: SkyEarthTable
    target: TargetTable


# --------------------------------------------------------------------------- reading the hardware files

_DEFAULTS = {"servo_file": "ses_servos.toml", "inertia_file": "ses_inertias.toml",
             "projection_file": "projection.toml"}
_MODELS = {"servo_file": ServoFile, "inertia_file": InertiaFile, "projection_file": ProjectionFile}


def read_data_file(kind: str, path: str | Path | None = None):
    """Read and validate one hardware data file; ``kind`` is ``servo_file``, ``inertia_file`` or
    ``projection_file``; ``path`` None reads the packaged default.

    Returns the validated model (:class:`ServoFile`, :class:`InertiaFile`, :class:`ProjectionFile`).
    Raises :class:`DualdomeInputError` ``"<kind> <path>: <field>: <problem>"``, one line per problem.
    """
    if kind not in _MODELS:
        raise DualdomeInputError(f"kind: must be one of {tuple(_MODELS)}, got {kind!r}")
    p = Path(path) if path is not None else packaged_path(_DEFAULTS[kind])
    return load_data_file(_MODELS[kind], p, kind)


def read_servo_file(path: str | Path | None = None) -> ServoFile:
    """The servo file at ``path`` (default: the packaged ``ses_servos.toml``), validated."""
    return read_data_file("servo_file", path)


def read_inertia_file(path: str | Path | None = None) -> InertiaFile:
    """The inertia file at ``path`` (default: the packaged ``ses_inertias.toml``), validated."""
    return read_data_file("inertia_file", path)


def read_projection_file(path: str | Path | None = None) -> dict:
    """The projection file at ``path`` (default: the packaged ``projection.toml``), validated,
    as the plain dict (units in the key names) the geometry classes' ``from_data`` read."""
    return read_data_file("projection_file", path).model_dump()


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


# --------------------------------------------------------------------------- maneuver profiles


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
    """The shipped maneuver profiles (``profiles/index.toml``): name -> entry."""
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
