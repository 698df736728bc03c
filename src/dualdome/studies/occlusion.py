"""Occlusion and shadows in one sphere (paper Sec. 1, 6, 8): what each projector's light cannot reach.

Solids, all simple (spheres and capsules, sizes in ``data/projection.toml``):

* the sky-Earth projector's two **pitch-gimbal hubs**, spheres on the pitch axis either
  side of the gimbal centre (they turn with the gimbals, so their shadow moves with attitude);
* the **target projector** (lens and CRT housing as a capsule from the lens to the mirror,
  and the mirror head as a sphere), in the sky-Earth projector's light;
* the **sky-Earth projector head** as a sphere, in the target projector's light.

A screen point is shadowed when the segment from the light source to it passes through a
solid. The sky-Earth light of a point comes from the sky or the Earth lamp (the one whose
hemisphere shows that scene direction); the target light from the mirror centre.

The beta trade-off (Sec. 8): the pitch axis is perpendicular to the roll axis, and the
roll axis stays within beta of the fourth (alpha) axis, so the pitch axis - and the hub
shadows, as seen from the gimbal centre - never come nearer than ``90 deg - beta`` to
the fourth axis: a smaller beta keeps a wider cone around the fourth axis (fore-aft by
default: the pilot's forward view) clear of the pitch hubs, while the reachable middle
gimbal angle grows to ``90 deg - beta`` and the gimbal rates with ``1 / cos theta``.
:func:`pitch_hub_shadow_study` measures both over an attitude sweep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_in_range
from ..frames import dcm_from_quat
from ..gimbal.kinematics import (dcm_transparency_from_mount_nb, four_gimbal_dcm_nb, inner_angles_nb, joint_axes_nb,
                                 min_theta_nb)
from ..facility.projectors import SkyEarthGeometry, TargetProjectorGeometry, lamp_offsets_nb
from ..facility.sphere import field_of_view_grid_nb, load_projection_data
from ..interface.sky_earth import SKY_EARTH, sky_earth_commands_nb
from ..units import DEG, FOOT, INCH

_SKY_EARTH_DTYPE = SKY_EARTH.dtype    # a global, so the njit sweep can make its record


@njit(cache=True)
def segment_distance_nb(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Shortest distance (m) between the segments ``p0``-``p1`` and ``q0``-``q1`` (end points, m; q0 == q1
    for a point)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = d1 @ d1
    e = d2 @ d2
    f = d2 @ r
    if e <= 1e-30:
        s = min(1.0, max(0.0, -(d1 @ r) / a))
        t = 0.0
    else:
        c = d1 @ r
        b = d1 @ d2
        denom = a * e - b * b
        s = min(1.0, max(0.0, (b * f - c * e) / denom)) if denom > 1e-30 else 0.0
        t = (b * s + f) / e
        if t < 0.0:
            t = 0.0
            s = min(1.0, max(0.0, -c / a))
        elif t > 1.0:
            t = 1.0
            s = min(1.0, max(0.0, (b - c) / a))
    diff = p0 + s * d1 - (q0 + t * d2)
    return math.sqrt(diff @ diff)


@njit(cache=True)
def static_alpha_nb(c: np.ndarray, beta: float) -> float:
    """Fourth-axis angle (rad) a drive law of Eq. (3) settles to for a held attitude ``c`` (the DCM
    mount -> transparency) with the gimbal offset ``beta`` (rad).

    alpha stays at 0 while |theta| is inside the cone ``pi/2 - beta`` and otherwise goes to
    the angle of smallest |theta| (for beta = 90 deg the cone is empty: Wilson's theta -> 0).
    """
    cone = 0.5 * math.pi - beta
    inner = inner_angles_nb(c, 0.0, beta, 0.0, 0.0, False)
    if abs(inner[1]) < cone:
        return 0.0
    return min_theta_nb(c, beta)[1]


@njit(cache=True)
def pitch_hub_sweep_nb(quats: np.ndarray, directions: np.ndarray, beta: float, gimbal_centre: np.ndarray,
                       dcm_body_from_mount: np.ndarray, dcm_t_from_ned: np.ndarray, screen_radius: float,
                       transparency_radius: float, separation: float, hub_radius: float,
                       hub_distance: float) -> np.ndarray:
    """Per attitude (rows): FoV fraction shadowed by the pitch hubs, the hub axis's angle from
    the fourth axis (rad, 0..pi/2), and |theta| (rad).

    ``quats`` (N, 4): the attitudes ``q_body_from_ned`` (unit quaternions); ``directions`` (M, 3):
    the field-of-view sample directions (unit vectors, sphere axes); ``beta``: the gimbal offset,
    rad; ``gimbal_centre`` (m), ``dcm_body_from_mount`` (DCM), ``dcm_t_from_ned`` (DCM),
    ``screen_radius``, ``transparency_radius`` and ``separation`` (m): as in
    :class:`~dualdome.facility.projectors.SkyEarthGeometry`; ``hub_radius`` (m): each hub's
    radius; ``hub_distance`` (m): its centre's distance from the gimbal centre along the pitch axis.
    """
    n = quats.shape[0]
    out = np.empty((n, 3))
    alpha_axis = dcm_body_from_mount[:, 0]
    lamps_t = lamp_offsets_nb(screen_radius, transparency_radius, separation)
    zero = np.zeros(3)
    for i in range(n):
        c_bn = dcm_from_quat(quats[i])
        c = dcm_transparency_from_mount_nb(c_bn, dcm_body_from_mount, dcm_t_from_ned)
        alpha = static_alpha_nb(c, beta)
        buf = np.empty(1, _SKY_EARTH_DTYPE)
        sky_earth_commands_nb(c_bn, zero, alpha, 0.0, 0.0, 0.0, False, gimbal_centre, dcm_body_from_mount,
                              dcm_t_from_ned, beta, screen_radius, transparency_radius, separation, buf)
        cmd = buf[0]
        angles = cmd.gimbal_angles.copy()
        c_act = four_gimbal_dcm_nb(angles[0], angles[1], angles[2], angles[3], beta)
        s_from_t = dcm_body_from_mount @ c_act.T
        pitch = s_from_t @ joint_axes_nb(angles, beta)[2]
        hub_a = gimbal_centre + hub_distance * pitch
        hub_b = gimbal_centre - hub_distance * pitch
        sky_lamp = gimbal_centre + s_from_t @ (cmd.lamp_position + lamps_t[0])
        earth_lamp = gimbal_centre + s_from_t @ (cmd.lamp_position + lamps_t[1])
        shadowed = 0
        for j in range(directions.shape[0]):
            d = directions[j]
            screen = screen_radius * d
            # Which hemisphere shows this scene direction: the sign of its z_T component.
            z_t = d @ (c_bn @ dcm_t_from_ned[2])
            lamp = sky_lamp if z_t < 0.0 else earth_lamp
            if (segment_distance_nb(lamp, screen, hub_a, hub_a) < hub_radius
                    or segment_distance_nb(lamp, screen, hub_b, hub_b) < hub_radius):
                shadowed += 1
        out[i, 0] = shadowed / directions.shape[0]
        out[i, 1] = math.acos(min(1.0, abs(pitch @ alpha_axis)))
        out[i, 2] = abs(angles[2])
    return out


@njit(cache=True)
def blocked_nb(sources: np.ndarray, directions: np.ndarray, screen_radius: float,
               capsules: np.ndarray) -> np.ndarray:
    """For each of the ``directions`` (rows, unit vectors, sphere axes): whether the segment from its
    light source (the row of ``sources``, m, sphere axes) to its point on the screen of
    ``screen_radius`` (m) passes through any of the ``capsules`` (rows ``(x0, y0, z0, x1, y1, z1,
    radius)``, m)."""
    out = np.zeros(directions.shape[0], dtype=np.bool_)
    for j in range(directions.shape[0]):
        screen = screen_radius * directions[j]
        for k in range(capsules.shape[0]):
            if segment_distance_nb(sources[j], screen, capsules[k, 0:3], capsules[k, 3:6]) < capsules[k, 6]:
                out[j] = True
                break
    return out


@dataclass(frozen=True)
class ShadowSolids:
    """Sizes of the solids of the study (m).

    Attributes
    ----------
    pitch_hub_radius : float
        Radius of each pitch-gimbal hub (a sphere), m.
    pitch_hub_distance : float
        Distance of each hub's centre from the gimbal centre along the pitch axis, m.
    ses_head_radius : float
        Radius of the sky-Earth projector head (a sphere about the gimbal centre), m.
    projector_body_radius : float
        Radius of the target projector's capsule from the lens to the mirror, m.
    mirror_head_radius : float
        Radius of the target projector's mirror head (a sphere), m.
    """

    pitch_hub_radius: float = 3.0 * INCH
    pitch_hub_distance: float = 14.0 * INCH
    ses_head_radius: float = 1.5 * FOOT
    projector_body_radius: float = 0.8 * FOOT
    mirror_head_radius: float = 0.6 * FOOT

    @classmethod
    def from_data(cls, data: dict | None = None) -> "ShadowSolids":
        """The solids of ``data`` (default: the packaged projection.toml)."""
        d = data or load_projection_data()
        se, t = d["sky_earth"], d["target"]
        return cls(se["pitch_hub_radius_in"] * INCH, se["pitch_hub_distance_in"] * INCH,
                   se["head_radius_ft"] * FOOT, t["projector_body_radius_ft"] * FOOT,
                   t["mirror_head_radius_ft"] * FOOT)


@dataclass(frozen=True)
class PitchHubStudy:
    """Results of :func:`pitch_hub_shadow_study`, one entry per beta.

    Attributes
    ----------
    beta_deg : ndarray
        The gimbal offsets beta of the study.
    clear_cone_deg : ndarray
        Smallest angle of the hub axis from the fourth axis over the sweep.
    clear_cone_bound_deg : ndarray
        90 deg - beta: the analytic bound of the clear cone.
    mean_shadow_fraction : ndarray
        Fraction of the field of view in the pitch hubs' shadow, mean over the sweep (a
        solid-angle fraction).
    forward_hit_fraction : ndarray
        Fraction of the attitudes whose hub axis is within 30 deg of the fourth axis.
    max_theta_deg : ndarray
        Largest |theta| over the sweep.
    rate_amplification : ndarray
        1 / cos(max theta): the gimbal-rate price, a ratio.
    """

    beta_deg: np.ndarray
    clear_cone_deg: np.ndarray
    clear_cone_bound_deg: np.ndarray
    mean_shadow_fraction: np.ndarray
    forward_hit_fraction: np.ndarray
    max_theta_deg: np.ndarray
    rate_amplification: np.ndarray

    def table(self) -> str:
        """Plain-text table of the study."""
        rows = ["beta  clear cone  bound  shadowed FoV  hub axis <30 deg  max|theta|  1/cos",
                " deg     deg       deg      %           of attitudes %     deg"]
        for i in range(len(self.beta_deg)):
            rows.append(f"{self.beta_deg[i]:4.0f}  {self.clear_cone_deg[i]:9.1f}  {self.clear_cone_bound_deg[i]:5.1f}"
                        f"  {100 * self.mean_shadow_fraction[i]:11.2f}  {100 * self.forward_hit_fraction[i]:15.1f}"
                        f"  {self.max_theta_deg[i]:9.1f}  {self.rate_amplification[i]:5.2f}")
        return "\n".join(rows)


def random_attitudes(n: int, seed: int) -> np.ndarray:
    """(``n``, 4) uniformly distributed unit quaternions (scalar first); ``n`` a count, ``seed`` the
    random generator's seed."""
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def pitch_hub_shadow_study(betas_deg=(10, 20, 30, 45, 60, 75, 90), n_attitudes: int = 300, seed: int = 0,
                           geometry: SkyEarthGeometry | None = None, solids: ShadowSolids | None = None,
                           fov_grid=(72, 24)) -> PitchHubStudy:
    """Shadow of the pitch-gimbal hubs over an attitude sweep, for each beta of ``betas_deg`` (in (0, 90]).

    ``n_attitudes`` random attitudes (a count, :func:`random_attitudes`); ``seed``: the random
    generator's seed; ``geometry``
    and ``solids``: the projector and the solids (None: the packaged projection.toml);
    ``fov_grid``: (azimuths, elevations), counts of the equal-area field-of-view grid.
    """
    betas = np.asarray([require_in_range("betas_deg", b, 0.0, 90.0, lo_open=True) for b in betas_deg])
    if int(n_attitudes) < 1:
        raise DualdomeInputError(f"n_attitudes: must be >= 1, got {n_attitudes}")
    base = geometry or SkyEarthGeometry.from_data()
    solids = solids or ShadowSolids.from_data()
    quats = random_attitudes(int(n_attitudes), seed)
    dirs = field_of_view_grid_nb(fov_grid[0], fov_grid[1], 170 * DEG, -60 * DEG, 0.5 * math.pi)
    cols = []
    for b in betas:
        r = pitch_hub_sweep_nb(quats, dirs, b * DEG, base.gimbal_centre, base.dcm_body_from_mount,
                               base.dcm_t_from_ned, base.screen_radius, base.transparency_radius,
                               base.separation, solids.pitch_hub_radius, solids.pitch_hub_distance)
        cols.append(r)
    clear = np.array([np.degrees(r[:, 1].min()) for r in cols])
    max_theta = np.array([np.degrees(r[:, 2].max()) for r in cols])
    return PitchHubStudy(beta_deg=betas, clear_cone_deg=clear, clear_cone_bound_deg=90.0 - betas,
                         mean_shadow_fraction=np.array([r[:, 0].mean() for r in cols]),
                         forward_hit_fraction=np.array([(r[:, 1] < 30 * DEG).mean() for r in cols]),
                         max_theta_deg=max_theta, rate_amplification=1.0 / np.cos(np.radians(max_theta)))


