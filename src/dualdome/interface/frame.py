"""One frame of a station's interface computing (what the paper's central computer ran).

From the own and the other aircraft's states: the relative geometry
(:func:`dualdome.geometry.relative_geometry_nb`); the fourth-axis angle alpha following the
drive law (integrated at the frame step); the sky-Earth gimbal angles, their rate commands
and the lamp-drive position for correct mapping
(:func:`dualdome.interface.sky_earth.sky_earth_commands_nb`); the commanded gimbal
accelerations; the target mirror angles and rates, the model-gimbal angles, the zoom and focus
drives (:func:`dualdome.interface.target.target_commands_nb`). The same kernels as the
interface's classes call, one frame in one call: :func:`commands_frame_nb` fills the
:data:`COMMANDS` fields of a frame record and updates the :data:`MEMORY` record.
"""

from __future__ import annotations

from numba import njit

from ..frames import dcm_from_quat, mat_t_vec3, mat_vec3
from ..geometry import GEOMETRY, dcm_target_from_own_body_nb, los_dot_body_nb, relative_geometry_nb
from ..gimbal.drive_laws import alpha_rate_for_attitude_nb, direction_tiebreak_nb
from ..gimbal.kinematics import (LOCK_MARGIN_COS, dcm_transparency_from_mount_nb, gimbal_accelerations_nb,
                                 inner_angles_nb)
from ..records import Field, Record
from .sky_earth import GIMBALS, SKY_EARTH, sky_earth_commands_nb
from .target import TARGET, target_commands_nb

DRIVE_TIEBREAK = "ses/drive_tiebreak"      # 1 on a frame where the alpha law's phi = 0 tie-break decided


@njit(cache=True)
def interface_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos,
                       other_vel, other_q, alpha, alpha_dot_prev, dt, phi_prev, psi_prev, has_prev,
                       law, gain, cone, gimbal_centre, dcm_body_from_mount, dcm_t_from_ned, beta,
                       screen_radius, transparency_radius, separation, frame):
    """One frame of the station's interface computing, into the record ``frame[0]`` (``frame``: a
    one-element record array holding the :data:`COMMANDS` fields).

    ``own_pos``, ``own_vel``, ``other_pos``, ``other_vel``: ECEF positions (m) and Earth-relative
    ECEF velocities (m/s) of the CGs; ``own_q``, ``other_q``: quaternions local NED -> body;
    ``own_omega`` (rad/s), ``own_omega_dot`` (rad/s^2): the own body rates and accelerations;
    ``own_eye``: the eye point, m, body axes (:func:`dualdome.geometry.relative_geometry_nb`).
    ``alpha_dot_prev``: the previous frame's fourth-axis rate, rad/s; ``dt``: the frame step, s;
    ``phi_prev``, ``psi_prev`` (rad), ``has_prev``: the previous commanded roll and yaw angles
    (continuity); ``law`` (a code), ``gain`` (rad/s), ``cone`` (rad): the drive law
    (:mod:`dualdome.gimbal.drive_laws`); ``beta``: the fourth-axis offset, rad;
    ``gimbal_centre`` (m), ``dcm_body_from_mount``, ``dcm_t_from_ned``, ``screen_radius``,
    ``transparency_radius``, ``separation`` (m): the sky-Earth projector's geometry. Fills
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

# The station's fixed numbers the interface computing needs.
INTERFACE_PARAMS = Record("interface_params", [
    Field("gain", (), "rad/s", "", "drive-law gain K"),
    Field("cone", (), "rad", "", "drive-law cone (90 deg - beta)"),
    Field("beta", (), "rad", "", "fourth-axis offset"),
    Field("screen_radius", (), "m", "", "sphere screen radius"),
    Field("transparency_radius", (), "m", "", "sky-Earth transparency radius"),
    Field("separation", (), "m", "", "sky-Earth hemisphere centres' separation"),
    Field("lens_to_mirror", (), "m", "", "target projector lens -> mirror distance"),
    Field("law", (), "1", "", "drive-law code (dualdome.gimbal.drive_laws)", dtype="i8"),
])

# One frame of the interface computing: the fields of the sky-Earth, target and geometry
# records, and the station's own commands. In the order they are computed (the station's
# non-finite check names the first non-finite one).
COMMANDS = [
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
    *GEOMETRY.fields,
]
INTERFACE_FRAME = Record("interface_frame", COMMANDS)


@njit(cache=True)
def commands_frame_nb(own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel,
                      other_q, dt, memory, params, projectors, chain, frame) -> bool:
    """The station's interface computing for one frame: the :data:`COMMANDS` fields of ``frame[0]``.

    ``own_pos``, ``own_vel``, ``own_q``, ``own_omega``, ``own_omega_dot``, ``own_eye``,
    ``other_pos``, ``other_vel``, ``other_q``: the two aircraft's states (SI, as in
    :func:`interface_frame_nb`); ``dt``: the frame step, s; ``projectors``: a
    :data:`dualdome.facility.projectors.PROJECTORS` record array (the projectors' and the model
    gimbal's mounts: gimbal centre in m, DCMs dimensionless).

    ``frame``: a one-element record array holding the :data:`COMMANDS` fields (the station's
    frame does).

    Advances alpha by ``mem.alpha_dot * dt``, then runs :func:`interface_frame_nb` and
    :func:`dualdome.interface.target.target_commands_nb`, updating the continuity memory
    ``memory[0]`` (``memory``: a :data:`MEMORY` record array); ``params``: an :data:`INTERFACE_PARAMS` record array, ``chain`` a
    :data:`dualdome.interface.target.CHAIN` one. Returns False (and leaves the commands
    unset) when there is no line of sight: the geometry is in the frame for the caller's message.
    """
    f, mem, par, mounts = frame[0], memory[0], params[0], projectors[0]
    alpha = mem.alpha + mem.alpha_dot * dt          # alpha integrated at the frame step
    mem.alpha = alpha
    ok, alpha_dot, los_dot = interface_frame_nb(
        own_pos, own_vel, own_q, own_omega, own_omega_dot, own_eye, other_pos, other_vel, other_q,
        alpha, mem.alpha_dot, dt, mem.phi, mem.psi, mem.has_inner != 0, par.law, par.gain, par.cone,
        mounts.gimbal_centre, mounts.dcm_body_from_mount, mounts.dcm_t_from_ned, par.beta, par.screen_radius,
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
                       mounts.mirror_centre, mounts.dcm_sphere_from_q, par.lens_to_mirror, par.screen_radius, chain,
                       mounts.dcm_k_from_model_mount, frame)
    mem.azimuth = f.mirror_angles[0]
    mem.has_azimuth = 1
    mem.model_phi = f.model_angles[1]
    mem.model_psi = f.model_angles[3]
    mem.has_model = 1
    f.lock_flag = 1 if abs(f.cos_theta) < LOCK_MARGIN_COS else 0
    return True
