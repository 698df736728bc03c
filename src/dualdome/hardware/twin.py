"""One frame of a station's hardware twin: the drives on the commands, then the optics.

From the commands sent at the start of the frame (they ramp at their rate within it): the four
sky-Earth gimbals as rate-augmented servos on the torque-coupled dynamics
(:mod:`dualdome.hardware.ses_gimbals`, RK4 at ``frame_dt / substeps``), the lamp drive and the
two mirror drives as the ideal 25 rad/s, zeta 0.7 second-order servos
(:mod:`dualdome.hardware.servo`, exact over the frame); then the optics
(:func:`dualdome.hardware.optics.projection_errors_nb`) from the *actual* hardware state: the
horizon ray V0 and the target image ray B seen from the eye (where the buffet mechanism put
it), their component differences B - V0 (the paper's Delta X, Y, Z of Fig. 10) and the
rotation vector taking V0 into B, both on sphere axes. :func:`twin_frame_nb` fills the
:data:`TWIN_FIELDS` of a frame record whose commands the interface computing filled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..gimbal.dynamics import inverse_dynamics_nb
from ..records import Field, Record
from .optics import projection_errors_nb
from .servo import ideal_servo_step_nb
from .ses_gimbals import ses_frame_nb, slew_limited_rates_nb

GIMBALS = ("alpha", "phi", "theta", "psi")
DELTA_COMPONENTS = ("dX", "dY", "dZ")
_XYZ = ("x", "y", "z")
_MIRROR = ("azimuth", "elevation")

# The station's fixed numbers the twin needs.
TWIN_PARAMS = Record("twin_params", [
    Field("beta", (), "rad", "", "fourth-axis offset"),
    Field("screen_radius", (), "m", "", "sphere screen radius"),
    Field("transparency_radius", (), "m", "", "sky-Earth transparency radius"),
    Field("separation", (), "m", "", "sky-Earth hemisphere centres' separation"),
    Field("lens_to_mirror", (), "m", "", "target projector lens -> mirror distance"),
    Field("hw_dt", (), "s", "", "hardware integration step"),
    Field("ideal_ad", (2, 2), "1", "", "the ideal lamp and mirror servos' exact state transition over a frame "
          "(position, rate; ad[0, 1] in s, ad[1, 0] in 1/s)"),
    Field("ideal_b0", (2,), "1", "", "their input matrix for the position command (b0[1] in 1/s)"),
    Field("ideal_b1", (2,), "1", "", "their input matrix for the rate command (b1[0] in s)"),
    Field("substeps", (), "1", "", "hardware steps per frame", dtype="i8"),
])

# One frame of the hardware twin and the optics, in the order they are computed.
TWIN_FIELDS = [
    Field("ses_angles", (4,), "rad", "gimbal", "actual gimbal angles", GIMBALS, path="ses/angles", logged=True),
    Field("ses_rates", (4,), "rad/s", "gimbal", "actual gimbal rates", GIMBALS, path="ses/rates", logged=True),
    Field("ses_torques", (4,), "N m", "gimbal", "sky-Earth drive torque", GIMBALS, path="ses/torques",
          logged=True),
    Field("ses_accels", (4,), "rad/s^2", "gimbal", "actual gimbal accelerations", GIMBALS, path="ses/accels",
          logged=True),
    Field("ses_limit_flags", (4,), "1", "gimbal", "limit flags: 1 stall torque, 2 slew curve, 3 both",
          GIMBALS, "i1", path="ses/limit_flags", logged=True),
    Field("tracking_errors", (4,), "rad", "gimbal", "tracking error: command minus actual angle", GIMBALS,
          path="ses/tracking_errors", logged=True),
    Field("lamp", (3,), "m", "transparency", "actual lamp-drive carriage position", _XYZ, path="ses/lamp",
          logged=True),
    Field("mirror", (2,), "rad", "mirror", "actual target mirror beam angles", _MIRROR, path="target/mirror",
          logged=True),
    Field("eye", (3,), "m", "sphere", "pilot's eye moved by the buffet mechanism (on its arm about the screen "
          "point ahead), from the sphere centre; V0 and B are seen from it", _XYZ, path="cockpit/eye", logged=True),
    Field("v0", (3,), "1", "sphere", "horizon-scene ray V0 from the eye (unit)", _XYZ, path="display/v0",
          logged=True),
    Field("b", (3,), "1", "sphere", "target-image ray B from the eye (unit)", _XYZ, path="display/b",
          logged=True),
    Field("delta_rotation", (3,), "rad", "sphere", "rotation vector of the smallest rotation taking the "
          "horizon ray V0 into the target-image ray B (its norm: the total separation)", DELTA_COMPONENTS,
          path="display/delta_rotation", logged=True),
    Field("delta_components", (3,), "rad", "sphere", "the paper's Delta X, Y, Z (Sec. 8.3): component "
          "differences B - V0 of the unit target-image and horizon rays (dimensionless; an angle in rad to "
          "first order)", DELTA_COMPONENTS, path="display/delta_components", logged=True),
]
TWIN = Record("twin_frame", TWIN_FIELDS)


@njit(cache=True)
def optics_frame_nb(ses, ideal_state, params, projectors, eye, frame) -> None:
    """The :data:`TWIN_FIELDS` of ``frame[0]`` from the hardware state and this frame's commands.

    ``ses``: the sky-Earth gimbals' state (:mod:`dualdome.hardware.ses_gimbals`, SI: rad,
    rad/s, N m); ``ideal_state``: (5, 2) positions and rates of the lamp (m) and mirror (rad)
    drives; ``frame``: a one-element record array holding those fields and the commands' (the
    station's frame); ``params``: a :data:`TWIN_PARAMS` record array; ``projectors``: a
    :data:`dualdome.facility.projectors.PROJECTORS` record array (the projectors' mounts, m).

    The optics (:func:`dualdome.hardware.optics.projection_errors_nb`) trace the actual
    gimbal angles, lamp position and mirror angles toward this frame's line of sight, and
    see V0 and B from ``eye`` (m, sphere axes: where the buffet mechanism put the pilot's eye).
    """
    f, par, mounts = frame[0], params[0], projectors[0]
    angles = ses[0:4].copy()
    lamp = ideal_state[0:3, 0].copy()
    mirror = ideal_state[3:5, 0].copy()
    optics = projection_errors_nb(angles, lamp, mirror, f.los_ned.copy(), eye, mounts.gimbal_centre,
                                  mounts.dcm_body_from_mount, mounts.dcm_t_from_ned, par.beta,
                                  par.transparency_radius, par.separation, mounts.mirror_centre,
                                  mounts.dcm_sphere_from_q, par.lens_to_mirror, par.screen_radius)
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
def twin_frame_nb(start, ses, ses_params, ideal_state, params, projectors, eye, frame) -> None:
    """One frame of the hardware twin with the servo models, then the optics, into ``frame[0]``.

    ``start``: the previous frame (a record array holding the interface's commands: they were
    sent at the start of this frame and ramp at their rates within it; the rate commands are
    clipped to the drives' slew rates); ``ses`` (SES state) and ``ideal_state`` (lamp and
    mirror servos, (5, 2)) are advanced in place; ``eye`` (m, sphere axes) is the pilot's eye
    at the frame's end, seen from by the optics; ``frame``: this frame (its commands and line
    of sight already computed). ``ses_params``: the gimbal drives' parameter rows
    (:mod:`dualdome.hardware.ses_gimbals`); ``params``: a :data:`TWIN_PARAMS` record array (with the
    exact discretisation of the ideal servos over a frame, :func:`dualdome.hardware.servo.ideal_discretization`);
    ``projectors``: a :data:`dualdome.facility.projectors.PROJECTORS` record array (the projectors' mounts, m).
    """
    s, par = start[0], params[0]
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
    new_ideal = ideal_servo_step_nb(ideal_state, position, rate, par.ideal_ad, par.ideal_b0, par.ideal_b1)
    for i in range(5):                 # element by element: a 2-D slice assignment compiles numba's
        for j in range(2):             # shape-mismatch message machinery, about 2 s of a first run
            ideal_state[i, j] = new_ideal[i, j]
    optics_frame_nb(ses, ideal_state, params, projectors, eye, frame)


@njit(cache=True)
def twin_on_commands_nb(ses, ses_params, ideal_state, params, projectors, eye, frame, perfect, inertias) -> None:
    """Every drive put on ``frame[0]``'s commands, then the optics: the first frame, or perfect servos.

    The sky-Earth gimbals take the commanded angles, rates and accelerations (the rates clipped to
    the drives' slew rates, unless ``perfect``: the hardware cannot start faster than that, while a
    lock start's bounded inverse can ask for about 100 times the body rate); with ``perfect`` the
    drive torques are the inverse dynamics (the torque needed to follow exactly, ``inertias``: the
    four gimbals' inertia rows, kg m^2, :func:`dualdome.gimbal.dynamics.inverse_dynamics_nb`), else
    they are left as they are in ``ses``. The lamp and mirror drives take their commanded positions
    and rates. ``ses``, ``ses_params``, ``ideal_state``, ``params``, ``projectors``, ``eye``, ``frame``
    as in :func:`twin_frame_nb`.
    """
    f, par = frame[0], params[0]
    for i in range(4):
        ses[i] = f.gimbal_angles[i]
        ses[4 + i] = f.gimbal_rates[i]
        ses[12 + i] = f.ses_commanded_accels[i]
    if not perfect:
        limited = slew_limited_rates_nb(ses[4:8].copy(), ses_params)
        for i in range(4):
            ses[4 + i] = limited[i]
    for i in range(3):
        ideal_state[i, 0] = f.lamp_position[i]
        ideal_state[i, 1] = f.lamp_rate[i]
    for i in range(2):
        ideal_state[3 + i, 0] = f.mirror_angles[i]
        ideal_state[3 + i, 1] = f.mirror_rates[i]
    if perfect:
        torques = inverse_dynamics_nb(ses[0:4].copy(), ses[4:8].copy(), ses[12:16].copy(), inertias, par.beta)
        for i in range(4):
            ses[8 + i] = torques[i]
    optics_frame_nb(ses, ideal_state, params, projectors, eye, frame)