@dataclass(frozen=True)
class ReachMaps:
    """Field-of-view directions (N, 3) and, for each, whether each projector's light is blocked.

    Attributes
    ----------
    directions : ndarray (N, 3)
        Field-of-view directions, unit vectors, sphere axes.
    sky_earth_blocked, target_blocked : ndarray (N,) of bool
        Whether the sky-Earth projector's light, and the target projector's, is blocked in each
        direction (a flag).
    sky_earth, target, solids
        The projector geometries and the solids the maps were computed with.
    """

    directions: np.ndarray
    sky_earth_blocked: np.ndarray
    target_blocked: np.ndarray
    sky_earth: SkyEarthGeometry | None = None
    target: TargetProjectorGeometry | None = None
    solids: ShadowSolids | None = None

    @property
    def sky_earth_blocked_fraction(self) -> float:
        """Fraction of the directions the sky-Earth light cannot reach (of the field of view's solid
        angle on the equal-area grid)."""
        return float(self.sky_earth_blocked.mean())

    @property
    def target_blocked_fraction(self) -> float:
        """Fraction of the directions the target projector's light cannot reach."""
        return float(self.target_blocked.mean())


def projector_reach(sky_earth: SkyEarthGeometry | None = None, target: TargetProjectorGeometry | None = None,
                    solids: ShadowSolids | None = None, quat_body_from_ned=(1.0, 0.0, 0.0, 0.0),
                    fov_grid=(144, 48), directions=None) -> ReachMaps:
    """Which field-of-view directions each projector cannot reach because of the other one.

    The sky-Earth lamps sit within a few inches of the gimbal centre, so the attitude
    matters little; it is taken level (identity) by default. ``directions`` (N, 3) replaces
    the equal-area grid (whose fractions are solid-angle fractions of the field of view).

    ``sky_earth``, ``target`` and ``solids``: the projectors and the solids (None: the packaged
    projection.toml); ``quat_body_from_ned``: the attitude, a quaternion (normalised here);
    ``fov_grid``: (azimuths, elevations), counts of the equal-area grid.
    """
    se = sky_earth or SkyEarthGeometry.from_data()
    tp = target or TargetProjectorGeometry.from_data()
    so = solids or ShadowSolids.from_data()
    q = np.asarray(quat_body_from_ned, float)
    c_bn = dcm_from_quat(q / np.linalg.norm(q))
    if directions is None:
        dirs = field_of_view_grid_nb(fov_grid[0], fov_grid[1], 170 * DEG, -60 * DEG, 0.5 * math.pi)
    else:
        dirs = np.ascontiguousarray(directions, dtype=float)
    c = dcm_transparency_from_mount_nb(c_bn, se.dcm_body_from_mount, se.dcm_t_from_ned)
    buf = SKY_EARTH.empty()
    sky_earth_commands_nb(c_bn, np.zeros(3), static_alpha_nb(c, se.beta), 0.0, 0.0, 0.0, False,
                          se.gimbal_centre, se.dcm_body_from_mount, se.dcm_t_from_ned, se.beta,
                          se.screen_radius, se.transparency_radius, se.separation, buf)
    cmd = buf[0]
    a = cmd["gimbal_angles"]
    c_act = four_gimbal_dcm_nb(a[0], a[1], a[2], a[3], se.beta)
    s_from_t = se.dcm_body_from_mount @ c_act.T
    lamps = [se.gimbal_centre + s_from_t @ (cmd["lamp_position"] + off) for off in se.lamp_offsets]
    z_t = dirs @ (c_bn @ se.dcm_t_from_ned[2])          # scene direction's z_T component
    ses_sources = np.where(z_t[:, None] < 0.0, lamps[0], lamps[1])
    target_solids = np.array([[*tp.lens_position, *tp.mirror_centre, so.projector_body_radius],
                              [*tp.mirror_centre, *tp.mirror_centre, so.mirror_head_radius]])
    # The mirror head itself is the target's source: it cannot block its own beam.
    ses_solid = np.array([[*se.gimbal_centre, *se.gimbal_centre, so.ses_head_radius]])
    tgt_sources = np.repeat(tp.mirror_centre[None, :], len(dirs), axis=0)
    return ReachMaps(dirs, blocked_nb(ses_sources, dirs, se.screen_radius, target_solids),
                     blocked_nb(tgt_sources, dirs, se.screen_radius, ses_solid), se, tp, so)



