"""The target image chain's fixed data: the model, the TV camera's zoom lens, the CRT and the projector's
zoom lens (paper Sec. 2.3 and 4.2), from data/projection.toml.

Part of the facility's fixed description (with :mod:`.sphere` and :mod:`.projectors`): the interface
computing drives zoom and focus against it (:mod:`dualdome.interface.target`). Lengths in m, angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DualdomeInputError, require_in_range, require_positive, require_rotation
from ..units import DEG, FOOT
from .sphere import load_projection_data

MM = 1e-3


@dataclass(frozen=True)
class TargetImageChain:
    """Camera, model, CRT and projector-lens data of the target image (checked).

    Lengths in m, angles in rad. The camera lens covers ``camera_focal_max / camera_zoom_ratio``
    to ``camera_focal_max``; the projector lens magnifications (screen image over CRT image)
    ``projector_magnification_max / (projector_zoom_ratio * projector_zoom_margin)`` to
    ``projector_magnification_max``.

    Attributes
    ----------
    model_scale : float
        Scale of the target model: full size over model size, dimensionless (120 for the
        paper's 120:1 model, Sec. 2.3).
    perspective_range : float
        Range at which the camera's perspective of the model is correct, m (800 ft): the camera
        sits ``perspective_range / model_scale`` from the model.
    range_min, range_max : float
        Shortest and longest target range the chain shows, m (300 ft and 45,000 ft, Table 1).
    target_size : float
        Size of the target aircraft, m (49 ft, an F-16's length), for the visual-angle check.
    camera_zoom_ratio : float
        Longest over shortest focal length of the TV camera's zoom lens, a ratio >= 1 (15).
    camera_focal_max : float
        Longest focal length of the camera's zoom lens, m (375 mm).
    projector_zoom_ratio : float
        Largest over smallest magnification of the projector's zoom lens, a ratio >= 1 (10).
    projector_zoom_margin : float
        Magnification travel beyond ``projector_zoom_ratio`` for the oblique incidence on the
        screen, a ratio >= 1 (1.01).
    projector_magnification_max : float
        Largest magnification of the projector lens, screen image over CRT image, a ratio (40,
        at the shortest range; it sets the raster scale).
    model_gimbal_beta : float
        Offset angle of the model's offset four-axis gimbal, rad, in (0, pi/2] (30 deg).
    dcm_k_from_model_mount : ndarray (3, 3)
        Passive DCM, model gimbal mount axes -> camera axes k (the image frame the model's
        attitude is taken in): how the model gimbal stands in front of the camera.
    """

    model_scale: float = 120.0
    perspective_range: float = 800.0 * FOOT
    range_min: float = 300.0 * FOOT
    range_max: float = 45000.0 * FOOT
    target_size: float = 49.0 * FOOT
    camera_zoom_ratio: float = 15.0
    camera_focal_max: float = 375.0 * MM
    projector_zoom_ratio: float = 10.0
    projector_zoom_margin: float = 1.01
    projector_magnification_max: float = 40.0
    model_gimbal_beta: float = 30.0 * DEG
    dcm_k_from_model_mount: np.ndarray = field(
        default_factory=lambda: np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))

    def __post_init__(self):
        for name in ("model_scale", "perspective_range", "range_min", "target_size", "camera_focal_max",
                     "projector_magnification_max"):
            require_positive(name, getattr(self, name))
        if self.range_max <= self.range_min:
            raise DualdomeInputError(f"range_max: must exceed range_min, got {self.range_max:g} m")
        for name in ("camera_zoom_ratio", "projector_zoom_ratio", "projector_zoom_margin"):
            if require_positive(name, getattr(self, name)) < 1.0:
                raise DualdomeInputError(f"{name}: must be >= 1, got {getattr(self, name):g}")
        require_in_range("model_gimbal_beta", self.model_gimbal_beta, 0.0, 0.5 * math.pi, lo_open=True)
        object.__setattr__(self, "dcm_k_from_model_mount",
                           require_rotation("dcm_k_from_model_mount", self.dcm_k_from_model_mount))

    @classmethod
    def from_data(cls, data: dict | None = None, **overrides) -> "TargetImageChain":
        """The chain in ``data`` (default: the packaged projection.toml); keywords override fields."""
        d = (data or load_projection_data())["target"]["image"]
        kw = dict(model_scale=d["model_scale"], perspective_range=d["perspective_range_ft"] * FOOT,
                  range_min=d["range_min_ft"] * FOOT, range_max=d["range_max_ft"] * FOOT,
                  target_size=d["target_size_ft"] * FOOT, camera_zoom_ratio=d["camera_zoom_ratio"],
                  camera_focal_max=d["camera_focal_max_mm"] * MM, projector_zoom_ratio=d["projector_zoom_ratio"],
                  projector_zoom_margin=d["projector_zoom_margin"],
                  projector_magnification_max=d["projector_magnification_max"],
                  model_gimbal_beta=d["model_gimbal_beta_deg"] * DEG)
        kw.update(overrides)
        return cls(**kw)

    @property
    def camera_distance(self) -> float:
        """Camera-to-model distance, m: the perspective range at model scale."""
        return self.perspective_range / self.model_scale

    @property
    def projector_magnification_min(self) -> float:
        """Smallest projector magnification the lens reaches, a ratio (screen image over CRT image)."""
        return self.projector_magnification_max / (self.projector_zoom_ratio * self.projector_zoom_margin)

    def true_visual_angle(self, range_m: float) -> float:
        """Angle (rad) a target of ``target_size`` subtends, broadside, at ``range_m``."""
        return 2.0 * math.atan(0.5 * self.target_size / range_m)
