"""Target projector interface computing (paper Sec. 2.3, 4.2): line of sight in, hardware commands out.

Per frame, from the line of sight (eye -> target, sphere axes), the range and the two
aircraft attitudes:

* **mirror angles** ``(A, E)`` (beam azimuth about the tilted azimuth axis, beam elevation)
  that put the image centre on the screen exactly in the line-of-sight direction *from
  the eye*: the mirror is not at the eye, so the beam is aimed at the screen point
  ``S = R los`` from the mirror centre (parallax correction, closed form); A is unwrapped
  against the previous frame (continuous branch); rate commands from the LOS rate;
* **image derotation**: the single mirror turns the image about the line of sight by an
  angle that depends on (A, E); the target *model* is turned in front of the camera so
  that the image seen from the eye has the target's true roll. The model's attitude
  relative to the camera equals the target's attitude relative to the image frame
  ``I = (los, image right, image down)`` on the screen; it is then resolved into offset
  four-gimbal angles of the model gimbal;
* **zoom and focus**: camera zoom (15:1 in focal length) and projector zoom (10:1 in
  magnification, plus a small margin for oblique incidence) driven together, log-evenly
  in range, so the image subtends the target's true visual angle from 300 to 45,000 ft.
  The camera sees the 1/120 model from 800/120 ft, so perspective is right at 800 ft.
  The projector magnification takes out the local magnification of the oblique
  projection; the throw T (varying with mirror motion) sets the focal length that gives
  that magnification, ``f = T/(m + 1)``, and the focus drive the CRT-to-lens distance
  ``s_o = T/m`` (thin lens). See docs/projection.md for the lens-range budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_positive, require_rotation
from ..gimbal.kinematics import inner_angles_nb, min_theta_nb, wrap_to_pi
from ..frames import dot3, mat_mul3, mat_mul_t3, mat_t_vec3
from ..facility.lenses import TargetImageChain
from ..facility.projectors import PROJECTORS, TargetProjectorGeometry, beam_direction_nb
from ..facility.sphere import field_of_view_grid_nb, require_direction, unit_nb
from ..records import Field, Record
from ..units import DEG



@njit(cache=True)
def mirror_command_nb(los: np.ndarray, los_dot: np.ndarray, azimuth_prev: float, has_prev: bool,
                      mirror_centre: np.ndarray, dcm_sphere_from_q: np.ndarray, screen_radius: float) -> np.ndarray:
    """Mirror beam angles and rates for a line of sight from the design eye (sphere centre).

    Returns ``(A, E, A_dot, E_dot, D)``: rad, rad, rad/s, rad/s and the mirror-to-screen
    distance D (m). The beam must go from the mirror centre M to ``S = R los``; in mirror axes
    ``w = Q^T (S - M)``: ``A = atan2(w_y, w_x)``, ``E = atan2(w_z, hypot(w_x, w_y))``.

    Parameters
    ----------
    los : ndarray
        Line of sight from the design eye, a unit vector, sphere axes, shape (3,).
    los_dot : ndarray
        Its rate, sphere axes, 1/s, shape (3,).
    azimuth_prev : float
        Previous frame's beam azimuth A, rad: the new one is unwrapped next to it.
    has_prev : bool
        Whether ``azimuth_prev`` holds a previous frame (else the principal value).
    mirror_centre : ndarray
        The mirror point on both drive axes, m, sphere axes, shape (3,).
    dcm_sphere_from_q : ndarray
        The mirror system's axes: columns x_Q, y_Q and the azimuth axis a (beam into the
        mirror), sphere components; a passive DCM Q -> sphere, shape (3, 3).
    screen_radius : float
        Radius R of the screen, m.
    """
    w = mat_t_vec3(dcm_sphere_from_q, screen_radius * los - mirror_centre)
    wd = mat_t_vec3(dcm_sphere_from_q, screen_radius * los_dot)
    rho2 = w[0] * w[0] + w[1] * w[1]
    rho = math.sqrt(rho2)
    out = np.empty(5)
    out[1] = math.atan2(w[2], rho)
    out[4] = math.sqrt(rho2 + w[2] * w[2])
    if rho <= 1e-12 * screen_radius:
        # On the azimuth axis (the singular point, outside the field of view): any A
        # serves; hold the previous one and command no azimuth rate rather than divide by 0.
        out[0] = azimuth_prev if has_prev else 0.0
        out[2] = 0.0
        out[3] = 0.0
        return out
    az = math.atan2(w[1], w[0])
    if has_prev:
        az = azimuth_prev + wrap_to_pi(az - azimuth_prev)
    out[0] = az
    rho_dot = (w[0] * wd[0] + w[1] * wd[1]) / rho
    out[2] = (w[0] * wd[1] - w[1] * wd[0]) / rho2
    out[3] = (rho * wd[2] - w[2] * rho_dot) / (rho2 + w[2] * w[2])
    return out


@njit(cache=True)
def mirrored_image_axes_nb(azimuth: float, elevation: float, dcm_sphere_from_q: np.ndarray) -> np.ndarray:
    """The projector's image right (row 0) and down (row 1) axes after the mirror, sphere axes.

    Before the mirror they are ``-x_Q`` and ``y_Q`` (the CRT shows the image reversed,
    which the single reflection undoes); the mirror normal is ``unit(a - d)``. Beam angles
    ``azimuth`` (A) and ``elevation`` (E), rad; ``dcm_sphere_from_q``: the DCM Q -> sphere of the mirror
    system's axes (columns x_Q, y_Q, a). Returns (2, 3) unit vectors.
    """
    a = dcm_sphere_from_q[:, 2]
    d = beam_direction_nb(azimuth, elevation, dcm_sphere_from_q)
    m = unit_nb(a - d)
    out = np.empty((2, 3))
    for row in range(2):
        e = -dcm_sphere_from_q[:, 0] if row == 0 else dcm_sphere_from_q[:, 1].copy()
        out[row] = e - 2.0 * dot3(e, m) * m
    return out


@njit(cache=True)
def screen_image_axes_nb(los: np.ndarray, azimuth: float, elevation: float, throw: float,
                         dcm_sphere_from_q: np.ndarray, screen_radius: float) -> np.ndarray:
    """(2, 3) d(direction from centre)/d(tan) for the image's right (row 0) and down (row 1) axes.

    A ray ``tan`` off the axis along the projector's image axis e meets the screen
    displaced by ``T (e' - (n.e')/(n.d) d) tan`` (e' the mirrored axis, n = los the screen
    normal at the image centre, d the beam, T the lens-to-screen throw, the lens being the
    centre of the ray bundle); divided by R this is the angle seen from the centre. The
    rows are tangent to the screen; oblique incidence makes them unequal and not quite
    orthogonal (keystone), which the zoom and derotation laws take into account.

    Parameters
    ----------
    los : ndarray
        Line of sight from the design eye to the image centre, a unit vector, sphere axes, shape (3,).
    azimuth, elevation : float
        Beam angles (A, E) of the mirror, rad.
    throw : float
        Projector lens -> screen distance along the beam, m.
    dcm_sphere_from_q : ndarray
        The mirror system's axes (columns x_Q, y_Q, a), a passive DCM Q -> sphere, shape (3, 3).
    screen_radius : float
        Radius R of the screen, m.

    Returns
    -------
    ndarray
        Shape (2, 3), sphere axes, dimensionless (rad of eye angle per unit tan).
    """
    d = beam_direction_nb(azimuth, elevation, dcm_sphere_from_q)
    mirrored = mirrored_image_axes_nb(azimuth, elevation, dcm_sphere_from_q)
    cos_inc = dot3(los, d)
    out = np.empty((2, 3))
    for row in range(2):
        e = mirrored[row]
        out[row] = (throw / screen_radius) * (e - dot3(los, e) / cos_inc * d)
    return out


@njit(cache=True)
def local_magnification_nb(axes: np.ndarray) -> float:
    """Geometric-mean angular magnification (beam tan -> eye angle) of the image axes, sqrt(area).

    ``axes``: the (2, 3) screen image axes of :func:`screen_image_axes_nb` (dimensionless,
    sphere axes). Returns the ratio (dimensionless).
    """
    c0 = axes[0, 1] * axes[1, 2] - axes[0, 2] * axes[1, 1]
    c1 = axes[0, 2] * axes[1, 0] - axes[0, 0] * axes[1, 2]
    c2 = axes[0, 0] * axes[1, 1] - axes[0, 1] * axes[1, 0]
    return math.sqrt(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2))


@njit(cache=True)
def magnification_samples_nb(directions: np.ndarray, projectors, lens_to_mirror: float,
                             screen_radius: float) -> np.ndarray:
    """(N, 2) local magnification (a ratio) and lens-to-screen throw (m) for each line of sight (rows).

    Parameters
    ----------
    directions : ndarray
        Lines of sight from the design eye, unit vectors, sphere axes, shape (N, 3).
    projectors : ndarray
        A one-element :data:`dualdome.facility.projectors.PROJECTORS` record array; its
        ``mirror_centre`` (the mirror point on both drive axes, m, sphere axes) and
        ``dcm_sphere_from_q`` (the mirror system's axes: columns x_Q, y_Q and the azimuth axis a,
        beam into the mirror, sphere components; a passive DCM Q -> sphere) are read.
    lens_to_mirror : float
        Projector lens exit pupil to mirror centre along a, m.
    screen_radius : float
        Radius R of the screen, m.
    """
    # The mirror's data as record fields and "no previous frame" as a run-time bool: the calls below
    # then have the station frame kernel's argument types and share its compiled code (one compile).
    p = projectors[0]
    n = directions.shape[0]
    out = np.empty((n, 2))
    zero = np.zeros(3)
    for i in range(n):
        los = directions[i]
        no_previous = i < 0
        mc = mirror_command_nb(los, zero, 0.0, no_previous, p.mirror_centre, p.dcm_sphere_from_q, screen_radius)
        throw = lens_to_mirror + mc[4]
        axes = screen_image_axes_nb(los, mc[0], mc[1], throw, p.dcm_sphere_from_q, screen_radius)
        out[i, 0] = local_magnification_nb(axes)
        out[i, 1] = throw
    return out


GIMBALS = ("alpha", "phi", "theta", "psi")
_MIRROR = ("azimuth", "elevation")

# What target_commands_nb fills: one frame of target-projector commands. The paths are the
# station's log channels of the logged ones.
TARGET = Record("target_commands", [
    Field("mirror_angles", (2,), "rad", "mirror", "commanded target mirror beam angles", _MIRROR,
          path="target/commanded_mirror", logged=True),
    Field("mirror_rates", (2,), "rad/s", "mirror", "commanded target mirror beam rates", _MIRROR,
          path="target/commanded_mirror_rate"),
    Field("throw", (), "m", "", "projector lens -> screen throw distance along the beam", path="target/throw",
          logged=True),
    Field("image_rotation", (), "rad", "", "image up from the screen's local up, about the LOS (mirror roll)",
          path="target/image_rotation"),
    Field("model_angles", (4,), "rad", "gimbal", "target model gimbal angles", GIMBALS,
          path="target/model_angles", logged=True),
    Field("camera_focal", (), "m", "", "camera focal length", path="target/camera_focal"),
    Field("projector_focal", (), "m", "", "projector focal length (thin lens: the magnification at the throw)",
          path="target/projector_focal"),
    Field("projector_magnification", (), "1", "", "screen image / CRT image",
          path="target/projector_magnification"),
    Field("focus_extension", (), "m", "", "projector focus extension (CRT-to-lens beyond the focal length)",
          path="target/focus_extension", logged=True),
    Field("zoom", (2,), "1", "", "camera and projector zoom (focal / shortest focal)", ("camera", "projector"),
          path="target/zoom", logged=True),
    Field("range_used", (), "m", "", "range after clamping to the image chain's", path="target/range_used"),
    Field("image_frame", (3, 3), "1", "sphere->image", "dcm_image_from_sphere (rows: los, image right, "
          "image down)", path="target/image_frame"),
    Field("range_flags", (2,), "1", "", "range clamped to 300-45,000 ft; projector zoom at a stop",
          ("range_clamped", "zoom_limited"), "i1", path="target/flags", logged=True),
])

# The lens chain's numbers the kernel needs (TargetImageChain, with the CRT raster scale).
CHAIN = Record("target_image_chain", [
    Field("range_min", (), "m", "", "shortest range the chain shows"),
    Field("range_max", (), "m", "", "longest range the chain shows"),
    Field("perspective_range", (), "m", "", "range the model is seen at by the camera"),
    Field("camera_focal_max", (), "m", "", "camera focal length at its long end"),
    Field("camera_zoom_ratio", (), "1", "", "camera zoom ratio"),
    Field("raster_scale", (), "1", "", "CRT raster scale (vidicon -> CRT)"),
    Field("magnification_max", (), "1", "", "largest projector magnification"),
    Field("magnification_min", (), "1", "", "smallest projector magnification"),
    Field("model_beta", (), "rad", "", "model gimbal's fourth-axis offset"),
])


@njit(cache=True)
def roll_about_nb(los: np.ndarray, up: np.ndarray) -> float:
    """Angle (rad) about ``los`` from the screen's local up (sphere up projected) to ``up``
    (``los`` a unit vector, ``up`` a unit vector normal to it; sphere axes, shape (3,) each).

    Positive clockwise as the pilot sees it looking along the LOS (right hand about los).
    """
    ref = np.array([0.0, 0.0, -1.0]) + los[2] * los
    if math.sqrt(dot3(ref, ref)) < 1e-9:            # looking straight up or down: forward is the reference
        ref = np.array([1.0, 0.0, 0.0]) - los[0] * los
    ref = unit_nb(ref)
    cx = ref[1] * up[2] - ref[2] * up[1]
    cy = ref[2] * up[0] - ref[0] * up[2]
    cz = ref[0] * up[1] - ref[1] * up[0]
    return math.atan2(cx * los[0] + cy * los[1] + cz * los[2], dot3(ref, up))


@njit(cache=True)
def derotated_image_frame_nb(los: np.ndarray, axes: np.ndarray, target_up: np.ndarray) -> np.ndarray:
    """``dcm_image_from_sphere`` (rows: los, right, down) whose up maps onto the target's true up.

    The screen image axes (rows of ``axes``, from :func:`screen_image_axes_nb`) are a
    little skewed by the oblique projection, so no rigid image frame is right in every
    direction at once. Start from ``down0`` along the image's down axis; the camera
    direction ``(p, q)`` (right, down) that lands along the target's up solves
    ``J (p, q) = up`` in the tangent plane; the frame is turned about the LOS so that the
    target's up has components along ``(p, q)``. Then the camera shows the model's up
    exactly where the pilot should see the target's up. Looking along the target's up
    axis (no up to show) the frame stays at ``(right0, down0)``.

    Parameters
    ----------
    los : ndarray
        Line of sight from the design eye, a unit vector, sphere axes, shape (3,).
    axes : ndarray
        The screen image axes, shape (2, 3), dimensionless, sphere axes.
    target_up : ndarray
        The target's up axis (its body -z), a unit vector, sphere axes, shape (3,).

    Returns
    -------
    ndarray
        The DCM sphere -> image, shape (3, 3).
    """
    down0 = unit_nb(axes[1] - dot3(axes[1], los) * los)
    right0 = np.empty(3)
    right0[0] = down0[1] * los[2] - down0[2] * los[1]
    right0[1] = down0[2] * los[0] - down0[0] * los[2]
    right0[2] = down0[0] * los[1] - down0[1] * los[0]
    y0 = dot3(target_up, right0)
    z0 = dot3(target_up, down0)
    out = np.empty((3, 3))
    out[0] = los
    if math.hypot(y0, z0) < 1e-9:
        out[1] = right0
        out[2] = down0
        return out
    j00, j01 = dot3(axes[0], right0), dot3(axes[1], right0)
    j10, j11 = dot3(axes[0], down0), dot3(axes[1], down0)
    det = j00 * j11 - j01 * j10
    p = (j11 * y0 - j01 * z0) / det
    q = (-j10 * y0 + j00 * z0) / det
    delta = math.atan2(z0, y0) - math.atan2(q, p)
    cd, sd = math.cos(delta), math.sin(delta)
    out[1] = cd * right0 + sd * down0
    out[2] = -sd * right0 + cd * down0
    return out


@njit(cache=True)
def projector_magnification_nb(range_m: float, local_magnification: float, throw: float, camera_focal: float,
                               raster_scale: float, perspective_range: float) -> float:
    """Projector lens magnification ``m = T / s_o`` (screen image / CRT image) for ``range_m``.

    The eye sees the half-angle ``mu k f_c tan_cam / s_o`` (``tan_cam = (b/2)/R_persp`` at
    the camera, raster scale k, CRT-to-lens distance s_o, local angular magnification
    mu of the oblique projection); it must be ``(b/2)/range``. Since ``mu`` is about
    ``T / R`` times the incidence stretch, m hardly depends on the throw: seen from the
    centre, an image's angle is its size on the screen over R. The focal length that
    gives m at the throw T is ``T / (m + 1)`` (thin lens): that is where the throw enters.

    Parameters
    ----------
    range_m : float
        Target range (clamped to the chain's), m.
    local_magnification : float
        Local angular magnification mu of the oblique projection (a ratio, :func:`local_magnification_nb`).
    throw : float
        Projector lens -> screen distance T along the beam, m.
    camera_focal : float
        Camera focal length f_c, m.
    raster_scale : float
        CRT raster scale k (vidicon -> CRT), a ratio.
    perspective_range : float
        Range R_persp at which the camera sees the model, m.

    Returns
    -------
    float
        The magnification m, a ratio.
    """
    s_o = local_magnification * raster_scale * camera_focal * range_m / perspective_range
    return throw / s_o


@njit(cache=True)
def target_commands_nb(los: np.ndarray, los_dot: np.ndarray, range_m: float, dcm_tb_from_sphere: np.ndarray,
                       azimuth_prev: float, has_prev: bool, model_alpha: float, use_model_alpha: bool,
                       phi_prev: float, psi_prev: float, has_model_prev: bool,
                       mirror_centre: np.ndarray, dcm_sphere_from_q: np.ndarray, lens_to_mirror: float,
                       screen_radius: float, image_chain, dcm_k_from_model_mount: np.ndarray, commands) -> None:
    """One frame of target-projector commands into ``commands[0]``: a one-element :data:`TARGET`
    record array, or of any record holding its fields (the station's frame does).

    Parameters
    ----------
    los : ndarray
        Line of sight from the design eye, a unit vector, sphere axes, shape (3,).
    los_dot : ndarray
        Its rate, sphere axes, 1/s, shape (3,).
    range_m : float
        Target range, m; clamped to the chain's [range_min, range_max] and flagged.
    dcm_tb_from_sphere : ndarray
        Target attitude relative to the own body: the passive DCM sphere -> target body, shape (3, 3).
    azimuth_prev : float
        Previous frame's beam azimuth, rad (continuous branch).
    has_prev : bool
        Whether ``azimuth_prev`` holds a previous frame.
    model_alpha : float
        Fourth-axis angle of the model gimbal, rad, used when ``use_model_alpha``.
    use_model_alpha : bool
        Whether to use ``model_alpha`` (else the fourth-axis angle giving the smallest |theta|).
    phi_prev, psi_prev : float
        Previous frame's model-gimbal roll and yaw angles, rad (continuity).
    has_model_prev : bool
        Whether ``phi_prev`` and ``psi_prev`` hold a previous frame.
    mirror_centre : ndarray
        The mirror point on both drive axes, m, sphere axes, shape (3,).
    dcm_sphere_from_q : ndarray
        The mirror system's axes: columns x_Q, y_Q and the azimuth axis a (beam into the
        mirror), sphere components; a passive DCM Q -> sphere, shape (3, 3).
    lens_to_mirror : float
        Projector lens exit pupil to mirror centre along a, m.
    screen_radius : float
        Radius R of the screen, m.
    image_chain : ndarray
        A one-element :data:`CHAIN` record array (SI; ratios dimensionless).
    dcm_k_from_model_mount : ndarray
        Passive DCM model gimbal mount -> camera axes k, shape (3, 3).
    commands : ndarray
        Output record array (see above); every :data:`TARGET` field is written.
    """
    out, chain = commands[0], image_chain[0]
    mc = mirror_command_nb(los, los_dot, azimuth_prev, has_prev, mirror_centre, dcm_sphere_from_q, screen_radius)
    az, el = mc[0], mc[1]
    throw = lens_to_mirror + mc[4]
    for i in range(2):
        out.mirror_angles[i] = mc[i]
        out.mirror_rates[i] = mc[2 + i]
    out.throw = throw
    axes = screen_image_axes_nb(los, az, el, throw, dcm_sphere_from_q, screen_radius)
    down0 = unit_nb(axes[1] - dot3(axes[1], los) * los)
    out.image_rotation = roll_about_nb(los, -down0)
    target_up = -dcm_tb_from_sphere[2]
    dcm_i_from_sphere = derotated_image_frame_nb(los, axes, target_up)
    # Model attitude relative to the camera = target attitude relative to the image frame.
    c_model = mat_mul3(mat_mul_t3(dcm_tb_from_sphere, dcm_i_from_sphere), dcm_k_from_model_mount)
    beta_m = chain.model_beta
    alpha_m = model_alpha if use_model_alpha else min_theta_nb(c_model, beta_m)[1]
    inner = inner_angles_nb(c_model, alpha_m, beta_m, phi_prev, psi_prev, has_model_prev)
    out.model_angles[0] = alpha_m
    for i in range(3):
        out.model_angles[1 + i] = inner[i]
    r_min, r_max = chain.range_min, chain.range_max
    rng = min(max(range_m, r_min), r_max)
    u = math.log(rng / r_min) / math.log(r_max / r_min)
    f_c = chain.camera_focal_max * chain.camera_zoom_ratio ** (-u)
    m = projector_magnification_nb(rng, local_magnification_nb(axes), throw, f_c, chain.raster_scale,
                                   chain.perspective_range)
    m_lo, m_hi = chain.magnification_min, chain.magnification_max
    limited = m < m_lo * (1.0 - 1e-9) or m > m_hi * (1.0 + 1e-9)
    m = min(max(m, m_lo), m_hi)
    f_p = throw / (m + 1.0)
    focus = throw / m - f_p            # CRT-to-lens distance s_o = T/m, beyond the focal length
    out.camera_focal = f_c
    out.projector_focal = f_p
    out.focus_extension = focus
    # The magnification the lens gives at this focus, and both zooms (focal / shortest focal).
    m_lens = throw / (f_p + focus)
    out.projector_magnification = m_lens
    out.zoom[0] = f_c / (chain.camera_focal_max / chain.camera_zoom_ratio)
    out.zoom[1] = chain.magnification_max / m_lens
    out.range_used = rng
    out.range_flags[0] = 1 if (range_m < r_min or range_m > r_max) else 0
    out.range_flags[1] = 1 if limited else 0
    for i in range(3):
        for j in range(3):
            out.image_frame[i, j] = dcm_i_from_sphere[i, j]


@dataclass(frozen=True)
class TargetCommands:
    """Target-projector commands for one frame (from :meth:`TargetInterface.compute`).

    Attributes
    ----------
    mirror_angles : ndarray
        (A, E) beam azimuth and elevation, rad, shape (2,).
    mirror_rates : ndarray
        Their rates, rad/s, shape (2,).
    throw : float
        Projector lens -> screen distance along the beam, m.
    image_rotation : float
        Image up from the screen's local up, about the LOS (the mirror's roll of the image), rad.
    model_angles : ndarray
        Model gimbal angles (alpha, phi, theta, psi), rad, shape (4,).
    camera_focal : float
        Camera focal length, m.
    projector_focal : float
        Thin-lens projector focal length giving the magnification at the throw, m.
    projector_magnification : float
        Screen image / CRT image, a ratio.
    focus_extension : float
        CRT-to-lens distance beyond the focal length, m.
    camera_zoom : float
        Focal / shortest focal, a ratio in [1, camera_zoom_ratio].
    projector_zoom : float
        Largest magnification / magnification, a ratio in [1, ratio * margin].
    range_used : float
        The range after clamping, m.
    range_clamped : bool
        True when the given range lay outside [range_min, range_max].
    zoom_limited : bool
        True when the projector zoom hit a stop (the visual angle is then wrong).
    dcm_image_from_sphere : ndarray
        DCM sphere -> image frame, shape (3, 3); rows: los, image right, image down (seen from the eye).
    """

    mirror_angles: np.ndarray       # (A, E) beam azimuth, elevation, rad
    mirror_rates: np.ndarray        # rad/s
    throw: float                    # projector lens -> screen along the beam, m
    image_rotation: float           # rad, image up from the screen's local up, about the LOS (mirror roll)
    model_angles: np.ndarray        # model gimbal (alpha, phi, theta, psi), rad
    camera_focal: float             # m
    projector_focal: float          # m, thin-lens focal length giving the magnification at the throw
    projector_magnification: float  # screen image / CRT image
    focus_extension: float          # CRT-to-lens distance beyond the focal length, m
    camera_zoom: float              # focal / shortest focal, in [1, camera_zoom_ratio]
    projector_zoom: float           # largest magnification / magnification, in [1, ratio * margin]
    range_used: float               # m, the range after clamping
    range_clamped: bool             # True when the given range lay outside [range_min, range_max]
    zoom_limited: bool              # True when the projector zoom hit a stop (visual angle then wrong)
    dcm_image_from_sphere: np.ndarray  # rows: los, image right, image down (seen from the eye)


class TargetInterface:
    """Line of sight, range and attitudes -> target-projector commands (paper Sec. 4.2).

    Parameters
    ----------
    geometry : TargetProjectorGeometry, optional
        The mirror system (SI, sphere axes); the packaged data by default.
    chain : TargetImageChain, optional
        The camera-CRT-projector lens chain (SI); the packaged data by default.
    """

    def __init__(self, geometry: TargetProjectorGeometry | None = None, chain: TargetImageChain | None = None):
        self.geometry = geometry or TargetProjectorGeometry.from_data()
        self.chain = chain or TargetImageChain.from_data()
        g, c = self.geometry, self.chain
        grid = field_of_view_grid_nb(68, 30, 170.0 * DEG, -60.0 * DEG, 0.5 * math.pi)
        mirror = PROJECTORS.new()
        mirror["mirror_centre"], mirror["dcm_sphere_from_q"] = g.mirror_centre, g.dcm_sphere_from_q
        samples = magnification_samples_nb(grid, mirror, g.lens_to_mirror, g.screen_radius)
        self.magnification_range = (float(samples[:, 0].min()), float(samples[:, 0].max()))
        self.throw_range = (float(samples[:, 1].min()), float(samples[:, 1].max()))
        # CRT raster scale (vidicon -> CRT), set once so the largest projector magnification
        # is just reached somewhere in the field of view at the shortest range:
        # m = T R_persp / (mu k f_c R), largest where T/mu is.
        t_over_mu = samples[:, 1] / samples[:, 0]
        self.raster_scale = float(t_over_mu.max() * c.perspective_range
                                  / (c.projector_magnification_max * c.camera_focal_max * c.range_min))
        needed = float(t_over_mu.max() / t_over_mu.min()) * (
            (c.range_max / c.range_min) / c.camera_zoom_ratio)
        if needed > c.projector_zoom_ratio * c.projector_zoom_margin * (1.0 + 1e-9):
            raise DualdomeInputError(
                f"projector_zoom_margin: {c.projector_zoom_margin:g} is too small for this mirror geometry: "
                f"the projector needs a {needed:.3f}:1 magnification range, "
                f"margin {needed / c.projector_zoom_ratio:.4f}")
        self.projector_zoom_needed = needed
        self.chain_record = CHAIN.new()
        for name, value in (("range_min", c.range_min), ("range_max", c.range_max),
                            ("perspective_range", c.perspective_range), ("camera_focal_max", c.camera_focal_max),
                            ("camera_zoom_ratio", c.camera_zoom_ratio), ("raster_scale", self.raster_scale),
                            ("magnification_max", c.projector_magnification_max),
                            ("magnification_min", c.projector_magnification_min),
                            ("model_beta", c.model_gimbal_beta)):
            self.chain_record[0][name] = value
        self._prev_azimuth = None
        self._prev_model = None

    def reset(self) -> None:
        """Forget the previous frame (branch and model-gimbal continuity)."""
        self._prev_azimuth = None
        self._prev_model = None

    # -- zoom laws ----------------------------------------------------------------
    def range_fraction(self, range_m: float) -> float:
        """Log position of the range ``range_m`` in [range_min, range_max], 0..1 (a fraction): both zooms follow it."""
        c = self.chain
        return math.log(range_m / c.range_min) / math.log(c.range_max / c.range_min)

    def camera_focal(self, range_m: float) -> float:
        """Camera focal length (m) for the range ``range_m``: the long end at the shortest range, 15:1 log-evenly."""
        c = self.chain
        return c.camera_focal_max * c.camera_zoom_ratio ** (-self.range_fraction(range_m))

    # -- per frame ------------------------------------------------------------------
    def compute(self, los, range_m: float, dcm_target_from_ned, dcm_own_from_ned, los_dot=None,
                model_alpha: float | None = None) -> TargetCommands:
        """Commands for one frame.

        Parameters
        ----------
        los : (3,) line of sight eye -> target, sphere (own body) axes, any length > 0.
        range_m : target range, m; clamped to [range_min, range_max] and flagged.
        dcm_target_from_ned, dcm_own_from_ned : (3, 3) the two attitudes, relative to one common frame
            (only the target's attitude relative to the own body, their product, is used).
        los_dot : (3,) rate of the unit line of sight, sphere axes, 1/s (default zero).
        model_alpha : fourth-axis angle of the model gimbal, rad; default: the one giving
            the smallest |theta| (the model gimbal's response does not matter to synchronization).
        """
        u = require_direction("los", los)
        rng = require_positive("range_m", range_m)
        c_tn = require_rotation("dcm_target_from_ned", dcm_target_from_ned)
        c_on = require_rotation("dcm_own_from_ned", dcm_own_from_ned)
        ud = np.zeros(3) if los_dot is None else require_finite("los_dot", los_dot).reshape(3)
        if model_alpha is not None:
            model_alpha = float(require_finite("model_alpha", model_alpha))
        return self.compute_unchecked(u, rng, c_tn, c_on, ud, model_alpha)

    def compute_from_states(self, own, other, model_alpha: float | None = None) -> TargetCommands:
        """Commands from two :class:`~dualdome.vehicle.state.VehicleState` records ``own`` (this sphere)
        and ``other`` (the target); ``model_alpha`` as in :meth:`compute` (rad, optional).

        The line of sight, its rate and the target's attitude come from
        :func:`dualdome.geometry.relative_geometry` (the ECEF states, each aircraft's attitude
        relative to its own local NED): the line of sight runs from the own pilot's eye point to
        the other aircraft's CG, its rate in sphere (own body) axes is ``los_rate_body x los_body``,
        and the two attitudes go to :meth:`compute` relative to the own body axes (the run's
        kernels: :func:`dualdome.geometry.los_dot_body_nb`, ``dcm_target_from_own_body_nb``).
        """
        from ..geometry import dcm_target_from_own_body_nb, los_dot_body_nb, relative_geometry_record

        # The run's own kernels: the geometry record, its LOS rate and the target's attitude.
        g = relative_geometry_record(own, other)
        return self.compute(g[0]["los_body"], float(g[0]["range"]), dcm_target_from_own_body_nb(g), np.eye(3),
                            los_dot=los_dot_body_nb(g), model_alpha=model_alpha)

    def compute_unchecked(self, los, range_m, dcm_target_from_ned, dcm_own_from_ned, los_dot,
                          model_alpha=None) -> TargetCommands:
        """As :meth:`compute` with arrays already checked.

        ``los`` (a unit vector, sphere axes), ``range_m`` (m), ``dcm_target_from_ned`` and
        ``dcm_own_from_ned`` (DCMs, shape (3, 3)), ``los_dot`` (1/s, shape (3,)) and
        ``model_alpha`` (rad, or None) as in :meth:`compute`; no defaults filled in.
        """
        g, c = self.geometry, self.chain
        has_prev = self._prev_azimuth is not None
        prev_model = self._prev_model
        buf = TARGET.empty()
        target_commands_nb(los, los_dot, float(range_m), dcm_target_from_ned @ dcm_own_from_ned.T,
                           self._prev_azimuth if has_prev else 0.0, has_prev,
                           0.0 if model_alpha is None else float(model_alpha), model_alpha is not None,
                           prev_model[0] if prev_model else 0.0, prev_model[1] if prev_model else 0.0,
                           prev_model is not None, g.mirror_centre, g.dcm_sphere_from_q, g.lens_to_mirror,
                           g.screen_radius, self.chain_record, c.dcm_k_from_model_mount, buf)
        out = buf[0]
        model = out["model_angles"]
        self._prev_azimuth = float(out["mirror_angles"][0])
        self._prev_model = (float(model[1]), float(model[3]))
        zoom, flags = out["zoom"], out["range_flags"]
        return TargetCommands(
            mirror_angles=out["mirror_angles"], mirror_rates=out["mirror_rates"], throw=float(out["throw"]),
            image_rotation=float(out["image_rotation"]), model_angles=model,
            camera_focal=float(out["camera_focal"]), projector_focal=float(out["projector_focal"]),
            projector_magnification=float(out["projector_magnification"]),
            focus_extension=float(out["focus_extension"]), camera_zoom=float(zoom[0]),
            projector_zoom=float(zoom[1]), range_used=float(out["range_used"]), range_clamped=bool(flags[0]),
            zoom_limited=bool(flags[1]), dcm_image_from_sphere=out["image_frame"])

    def crt_image_tan(self, commands: TargetCommands, camera_tan: float) -> float:
        """Beam tan off the projector axis of a point ``camera_tan`` off the camera axis (seen at the camera).

        ``camera_tan``: the tangent of the point's angle off the camera axis, dimensionless;
        ``commands``: the frame's :class:`TargetCommands` (its focal lengths and focus, m).
        Returns a tangent, dimensionless.

        The camera image is ``f_c camera_tan``, the CRT ``raster_scale`` times larger, and the
        lens is ``f_p + focus_extension`` from the CRT: the hardware chain, for checks.
        """
        h = self.raster_scale * commands.camera_focal * camera_tan
        return h / (commands.projector_focal + commands.focus_extension)

    def discontinuity_directions(self) -> np.ndarray:
        """(2, 3) unit directions from the design eye of the mirror system's two singular screen points."""
        pts = self.geometry.discontinuity_points()
        return pts / np.linalg.norm(pts, axis=1)[:, None]
