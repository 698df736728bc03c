"""Sky-Earth-sun projector interface computing (paper Sec. 2.4, 4.1): attitude in, hardware commands out.

The projector (paper Figs. 4, 5): two 9-in-radius hemispherical transparencies (sky above,
Earth below) on the innermost (yaw) gimbal of an offset four-axis gimbal whose centre
sits at ``gimbal_centre`` (sphere axes, m) away from the sphere centre; each is lit by a
point lamp; both lamps ride one three-axis rectilinear drive on the inner gimbal.

Frames
------
* sphere (= aircraft body axes, origin at the design eye point);
* mount: fixed in the sphere, ``dcm_body_from_mount``;
* transparency T: the inner gimbal, held inertially fixed; it *stands for* NED through
  the fixed ``dcm_t_from_ned`` (identity by default), so the sky hemisphere is on -z_T.
  ``C = dcm_t_from_mount = dcm_t_from_ned @ dcm_ned_from_body @ dcm_body_from_mount``.

Correct mapping
---------------
A transparency point ``P = c + r u`` (c: hemisphere centre, u: the scene direction, both
in sphere axes) must light the screen point ``S = R u`` (seen from the eye at the centre
in its true direction u). The homothety of ratio ``k = R / (R - r)`` centred at
``L = k c`` maps the transparency sphere onto the screen with ``P -> S`` for every u,
so a point lamp at ``L`` maps the hemisphere exactly (docs/projection.md). Both
hemispheres' lamps then sit at a fixed separation ``k s`` along z_T, and the drive
carriage (their midpoint) must be at ``(k - 1) dcm_t_from_sphere @ gimbal_centre`` in
transparency axes, relative to the gimbal centre.

The sun projector shines from the sky lamp toward the transparency's zenith point
(paper Sec. 2.4: "a mechanical analog of the vector between the light source and
transparency zenith"); by the same homothety its spot lands exactly at the zenith.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite
from ..frames import dcm_from_quat, mat_mul_t3, mat_t_vec3, mat_vec3
from ..gimbal.kinematics import dcm_transparency_from_mount_nb, gimbal_rates_nb, inner_angles_nb
from ..facility.projectors import SkyEarthGeometry, lamp_offsets_nb, mapping_ratio_nb
from ..records import Field, Record

GIMBALS = ("alpha", "phi", "theta", "psi")
XYZ = ("x", "y", "z")

# What sky_earth_commands_nb fills: one frame of sky-Earth-sun commands. The paths are the
# station's log channels of the logged ones.
SKY_EARTH = Record("sky_earth_commands", [
    Field("gimbal_angles", (4,), "rad", "gimbal", "commanded sky-Earth gimbal angles", GIMBALS,
          path="ses/commanded_angles", logged=True),
    Field("gimbal_rates", (4,), "rad/s", "gimbal", "commanded gimbal rates", GIMBALS,
          path="ses/commanded_rates", logged=True),
    Field("cos_theta", (), "1", "", "cos(theta) of the commanded angles (0 at gimbal lock)",
          path="ses/cos_theta", logged=True),
    Field("lamp_position", (3,), "m", "transparency", "commanded lamp-drive carriage position", XYZ,
          path="ses/commanded_lamp", logged=True),
    Field("lamp_rate", (3,), "m/s", "transparency", "commanded lamp-drive carriage rate (seen on the inner "
          "gimbal)", XYZ, path="ses/commanded_lamp_rate"),
    Field("sun_vector", (3,), "m", "transparency", "sun projector: sky lamp -> transparency zenith", XYZ,
          path="ses/sun_vector"),
])


@njit(cache=True)
def sky_earth_commands_nb(dcm_body_from_ned: np.ndarray, omega_body: np.ndarray,
                          alpha: float, alpha_dot: float,
                          phi_prev: float, psi_prev: float, has_prev: bool,
                          gimbal_centre: np.ndarray, dcm_body_from_mount: np.ndarray,
                          dcm_t_from_ned: np.ndarray, beta: float, screen_radius: float,
                          transparency_radius: float, separation: float, commands) -> None:
    """One frame of sky-Earth-sun commands into ``commands[0]``: a one-element :data:`SKY_EARTH`
    record array, or of any record holding its fields (the station's frame does).

    Parameters
    ----------
    dcm_body_from_ned : ndarray
        Own-aircraft attitude, the passive DCM NED -> body, shape (3, 3).
    omega_body : ndarray
        Body rates relative to NED, body axes, rad/s, shape (3,).
    alpha, alpha_dot : float
        Fourth-axis angle (rad) and rate (rad/s), from the drive law.
    phi_prev, psi_prev : float
        Previous frame's roll and yaw gimbal angles, rad (continuity: the new ones are unwrapped
        next to them).
    has_prev : bool
        Whether ``phi_prev`` and ``psi_prev`` hold a previous frame (else the principal angles).
    gimbal_centre : ndarray
        Where the four gimbal axes meet, m, sphere axes, from the sphere centre, shape (3,).
    dcm_body_from_mount : ndarray
        Passive DCM gimbal mount -> sphere (body) axes, shape (3, 3).
    dcm_t_from_ned : ndarray
        Passive DCM NED -> transparency axes (identity: z_T = down), shape (3, 3).
    beta : float
        Offset of the roll axis from the fourth axis, rad, in (0, pi/2].
    screen_radius, transparency_radius, separation : float
        Screen radius R, transparency sphere radius r, hemisphere-centre separation s, m
        (:class:`SkyEarthGeometry`).
    commands : ndarray
        Output record array (see above); every :data:`SKY_EARTH` field is written (SI,
        transparency and gimbal axes as the fields say).
    """
    dcm_sphere_from_t = mat_mul_t3(dcm_body_from_ned, dcm_t_from_ned)
    c = dcm_transparency_from_mount_nb(dcm_body_from_ned, dcm_body_from_mount, dcm_t_from_ned)
    inner = inner_angles_nb(c, alpha, beta, phi_prev, psi_prev, has_prev)
    angles = np.empty(4)
    angles[0] = alpha
    angles[1:] = inner
    # The transparency is inertially fixed and the mount turns with the aircraft, so the
    # transparency turns relative to the mount at minus the body rate.
    omega_t = -mat_vec3(c, mat_t_vec3(dcm_body_from_mount, omega_body))
    rates = gimbal_rates_nb(angles, omega_t, alpha_dot, beta)
    out = commands[0]
    for i in range(4):
        out.gimbal_angles[i] = angles[i]
        out.gimbal_rates[i] = rates[i]
    out.cos_theta = rates[4]
    k = mapping_ratio_nb(screen_radius, transparency_radius)
    lamp = (k - 1.0) * mat_t_vec3(dcm_sphere_from_t, gimbal_centre)
    # The sphere turns at omega_body relative to T: d/dt (C_ts g) = C_ts (omega x g).
    w_cross_g = np.empty(3)
    w_cross_g[0] = omega_body[1] * gimbal_centre[2] - omega_body[2] * gimbal_centre[1]
    w_cross_g[1] = omega_body[2] * gimbal_centre[0] - omega_body[0] * gimbal_centre[2]
    w_cross_g[2] = omega_body[0] * gimbal_centre[1] - omega_body[1] * gimbal_centre[0]
    lamp_rate = (k - 1.0) * mat_t_vec3(dcm_sphere_from_t, w_cross_g)
    # Sun: from the sky lamp to the transparency zenith (-z of NED, in T axes).
    zenith_t = -dcm_t_from_ned[:, 2]
    sky_lamp = lamp + lamp_offsets_nb(screen_radius, transparency_radius, separation)[0]
    for i in range(3):
        out.lamp_position[i] = lamp[i]
        out.lamp_rate[i] = lamp_rate[i]
        centre_i = -0.5 * separation if i == 2 else 0.0
        out.sun_vector[i] = centre_i + transparency_radius * zenith_t[i] - sky_lamp[i]


@dataclass(frozen=True)
class SkyEarthCommands:
    """Sky-Earth-sun commands for one frame (from :meth:`SkyEarthInterface.compute`).

    Attributes
    ----------
    angles : ndarray
        Gimbal angle commands (alpha, phi, theta, psi), rad, shape (4,).
    rates : ndarray
        Their rate commands, rad/s, shape (4,).
    cos_theta : float
        cos(theta), the inner Jacobian determinant, dimensionless; ``|.|`` small = near gimbal lock.
    lamp_position : ndarray
        Lamp-drive carriage, transparency axes, from the gimbal centre, m, shape (3,).
    lamp_rate : ndarray
        Its rate seen on the inner gimbal, m/s, transparency axes, shape (3,).
    sun_vector : ndarray
        Sun projector axis: sky lamp -> transparency zenith, transparency axes, m, shape (3,).
    """

    angles: np.ndarray          # (alpha, phi, theta, psi), rad
    rates: np.ndarray           # their rate commands, rad/s
    cos_theta: float            # inner Jacobian determinant; |.| small = near gimbal lock
    lamp_position: np.ndarray   # drive carriage, transparency axes, from the gimbal centre, m
    lamp_rate: np.ndarray       # m/s, same axes
    sun_vector: np.ndarray      # sky lamp -> transparency zenith, transparency axes, m

    @property
    def sun_direction(self) -> np.ndarray:
        """Unit sun-projector axis, transparency axes."""
        return self.sun_vector / np.linalg.norm(self.sun_vector)


class SkyEarthInterface:
    """Attitude -> sky-Earth-sun projector commands (paper Sec. 4.1), continuous frame to frame.

    ``compute`` keeps the previous frame's roll and yaw gimbal angles so that phi and psi
    stay continuous (unwrapped); :meth:`reset` forgets them.

    Parameters
    ----------
    geometry : SkyEarthGeometry, optional
        The projector's geometry (SI, sphere axes); the packaged data by default.
    """

    def __init__(self, geometry: SkyEarthGeometry | None = None):
        self.geometry = geometry or SkyEarthGeometry.from_data()
        self._prev = None

    def reset(self) -> None:
        """Forget the previous solution (the next frame picks the principal angles)."""
        self._prev = None

    def compute(self, quat_body_from_ned, omega_body, alpha: float, alpha_dot: float = 0.0) -> SkyEarthCommands:
        """Commands for one frame.

        Parameters
        ----------
        quat_body_from_ned : (4,) own attitude, scalar first.
        omega_body : (3,) body rates, rad/s, body axes.
        alpha, alpha_dot : fourth-axis angle (rad) and rate (rad/s) from the drive law.
        """
        q = require_finite("quat_body_from_ned", quat_body_from_ned).reshape(-1)
        if q.size != 4 or abs(np.linalg.norm(q) - 1.0) > 1e-6:
            raise DualdomeInputError(f"quat_body_from_ned: must be a unit 4-vector, got {q!r}")
        w = require_finite("omega_body", omega_body).reshape(-1)
        if w.size != 3:
            raise DualdomeInputError(f"omega_body: must be a 3-vector, got {w.size} values")
        alpha = float(require_finite("alpha", alpha))
        alpha_dot = float(require_finite("alpha_dot", alpha_dot))
        out = self.compute_dcm(dcm_from_quat(q), w, alpha, alpha_dot)
        return out

    def compute_state(self, own, alpha: float, alpha_dot: float = 0.0) -> SkyEarthCommands:
        """:meth:`compute` from a :class:`~dualdome.vehicle.state.VehicleState` ``own`` (the own aircraft).

        ``alpha`` and ``alpha_dot``: fourth-axis angle (rad) and rate (rad/s) from the drive law.
        """
        return self.compute(own.quat_body_from_ned, own.omega_body, alpha, alpha_dot)

    def compute_dcm(self, dcm_body_from_ned: np.ndarray, omega_body: np.ndarray, alpha: float,
                    alpha_dot: float) -> SkyEarthCommands:
        """As :meth:`compute` from a DCM (unchecked arrays; the run calls the same kernel from its frame).

        Parameters
        ----------
        dcm_body_from_ned : ndarray
            Own attitude, the passive DCM NED -> body, shape (3, 3).
        omega_body : ndarray
            Body rates relative to NED, body axes, rad/s, shape (3,).
        alpha, alpha_dot : float
            Fourth-axis angle (rad) and rate (rad/s) from the drive law.
        """
        g = self.geometry
        has_prev = self._prev is not None
        phi_prev, psi_prev = (self._prev if has_prev else (0.0, 0.0))
        buf = SKY_EARTH.empty()
        sky_earth_commands_nb(dcm_body_from_ned, omega_body, alpha, alpha_dot, phi_prev, psi_prev, has_prev,
                              g.gimbal_centre, g.dcm_body_from_mount, g.dcm_t_from_ned, g.beta, g.screen_radius,
                              g.transparency_radius, g.separation, buf)
        out = buf[0]
        angles = out["gimbal_angles"]
        self._prev = (float(angles[1]), float(angles[3]))
        return SkyEarthCommands(angles, out["gimbal_rates"], float(out["cos_theta"]), out["lamp_position"],
                                out["lamp_rate"], out["sun_vector"])

    def sun_beam_half_angle(self, commands: SkyEarthCommands) -> float:
        """Half-angle (rad) of the sun projector's beam that lights a disk of ``sun_disk_diameter``
        for the lamp position of ``commands`` (a frame's :class:`SkyEarthCommands`).

        The disk is the cap of angular radius rho about the zenith on the sky transparency
        (the homothety keeps angles about the centre), seen from the sky lamp.
        """
        g = self.geometry
        rho = 0.5 * g.sun_disk_diameter
        zen = -g.dcm_t_from_ned[:, 2]
        ref = np.array([1.0, 0.0, 0.0]) if abs(zen[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(zen, ref)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(zen, e1)
        lamp = commands.lamp_position + g.lamp_offsets[0]
        centre = np.array([0.0, 0.0, -0.5 * g.separation])
        axis = commands.sun_direction
        worst = 0.0
        for ang in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
            u = math.cos(rho) * zen + math.sin(rho) * (math.cos(ang) * e1 + math.sin(ang) * e2)
            v = centre + g.transparency_radius * u - lamp
            worst = max(worst, math.acos(min(1.0, float(v @ axis) / float(np.linalg.norm(v)))))
        return worst
