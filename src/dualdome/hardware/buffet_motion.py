"""The cockpit's buffet mechanism as hardware: where the buffet puts the pilot's eye.

Paper Sec. 2.2: "The cockpit structure is mounted on a buffet mechanism that moves the pilot's
eye point on a virtual radius arm fixed at the projection screen surface to avoid parallax
errors. The buffet system is capable of producing accelerations up to +-1 g at frequencies up
to 20 Hz." The interface computing (:class:`dualdome.interface.cockpit.BuffetModel`) makes the
acceleration command; this module is what the cockpit then does.

Model (numbers in ``data/buffet.toml`` ``[mechanism]``, all [assumption] but the arm):

* The eye moves on an arc of radius R (the screen radius) about a pivot P on the screen, the
  screen point straight ahead by default (``pivot_azimuth_deg``, ``pivot_elevation_deg``): the
  "virtual radius arm fixed at the projection screen surface". The arc lies in the vertical
  plane through the pivot; positive arc displacement s moves the eye down (sphere +z at the
  default pivot). Sphere axes, from the sphere centre (the design eye point)::

      eye(s) = R (1 - cos(s / R)) p + R sin(s / R) d        p = unit(P), d = unit(down - (down.p) p)

  so the eye stays at distance R from the pivot and the line eye -> pivot turns with the
  cockpit (the straight-ahead scene does not move against the cockpit: the paper's "to avoid
  parallax errors").
* The arc displacement follows the commanded acceleration a (along the arc) through the
  mechanism's centring loop ``s'' = a - 2 zeta_c w_c s' - w_c^2 s`` (a buffet rig holds its
  mean position; w_c = 2 pi x 1 Hz, zeta_c = 0.7 by default, far below the buffet band, so at
  the 10-20 Hz of the buffet ``|s| = |a| / w^2`` within 1 %). The command is held over a frame
  (sent at the frame's start, as every command) and the loop is stepped exactly (matrix
  exponential, :func:`dualdome.hardware.servo.ideal_discretization`).

Size: 1 g at 20 Hz is 0.62 mm of eye travel, at the buffet spectrum's 12 Hz centre 1.7 mm;
seen from the sphere centre that is a parallax of s / R = 0.1-0.3 mrad (0.006-0.016 deg) on
each image (docs/projection.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..data_files import buffet_file
from ..errors import DualdomeInputError, require_in_range, require_positive
from ..units import DEG
from .servo import ideal_discretization
from ..facility.sphere import direction_from_azimuth_elevation_nb


@njit(cache=True)
def buffet_eye_step_nb(state: np.ndarray, accel: float, ad: np.ndarray, b0: np.ndarray, inv_wc2: float,
                       radius: float, pivot_dir: np.ndarray, arc_dir: np.ndarray, eye: np.ndarray) -> None:
    """Advance the arc state one frame under ``accel`` (m/s^2, held); write the eye position into ``eye``.

    The centring loop ``s'' = a - 2 zeta_c w_c s' - w_c^2 s`` is the servo form
    ``s'' = w_c^2 (u - s) - 2 zeta_c w_c s'`` with ``u = a / w_c^2``, stepped exactly.

    Parameters
    ----------
    state : ndarray
        Arc state ``(s, s_dot)``: displacement along the arc, m, and its rate, m/s; shape (2,),
        updated in place.
    accel : float
        Commanded acceleration along the arc, m/s^2, held over the frame.
    ad : ndarray
        Exact state transition of the centring loop over one frame, shape (2, 2), entries in
        ``[[1, s], [1/s, 1]]``: :func:`dualdome.hardware.servo.ideal_discretization`.
    b0 : ndarray
        Its input vector of the held ``u = accel / w_c^2`` (m), shape (2,), entries in ``(1, 1/s)``.
    inv_wc2 : float
        ``1 / w_c^2``, the inverse square of the centring loop's natural frequency, s^2.
    radius : float
        Radius of the arm = of the screen, m.
    pivot_dir : ndarray
        Direction from the sphere centre to the pivot, a unit vector, sphere axes, shape (3,).
    arc_dir : ndarray
        Direction along the arc at the design eye point, a unit vector (down, orthogonal to ``pivot_dir``),
        sphere axes, shape (3,).
    eye : ndarray
        Output: the eye position, m, sphere axes, from the sphere centre; shape (3,), written in place.
    """
    u = accel * inv_wc2
    s0, s1 = state[0], state[1]
    state[0] = ad[0, 0] * s0 + ad[0, 1] * s1 + b0[0] * u
    state[1] = ad[1, 0] * s0 + ad[1, 1] * s1 + b0[1] * u
    angle = state[0] / radius
    a = radius * (1.0 - math.cos(angle))
    b = radius * math.sin(angle)
    for i in range(3):
        eye[i] = a * pivot_dir[i] + b * arc_dir[i]


def _load_mechanism(config: dict | None) -> dict:
    cfg = config
    if cfg is None:
        cfg = buffet_file().model_dump()
    try:
        return dict(cfg["mechanism"])
    except KeyError:
        raise DualdomeInputError("config: buffet configuration lacks [mechanism]") from None


class BuffetEyeMotion:
    """The pilot's eye on the buffet mechanism's virtual radius arm, stepped once a frame.

    Parameters
    ----------
    dt : float
        Frame time, s.
    screen_radius : float
        Radius of the arm = of the screen, m.
    config : dict, optional
        Contents of ``data/buffet.toml`` (that file by default); its ``[mechanism]`` table.
    """

    def __init__(self, dt: float, screen_radius: float, config: dict | None = None):
        m = _load_mechanism(config)
        try:
            fc = require_positive("mechanism.centring_frequency_hz", m["centring_frequency_hz"])
            zc = require_in_range("mechanism.centring_damping_ratio", m["centring_damping_ratio"], 0.0, 2.0,
                                  lo_open=True)
            az = require_in_range("mechanism.pivot_azimuth_deg", m["pivot_azimuth_deg"], -180.0, 180.0)
            el = require_in_range("mechanism.pivot_elevation_deg", m["pivot_elevation_deg"], -60.0, 60.0)
        except KeyError as exc:
            raise DualdomeInputError(f"config: buffet [mechanism] lacks {exc}") from None
        self.dt = require_positive("dt", dt)
        self.radius = require_positive("screen_radius", screen_radius)
        self.centring_frequency = 2.0 * math.pi * fc    # rad/s
        self.centring_damping = zc
        self.pivot_dir = direction_from_azimuth_elevation_nb(az * DEG, el * DEG)
        down = np.array([0.0, 0.0, 1.0])
        d = down - (down @ self.pivot_dir) * self.pivot_dir
        self.arc_dir = d / np.linalg.norm(d)
        self._ad, self._b0, _ = ideal_discretization(self.centring_frequency, zc, self.dt)
        self._inv_wc2 = 1.0 / self.centring_frequency ** 2
        self.state = np.zeros(2)
        self.eye = np.zeros(3)

    @property
    def pivot(self) -> np.ndarray:
        """The arm's pivot on the screen, m, sphere axes."""
        return self.radius * self.pivot_dir

    def reset(self) -> np.ndarray:
        """Back to the design eye point (arc displacement and rate zero); returns the eye (zeros)."""
        self.state[:] = 0.0
        self.eye[:] = 0.0
        return self.eye

    def step(self, accel: float) -> np.ndarray:
        """Advance one frame under the acceleration command ``accel`` (m/s^2) sent at its start;
        returns the eye position (m, sphere axes; the same array, updated in place)."""
        buffet_eye_step_nb(self.state, accel, self._ad, self._b0, self._inv_wc2, self.radius,
                           self.pivot_dir, self.arc_dir, self.eye)
        return self.eye

    def eye_at(self, arc: float) -> np.ndarray:
        """The eye position (m, sphere axes) for arc displacement ``arc`` (m) along the arm."""
        angle = arc / self.radius
        return self.radius * ((1.0 - math.cos(angle)) * self.pivot_dir + math.sin(angle) * self.arc_dir)
