"""Kinematic tracker: the sky-Earth gimbal commands for a prescribed aircraft body-rate history.

The transparency stands for the inertial (NED) frame, so relative to the projector
mount (fixed to the cockpit) it turns at minus the aircraft's body rate. The tracker
integrates the aircraft attitude (quaternion, NED -> body) and the fourth-axis angle
alpha under a drive law with classical RK4 at a fixed step, and at every sample
solves Eq. (1) for the inner three angles and the gimbal rates and accelerations.

Body rates follow the paper's constant-rate test cases (Table 2) with a first-order
lag onset: ``omega(t) = omega_final (1 - exp(-t / lag))`` (Sec. 8.4: the rates were
"modified by a first-order lag to control the onset acceleration"). The paper gives no time
constant: the default lag of 1 s is dualdome's assumption, chosen so that the onset
accelerations stay within Table 1 (8 rad/s^2 for p = 8 rad/s, 3 rad/s^2 for q, r = 3).

Fourth-axis acceleration is the backward difference of the commanded alpha_dot over one
step: it converges to the law's derivative where the law is smooth (Eq. 4) and shows a
jump of the law (Eq. 3 at the cone edge) as the one-step spike a servo would be asked for.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from ..errors import DualdomeInputError, require_finite, require_positive, require_rotation
from ..frames import (dcm_from_quat, dcm_from_quat_into, mat_mul_t3_into, mat_vec3_into, quat_derivative_into,
                      quat_from_euler321, quat_normalize_into)
from ..paper_tables import OFFSET_BETA, TABLE2_RATES
from .drive_laws import DriveLaw, alpha_rate_for_attitude_nb
from .kinematics import (
    dcm_transparency_from_mount_into_nb,
    dcm_transparency_from_mount_nb,
    four_gimbal_dcm_nb,
    gimbal_accelerations_from_axes_into_nb,
    gimbal_rates_into_nb,
    inner_angles_into_nb,
    inner_phi_theta_into_nb,
    min_theta_nb,
    min_theta_pair_nb,
)

# Table 2 of the paper: body rates (p, q, r) of the constant-rate test cases, rad/s, by name.
TABLE2_PRESETS = TABLE2_RATES

DEFAULT_LAG = 1.0   # s, first-order onset lag [assumption, not the paper's]: onsets within Table 1
DEFAULT_DT = 0.002  # s


@njit(cache=True)
def body_rate_nb(omega_final: np.ndarray, lag: float, t: float) -> np.ndarray:
    """Body rates (rad/s) at time t for a first-order-lag onset to ``omega_final``.

    Parameters
    ----------
    omega_final : ndarray
        Body rates (p, q, r) after the onset, body axes, rad/s, shape (3,).
    lag : float
        The first-order onset lag, s (0 or less: a step onset).
    t : float
        Time since the onset's start, s.
    """
    out = np.empty(3)
    body_rate_into_nb(omega_final, lag, t, out)
    return out


@njit(cache=True)
def body_rate_into_nb(omega_final: np.ndarray, lag: float, t: float, out: np.ndarray) -> None:
    """:func:`body_rate_nb` into ``out``: no allocation.

    Parameters
    ----------
    omega_final : ndarray
        Body rates (p, q, r) after the onset, body axes, rad/s, shape (3,).
    lag : float
        The first-order onset lag, s (0 or less: a step onset).
    t : float
        Time since the onset's start, s.
    out : ndarray
        Output: the body rates at ``t``, rad/s, shape (3,).
    """
    k = 1.0 if lag <= 0.0 else 1.0 - math.exp(-t / lag)
    for i in range(3):
        out[i] = omega_final[i] if lag <= 0.0 else omega_final[i] * k


@njit(cache=True)
def body_rate_dot_nb(omega_final: np.ndarray, lag: float, t: float) -> np.ndarray:
    """Body angular accelerations (rad/s^2) at time t for the lagged onset.

    Parameters
    ----------
    omega_final : ndarray
        Body rates (p, q, r) after the onset, body axes, rad/s, shape (3,).
    lag : float
        The first-order onset lag, s (0 or less: a step onset).
    t : float
        Time since the onset's start, s.
    """
    out = np.empty(3)
    body_rate_dot_into_nb(omega_final, lag, t, out)
    return out


@njit(cache=True)
def body_rate_dot_into_nb(omega_final: np.ndarray, lag: float, t: float, out: np.ndarray) -> None:
    """:func:`body_rate_dot_nb` into ``out``: no allocation.

    Parameters
    ----------
    omega_final : ndarray
        Body rates (p, q, r) after the onset, body axes, rad/s, shape (3,).
    lag : float
        The first-order onset lag, s (0 or less: a step onset).
    t : float
        Time since the onset's start, s.
    out : ndarray
        Output: the body angular accelerations at ``t``, rad/s^2, shape (3,).
    """
    k = 0.0 if lag <= 0.0 else math.exp(-t / lag) / lag
    for i in range(3):
        out[i] = 0.0 if lag <= 0.0 else omega_final[i] * k


@njit(cache=True)
def _alpha_rate_at(q, alpha, beta, law, gain, cone, dcm_bm, dcm_tn, phi_prev, work):
    """The law's alpha_dot (rad/s) at attitude ``q`` and fourth-axis angle ``alpha`` (rad), roll unwrapped
    near ``phi_prev`` (rad); ``work`` (6, 3, 3) scratch."""
    dcm_from_quat_into(q, work[4])
    dcm_transparency_from_mount_into_nb(work[4], dcm_bm, dcm_tn, work[0], work[5])
    phi, theta = inner_phi_theta_into_nb(work[5], alpha, beta, phi_prev, True, work[0:2], work[2])
    return alpha_rate_for_attitude_nb(law, gain, cone, work[5], beta, theta, phi)


@njit(cache=True)
def track_nb(omega_final, lag, q0, alpha0, beta, law, gain, cone, dt, n_steps, dcm_bm, dcm_tn):
    """Integrate attitude and alpha, then solve the gimbal angles, rates and accelerations.

    Returns ``(t, quat, angles, rates, accels, omega_body, omega_dot_body, theta_min, cos_theta)``,
    each with ``n_steps + 1`` rows; angles/rates/accels ordered (alpha, phi, theta, psi).

    Parameters
    ----------
    omega_final : ndarray
        Body rates (p, q, r) after the onset, body axes, rad/s, shape (3,).
    lag : float
        The first-order onset lag, s (0 or less: a step onset).
    q0 : ndarray
        Initial aircraft attitude, the quaternion body from NED (scalar first), shape (4,).
    alpha0 : float
        Initial fourth-axis angle, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    law : int
        The drive law's code (:data:`~dualdome.gimbal.drive_laws.LAW_CODES`).
    gain : float
        The law's gain K, rad/s.
    cone : float
        The law's cone angle, rad.
    dt : float
        The fixed RK4 step, s.
    n_steps : int
        The number of steps.
    dcm_bm : ndarray
        The mount's fixed orientation: DCM body from mount, shape (3, 3).
    dcm_tn : ndarray
        The transparency's fixed orientation: DCM transparency from NED, shape (3, 3).
    """
    n = n_steps + 1
    t = np.empty(n)
    quat = np.empty((n, 4))
    angles = np.empty((n, 4))
    rates = np.empty((n, 4))
    accels = np.empty((n, 4))
    w_body = np.empty((n, 3))
    wd_body = np.empty((n, 3))
    theta_min = np.empty(n)
    cos_theta = np.empty(n)
    # scratch, allocated once: every step below writes into these
    work = np.empty((6, 3, 3))
    kq = np.empty((4, 4))          # the quaternion's RK4 stages
    qs = np.empty(4)               # a stage's quaternion
    w = np.empty((3, 3))           # body rates at the step's start, middle and end
    inner = np.empty(3)
    axes = np.empty((4, 3))
    vectors = np.empty((3, 3))
    omega_t = np.empty(3)
    omega_dot_t = np.empty(3)
    r5 = np.empty(5)
    a5 = np.empty(5)
    q = q0.copy()
    alpha = alpha0
    c0 = dcm_transparency_from_mount_nb(dcm_from_quat(q), dcm_bm, dcm_tn)
    inner_angles_into_nb(c0, alpha, beta, 0.0, 0.0, False, work[0:4], inner)
    phi_prev, psi_prev = inner[0], inner[2]
    alpha_dot_prev = 0.0
    for k in range(n):
        tk = k * dt
        if k > 0:
            # Classical RK4 on (q, alpha); the law sees the inner angles of each stage.
            h = dt
            t0 = tk - h
            body_rate_into_nb(omega_final, lag, t0, w[0])
            body_rate_into_nb(omega_final, lag, t0 + 0.5 * h, w[1])
            body_rate_into_nb(omega_final, lag, tk, w[2])
            quat_derivative_into(q, w[0], kq[0])
            ka1 = _alpha_rate_at(q, alpha, beta, law, gain, cone, dcm_bm, dcm_tn, phi_prev, work)
            for i in range(4):
                qs[i] = q[i] + 0.5 * h * kq[0, i]
            quat_derivative_into(qs, w[1], kq[1])
            ka2 = _alpha_rate_at(qs, alpha + 0.5 * h * ka1, beta, law, gain, cone, dcm_bm, dcm_tn,
                                 phi_prev, work)
            for i in range(4):
                qs[i] = q[i] + 0.5 * h * kq[1, i]
            quat_derivative_into(qs, w[1], kq[2])
            ka3 = _alpha_rate_at(qs, alpha + 0.5 * h * ka2, beta, law, gain, cone, dcm_bm, dcm_tn,
                                 phi_prev, work)
            for i in range(4):
                qs[i] = q[i] + h * kq[2, i]
            quat_derivative_into(qs, w[2], kq[3])
            ka4 = _alpha_rate_at(qs, alpha + h * ka3, beta, law, gain, cone, dcm_bm, dcm_tn,
                                 phi_prev, work)
            for i in range(4):
                q[i] = q[i] + (h / 6.0) * (kq[0, i] + 2.0 * kq[1, i] + 2.0 * kq[2, i] + kq[3, i])
            quat_normalize_into(q, q)
            alpha = alpha + (h / 6.0) * (ka1 + 2.0 * ka2 + 2.0 * ka3 + ka4)
        dcm_bn = work[4]
        c = work[5]
        dcm_from_quat_into(q, dcm_bn)
        dcm_transparency_from_mount_into_nb(dcm_bn, dcm_bm, dcm_tn, work[0], c)
        inner_angles_into_nb(c, alpha, beta, phi_prev, psi_prev, True, work[0:4], inner)
        phi_prev, psi_prev = inner[0], inner[2]
        tmin = min_theta_pair_nb(c, beta)[0]
        alpha_dot = alpha_rate_for_attitude_nb(law, gain, cone, c, beta, inner[1], inner[0])
        alpha_ddot = (alpha_dot - alpha_dot_prev) / dt if k > 0 else 0.0
        alpha_dot_prev = alpha_dot
        body_rate_into_nb(omega_final, lag, tk, w_body[k])
        body_rate_dot_into_nb(omega_final, lag, tk, wd_body[k])
        c_tb = work[0]
        mat_mul_t3_into(dcm_tn, dcm_bn, c_tb)
        # The transparency is inertial: relative to the mount it turns at -omega_body.
        mat_vec3_into(c_tb, w_body[k], omega_t)
        mat_vec3_into(c_tb, wd_body[k], omega_dot_t)
        for i in range(3):
            omega_t[i] = -omega_t[i]
            omega_dot_t[i] = -omega_dot_t[i]
        ang = angles[k]
        ang[0] = alpha
        for i in range(3):
            ang[1 + i] = inner[i]
        gimbal_rates_into_nb(ang, omega_t, alpha_dot, beta, work[0:4], axes, vectors, r5)
        gimbal_accelerations_from_axes_into_nb(ang, r5[:4], omega_dot_t, alpha_ddot, axes, work[0], vectors, a5)
        t[k] = tk
        for i in range(4):
            quat[k, i] = q[i]
            rates[k, i] = r5[i]
            accels[k, i] = a5[i]
        theta_min[k] = tmin
        cos_theta[k] = r5[4]
    return t, quat, angles, rates, accels, w_body, wd_body, theta_min, cos_theta


GIMBALS = ("alpha", "phi", "theta", "psi")


@dataclass
class TrackResult:
    """Time histories of a kinematic tracking run. Angles rad, rates rad/s, accelerations rad/s^2.

    Attributes
    ----------
    t : ndarray
        Sample times, s, shape (N,).
    quat_body_from_ned : ndarray
        Aircraft attitude, the quaternion body from NED, shape (N, 4).
    angles : ndarray
        Gimbal angles (alpha, phi, theta, psi), rad, shape (N, 4).
    rates : ndarray
        Gimbal rates, same order, rad/s, shape (N, 4).
    accels : ndarray
        Gimbal accelerations, same order, rad/s^2, shape (N, 4).
    omega_body : ndarray
        Aircraft body rates (p, q, r), body axes, rad/s, shape (N, 3).
    omega_dot_body : ndarray
        Their time derivatives, body axes, rad/s^2, shape (N, 3).
    theta_min : ndarray
        The smallest |theta| any alpha could reach at each sample's attitude, rad, shape (N,).
    cos_theta : ndarray
        cos(theta), dimensionless: the determinant of the inner Jacobian, shape (N,).
    law : DriveLaw
        The fourth-axis drive law the run used.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    """

    t: np.ndarray                  # (N,) s
    quat_body_from_ned: np.ndarray  # (N, 4) aircraft attitude
    angles: np.ndarray             # (N, 4) (alpha, phi, theta, psi)
    rates: np.ndarray              # (N, 4)
    accels: np.ndarray             # (N, 4)
    omega_body: np.ndarray         # (N, 3) p, q, r
    omega_dot_body: np.ndarray     # (N, 3)
    theta_min: np.ndarray          # (N,) smallest |theta| any alpha could reach, rad
    cos_theta: np.ndarray          # (N,) determinant of the inner Jacobian
    law: DriveLaw = field(default=None)
    beta: float = OFFSET_BETA

    def maxima(self, skip_start: bool = False) -> dict[str, float]:
        """Peak |theta| (rad) and peak |rate| and |acceleration| of each gimbal.

        A gimbal rate's peak is the larger of the sampled rate and the angle step between
        samples over dt: passing through lock on the principal theta branch flips phi and
        psi by 180 deg between two samples, a demand the sampled rates alone would not show.
        ``skip_start``: leave out the start transient (the t = 0 sample and the first step,
        see :meth:`start_transient`), so the peaks are those of the run proper.
        """
        k0 = 1 if skip_start and len(self.t) > 2 else 0
        out = {"abs_theta": float(np.max(np.abs(self.angles[k0:, 2])))}
        dt = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        step_rates = (np.abs(np.diff(self.angles[k0:], axis=0)) / dt if len(self.t) - k0 > 1
                      else np.zeros((1, 4)))
        for i, g in enumerate(GIMBALS):
            out[f"{g}_rate"] = float(max(np.max(np.abs(self.rates[k0:, i])), np.max(step_rates[:, i])))
            out[f"{g}_accel"] = float(np.max(np.abs(self.accels[k0:, i])))
        return out

    def start_transient(self) -> dict[str, float]:
        """The start transient: |theta| (rad), |rate| and |acceleration| of each gimbal at t = 0,
        the rate peak also counting the first step (angle change over dt, as in :meth:`maxima`).

        A start at the cone edge (Eq. 3) or near gimbal lock asks for its peak rates here, in
        one sample the servos never see; :meth:`maxima` with ``skip_start`` gives the rest.
        """
        out = {"abs_theta": float(abs(self.angles[0, 2]))}
        dt = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        step = np.abs(self.angles[1] - self.angles[0]) / dt if len(self.t) > 1 else np.zeros(4)
        for i, g in enumerate(GIMBALS):
            out[f"{g}_rate"] = float(max(abs(self.rates[0, i]), step[i]))
            out[f"{g}_accel"] = float(abs(self.accels[0, i]))
        return out

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns with unit suffixes (degrees for people), for CSV export."""
        cols = {"t_s": self.t}
        for i, g in enumerate(GIMBALS):
            cols[f"{g}_deg"] = np.degrees(self.angles[:, i])
        for i, g in enumerate(GIMBALS):
            cols[f"{g}_rate_deg_s"] = np.degrees(self.rates[:, i])
        for i, g in enumerate(GIMBALS):
            cols[f"{g}_accel_deg_s2"] = np.degrees(self.accels[:, i])
        for i, g in enumerate("pqr"):
            cols[f"{g}_rad_s"] = self.omega_body[:, i]
        cols["theta_min_deg"] = np.degrees(self.theta_min)
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`columns` to ``path`` as CSV (written to a temporary name, then moved)."""
        path = Path(path)
        cols = self.columns()
        tmp = path.with_suffix(path.suffix + ".part")
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols.keys())
            w.writerows(np.column_stack(list(cols.values())).tolist())
        tmp.replace(path)
        return path

    def plot(self, path: str | Path, title: str = "") -> Path:
        """Plot angles, rates and accelerations against time to a PNG.

        Parameters
        ----------
        path : str or Path
            The PNG file to write (through a temporary name, then moved).
        title : str
            The figure's title.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        path = Path(path)
        fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
        data = [(self.angles, "angle, deg (wrapped)"), (self.rates, "rate, deg/s"), (self.accels, "acceleration, deg/s²")]
        for row, (ax, (arr, label)) in enumerate(zip(axes, data)):
            for i, g in enumerate(GIMBALS):
                y = np.degrees(arr[:, i])
                if row == 0 and g != "theta":
                    y = _wrapped_for_plot(y)
                ax.plot(self.t, y, label=g)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        cone = math.degrees(self.law.cone) if self.law is not None else 60.0
        for s in (1, -1):
            axes[0].axhline(s * cone, color="k", ls=":", lw=0.8)
        axes[0].legend(ncol=4, loc="upper right")
        axes[-1].set_xlabel("time, s")
        axes[0].set_title(title)
        fig.tight_layout()
        tmp = path.with_name(path.stem + ".part.png")
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        tmp.replace(path)
        return path


