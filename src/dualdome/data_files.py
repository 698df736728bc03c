"""The one loader of the hardware data files a station is built from, read in full and validated.

Three files describe one station's hardware (packaged defaults in ``dualdome/data``; a
scenario may name its own, see :class:`dualdome.sim.scenario.StationConfig`):

* ``ses_servos.toml`` (``servo_file``): the loop design ``[loop]`` (natural frequency,
  damping) and the four sky-Earth gimbal drives ``[alpha] [phi] [theta] [psi]``;
* ``ses_inertias.toml`` (``inertia_file``): the principal moments ``[inertias]`` of the four
  gimbals (slug ft^2), and optionally the geometry they were estimated from;
* ``projection.toml`` (``projection_file``): the projection geometry of both projectors.

Each file is validated against a pydantic model whose field names carry the units
(``natural_frequency_rad_s``, ``stall_torque_ft_lb``); a problem is raised as a
:class:`~dualdome.errors.DualdomeInputError` naming the file and the field::

    servo_file /x/y.toml: psi.stall_torque_ft_lb: must be > 0, got -1.0

Physical checks beyond single fields (each body's principal moments satisfy the triangle
inequality ``I_a <= I_b + I_c``) are made here, on load, naming the body.
The models turn the file's units into SI for the rest of the package.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, ValidationError,
                      model_validator)

from .errors import DualdomeInputError
from .schema import Number, describe
from .textio import load_toml_file
from .units import FOOT_POUND, SLUG_FT2

GIMBALS = ("alpha", "phi", "theta", "psi")   # outer to inner (= dualdome.gimbal.dynamics.GIMBAL_NAMES)


Positive = Annotated[Number, Field(gt=0.0)]
NonNegative = Annotated[Number, Field(ge=0.0)]
Vector3 = Annotated[list[Number], Field(min_length=3, max_length=3)]


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


# --------------------------------------------------------------------------- servo file


class LoopDesign(_Table):
    """The second-order response every sky-Earth servo loop is tuned to."""

    natural_frequency_rad_s: Positive
    damping_ratio: Annotated[Number, Field(gt=0.0, le=2.0)]


class DriveTable(_Table):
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


class ServoFile(_Table):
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


class Materials(_Table):
    acrylic_density_kg_m3: Positive
    aluminium_density_kg_m3: Positive


class YawGimbalGeometry(_Table):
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


class RingGimbalGeometry(_Table):
    ring_mean_radius_in: Positive
    ring_radial_width_in: Positive
    ring_axial_height_in: Positive
    hub_mass_lb: NonNegative

    @model_validator(mode="after")
    def _width_inside(self):
        if self.ring_radial_width_in >= 2.0 * self.ring_mean_radius_in:
            raise ValueError("ring_radial_width_in: must be less than twice ring_mean_radius_in")
        return self


class PrincipalMoments(_Table):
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


class InertiaFile(_Table):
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


class SphereTable(_Table):
    diameter_ft: Positive
    fov_horizontal_deg: Annotated[Number, Field(gt=0.0, le=360.0)]
    fov_elevation_max_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]
    fov_elevation_min_deg: Annotated[Number, Field(ge=-90.0, le=90.0)]

    @model_validator(mode="after")
    def _order(self):
        if self.fov_elevation_min_deg >= self.fov_elevation_max_deg:
            raise ValueError("fov_elevation_min_deg: must be below fov_elevation_max_deg")
        return self


class SkyEarthTable(_Table):
    gimbal_centre_ft: Vector3
    mount_euler321_deg: Vector3
    beta_deg: Annotated[Number, Field(gt=0.0, le=90.0)]
    transparency_diameter_in: Positive
    hemisphere_separation_in: NonNegative
    sun_disk_diameter_deg: Positive
    pitch_hub_radius_in: Positive
    pitch_hub_distance_in: Positive
    head_radius_ft: Positive


class TargetImageTable(_Table):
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


class TargetTable(_Table):
    mirror_centre_ft: Vector3
    tilt_deg: Annotated[Number, Field(ge=0.0, le=90.0)]
    tilt_azimuth_deg: Annotated[Number, Field(ge=-360.0, le=360.0)]
    lens_to_mirror_in: Positive
    projector_body_radius_ft: Positive
    mirror_head_radius_ft: Positive
    image: TargetImageTable


class ProjectionFile(_Table):
    """``projection.toml``: sphere, sky-Earth projector and target projector geometry."""

    sphere: SphereTable
    sky_earth: SkyEarthTable
    target: TargetTable


# --------------------------------------------------------------------------- loading

def _problem(err: dict) -> str:
    path = ".".join(str(p) for p in err["loc"]) or "file"
    return f"{path}: {describe(err)}"


_DEFAULTS = {"servo_file": "ses_servos.toml", "inertia_file": "ses_inertias.toml",
             "projection_file": "projection.toml"}
_MODELS = {"servo_file": ServoFile, "inertia_file": InertiaFile, "projection_file": ProjectionFile}


def packaged_path(name: str) -> Path:
    """Path of a packaged data file (``dualdome/data/name``)."""
    return Path(str(resources.files("dualdome") / "data" / name))


def read_data_file(kind: str, path: str | Path | None = None):
    """Read and validate one hardware data file; ``kind`` is ``servo_file``, ``inertia_file`` or
    ``projection_file``; ``path`` None reads the packaged default.

    Returns the validated model (:class:`ServoFile`, :class:`InertiaFile`, :class:`ProjectionFile`).
    Raises :class:`DualdomeInputError` ``"<kind> <path>: <field>: <problem>"``, one line per problem.
    """
    if kind not in _MODELS:
        raise DualdomeInputError(f"kind: must be one of {tuple(_MODELS)}, got {kind!r}")
    p = Path(path) if path is not None else packaged_path(_DEFAULTS[kind])
    where = f"{kind} {p}"
    data = load_toml_file(p, kind)       # UTF-8 text and TOML, or one line naming the file
    try:
        return _MODELS[kind].model_validate(data)
    except ValidationError as exc:
        problems = [_problem(e) for e in exc.errors(include_url=False)]
        raise DualdomeInputError("\n".join(f"{where}: {q}" for q in problems)) from None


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