def plot_occlusion(study: PitchHubStudy | None = None, reach: ReachMaps | None = None):
    """Figure: the two projectors' unreachable regions (azimuth-elevation) and the beta trade-off,
    from ``study`` (:func:`pitch_hub_shadow_study`) and ``reach`` (:func:`projector_reach`); each
    computed with its defaults when None."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    study = study or pitch_hub_shadow_study()
    reach = reach or projector_reach()
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.5))
    # Display on a uniform azimuth-elevation raster (the equal-area grid is sparse near the zenith).
    az = np.radians(np.linspace(-179.5, 179.5, 360))
    el = np.radians(np.linspace(-89.5, 89.5, 180))
    azz, ell = np.meshgrid(az, el)
    raster = np.column_stack([(np.cos(ell) * np.cos(azz)).ravel(), (np.cos(ell) * np.sin(azz)).ravel(),
                              (-np.sin(ell)).ravel()])
    shown = projector_reach(reach.sky_earth, reach.target, reach.solids, directions=raster)
    image = np.zeros(len(raster))
    image[shown.sky_earth_blocked] += 1
    image[shown.target_blocked] += 2
    cmap = matplotlib.colors.ListedColormap(["white", "tab:blue", "tab:red", "tab:purple"])
    ax0.pcolormesh(np.degrees(az), np.degrees(el), image.reshape(ell.shape), cmap=cmap, vmin=-0.5, vmax=3.5,
                   shading="auto")
    ax0.fill_between([-180, 180], -90, -60, color="0.85", zorder=0.5, alpha=0.6)
    ax0.axvspan(170, 180, color="0.85", alpha=0.6)
    ax0.axvspan(-180, -170, color="0.85", alpha=0.6)
    ax0.plot([], [], "s", c="tab:blue", label=f"sky-Earth blocked ({100 * reach.sky_earth_blocked_fraction:.1f} % of FoV)")
    ax0.plot([], [], "s", c="tab:red", label=f"target blocked ({100 * reach.target_blocked_fraction:.1f} % of FoV)")
    ax0.plot([], [], "s", c="0.85", label="outside the field of view")
    ax0.set_xlim(-180, 180)
    ax0.set_ylim(-90, 90)
    ax0.set_xlabel("azimuth from the eye, deg")
    ax0.set_ylabel("elevation, deg")
    ax0.set_title("Field of view each projector cannot reach")
    ax0.legend(loc="lower left", fontsize=8)
    ax1.plot(study.beta_deg, study.clear_cone_deg, "o-", label="pitch-hub-free cone about the fourth axis")
    ax1.plot(study.beta_deg, study.clear_cone_bound_deg, "k--", lw=0.8, label="90 deg - beta")
    ax1.plot(study.beta_deg, study.max_theta_deg, "s-", label="largest |theta| (rates x 1/cos)")
    ax1.set_xlabel("beta, deg")
    ax1.set_ylabel("deg")
    ax1.set_title("Pitch-hub shadow vs. beta")
    ax2 = ax1.twinx()
    ax2.plot(study.beta_deg, 100 * study.forward_hit_fraction, "^:", c="tab:green",
             label="attitudes with hub axis < 30 deg of fourth axis")
    ax2.set_ylabel("% of attitudes")
    h1, l1 = ax1.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax1.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center")
    fig.tight_layout()
    return fig
