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
``control_loading.toml``               :class:`ControlLoadingFile`         interface.cockpit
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
    ``"<where>: <field>: <problem>"`` (``where`` names the file in the messages)."""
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
    """The second-order response every sky-Earth servo loop is tuned to.

    Attributes
    ----------
    natural_frequency_rad_s : float
        Natural frequency, rad/s (> 0).
    damping_ratio : float
        Damping ratio (dimensionless, > 0, <= 2).
    """

    natural_frequency_rad_s: Positive
    damping_ratio: Annotated[Number, Field(gt=0.0, le=2.0)]


class DriveTable(DataTable):
    """One gimbal drive, in the file's units (see :class:`dualdome.hardware.servo.DriveParams`).

    Attributes
    ----------
    kind : "hydraulic" or "torque_motor"
        The drive's kind (the paper's Sec. 2.4: hydraulic outer gimbals, torque-motor inner ones).
    stall_torque_ft_lb : float
        Torque at zero speed, ft lb.
    slew_rate_rad_s : float
        No-load speed of the torque-speed curve, rad/s.
    torque_speed_exponent : float
        Exponent n of the torque-speed curve ``T_stall (1 - (w / w_slew)^n)`` (dimensionless).
    torque_lag_s : float
        Time constant of the first-order lag from torque command to torque, s.
    coulomb_friction_ft_lb : float
        Coulomb friction torque, ft lb.
    viscous_friction_ft_lb_s : float
        Viscous friction torque per rad/s, ft lb s.
    friction_smoothing_rate_rad_s : float
        Speed over which the Coulomb friction is smoothed, rad/s.
    """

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
    """``ses_servos.toml``: the loop design and the four drives.

    Attributes
    ----------
    loop : LoopDesign
        The response every sky-Earth loop is tuned to.
    alpha, phi, theta, psi : DriveTable
        The drives of the fourth (alpha), roll, pitch and yaw gimbals.
    """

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
    """Densities of the gimbals' materials.

    Attributes
    ----------
    acrylic_density_kg_m3 : float
        Density of the acrylic transparencies, kg/m^3.
    aluminium_density_kg_m3 : float
        Density of the aluminium rings and flanges, kg/m^3.
    """

    acrylic_density_kg_m3: Positive
    aluminium_density_kg_m3: Positive


class YawGimbalGeometry(DataTable):
    """The yaw gimbal: the transparency pair (two hemispheres) on its mounting flanges.

    Attributes
    ----------
    hemisphere_outer_diameter_in : float
        Outer diameter of each hemisphere, in (the paper's 18).
    hemisphere_wall_in : float
        Wall thickness, in (less than the outer radius).
    hemisphere_separation_in : float
        Distance between the two hemispheres' centres along the yaw axis, in.
    flange_mean_radius_in, flange_radial_width_in, flange_axial_height_in : float
        Each rim flange ring's mean radius, radial width and axial height, in.
    """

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
    """A ring gimbal (pitch, roll or alpha) with the bearing hubs of the gimbal inside it.

    Attributes
    ----------
    ring_mean_radius_in, ring_radial_width_in, ring_axial_height_in : float
        The ring's mean radius, radial width (less than twice the radius) and axial height, in.
    hub_mass_lb : float
        Mass of each of its two bearing hubs, lb (point masses at the inner gimbal's pivots).
    """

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
    """(Ix, Iy, Iz) of each gimbal about its own axes, slug ft^2 (= ft-lb-sec^2, the paper's unit).

    Attributes
    ----------
    alpha_slug_ft2, phi_slug_ft2, theta_slug_ft2, psi_slug_ft2 : list of 3 float
        Principal moments of the fourth (alpha), roll, pitch and yaw gimbals, slug ft^2, each
        triple satisfying the triangle inequality.
    """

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
    """``ses_inertias.toml``: the four gimbals' principal moments (and the geometry behind them).

    Attributes
    ----------
    materials : Materials or None
        Densities the moments were estimated from.
    yaw_gimbal : YawGimbalGeometry or None
        Geometry of the transparency pair.
    pitch_gimbal, roll_gimbal, alpha_gimbal : RingGimbalGeometry or None
        Geometry of the ring gimbals.
    inertias : PrincipalMoments
        The moments the simulator uses.
    """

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
    """None, or what is wrong when the principal ``moments`` (3 numbers, any unit) break
    ``I_a <= I_b + I_c``.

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
    """The projection sphere and its field of view (sphere axes: x forward, y right, z down).

    Attributes
    ----------
    diameter_ft : float
        Sphere diameter, ft (the paper's 40).
    fov_horizontal_deg : float
        Horizontal field of view, deg (the paper's 340).
    fov_elevation_max_deg, fov_elevation_min_deg : float
        Highest and lowest elevation shown, deg (the paper's 90 and -60).
    """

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
    """The sky-Earth projector: where it sits in the sphere and its optics.

    Attributes
    ----------
    gimbal_centre_ft : list of 3 float
        Gimbal centre from the sphere centre, sphere axes, ft.
    mount_euler321_deg : list of 3 float
        3-2-1 Euler angles (roll, pitch, yaw) of the mount axes from the sphere axes, deg.
    beta_deg : float
        Fourth-axis offset beta, deg (the paper's 30).
    transparency_diameter_in : float
        Diameter of the hemispherical transparencies, in (the paper's 18).
    hemisphere_separation_in : float
        Distance between the sky and Earth hemisphere centres, along transparency z, in.
    sun_disk_diameter_deg : float
        Angular diameter of the sun's disk on the screen, deg.
    pitch_hub_radius_in, pitch_hub_distance_in : float
        Radius of the pitch-gimbal hubs and their distance from the gimbal centre, in
        (occlusion study).
    head_radius_ft : float
        Radius of the whole projector head taken as a sphere, ft (its shadow on the target
        projector).
    """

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
    """The target image chain: scale model, TV camera zoom and projector magnification.

    Attributes
    ----------
    model_scale : float
        Scale ratio of the target model (the paper's 120).
    perspective_range_ft : float
        Range at which the model's perspective is correct, ft.
    range_min_ft, range_max_ft : float
        Range span shown, ft (the paper's 300 and 45000).
    target_size_ft : float
        Size of the target aircraft, ft (its length: the visual-angle check).
    camera_zoom_ratio : float
        The camera's useful zoom ratio (>= 1, the paper's 15).
    camera_focal_max_mm : float
        Longest focal length of the camera zoom, mm.
    projector_zoom_ratio : float
        The projector's magnification ratio (>= 1, the paper's 10).
    projector_zoom_margin : float
        The ratio of magnification travel beyond ``projector_zoom_ratio`` (>= 1) for oblique incidence.
    projector_magnification_max : float
        The ratio of screen image to CRT image at the shortest range (sets the raster scale).
    model_gimbal_beta_deg : float
        Fourth-axis offset of the model's four-axis gimbal, deg.
    """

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
    """The target projector: its mirror's mounting and the image chain.

    Attributes
    ----------
    mirror_centre_ft : list of 3 float
        Mirror centre (on both drive axes) from the sphere centre, sphere axes, ft.
    tilt_deg : float
        Lean of the mirror's azimuth axis from the sphere vertical, deg (the paper's 25).
    tilt_azimuth_deg : float
        Azimuth toward which that axis leans, deg.
    lens_to_mirror_in : float
        Projector lens (exit pupil) to mirror centre along the azimuth axis, in.
    projector_body_radius_ft, mirror_head_radius_ft : float
        Radii of the projector body (a capsule) and mirror head (a sphere), ft (occlusion study).
    image : TargetImageTable
        The image chain.
    """

    mirror_centre_ft: Vector3
    tilt_deg: Annotated[Number, Field(ge=0.0, le=90.0)]
    tilt_azimuth_deg: Annotated[Number, Field(ge=-360.0, le=360.0)]
    lens_to_mirror_in: Positive
    projector_body_radius_ft: Positive
    mirror_head_radius_ft: Positive
    image: TargetImageTable


class ProjectionFile(DataTable):
    """``projection.toml``: sphere, sky-Earth projector and target projector geometry.

    Attributes
    ----------
    sphere : SphereTable
        The projection sphere.
    sky_earth : SkyEarthTable
        The sky-Earth projector.
    target : TargetTable
        The target projector.
    """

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
    """``station_defaults.toml``: a station's fourth-axis drive where a scenario gives none.

    Attributes
    ----------
    drive_law : str
        Name of the drive law (a registered law of :mod:`dualdome.gimbal.drive_laws`).
    drive_gain_per_s : float
        Its gain K, 1/s.
    alpha0_deg : float or "min_theta"
        Initial fourth-axis angle, deg, or "min_theta": the alpha that minimises |theta| for the
        own aircraft's initial attitude.
    """

    drive_law: str
    drive_gain_per_s: NonNegative
    alpha0_deg: Literal["min_theta"] | Number


def station_defaults_file() -> StationDefaultsFile:
    """The packaged ``station_defaults.toml``."""
    return load_packaged(StationDefaultsFile, "station_defaults.toml")


# --------------------------------------------------------------------------- cockpit: buffet and g suit


class BuffetServoTable(DataTable):
    """The buffet servo's reach.

    Attributes
    ----------
    max_accel_g : float
        Largest acceleration, g (the paper's 1).
    max_frequency_hz : float
        Highest frequency, Hz (the paper's 20).
    """

    max_accel_g: Positive
    max_frequency_hz: Positive


class BuffetBoundaryTable(DataTable):
    """Buffet onset boundary: angle of attack against Mach number.

    Attributes
    ----------
    mach : list of float
        Mach numbers (dimensionless), increasing, at least 2.
    onset_alpha_deg : list of float
        Onset angle of attack at each Mach number, deg.
    heavy_delta_deg : float
        Angle of attack beyond onset at which the severity reaches 1, deg.
    """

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
    """The buffet's band-limited spectrum.

    Attributes
    ----------
    centre_frequency_hz : float
        Centre frequency, Hz.
    damping_ratio : float
        Damping ratio setting the width of the band (dimensionless).
    peak_factor : float
        Ratio of full amplitude to RMS (dimensionless).
    """

    centre_frequency_hz: Positive
    damping_ratio: Positive
    peak_factor: Positive


class BuffetMechanismTable(DataTable):
    """The mechanism that moves the eye point: its pivot and centring loop.

    Attributes
    ----------
    pivot_azimuth_deg, pivot_elevation_deg : float
        Direction of the pivot (a screen point) from the sphere centre (the design eye point), deg.
    centring_frequency_hz : float
        Natural frequency of the centring loop, Hz.
    centring_damping_ratio : float
        Its damping ratio (dimensionless).
    """

    pivot_azimuth_deg: Number
    pivot_elevation_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]
    centring_frequency_hz: Positive
    centring_damping_ratio: Positive


class BuffetFile(DataTable):
    """``buffet.toml``: the buffet servo, onset boundary, spectrum and the eye's mechanism.

    Attributes
    ----------
    servo : BuffetServoTable
        The buffet servo.
    boundary : BuffetBoundaryTable
        The onset boundary.
    spectrum : BuffetSpectrumTable
        The spectrum.
    mechanism : BuffetMechanismTable
        The eye's mechanism.
    """

    servo: BuffetServoTable
    boundary: BuffetBoundaryTable
    spectrum: BuffetSpectrumTable
    mechanism: BuffetMechanismTable


class GSuitScheduleTable(DataTable):
    """The anti-g valve's pressure schedule.

    Attributes
    ----------
    onset_g : float
        Normal load factor at which the valve starts to open, g.
    slope_psi_per_g : float
        Suit pressure per g above onset, psi/g.
    max_psi : float
        Largest suit pressure the valve meters, psi (gauge).
    """

    onset_g: Number
    slope_psi_per_g: Positive
    max_psi: Positive


class GSuitFile(DataTable):
    """``gsuit.toml``: the anti-g valve schedule.

    Attributes
    ----------
    schedule : GSuitScheduleTable
        The valve's schedule.
    """

    schedule: GSuitScheduleTable


class ControlTravelTable(DataTable):
    """Full travel of each cockpit control from neutral.

    Attributes
    ----------
    pitch_in, roll_in, yaw_in : float
        Stick fore and aft, stick left and right, pedals, in.
    """

    pitch_in: Positive
    roll_in: Positive
    yaw_in: Positive


class ControlBreakoutTable(DataTable):
    """Breakout force of each control: what starts it moving from neutral.

    Attributes
    ----------
    pitch_lbf, roll_lbf, yaw_lbf : float
        Stick fore and aft, stick sideways, pedals, lbf (>= 0).
    """

    pitch_lbf: NonNegative
    roll_lbf: NonNegative
    yaw_lbf: NonNegative


class ControlGradientTable(DataTable):
    """Feel schedule: force gradient of each control against dynamic pressure.

    Attributes
    ----------
    dynamic_pressure_psf : list of float
        Dynamic pressures, lbf/ft^2, increasing from >= 0, at least 2.
    pitch_lbf_per_in, roll_lbf_per_in, yaw_lbf_per_in : list of float
        Gradient at each dynamic pressure, lbf per inch of travel (>= 0).
    """

    dynamic_pressure_psf: Annotated[list[NonNegative], Field(min_length=2)]
    pitch_lbf_per_in: Annotated[list[NonNegative], Field(min_length=2)]
    roll_lbf_per_in: Annotated[list[NonNegative], Field(min_length=2)]
    yaw_lbf_per_in: Annotated[list[NonNegative], Field(min_length=2)]

    @model_validator(mode="after")
    def _schedule(self):
        n = len(self.dynamic_pressure_psf)
        for key in ("pitch_lbf_per_in", "roll_lbf_per_in", "yaw_lbf_per_in"):
            if len(getattr(self, key)) != n:
                raise ValueError(f"{key}: must have one value per dynamic_pressure_psf ({n}), "
                                 f"got {len(getattr(self, key))}")
        if any(b <= a for a, b in zip(self.dynamic_pressure_psf, self.dynamic_pressure_psf[1:])):
            raise ValueError("dynamic_pressure_psf: must increase")
        return self


class ControlLoadingFile(DataTable):
    """``control_loading.toml``: the control loader's feel (travel, breakout, gradient schedule).

    Attributes
    ----------
    travel : ControlTravelTable
        Full travel of each control.
    breakout : ControlBreakoutTable
        Breakout forces.
    gradient : ControlGradientTable
        Force gradients against dynamic pressure.
    """

    travel: ControlTravelTable
    breakout: ControlBreakoutTable
    gradient: ControlGradientTable


def control_loading_file() -> ControlLoadingFile:
    """The packaged ``control_loading.toml``."""
    return load_packaged(ControlLoadingFile, "control_loading.toml")


def buffet_file() -> BuffetFile:
    """The packaged ``buffet.toml``."""
    return load_packaged(BuffetFile, "buffet.toml")


def gsuit_file() -> GSuitFile:
    """The packaged ``gsuit.toml``."""
    return load_packaged(GSuitFile, "gsuit.toml")


# --------------------------------------------------------------------------- maneuver profiles


class ProfileEntry(DataTable):
    """One shipped body-rate profile: its CSV file and how it was flown.

    Attributes
    ----------
    file : str
        The CSV file's name (the profile's name with ``.csv``).
    start_altitude_ft : float
        Altitude of the trimmed start, ft.
    start_mach : float
        Mach number of the start (dimensionless).
    load_factor_command_g : float
        Load factor the pilot commands, g.
    roll_rate_command_deg_s : float
        Roll rate the pilot commands, deg/s.
    g_onset_g_s : float
        Onset rate of the load-factor command, g/s.
    turn_deg : float or None
        Heading change of a spiral, deg.
    descent_angle_deg : float or None
        Flight-path angle held in a spiral, deg (<= 0).
    """

    file: Annotated[str, Field(pattern=r"^[A-Za-z0-9_]+\.csv$")]
    start_altitude_ft: Positive
    start_mach: Positive
    load_factor_command_g: Positive
    roll_rate_command_deg_s: Positive
    g_onset_g_s: Positive
    turn_deg: Positive | None = None
    descent_angle_deg: Annotated[Number, Field(ge=-90.0, le=0.0)] | None = None


class ProfileIndexFile(RootModel[dict[str, ProfileEntry]]):
    """``profiles/index.toml``: one table per shipped profile, named as the profile.

    Attributes
    ----------
    root : dict of str to ProfileEntry
        The entries by profile name.
    """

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
    """What the pilots need of the aircraft's flight-control system.

    Attributes
    ----------
    roll_rate_norm_per_rad_s : float
        Aileron per rad/s of commanded roll rate (JSBSim's ``fcs/roll-rate-norm``), 1/(rad/s).
    elevator_min, elevator_max : float
        The stick limits the FCS clips to, dimensionless (JSBSim's sign: < 0 pulls).
    full_aft_stick_load_factor_g : float
        Normal load factor of full aft stick, g (the g-command scaling).
    """

    roll_rate_norm_per_rad_s: Positive
    elevator_min: Annotated[Number, Field(ge=-1.0, lt=0.0)]
    elevator_max: Annotated[Number, Field(gt=0.0, le=1.0)]
    full_aft_stick_load_factor_g: Annotated[Number, Field(gt=1.0)]


class PilotLoopsTable(DataTable):
    """The pilots' outer-loop gains tuned on the aircraft.

    Attributes
    ----------
    nz_kp_per_g : float
        Stick per g of load-factor error, 1/g.
    nz_ki_per_g_s : float
        Stick per g s of its integral, 1/(g s).
    roll_kp_per_s : float
        Roll-rate command per rad of bank error, 1/s.
    speed_kp_per_m_s : float
        Throttle per m/s of speed error, s/m.
    speed_ki_per_m : float
        Throttle per m of its integral, 1/m.
    response_lag_s : float
        Lag of the load factor behind its command, s.
    """

    nz_kp_per_g: NonNegative
    nz_ki_per_g_s: NonNegative
    roll_kp_per_s: Positive
    speed_kp_per_m_s: NonNegative
    speed_ki_per_m: NonNegative
    response_lag_s: NonNegative


class AircraftFile(DataTable):
    """``aircraft/<name>.toml``: an aircraft's flight-control system and the pilots' gains on it.

    Attributes
    ----------
    fcs : FlightControlTable
        The flight-control system.
    loops : PilotLoopsTable
        The pilots' outer-loop gains.
    """

    fcs: FlightControlTable
    loops: PilotLoopsTable


def aircraft_file(name: str = "f16") -> AircraftFile:
    """The packaged aircraft file ``aircraft/<name>.toml``; ``name`` is the aircraft's (JSBSim's) name."""
    path = packaged_path(f"aircraft/{name}.toml")
    if not path.is_file():
        shipped = sorted(p.stem for p in path.parent.glob("*.toml"))
        raise DualdomeInputError(f"aircraft: no data file for {name!r}; shipped: {shipped}")
    return load_packaged(AircraftFile, f"aircraft/{name}.toml")