def _wrapped_for_plot(deg: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-180, 180) deg, with NaN at each wrap so the plot draws no vertical jump."""
    wrapped = (deg + 180.0) % 360.0 - 180.0
    out = wrapped.copy()
    out[1:][np.abs(np.diff(wrapped)) > 180.0] = np.nan
    return out


def track_body_rates(omega_body_final, duration: float, law: DriveLaw, *, dt: float = DEFAULT_DT,
                     lag: float = DEFAULT_LAG, alpha0: float | None = None, attitude0=(0.0, 0.0, 0.0),
                     beta: float = OFFSET_BETA, dcm_body_from_mount=None,
                     dcm_transparency_from_ned=None) -> TrackResult:
    """Track a constant body-rate vector reached through a first-order lag.

    Parameters
    ----------
    omega_body_final : array_like
        Body rates (p, q, r) after the onset, body axes, rad/s, 3 values.
    duration : float
        The run's length, s (rounded to a whole number of steps).
    law : DriveLaw
        The fourth-axis drive law.
    dt : float
        The fixed RK4 step, s.
    lag : float
        The first-order onset lag, s (0: a step onset).
    alpha0 : float or None
        Initial fourth-axis angle, rad; None (default): the alpha minimising |theta| for
        ``attitude0`` (``min_theta_nb``), as far from gimbal lock as that attitude allows.
    attitude0 : array_like
        Initial aircraft attitude (roll, pitch, yaw), 3-2-1 Euler angles from NED, rad.
    beta : float
        Offset of the roll axis from the fourth axis (Eq. 1), rad.
    dcm_body_from_mount : array_like or None
        The projector mount's fixed orientation: DCM body from mount, (3, 3); None: identity.
    dcm_transparency_from_ned : array_like or None
        The transparency's inertially fixed orientation: DCM transparency from NED, (3, 3);
        None: identity.
    """
    from .kinematics import OffsetFourGimbal

    omega = require_finite("rates", omega_body_final).reshape(-1)
    if omega.size != 3:
        raise DualdomeInputError(f"rates: must be (p, q, r), got {omega.size} values")
    duration = require_positive("duration", duration)
    dt = require_positive("dt", dt)
    lag = require_positive("lag", lag, allow_zero=True)
    if not isinstance(law, DriveLaw):
        raise DualdomeInputError(f"law: must be a DriveLaw, got {type(law).__name__}")
    if alpha0 is not None:
        alpha0 = float(require_finite("alpha0", alpha0))
    att = require_finite("attitude0", attitude0).reshape(-1)
    if att.size != 3:
        raise DualdomeInputError("attitude0: must be (roll, pitch, yaw)")
    beta = OffsetFourGimbal(beta).beta
    dcm_bm = np.eye(3) if dcm_body_from_mount is None else require_rotation("dcm_body_from_mount", dcm_body_from_mount)
    dcm_tn = (np.eye(3) if dcm_transparency_from_ned is None
              else require_rotation("dcm_transparency_from_ned", dcm_transparency_from_ned))
    n_steps = int(round(duration / dt))
    if n_steps < 1:
        raise DualdomeInputError(f"dt: must be shorter than duration ({duration:g} s), got {dt:g} s")
    q0 = quat_from_euler321(att[0], att[1], att[2])
    if alpha0 is None:
        c0 = dcm_transparency_from_mount_nb(dcm_from_quat(q0), dcm_bm, dcm_tn)
        alpha0 = float(min_theta_nb(c0, beta)[1])
    out = track_nb(omega, lag, q0, alpha0, beta, law.code, law.gain, law.cone, dt, n_steps, dcm_bm, dcm_tn)
    return TrackResult(*out, law=law, beta=beta)


__all__ = ["TABLE2_PRESETS", "TrackResult", "track_body_rates", "track_nb", "four_gimbal_dcm_nb"]
