"""The paper's constant-rate study (Section 8.4, Table 2): the optimum drive-law gain and the design check.

The Table 2 body-rate vectors, reached through a first-order lag, are tracked by the
offset four-gimbal over a grid of initial fourth-axis angle alpha0 and aircraft pitch
attitude. For each drive law the gain K is swept on a logarithmic grid and the
**optimum K** is the one that minimises

    J(K) = max over the grid and time of max(|phi_dot|, |psi_dot|)

the peak inner-gimbal rate, which is what the fourth axis exists to bound: a small K
lets the pitch gimbal near lock (the roll and yaw rates grow like 1/cos theta), a large K
makes the fourth axis itself whip the inner gimbals. At the optimum the worst run of each
case is checked against the design limits: kinematic peak rates against each drive's slew
rate, the torques to follow the commands exactly (inverse dynamics, default inertias)
against the stall torques, and the commands flown through the coupled servo model
(:mod:`dualdome.hardware.ses_gimbals`) for the torques, rates and tracking errors the
hardware would really show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DualdomeInputError
from ..gimbal.drive_laws import count_tiebreaks_nb, make_law
from ..gimbal.dynamics import GIMBAL_NAMES, FourGimbalDynamics
from ..gimbal.kinematics import OffsetFourGimbal
from ..gimbal.tracker import DEFAULT_LAG, TABLE2_PRESETS, TrackResult, track_body_rates
from ..frames import dcm_from_euler321

LOCK_START = math.radians(85.0)  # starts this close to lock are left out (degenerate, not a maneuver)


@dataclass(frozen=True)
class Table2Grid:
    """The study grid. Angles in degrees (a user-facing table), times in s, gains in rad/s.

    Attributes
    ----------
    cases : tuple of str
        Names of the Table 2 rate vectors (keys of :data:`dualdome.gimbal.tracker.TABLE2_PRESETS`).
    alpha0_deg, pitch0_deg : tuple of float
        Initial fourth-axis angles and aircraft pitch attitudes of the starts, deg (every pair).
    duration : float
        Length of each run, s.
    dt : float
        Integration step of the tracker, s.
    lag : float
        Time constant of the first-order lag through which the body rates are reached, s.
    gains : tuple of float
        The gains K swept, rad/s.
    """

    cases: tuple = tuple(sorted(TABLE2_PRESETS))
    alpha0_deg: tuple = tuple(range(-180, 180, 45))
    pitch0_deg: tuple = (0.0, 30.0, 60.0, 80.0)
    duration: float = 6.0
    dt: float = 0.004
    lag: float = DEFAULT_LAG
    gains: tuple = tuple(np.round(np.geomspace(2.0, 320.0, 12), 2))

    @classmethod
    def quick(cls) -> "Table2Grid":
        """A reduced grid small enough for CI (about 1/8 of the runs)."""
        return cls(alpha0_deg=(-135.0, -45.0, 45.0, 135.0), pitch0_deg=(0.0, 60.0), duration=4.0,
                   gains=(2.5, 5.0, 10.0, 20.0, 40.0, 80.0, 160.0))

    def starts(self) -> list[tuple[float, float]]:
        """(alpha0, pitch0) in rad of every start, less those within 5 deg of gimbal lock."""
        g = OffsetFourGimbal()
        out = []
        for a in self.alpha0_deg:
            for p in self.pitch0_deg:
                c = dcm_from_euler321(0.0, math.radians(p), 0.0).T
                if abs(g.inner_angles(c, math.radians(a))[1]) < LOCK_START:
                    out.append((math.radians(a), math.radians(p)))
        return out


@dataclass
class CaseResult:
    """Worst run of one Table 2 case at one law and gain.

    Attributes
    ----------
    case : str
        Name of the Table 2 case.
    alpha0, pitch0 : float
        Initial fourth-axis angle and aircraft pitch attitude of the worst run (by J), rad.
    maxima : dict
        Per quantity of :meth:`TrackResult.maxima`, its maximum over every start of the grid (SI).
    worst : TrackResult
        The worst run.
    tiebreak_frames : int
        Samples, a count over every start, on which the law's sin(phi) = 0 tie-break decided.
    """

    case: str
    alpha0: float
    pitch0: float
    maxima: dict
    worst: TrackResult = field(repr=False)
    tiebreak_frames: int = 0


def run_case(case: str, law_name: str, gain: float, grid: Table2Grid) -> CaseResult:
    """Every start of ``grid`` for one ``case`` (a name of ``TABLE2_PRESETS``), the drive law
    ``law_name`` (a name of :data:`dualdome.gimbal.drive_laws.LAWS`) at ``gain`` (rad/s): the max of
    each quantity and the run with the largest J."""
    rates = TABLE2_PRESETS[case]
    law = make_law(law_name, gain)
    maxima: dict[str, float] = {}
    worst, worst_j, worst_start = None, -1.0, (0.0, 0.0)
    tiebreaks = 0
    for a0, p0 in grid.starts():
        res = track_body_rates(rates, grid.duration, law, dt=grid.dt, lag=grid.lag, alpha0=a0,
                               attitude0=(0.0, p0, 0.0))
        tiebreaks += count_tiebreaks_nb(res.angles, np.ascontiguousarray(res.rates[:, 0]))
        m = res.maxima()
        for k, v in m.items():
            maxima[k] = max(maxima.get(k, 0.0), v)
        j = max(m["phi_rate"], m["psi_rate"])
        if j > worst_j:
            worst, worst_j, worst_start = res, j, (a0, p0)
    return CaseResult(case, worst_start[0], worst_start[1], maxima, worst, tiebreaks)


def criterion(results: list[CaseResult]) -> float:
    """J: the peak inner-gimbal (phi or psi) rate over all cases ``results``, rad/s."""
    return max(max(r.maxima["phi_rate"], r.maxima["psi_rate"]) for r in results)


@dataclass
class GainSweep:
    """J(K) over the gain grid for one law, and the optimum.

    Attributes
    ----------
    law : str
        Name of the drive law.
    gains : ndarray
        The gains K, rad/s.
    j : ndarray
        J at each gain, rad/s.
    max_theta : ndarray
        Peak |theta| over the grid at each gain, rad.
    best_gain : float
        The optimum K, rad/s.
    best : list of CaseResult
        One per case, at the best gain.
    """

    law: str
    gains: np.ndarray
    j: np.ndarray
    max_theta: np.ndarray
    best_gain: float
    best: list


def sweep_gain(law_name: str, grid: Table2Grid, progress=None) -> GainSweep:
    """Sweep K over the gains of ``grid`` (a :class:`Table2Grid`) for the drive law ``law_name``; the
    optimum minimises J (ties: the smaller K).

    ``progress``: called with one line of text after each gain.
    """
    if not grid.gains:
        raise DualdomeInputError("gains: the sweep needs at least one gain")
    js, thetas, all_results = [], [], []
    for k in grid.gains:
        results = [run_case(c, law_name, float(k), grid) for c in grid.cases]
        js.append(criterion(results))
        thetas.append(max(r.maxima["abs_theta"] for r in results))
        all_results.append(results)
        if progress is not None:
            progress(f"{law_name} K = {float(k):g} rad/s: J = {js[-1]:.1f} rad/s")
    i = int(np.argmin(js))
    return GainSweep(law_name, np.array(grid.gains, float), np.array(js), np.array(thetas),
                     float(grid.gains[i]), all_results[i])


@dataclass
class DesignCheck:
    """Peaks of one run against the drive limits, per gimbal (alpha, phi, theta, psi). SI.

    Attributes
    ----------
    case : str
        Name of the Table 2 case.
    kinematic_rate, kinematic_accel : ndarray (4,)
        Peak commanded rates, rad/s, and accelerations, rad/s^2.
    inverse_torque : ndarray (4,)
        Peak torques to follow the commands exactly (inverse dynamics), N m.
    servo_torque : ndarray (4,)
        Peak drive torques of the servo model, N m.
    servo_rate : ndarray (4,)
        Peak rates of the servo model, rad/s.
    servo_error : ndarray (4,)
        Peak tracking errors of the servo model, rad.
    stall_frames : ndarray (4,)
        Frames at the stall-torque limit, a count.
    slew_frames : ndarray (4,)
        Frames on the slew (torque-speed) limit, a count.
    slew_limit : ndarray (4,)
        Each drive's slew rate, rad/s.
    stall_limit : ndarray (4,)
        Each drive's stall torque, N m.
    """

    case: str
    kinematic_rate: np.ndarray
    kinematic_accel: np.ndarray
    inverse_torque: np.ndarray
    servo_torque: np.ndarray
    servo_rate: np.ndarray
    servo_error: np.ndarray
    stall_frames: np.ndarray
    slew_frames: np.ndarray
    slew_limit: np.ndarray
    stall_limit: np.ndarray

    def exceeded(self) -> list[str]:
        """Human-readable list of the limits the commands exceed."""
        out = []
        for i, g in enumerate(GIMBAL_NAMES):
            if self.kinematic_rate[i] > self.slew_limit[i]:
                out.append(f"{g} rate {self.kinematic_rate[i]:.1f} > slew {self.slew_limit[i]:.1f} rad/s")
            if self.inverse_torque[i] > self.stall_limit[i]:
                out.append(f"{g} torque {self.inverse_torque[i]:.0f} > stall {self.stall_limit[i]:.0f} N m")
        return out


def design_check(result: CaseResult, hardware_dt: float = 0.001) -> DesignCheck:
    """Check the worst run of a case (``result``) against the default drives; fly it through the
    servo model at a step of at most ``hardware_dt`` (s, a whole fraction of the frame)."""
    from ..hardware.ses_gimbals import SesGimbalParams, SesGimbals

    run = result.worst
    params = SesGimbalParams.design(beta=run.beta)
    dyn = FourGimbalDynamics(params.inertias, run.beta)
    torque = dyn.inverse_history(run.angles, run.rates, run.accels)
    frame_dt = float(run.t[1] - run.t[0])
    hw_dt = frame_dt / max(1, int(round(frame_dt / hardware_dt)))
    hw = SesGimbals(params, dt=hw_dt)
    flown = hw.run(run.angles, run.rates, frame_dt=frame_dt)
    m = flown.maxima()
    return DesignCheck(
        case=result.case,
        kinematic_rate=np.max(np.abs(run.rates), axis=0),
        kinematic_accel=np.max(np.abs(run.accels), axis=0),
        inverse_torque=np.max(np.abs(torque), axis=0),
        servo_torque=m["torque"], servo_rate=m["rate"], servo_error=m["error"],
        stall_frames=m["stall_frames"], slew_frames=m["slew_frames"],
        slew_limit=np.array([d.slew_rate for d in params.drives]),
        stall_limit=np.array([d.stall_torque for d in params.drives]),
    )
