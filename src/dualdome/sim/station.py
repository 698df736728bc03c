"""One station (sphere): interface computing, hardware twin and optics, joined for the simulator.

Per frame, from the own and the other aircraft's states at the end of the frame:

1. **Geometry** (:func:`dualdome.geometry.relative_geometry_nb`): line of sight from the
   pilot's eye, range, range rate, LOS rate.
2. **Interface computing** (what the paper's central computer ran):
   the fourth-axis angle alpha follows the drive law (integrated at the frame step);
   :func:`dualdome.interface.sky_earth.sky_earth_commands_nb` gives the sky-Earth gimbal
   angles, their rate commands and the lamp-drive position for correct mapping;
   :class:`dualdome.interface.target.TargetInterface` gives the target mirror angles and
   rates, the model-gimbal angles, the zoom and focus drives.
3. **Hardware twin**, from the commands sent at the start of the frame (the commands ramp
   at their rate within the frame): the four sky-Earth gimbals as rate-augmented servos
   on the torque-coupled dynamics (:mod:`dualdome.hardware.ses_gimbals`, RK4 at
   ``frame_dt / substeps``), the lamp drive and the two mirror drives as the ideal
   25 rad/s, zeta 0.7 second-order servos (:mod:`dualdome.hardware.servo`, exact over the
   frame). ``servos="perfect"`` puts every drive exactly on its command at the end of the
   frame; the sky-Earth drive torques are then the inverse dynamics (the torque a drive
   would need to follow exactly).
4. **Cockpit drives** (:class:`dualdome.interface.cockpit.CockpitDrives`): instruments,
   attitude-indicator gimbals, buffet and g-suit commands.
5. **Optics** (:func:`dualdome.hardware.optics.projection_errors_nb`): from the *actual*
   hardware state, the horizon ray V0 and the target image ray B seen from the eye (where
   the buffet mechanism put it, :mod:`dualdome.hardware.buffet_motion`, under the buffet
   command sent at the frame's start; the interface computing aims from the design eye
   point, as the facility's did: docs/projection.md); their component differences B - V0
   (the paper's Delta X, Y, Z of Fig. 10, rad to first order) and the rotation vector
   taking V0 into B (rad), both on sphere axes.

The fourth axis starts at ``alpha0``, by default the alpha minimising |theta| for the own
aircraft's initial attitude. Frames whose commanded angles are within the gimbal-lock margin
(``|cos theta| < LOCK_MARGIN_COS``; the rates there come from the bounded regularised inverse)
are flagged in ``ses/lock_flag``; the rate commands fed to the sky-Earth servos are clipped to
the drives' slew rates. One isfinite pass over the frame array (commands, hardware state,
optics) ends each frame: a NaN or infinity raises :class:`dualdome.errors.NonFiniteError`
naming its channel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, NonFiniteError, require_in_range, require_positive
from ..frames import dcm_from_quat, mat_t_vec3, mat_vec3
from ..geometry import GEOMETRY, dcm_target_from_own_body_nb, los_dot_body_nb, relative_geometry_nb
from ..gimbal.drive_laws import alpha_rate_for_attitude_nb, direction_tiebreak_nb, make_law
from ..gimbal.dynamics import inverse_dynamics_nb
from ..gimbal.kinematics import (LOCK_MARGIN_COS, dcm_transparency_from_mount_nb, gimbal_accelerations_nb,
                                 inner_angles_nb, min_theta_nb)
from ..interface.sky_earth import SKY_EARTH, sky_earth_commands_nb
from ..hardware.buffet_motion import BuffetEyeMotion
from ..facility.projectors import SkyEarthGeometry, TargetProjectorGeometry
from ..hardware.optics import projection_errors_nb
from ..hardware.servo import REFERENCE_WN, REFERENCE_ZETA, ideal_discretization, ideal_servo_step_nb
from ..hardware.ses_gimbals import ses_frame_nb, slew_limited_rates_nb
from ..interface.cockpit import COCKPIT
from ..interface.target import TARGET, TargetInterface, target_commands_nb
from ..facility.lenses import TargetImageChain
from ..paper_tables import OFFSET_BETA
from ..vehicle.state import VehicleState
from ..records import ALL_FINITE, Field, Record, first_nonfinite_nb
from .channels import (DELTA_COMPONENTS, DELTA_DIFFERENCES, DELTA_ROTATION, DRIVE_TIEBREAK, GIMBALS, SES_ACCELS,
                       SES_ANGLES, SES_COMMANDED_ANGLES, SES_COMMANDED_RATES, SES_RATES, SES_TORQUES, station_path)
from .recorder import Channel

SERVO_SOURCE = "servo data file (data/ses_servos.toml)"



@njit(cache=True)
def interface_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos,
                       other_vel, other_q, alpha, alpha_dot_prev, dt, phi_prev, psi_prev, has_prev,
                       law, gain, cone, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned, beta,
                       screen_radius, transparency_radius, separation, frame):
    """One frame of the station's interface computing, into the frame record ``frame[0]``.

    ``own_pos``, ``own_vel``, ``other_pos``, ``other_vel``: ECEF positions (m) and Earth-relative
    ECEF velocities (m/s) of the CGs (:func:`dualdome.geometry.relative_geometry_nb`). Fills
    the geometry (:data:`dualdome.geometry.GEOMETRY`), the sky-Earth commands
    (:data:`dualdome.interface.sky_earth.SKY_EARTH`) and the commanded gimbal accelerations
    of ``f``.

    Returns ``(line_of_sight, alpha_dot, los_dot)``: whether the geometry is finite with a
    nonzero range, the new fourth-axis rate (rad/s) and d(unit LOS)/dt in body axes (1/s).
    ``alpha`` is the fourth-axis angle already advanced to this frame; the drive law is
    evaluated at it and the sky-Earth commands use the rate it gives.
    """
    ok = relative_geometry_nb(own_pos, own_vel, own_q, own_omega, own_eye, other_pos, other_vel, other_q, frame)
    c_bn = dcm_from_quat(own_q)
    c = dcm_transparency_from_mount_nb(c_bn, dcm_body_from_mount, dcm_t_from_ned)
    inner = inner_angles_nb(c, alpha, beta, phi_prev, psi_prev, has_prev)
    alpha_dot = alpha_rate_for_attitude_nb(law, gain, cone, c, beta, inner[1], inner[0])
    sky_earth_commands_nb(c_bn, own_omega, alpha, alpha_dot, phi_prev, psi_prev, has_prev, gimbal_centre,
                          dcm_body_from_mount, dcm_t_from_ned, beta, screen_radius, transparency_radius,
                          separation, frame)
    f = frame[0]
    # Commanded accelerations: the transparency's angular acceleration relative to the mount
    # is minus the body's (mount axes turned into transparency axes), plus alpha's change.
    omega_dot_t = -mat_vec3(c, mat_t_vec3(dcm_body_from_mount, own_omega_dot))
    alpha_ddot = (alpha_dot - alpha_dot_prev) / dt if dt > 0.0 else 0.0
    accels = gimbal_accelerations_nb(f.gimbal_angles.copy(), f.gimbal_rates.copy(), omega_dot_t, alpha_ddot,
                                     beta)
    for i in range(4):
        f.ses_commanded_accels[i] = accels[i]
    return ok, alpha_dot, los_dot_body_nb(frame)


# The interface computing's memory of a station, kept between frames (continuity of the
# drive law's alpha and of the gimbal solutions).
MEMORY = Record("station_memory", [
    Field("alpha", (), "rad", "gimbal", "fourth-axis angle"),
    Field("alpha_dot", (), "rad/s", "gimbal", "fourth-axis rate from the drive law"),
    Field("phi", (), "rad", "gimbal", "previous commanded roll gimbal angle"),
    Field("psi", (), "rad", "gimbal", "previous commanded yaw gimbal angle"),
    Field("azimuth", (), "rad", "mirror", "previous target mirror azimuth (branch continuity)"),
    Field("model_phi", (), "rad", "gimbal", "previous model roll gimbal angle"),
    Field("model_psi", (), "rad", "gimbal", "previous model yaw gimbal angle"),
    Field("has_inner", (), "1", "", "1: phi, psi hold a previous frame's", dtype="i1"),
    Field("has_azimuth", (), "1", "", "1: azimuth holds a previous frame's", dtype="i1"),
    Field("has_model", (), "1", "", "1: model_phi, model_psi hold a previous frame's", dtype="i1"),
])

# The station's fixed numbers the frame kernels need.
PARAMS = Record("station_params", [
    Field("gain", (), "rad/s", "", "drive-law gain K"),
    Field("cone", (), "rad", "", "drive-law cone (90 deg - beta)"),
    Field("beta", (), "rad", "", "fourth-axis offset"),
    Field("screen_radius", (), "m", "", "sphere screen radius"),
    Field("transparency_radius", (), "m", "", "sky-Earth transparency radius"),
    Field("separation", (), "m", "", "sky-Earth hemisphere centres' separation"),
    Field("lens_to_mirror", (), "m", "", "target projector lens -> mirror distance"),
    Field("hw_dt", (), "s", "", "hardware integration step"),
    Field("law", (), "1", "", "drive-law code (dualdome.gimbal.drive_laws)", dtype="i8"),
    Field("substeps", (), "1", "", "hardware steps per frame", dtype="i8"),
])

# One frame of a station: every recorded value but the cockpit's, and what the next frame's
# hardware needs (the commands sent at its start). Declared once: the log channels, the
# values by path and the names in the non-finite check come from here. The float fields are
# in the order the frame is computed, so the first non-finite one names where it began. The
# interface's kernels fill their own records' fields of it (sky-Earth, target, geometry).
_LAMP = ("x", "y", "z")
_MIRROR = ("azimuth", "elevation")
FRAME_COMMANDS = [
    *SKY_EARTH.fields,
    Field("ses_commanded_accels", (4,), "rad/s^2", "gimbal", "commanded gimbal accelerations", GIMBALS,
          path="ses/commanded_accels"),
    *TARGET.fields,
    Field("drive_tiebreak", (), "1", "", "1: the fourth-axis law commanded a nonzero rate whose sign came "
          "from its sin(phi) = 0 tie-break (|sin phi| <= 1e-12), not from sin(phi)", dtype="i1",
          path=DRIVE_TIEBREAK, logged=True),
    Field("lock_flag", (), "1", "", f"1: commanded angles within the lock margin, |cos theta| < "
          f"{LOCK_MARGIN_COS:g} (rates from the regularised, bounded inverse)", dtype="i1",
          path="ses/lock_flag", logged=True),
]
FRAME_HARDWARE = [
    Field("ses_angles", (4,), "rad", "gimbal", "actual gimbal angles", GIMBALS, path=SES_ANGLES, logged=True),
    Field("ses_rates", (4,), "rad/s", "gimbal", "actual gimbal rates", GIMBALS, path=SES_RATES, logged=True),
    Field("ses_torques", (4,), "N m", "gimbal", "sky-Earth drive torque", GIMBALS, path=SES_TORQUES,
          logged=True),
    Field("ses_accels", (4,), "rad/s^2", "gimbal", "actual gimbal accelerations", GIMBALS, path=SES_ACCELS,
          logged=True),
    Field("ses_limit_flags", (4,), "1", "gimbal", "limit flags: 1 stall torque, 2 slew curve, 3 both",
          GIMBALS, "i1", path="ses/limit_flags", logged=True),
    Field("tracking_errors", (4,), "rad", "gimbal", "tracking error: command minus actual angle", GIMBALS,
          path="ses/tracking_errors", logged=True),
    Field("lamp", (3,), "m", "transparency", "actual lamp-drive carriage position", _LAMP, path="ses/lamp",
          logged=True),
    Field("mirror", (2,), "rad", "mirror", "actual target mirror beam angles", _MIRROR, path="target/mirror",
          logged=True),
    Field("eye", (3,), "m", "sphere", "pilot's eye moved by the buffet mechanism (on its arm about the screen "
          "point ahead), from the sphere centre; V0 and B are seen from it", _LAMP, path="cockpit/eye", logged=True),
    Field("v0", (3,), "1", "sphere", "horizon-scene ray V0 from the eye (unit)", _LAMP, path="display/v0",
          logged=True),
    Field("b", (3,), "1", "sphere", "target-image ray B from the eye (unit)", _LAMP, path="display/b",
          logged=True),
    Field("delta_rotation", (3,), "rad", "sphere", "rotation vector of the smallest rotation taking the "
          "horizon ray V0 into the target-image ray B (its norm: the total separation)", DELTA_COMPONENTS,
          path=DELTA_ROTATION, logged=True),
    Field("delta_components", (3,), "rad", "sphere", "the paper's Delta X, Y, Z (Sec. 8.3): component "
          "differences B - V0 of the unit target-image and horizon rays (dimensionless; an angle in rad to "
          "first order)", DELTA_COMPONENTS, path=DELTA_DIFFERENCES, logged=True),
]
FRAME = Record("station_frame", FRAME_COMMANDS + list(GEOMETRY.fields) + FRAME_HARDWARE)
FRAME_DTYPE = FRAME.dtype                 # globals, for the kernels
FRAME_FLOAT_WORDS = FRAME.float_words

# What station_frame_nb returns besides the index of the first non-finite float word of the frame.
FRAME_OK = ALL_FINITE
FRAME_NO_LINE_OF_SIGHT = -2


@njit(cache=True)
def commands_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel,
                      other_q, dt, memory, params, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned,
                      mirror_centre, dcm_sphere_from_q, chain, dcm_k_from_model_mount, words) -> bool:
    """The station's interface computing for one frame: the commands and geometry of the frame.

    ``words``: the frame's float64 words (``FRAME.words`` of them; viewed here as the
    :data:`FRAME` record: numpy takes microseconds to make a record array, numba nothing).

    Advances alpha by ``mem.alpha_dot * dt``, then runs :func:`interface_frame_nb` and
    :func:`dualdome.interface.target.target_commands_nb`, updating the continuity memory
    ``memory[0]`` (:data:`MEMORY`); ``params``: a :data:`PARAMS` record, ``chain`` a
    :data:`dualdome.interface.target.CHAIN` one. Returns False (and leaves the commands
    unset) when there is no line of sight: the geometry is in the frame for the caller's message.
    """
    frame = words.view(FRAME_DTYPE)
    f, mem, par = frame[0], memory[0], params[0]
    alpha = mem.alpha + mem.alpha_dot * dt          # alpha integrated at the frame step
    mem.alpha = alpha
    ok, alpha_dot, los_dot = interface_frame_nb(
        own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel, other_q,
        alpha, mem.alpha_dot, dt, mem.phi, mem.psi, mem.has_inner != 0, par.law, par.gain, par.cone,
        gimbal_centre, dcm_body_from_mount, dcm_t_from_ned, par.beta, par.screen_radius,
        par.transparency_radius, par.separation, frame)
    if not ok:
        return False
    mem.alpha_dot = alpha_dot
    angles = f.gimbal_angles
    # angles[1], angles[2] are the phi, theta the law was evaluated at (same alpha, same resolution).
    f.drive_tiebreak = 1 if alpha_dot != 0.0 and direction_tiebreak_nb(angles[2], angles[1]) else 0
    mem.phi = angles[1]
    mem.psi = angles[3]
    mem.has_inner = 1
    target_commands_nb(f.los_body.copy(), los_dot, f.range, dcm_target_from_own_body_nb(frame), mem.azimuth,
                       mem.has_azimuth != 0, 0.0, False, mem.model_phi, mem.model_psi, mem.has_model != 0,
                       mirror_centre, dcm_sphere_from_q, par.lens_to_mirror, par.screen_radius, chain,
                       dcm_k_from_model_mount, frame)
    mem.azimuth = f.mirror_angles[0]
    mem.has_azimuth = 1
    mem.model_phi = f.model_angles[1]
    mem.model_psi = f.model_angles[3]
    mem.has_model = 1
    f.lock_flag = 1 if abs(f.cos_theta) < LOCK_MARGIN_COS else 0
    return True


@njit(cache=True)
def optics_frame_nb(ses, ideal_state, params, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned,
                    mirror_centre, dcm_sphere_from_q, eye, words) -> None:
    """The hardware part of the frame (its float64 ``words``) from the hardware state and this frame's commands.

    The optics (:func:`dualdome.hardware.optics.projection_errors_nb`) trace the actual
    gimbal angles, lamp position and mirror angles toward this frame's line of sight, and
    see V0 and B from ``eye`` (m, sphere axes: where the buffet mechanism put the pilot's eye).
    """
    f, par = words.view(FRAME_DTYPE)[0], params[0]
    angles = ses[0:4].copy()
    lamp = ideal_state[0:3, 0].copy()
    mirror = ideal_state[3:5, 0].copy()
    optics = projection_errors_nb(angles, lamp, mirror, f.los_ned.copy(), eye, gimbal_centre,
                                  dcm_body_from_mount, dcm_t_from_ned, par.beta, par.transparency_radius,
                                  par.separation, mirror_centre, dcm_sphere_from_q, par.lens_to_mirror,
                                  par.screen_radius)
    for i in range(4):
        f.ses_angles[i] = ses[i]
        f.ses_rates[i] = ses[4 + i]
        f.ses_torques[i] = ses[8 + i]
        f.ses_accels[i] = ses[12 + i]
        f.ses_limit_flags[i] = np.int8(ses[16 + i])
        f.tracking_errors[i] = f.gimbal_angles[i] - angles[i]
    for i in range(3):
        f.lamp[i] = lamp[i]
        f.eye[i] = eye[i]
        f.v0[i] = optics[0, i]
        f.b[i] = optics[1, i]
        f.delta_rotation[i] = optics[2, i]
        f.delta_components[i] = optics[3, i]
    for i in range(2):
        f.mirror[i] = mirror[i]


@njit(cache=True)
def station_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel,
                     other_q, dt, memory, params, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned,
                     mirror_centre, dcm_sphere_from_q, chain, dcm_k_from_model_mount, ses, ses_params,
                     ideal_state, ideal_ad, ideal_b0, ideal_b1, start, eye, words) -> int:
    """One whole frame with the hardware servo models: commands, hardware, optics, into ``words``.

    ``words`` are the float64 words of the :data:`FRAME` record to fill; ``start`` those of
    the previous frame (its commands were sent at the start of this frame and
    ramp at their rates within it; the rate commands are clipped to the drives' slew rates);
    ``ses`` (SES state) and ``ideal_state`` (lamp and mirror servos, (5, 2)) are advanced in
    place; ``eye`` (m, sphere axes) is the pilot's eye at the frame's end, seen from by the
    optics. Returns ``FRAME_OK``; ``FRAME_NO_LINE_OF_SIGHT`` (nothing but the
    geometry and alpha moved); or the index of the first non-finite word (one isfinite pass
    over commands, geometry, hardware state and optics).
    """
    if not commands_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos,
                             other_vel, other_q, dt, memory, params, gimbal_centre, dcm_body_from_mount,
                             dcm_t_from_ned, mirror_centre, dcm_sphere_from_q, chain, dcm_k_from_model_mount,
                             words):
        return FRAME_NO_LINE_OF_SIGHT
    s, par = start.view(FRAME_DTYPE)[0], params[0]
    commands = np.empty(8)
    for i in range(4):
        commands[i] = s.gimbal_angles[i]
        commands[4 + i] = s.gimbal_rates[i]
    commands[4:8] = slew_limited_rates_nb(commands[4:8], ses_params)
    new_ses = ses_frame_nb(ses, commands, ses_params, par.hw_dt, par.substeps)
    ses[:] = new_ses
    position = np.empty(5)
    rate = np.empty(5)
    for i in range(3):
        position[i] = s.lamp_position[i]
        rate[i] = s.lamp_rate[i]
    for i in range(2):
        position[3 + i] = s.mirror_angles[i]
        rate[3 + i] = s.mirror_rates[i]
    new_ideal = ideal_servo_step_nb(ideal_state, position, rate, ideal_ad, ideal_b0, ideal_b1)
    ideal_state[:, :] = new_ideal
    optics_frame_nb(ses, ideal_state, params, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned,
                    mirror_centre, dcm_sphere_from_q, eye, words)
    return first_nonfinite_nb(words, FRAME_FLOAT_WORDS)


class DomeStation:
    """Interface computing, hardware twin and optics of one sphere.

    Parameters
    ----------
    name : str
        The vehicle (and sphere) it belongs to.
    frame_dt : float
        Frame period, s (the simulator's); the hardware steps at ``frame_dt / substeps``.
    beta : float
        Fourth-axis offset, rad (paper: 30 deg).
    law : str
        Fourth-axis drive law (``eq4``, ``eq3``, ``eq2``, ``eq2c``, ``frozen``).
    gain : float
        Drive-law gain K, rad/s.
    servos : {"model", "perfect"}
        The hardware servo models, or every drive exactly on its command.
    substeps : int
        Hardware integration steps per frame (the sky-Earth gimbal RK4).
    alpha0 : float or None
        Initial fourth-axis angle, rad. None (the default): the alpha that minimises
        |theta| for the own vehicle's initial attitude (``min_theta_nb``), computed in
        :meth:`initialize`; the start is then as far from gimbal lock as the attitude allows.
    ses_params : SesGimbalParams, optional
        Inertias, drives and gains of the sky-Earth gimbals (default: the data files).
    projection : dict, optional
        Projection data (default: ``data/projection.toml``).
    """

    def __init__(self, name: str, *, frame_dt: float, beta: float = OFFSET_BETA,
                 law: str = "eq4", gain: float = 1.0, servos: str = "model", substeps: int = 8,
                 alpha0: float | None = None, ses_params=None, projection: dict | None = None):
        from ..hardware.ses_gimbals import STATE_SIZE, SesGimbalParams, check_params_array, check_step

        self.name = name
        self.frame_dt = require_positive("frame_dt", frame_dt)
        self.beta = require_in_range("beta", beta, 0.0, 0.5 * math.pi, lo_open=True)
        if self.beta >= 0.5 * math.pi:
            raise DualdomeInputError("beta: must be < 90 deg: at 90 deg the drive laws' cone (90 deg - beta) "
                                     "is 0, where Eqs. (3) and (4) are not defined")
        self.law = make_law(law, require_positive("gain", gain, allow_zero=True), 0.5 * math.pi - self.beta)
        if servos not in ("model", "perfect"):
            raise DualdomeInputError(f"servos: must be 'model' or 'perfect', got {servos!r}")
        self.perfect = servos == "perfect"
        if not isinstance(substeps, int) or substeps < 1:
            raise DualdomeInputError(f"substeps: must be an integer >= 1, got {substeps!r}")
        self.substeps = substeps
        self.alpha0 = None if alpha0 is None else float(require_in_range("alpha0", alpha0, -4 * math.pi,
                                                                          4 * math.pi))
        # Geometry of both projectors, with this station's beta.
        self.ses_geometry = SkyEarthGeometry.from_data(projection, beta=self.beta)
        self.target_geometry = TargetProjectorGeometry.from_data(projection)
        self.target_interface = TargetInterface(self.target_geometry, TargetImageChain.from_data(projection))
        # Hardware: sky-Earth gimbals and the ideal servos of lamp (3) and mirror (2) drives.
        self.ses_params = ses_params or SesGimbalParams.design(beta=self.beta)
        self._params = check_params_array(self.ses_params.to_array())
        self._inertias = np.ascontiguousarray(self.ses_params.inertias, dtype=float)
        self.hw_dt = self.frame_dt / self.substeps
        if not self.perfect:
            try:
                check_step(self.hw_dt, self._params)
            except DualdomeInputError as exc:
                raise DualdomeInputError(f"hardware_substeps: {substeps} per {self.frame_dt:g} s frame "
                                         f"gives a step of {self.hw_dt:g} s; {exc}") from None
        self._state_size = STATE_SIZE
        # Lamp and mirror drives: the ideal second-order servo of Sec. 8.2, exact over a frame.
        self._ideal = ideal_discretization(REFERENCE_WN, REFERENCE_ZETA, self.frame_dt)
        from ..interface.cockpit import CockpitDrives

        self.cockpit = CockpitDrives(self.frame_dt)
        # The buffet mechanism moves the pilot's eye (sphere axes) on its arm about the screen.
        self.buffet_eye = BuffetEyeMotion(self.frame_dt, self.ses_geometry.screen_radius)
        g, tg = self.ses_geometry, self.target_geometry
        self._par = PARAMS.new()
        for field, value in (("law", self.law.code), ("gain", self.law.gain), ("cone", self.law.cone),
                             ("beta", self.beta), ("screen_radius", g.screen_radius),
                             ("transparency_radius", g.transparency_radius), ("separation", g.separation),
                             ("lens_to_mirror", tg.lens_to_mirror), ("hw_dt", self.hw_dt),
                             ("substeps", self.substeps)):
            self._par[0][field] = value
        self._mem = MEMORY.new()
        self._read_frame = FRAME.reader(name)
        self._read_cockpit = COCKPIT.reader(name)

    # ------------------------------------------------------------------ channels

    def channels(self) -> list[Channel]:
        """Every channel this station records (full log paths)."""
        slew = tuple(d.slew_rate for d in self.ses_params.drives)
        stall = tuple(d.stall_torque for d in self.ses_params.drives)
        how = "every drive on its command (perfect servos)" if self.perfect else \
            "rate-augmented servos on the coupled gimbal dynamics"
        torque_note = "inverse dynamics: torque needed to follow exactly" if self.perfect else "drive torque"
        slew_limit = {"limit": slew, "limit_source": SERVO_SOURCE + ", slew rates"}
        # What the frame's declaration cannot know: limits from the servo file, the servo mode.
        overrides = {
            "gimbal_rates": slew_limit,
            "ses_angles": {"description": f"actual gimbal angles ({how})"},
            "ses_rates": slew_limit,
            "ses_torques": {"description": f"sky-Earth {torque_note}", "limit": stall,
                            "limit_source": SERVO_SOURCE + ", stall torques"},
            "lock_flag": {"extra": {"lock_margin_cos": LOCK_MARGIN_COS}},
        }
        return [Channel(path, **kw) for path, kw in FRAME.channels(self.name, overrides)
                + COCKPIT.channels(self.name)]

    # ------------------------------------------------------------------ stepping

    def initialize(self, own: VehicleState, other: VehicleState) -> dict:
        """Commands at t = 0; the hardware starts on them (rates as commanded, within the slew rates).

        With ``alpha0`` None the fourth axis starts at the alpha minimising |theta| for
        ``own``'s attitude (:attr:`alpha_start` holds the angle used).
        """
        mem = self._mem = MEMORY.new()
        g = self.ses_geometry
        if self.alpha0 is None:
            c = dcm_transparency_from_mount_nb(dcm_from_quat(np.asarray(own.quat_body_from_ned, float)),
                                               g.dcm_body_from_mount, g.dcm_t_from_ned)
            self.alpha_start = float(min_theta_nb(c, self.beta)[1])
        else:
            self.alpha_start = self.alpha0
        mem[0]["alpha"] = self.alpha_start
        self.target_interface.reset()
        self.cockpit.attitude_indicator.reset()
        self.cockpit.g_meter.reset()
        self._eye = self.buffet_eye.reset()
        self._buffet_accel = 0.0
        words = self._commands(own, other, 0.0)
        self._ses = np.zeros(self._state_size)
        self._ideal_state = np.empty((5, 2))
        g, tg, ti = self.ses_geometry, self.target_geometry, self.target_interface
        # The arguments of station_frame_nb that stay the same object every frame (the
        # arrays are updated in place), bound once.
        self._frame_args = (mem, self._par, g.gimbal_centre, g.dcm_body_from_mount, g.dcm_t_from_ned,
                            tg.mirror_centre, tg.dcm_sphere_from_q, ti.chain_record,
                            ti.chain.dcm_k_from_model_mount, self._ses, self._params, self._ideal_state,
                            *self._ideal)
        self._hardware_on_commands(words)
        self._check_finite(first_nonfinite_nb(words, FRAME.float_words), own)
        return self._finish(words, own)

    def step(self, own: VehicleState, other: VehicleState, dt: float) -> dict:
        """Advance the hardware over one frame, then make the commands for the next one."""
        if abs(dt - self.frame_dt) > 1e-12 * self.frame_dt:
            raise DualdomeInputError(f"dt: station {self.name} was built for frames of "
                                     f"{self.frame_dt:g} s, got {dt:g} s")
        # The cockpit moves under the buffet command sent at the frame's start.
        self._eye = self.buffet_eye.step(self._buffet_accel)
        if self.perfect:
            words = self._commands(own, other, dt)
            self._ses[20:24] = 0.0
            self._hardware_on_commands(words)
            code = first_nonfinite_nb(words, FRAME.float_words)
        else:
            words = np.empty(FRAME.words)
            code = station_frame_nb(own.position_ecef, own.velocity_ecef, own.quat_body_from_ned, own.omega_body,
                                    own.omega_dot_body, own.eye_body, other.position_ecef, other.velocity_ecef,
                                    other.quat_body_from_ned, dt, *self._frame_args, self._start, self._eye,
                                    words)
            if code == FRAME_NO_LINE_OF_SIGHT:
                self._no_line_of_sight(own, other, words)
        if code != FRAME_OK:
            self._check_finite(code, own)
        return self._finish(words, own)

    def _check_finite(self, code: int, own: VehicleState) -> None:
        """Raise :class:`NonFiniteError` naming the field of the frame's float word ``code`` (``FRAME_OK``: nothing)."""
        if code != FRAME_OK:
            raise NonFiniteError(f"{self.name}/{FRAME.name_of_word(code)}", own.t)

    def _commands(self, own: VehicleState, other: VehicleState, dt: float) -> np.ndarray:
        """Interface computing for the state ``own`` (seeing ``other``): a fresh frame (its float64 words)."""
        g, tg, ti = self.ses_geometry, self.target_geometry, self.target_interface
        words = np.empty(FRAME.words)
        if not commands_frame_nb(own.position_ecef, own.velocity_ecef, own.quat_body_from_ned, own.omega_body,
                                 own.omega_dot_body, own.eye_body, other.position_ecef, other.velocity_ecef,
                                 other.quat_body_from_ned, dt, self._mem, self._par, g.gimbal_centre,
                                 g.dcm_body_from_mount, g.dcm_t_from_ned, tg.mirror_centre, tg.dcm_sphere_from_q,
                                 ti.chain_record, ti.chain.dcm_k_from_model_mount, words):
            self._no_line_of_sight(own, other, words)
        return words

    def _no_line_of_sight(self, own: VehicleState, other: VehicleState, words: np.ndarray):
        # A non-finite geometry is a non-finite state, not a missing line of sight.
        # (only the geometry is set when there is no line of sight; the rest is uninitialised)
        bad = first_nonfinite_nb(words[_GEOMETRY_WORDS], _GEOMETRY_WORDS.stop - _GEOMETRY_WORDS.start)
        self._check_finite(FRAME_OK if bad == FRAME_OK else _GEOMETRY_WORDS.start + bad, own)
        raise DualdomeInputError(f"vehicles: no line of sight from {own.name} to {other.name} "
                                 f"at t = {own.t:g} s (range {float(words[_W['range']][0])!r} m)")

    def _hardware_on_commands(self, words: np.ndarray) -> None:
        """Put the hardware on this frame's commands (the start, or perfect servos), then optics."""
        s, f, ideal = self._ses, words, self._ideal_state
        s[0:4] = f[_W["gimbal_angles"]]
        s[4:8] = f[_W["gimbal_rates"]]
        s[12:16] = f[_W["ses_commanded_accels"]]
        if not self.perfect:
            # The drives cannot start faster than their slew rates (at a lock start the
            # bounded inverse can still ask for ~100 times the body rate).
            s[4:8] = slew_limited_rates_nb(s[4:8].copy(), self._params)
        ideal[0:3, 0] = f[_W["lamp_position"]]
        ideal[3:5, 0] = f[_W["mirror_angles"]]
        ideal[0:3, 1] = f[_W["lamp_rate"]]
        ideal[3:5, 1] = f[_W["mirror_rates"]]
        if self.perfect:
            s[8:12] = inverse_dynamics_nb(s[0:4].copy(), s[4:8].copy(), s[12:16].copy(), self._inertias,
                                          self.beta)
        g, tg = self.ses_geometry, self.target_geometry
        optics_frame_nb(s, ideal, self._par, g.gimbal_centre, g.dcm_body_from_mount,
                        g.dcm_t_from_ned, tg.mirror_centre, tg.dcm_sphere_from_q, self._eye, words)

    def _finish(self, words: np.ndarray, own: VehicleState) -> dict:
        """Keep the frame for the next frame's hardware; step the cockpit; the values by channel path."""
        self._start = words
        ck_words = self.cockpit.step_words(own)
        self._buffet_accel = float(ck_words[_BUFFET_ACCEL_WORD])     # sent to the buffet mechanism next frame
        values = self._read_frame(words)
        values.update(self._read_cockpit(ck_words))
        return values


# The channel paths of the frame's fields under their old names (the report reads some).
SES_ERRORS, SES_FLAGS, SES_COS_THETA, SES_LOCK_FLAG, LAMP_COMMANDED, LAMP, MIRROR_COMMANDED, MIRROR, \
    MODEL_ANGLES, ZOOM, FOCUS, THROW, RANGE_FLAGS, V0, B, ASPECT = (
        FRAME[n].path for n in ("tracking_errors", "ses_limit_flags", "cos_theta", "lock_flag", "lamp_position",
                                "lamp", "mirror_angles", "mirror", "model_angles", "zoom", "focus_extension",
                                "throw", "range_flags", "v0", "b", "aspect_ata"))
# The float64 words of the frame's float fields, by name (Python reads the frame's words).
_W = {f.name: FRAME.words_of(f.name) for f in FRAME.fields if f.dtype == "f8"}
# The buffet acceleration command in the cockpit's record, as a float64 word.
_BUFFET_ACCEL_WORD = COCKPIT.words_of("buffet").start + 1
# The frame's geometry fields, as float64 words (for the check of a frame without a line of sight).
_GEOMETRY_WORDS = slice(FRAME.offsets[GEOMETRY.fields[0].name] // 8,
                        FRAME.offsets[GEOMETRY.fields[-1].name] // 8 + GEOMETRY.fields[-1].size)
