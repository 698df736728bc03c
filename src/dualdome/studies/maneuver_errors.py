"""Part (b) of the paper's study (Section 8.4, Figs. 11-12): projection errors in maneuvers.

Each maneuver profile is replayed as the body-rate history of aircraft A through the dual
simulator, once with the fourth-axis law Eq. (3) and once with Eq. (4), with the servo
models of the data files. The target, aircraft B, replays the same profile from a point
2,000 ft ahead and 500 ft to the right: both fly the same velocity history, so B stays
fixed in inertial space relative to A and its image must stay registered on the horizon
however A maneuvers. Delta X, Y, Z of station A measure that registration.

Three families of profile (:data:`CASES`), and the study page says which is which:

* ``*_4g``: loop, split S, spiral flown in JSBSim at up to 4 g near Mach 1 (the paper's
  "normal acceleration did not exceed 4g at Mach 1");
* ``*_4g_x2``: the paper's literal "twice the amplitude of p, q, and r": the 4 g profile's
  body rates and accelerations multiplied by 2 and replayed through the station as
  prescribed motion (kinematics only: over the same time the aircraft turns twice as far);
* ``*_8g``: the same maneuvers flown in JSBSim with 8 g commanded, twice the roll rate
  and twice the g onset (what an aircraft flying "twice the amplitude" does).

The error measured is the paper's: Delta X, Y, Z = the component differences B - V0 of
the unit rays (``display/delta_components``; rad to first order), plotted in degrees with
the paper's 4 in. per degree on the screen. Reported per profile and law: the peak and RMS
during fourth-gimbal motion (where the commanded alpha rate is nonzero, either law's
periods joined so both laws are compared on the same samples) and over the whole run; the
frames on which the drive law's sin(phi) = 0 tie-break decided; the peak gimbal rates,
accelerations and drive torques against the drives (the sizing check).

The spiral profiles never move the fourth gimbal: see :func:`roll_axis_elevation` and
docs/dynamics.md ("Why a spiral stays inside the cone").
"""

from __future__ import annotations

import html
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..paper_tables import OFFSET_BETA
from ..sim.channels import (DELTA_DIFFERENCES, DELTA_ROTATION, DRIVE_TIEBREAK, SES_ACCELS, SES_ANGLES,
                            SES_COMMANDED_RATES, SES_RATES, SES_TORQUES, station_path)
from ..sim.recorder import open_log
from ..outputs.report import _motion_intervals
from .maneuvers import PROFILE_DIR, load_profile

# The paper, Sec. 8.4: "One degree of angular separation corresponds to 4 in. of separation on
# the screen" (the 20-ft radius gives 4.19 in.; the study's figures use the paper's figure).
PAPER_INCHES_PER_DEGREE = 4.0


@dataclass(frozen=True)
class ProfileCase:
    """One maneuver input of part (b): a shipped profile, replayed with its rates x ``scale``.

    Attributes
    ----------
    name : str
        The case's name (a key of :data:`CASES`).
    profile : str
        The shipped profile it replays (``data/profiles/<profile>.csv``).
    scale : float
        Factor on the profile's body rates and accelerations, dimensionless.
    how : str
        What it is, for the page.
    """

    name: str
    profile: str
    scale: float
    how: str


STUDY_ALPHA0_DEG = 0.0    # deg: the study's explicit fourth-gimbal start (see scenario_for)


def _cases():
    out = []
    for m in ("loop", "split_s", "spiral"):
        out.append(ProfileCase(f"{m}_4g", f"{m}_4g", 1.0, "flown in JSBSim, 4 g"))
    for m in ("loop", "split_s", "spiral"):
        out.append(ProfileCase(f"{m}_4g_x2", f"{m}_4g", 2.0,
                               "the 4 g profile's p, q, r x 2, replayed (prescribed motion; its phases named "
                               "as the 4 g profile's)"))
    for m in ("loop", "split_s", "spiral"):
        out.append(ProfileCase(f"{m}_8g", f"{m}_8g", 1.0, "flown in JSBSim, 8 g commanded"))
    return {c.name: c for c in out}


CASES: dict[str, ProfileCase] = _cases()
PROFILES = tuple(CASES)
QUICK_PROFILES = ("split_s_4g",)
TARGET_OFFSET_FT = (2000.0, 500.0, 0.0)   # B relative to A at the start, A's initial heading axes
# A period of fourth-gimbal motion: alpha moving, with on/off pulses less than MERGE_GAP_S apart
# joined (Eq. 3 switches the drive on and off repeatedly) and SETTLE_S added after the last stop,
# so the transient the switching leaves behind is counted with the motion that caused it.
MERGE_GAP_S = 1.0
SETTLE_S = 0.5


def rates_file_for(case: ProfileCase | str, work_dir: Path | None = None) -> Path:
    """The body-rate file ``case`` (a :class:`ProfileCase` or its name) replays: the shipped profile,
    or its rates x scale written to ``work_dir``."""
    from ..vehicle.prescribed import save_rate_history

    case = CASES[case] if isinstance(case, str) else case
    if case.scale == 1.0:
        return PROFILE_DIR / f"{case.profile}.csv"
    if work_dir is None:
        raise ValueError("work_dir: a scaled profile needs a folder to be written to")
    path = Path(work_dir) / f"{case.name}.csv"
    if not path.exists():
        save_rate_history(path, *load_profile(case.profile).scaled_rates(case.scale))
    return path


def scenario_for(profile: str, law: str, gain: float, *, duration: float | None = None,
                 frame_rate_hz: float = 50.0, substeps: int = 8, servos: str = "model",
                 work_dir: Path | None = None):
    """The dual-simulator scenario of one case ``profile`` (a name of :data:`CASES` or a shipped
    profile) and drive law ``law`` (a name of :data:`dualdome.gimbal.drive_laws.LAWS`) at ``gain``
    (rad/s).

    A replays the case's rates, B the same from ahead. ``duration``: the run's length, s (None: the
    profile's); ``frame_rate_hz``: the frame rate; ``substeps``: hardware steps per frame, a count;
    ``servos``: "model" or "perfect"; ``work_dir``: where a scaled case's rate file is written.
    """
    from ..sim.scenario import Scenario

    case = CASES.get(profile) or ProfileCase(profile, profile, 1.0, "shipped profile")
    rec = load_profile(case.profile)
    phi0, theta0, psi0 = _euler(rec.quat_body_from_ned[0])
    path = str(rates_file_for(case, work_dir))
    initial = {"altitude_ft": float(rec.altitude[0]) / 0.3048, "mach": float(rec.mach[0]),
               "heading_deg": math.degrees(psi0), "pitch_deg": math.degrees(theta0),
               "roll_deg": math.degrees(phi0)}
    c, s = math.cos(psi0), math.sin(psi0)
    dn = TARGET_OFFSET_FT[0] * c - TARGET_OFFSET_FT[1] * s
    de = TARGET_OFFSET_FT[0] * s + TARGET_OFFSET_FT[1] * c
    # The study starts the fourth gimbal at its zero, an explicit alpha0 (STUDY_ALPHA0_DEG), not at
    # the station's default min-|theta| angle: from that start these profiles barely move the
    # fourth gimbal (the split S once, for 0.7 s; the spiral never), and the study is about what
    # the drive laws do while it moves.
    station = {"drive_law": law, "drive_gain_per_s": gain, "servos": servos, "alpha0_deg": STUDY_ALPHA0_DEG}
    return Scenario.model_validate({
        "title": f"{case.name}, {law} K = {gain:g} rad/s",
        "mode": "cooperative",
        "duration_s": float(duration if duration is not None else rec.t[-1]),
        "frame_rate_hz": frame_rate_hz, "hardware_substeps": substeps,
        "vehicles": {
            "A": {"kind": "prescribed", "rates_file": path, "initial": dict(initial)},
            "B": {"kind": "prescribed", "rates_file": path,
                  "initial": dict(initial, north_ft=dn, east_ft=de)},
        },
        "stations": {"A": station},
        "outputs": {"report": False, "tacview": False},
    })


def _euler(q):
    from ..frames import euler321_from_quat

    return euler321_from_quat(np.asarray(q, dtype=float))


def fly(scenario, log_path: Path) -> None:
    """Fly ``scenario`` (a :class:`~dualdome.sim.scenario.Scenario`) into the log ``log_path`` (no
    report, no replay)."""
    from ..sim.build import build_simulator
    from ..sim.recorder import Recorder

    sim = build_simulator(scenario)
    sim.start()
    with Recorder(log_path, sim.channels(), frame_dt=sim.dt, flush_interval_s=1.0) as rec:
        sim.run(rec)


def motion_periods(intervals: list[tuple[float, float]], t_end: float) -> list[tuple[float, float]]:
    """Join the alpha on/off ``intervals`` (s) less than MERGE_GAP_S apart and extend each by
    SETTLE_S, up to ``t_end`` (s) at most."""
    out: list[list[float]] = []
    for t0, t1 in intervals:
        if out and t0 - out[-1][1] < MERGE_GAP_S:
            out[-1][1] = t1
        else:
            out.append([t0, t1])
    return [(a, min(b + SETTLE_S, t_end)) for a, b in out]


def error_statistics(log_path: Path, station: str = "A") -> dict:
    """The projection errors of one run (the log ``log_path``, station ``station``) and what the
    drives did.

    Returns a dict: ``t`` (s); ``delta_deg`` (N, 3): the paper's Delta X, Y, Z, the component
    differences B - V0 read as angles, deg; ``rotation_deg`` (N, 3): the rotation vector
    V0 -> B, deg; ``intervals``: periods of fourth-gimbal motion (s, :func:`motion_periods`);
    ``moving``: mask of their samples; ``motion_s``; ``peak_all_deg``, ``rms_all_deg``: per
    component over the run; ``tiebreak_frames``: frames on which the drive law's sin(phi) = 0
    tie-break decided; ``peak_abs_theta_deg`` (actual pitch gimbal); ``peak_rate``, ``peak_accel``,
    ``peak_torque`` (per gimbal, SI) and
    ``slew``, ``stall`` (the drives' limits recorded in the log).
    """
    with open_log(log_path) as log:
        t = log["time"][:]
        n = len(t)
        delta = np.degrees(log[station_path(station, DELTA_DIFFERENCES)][:n])
        rotation = np.degrees(log[station_path(station, DELTA_ROTATION)][:n])
        alpha_rate = log[station_path(station, SES_COMMANDED_RATES)][:n, 0]
        tiebreak = int(np.sum(log[station_path(station, DRIVE_TIEBREAK)][:n]))
        rates = log[station_path(station, SES_RATES)]
        torques = log[station_path(station, SES_TORQUES)]
        drives = {"peak_abs_theta_deg": float(np.degrees(np.max(np.abs(log[station_path(station, SES_ANGLES)][:n, 2])))),
                  "peak_rate": np.max(np.abs(rates[:n]), axis=0).tolist(),
                  "peak_accel": np.max(np.abs(log[station_path(station, SES_ACCELS)][:n]), axis=0).tolist(),
                  "peak_torque": np.max(np.abs(torques[:n]), axis=0).tolist(),
                  "slew": np.asarray(rates.attrs["limit"], float).tolist(),
                  "stall": np.asarray(torques.attrs["limit"], float).tolist()}
    intervals = motion_periods(_motion_intervals(t, alpha_rate), float(t[-1]))
    moving = np.zeros(n, bool)
    for t0, t1 in intervals:
        moving |= (t >= t0) & (t <= t1)
    out = {"t": t, "delta_deg": delta, "rotation_deg": rotation, "intervals": intervals, "moving": moving,
           "motion_s": float(np.sum(moving) * (t[1] - t[0])), "tiebreak_frames": tiebreak, **drives}
    out["peak_all_deg"] = np.max(np.abs(delta), axis=0).tolist()
    out["rms_all_deg"] = np.sqrt(np.mean(delta * delta, axis=0)).tolist()
    return out


def compare_laws(stats: dict) -> dict:
    """Each law's errors on the same samples: the fourth-gimbal motion of any law in ``stats``.

    ``stats``: law -> :func:`error_statistics` of runs on the same time base. Adds to each law's
    dict ``peak_motion_deg`` / ``rms_motion_deg`` (per component, deg), ``peak_deg`` (the largest
    |Delta X|, |Delta Y|, |Delta Z|) and ``rms_deg`` (RMS of |B - V0|, deg) over those samples;
    returns {"moved": any law moved alpha, "motion_s": length of the common window, s}.
    """
    laws = list(stats)
    n = min(len(stats[k]["t"]) for k in laws)
    common = np.zeros(n, bool)
    for k in laws:
        common |= stats[k]["moving"][:n]
    dt = float(stats[laws[0]]["t"][1] - stats[laws[0]]["t"][0])
    for k in laws:
        d = stats[k]["delta_deg"][:n][common]
        if d.size:
            stats[k]["peak_motion_deg"] = np.max(np.abs(d), axis=0).tolist()
            stats[k]["rms_motion_deg"] = np.sqrt(np.mean(d * d, axis=0)).tolist()
            stats[k]["peak_deg"] = float(np.max(np.abs(d)))
            stats[k]["rms_deg"] = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
        else:
            stats[k]["peak_motion_deg"] = stats[k]["rms_motion_deg"] = [0.0, 0.0, 0.0]
            stats[k]["peak_deg"] = stats[k]["rms_deg"] = 0.0
    return {"moved": bool(common.any()), "motion_s": float(common.sum() * dt)}


def roll_axis_elevation(quat_body_from_ned: np.ndarray, beta: float = OFFSET_BETA) -> np.ndarray:
    """Elevation (rad, + up) of the roll-gimbal axis at alpha = 0: the body axis ``beta`` (rad) above
    the nose, for the attitudes ``quat_body_from_ned`` (unit quaternions, (4,) or (N, 4)).

    With the fourth axis at rest (alpha = 0) the pitch-gimbal angle is minus this elevation
    (sin theta = -(sin theta_a cos beta + cos theta_a cos phi_a sin beta) for aircraft pitch
    theta_a and bank phi_a; heading is taken up by the yaw gimbal), so Eqs. (3), (4) move the
    fourth gimbal only where |elevation| reaches 90 deg - beta = 60 deg (docs/dynamics.md).
    """
    from ..frames import dcm_from_quat

    q = np.atleast_2d(np.asarray(quat_body_from_ned, float))
    axis_body = np.array([math.cos(beta), 0.0, -math.sin(beta)])
    down = np.array([dcm_from_quat(qk).T @ axis_body for qk in q])[:, 2]
    return -np.arcsin(np.clip(down, -1.0, 1.0))


def _plot(name: str, stats: dict, phases) -> bytes:
    """Figs. 11 and 12 in the paper's form: Delta X, Y, Z (component differences) in deg, inches on the
    right, the phases of the maneuver named along the abscissa; one column per law."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs.figures import figure_png

    laws = list(stats)
    fig, axes = plt.subplots(3, len(laws), figsize=(6 * len(laws), 7.5), sharex=True, sharey="row", squeeze=False)
    k = PAPER_INCHES_PER_DEGREE
    figure = {"eq3": "Fig. 11: drive Eq. (3)", "eq4": "Fig. 12: drive Eq. (4)"}
    for j, law in enumerate(laws):
        s = stats[law]
        t_end = float(s["t"][-1])
        for i, comp in enumerate(("ΔX", "ΔY", "ΔZ")):
            ax = axes[i, j]
            for t0, t1 in s["intervals"]:
                ax.axvspan(t0, max(t1, t0 + 1e-3), color="orange", alpha=0.2, lw=0)
            ax.plot(s["t"], s["delta_deg"][:, i], lw=0.9, color="k")
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{comp}, deg")
            if j == len(laws) - 1:
                sec = ax.secondary_yaxis("right", functions=(lambda d: d * k, lambda x: x / k))
                sec.set_ylabel("in. on the screen")
            ax.set_xlim(0.0, t_end)
            for ph in phases[1:]:
                if ph.t_start < t_end:
                    ax.axvline(ph.t_start, color="0.5", lw=0.6, ls="--")
        bottom = axes[-1, j]
        for m, ph in enumerate(phases):
            if ph.t_start >= t_end:
                continue
            end = min(ph.t_end, t_end) if math.isfinite(ph.t_end) else t_end
            bottom.annotate(ph.name, xy=(0.5 * (ph.t_start + end), 0.0), xycoords=("data", "axes fraction"),
                            xytext=(0, -22 - 12 * (m % 2)), textcoords="offset points", ha="center", va="top",
                            fontsize=7)
        axes[0, j].set_title(f"{name}: {figure.get(law, law)}", fontsize=10)
        bottom.set_xlabel("time, s (shaded: fourth gimbal moving)", labelpad=30)
    fig.suptitle(f"Projection errors ΔX, ΔY, ΔZ = components of B − V0 (1 deg = {k:g} in. on the screen)",
                 fontsize=10)
    fig.tight_layout()
    return figure_png(fig)


def maneuver_part(*, quick: bool = False, gains: dict | None = None, progress=None):
    """Run part (b); returns (summary, [(file name, png bytes)], html fragment).

    ``quick``: one profile, 20 s (a smoke test); ``gains``: law name -> gain K, rad/s (None: Eq. (3)
    10 rad/s, Eq. (4) 40 rad/s); ``progress``: None or a function called with one line of text as
    the work goes on.
    """
    from ..outputs.figures import img_tag

    gains = gains or {"eq3": 10.0, "eq4": 40.0}
    names = QUICK_PROFILES if quick else PROFILES
    summary = {"gains_rad_s": gains, "target_offset_ft": list(TARGET_OFFSET_FT),
               "measure": "Delta X, Y, Z = components of B - V0 (unit rays), deg to first order",
               "profiles": {}}
    images, frags = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            case = CASES[name]
            rec = load_profile(case.profile)
            duration = min(float(rec.t[-1]), 20.0) if quick else None
            stats = {}
            for law in ("eq3", "eq4"):
                log = Path(tmp) / f"{name}_{law}.h5"
                fly(scenario_for(name, law, gains[law], duration=duration, work_dir=Path(tmp)), log)
                stats[law] = error_statistics(log)
            common = compare_laws(stats)
            elevation = np.degrees(np.max(np.abs(roll_axis_elevation(rec.quat_body_from_ned))))
            if progress is not None:
                progress(f"{name}: fourth gimbal {'moves' if common['moved'] else 'never moves'}; peak |delta| "
                         f"Eq. (3) {stats['eq3']['peak_deg']:.3f}, Eq. (4) {stats['eq4']['peak_deg']:.3f} deg")
            png = _plot(name, stats, rec.phases)
            images.append((f"errors_{name}.png", png))
            entry = {"how": case.how, "scale": case.scale, "profile": case.profile,
                     "fourth_gimbal_moves": common["moved"], "common_motion_s": common["motion_s"],
                     "peak_roll_axis_elevation_deg": float(elevation) if case.scale == 1.0 else None}
            for law, st in stats.items():
                entry[law] = {k: v for k, v in st.items() if k not in ("t", "delta_deg", "rotation_deg", "moving")}
            if common["moved"]:
                entry["ratio_peak"] = _ratio(stats["eq3"]["peak_deg"], stats["eq4"]["peak_deg"])
                entry["ratio_rms"] = _ratio(stats["eq3"]["rms_deg"], stats["eq4"]["rms_deg"])
            summary["profiles"][name] = entry
            frags.append(f"<h3>{html.escape(name)}: {html.escape(case.how)}</h3>{img_tag(png)}"
                         f"{_table(stats, entry)}")
    moved = {k: p for k, p in summary["profiles"].items() if p["fourth_gimbal_moves"]}
    laws = ("eq3", "eq4")
    peaks = {law: max((p[law]["peak_deg"] for p in moved.values()), default=0.0) for law in laws}
    rms = {law: max((p[law]["rms_deg"] for p in moved.values()), default=0.0) for law in laws}
    every = bool(moved) and all(p["eq4"]["peak_deg"] < p["eq3"]["peak_deg"] and p["eq4"]["rms_deg"] < p["eq3"]["rms_deg"]
                                for p in moved.values())
    better = peaks["eq4"] < peaks["eq3"]
    factor_peak = min((p["ratio_peak"] for p in moved.values()), default=float("nan"))
    factor_rms = min((p["ratio_rms"] for p in moved.values()), default=float("nan"))
    headline = (f"Peak projection error during fourth-gimbal motion: Eq. (3) {peaks['eq3']:.3f} deg, "
                f"Eq. (4) {peaks['eq4']:.3f} deg (RMS {rms['eq3']:.3f} vs {rms['eq4']:.3f} deg): the twin "
                + ("reproduces the paper's finding that Eq. (4) is a definite improvement over Eq. (3)."
                   if better else "does NOT reproduce the paper's finding that Eq. (4) improves on Eq. (3)."))
    summary.update(peak_motion_deg=peaks, rms_motion_deg=rms, eq4_better=better, headline=headline,
                   eq4_better_in_every_moving_profile=every, profiles_moving=sorted(moved),
                   smallest_ratio_peak=factor_peak, smallest_ratio_rms=factor_rms,
                   tiebreak_frames=sum(p[law]["tiebreak_frames"] for p in summary["profiles"].values()
                                       for law in laws))
    quiet = sorted(set(summary["profiles"]) - set(moved))
    frag = (f"<h2>(b) Maneuver profiles, Eq. (3) against Eq. (4) (Figs. 11 and 12)</h2>"
            f"<p>Aircraft A replays each profile; the target B replays it from {TARGET_OFFSET_FT[0]:g} ft ahead and "
            f"{TARGET_OFFSET_FT[1]:g} ft right, so it is fixed relative to A in inertial space. Gains: Eq. (3) "
            f"{gains['eq3']:g}, Eq. (4) {gains['eq4']:g} rad/s (the optimum of part (a)). Three kinds of input: "
            "<b>*_4g</b> flown in JSBSim at up to 4 g; <b>*_4g_x2</b> the paper's \"twice the amplitude of p, q, and "
            "r\": the 4 g profile's body rates x 2 replayed as prescribed motion; <b>*_8g</b> flown in JSBSim with "
            "8 g commanded. The error is the paper's &Delta;X, &Delta;Y, &Delta;Z: the components of B &minus; V0 "
            f"(deg; {PAPER_INCHES_PER_DEGREE:g} in. per deg as the paper); peak = the largest component, RMS = of "
            "|B &minus; V0|, both over the samples where either law moves the fourth gimbal. Varied: the input and "
            "the law; fixed: 50 Hz frames, 8 hardware substeps, the servo models of the data files "
            "(tests/studies/test_paper_finding.py repeats the comparison at K = 5 and 20 rad/s, 50 and 100 Hz).</p>"
            f"<p><b>{html.escape(headline)}</b></p>"
            f"<p>Fourth gimbal moves in: {html.escape(', '.join(sorted(moved)) or 'none')}; Eq. (4)'s peak and RMS "
            f"are below Eq. (3)'s in {'every one' if every else 'NOT every one'} of them (smallest factor "
            f"Eq. (3) / Eq. (4): peak {factor_peak:.2f}, RMS {factor_rms:.2f}). Never moves in: "
            f"{html.escape(', '.join(quiet) or 'none')} (a spiral keeps |theta| below 60 deg: the roll axis "
            "never comes within 30 deg of the vertical, see docs/dynamics.md). The sin(phi) = 0 tie-break of the "
            f"drive law decided on {summary['tiebreak_frames']} frames over all these runs.</p>"
            + "".join(frags))
    return summary, images, frag


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0.0 else float("inf")


def _table(stats: dict, entry: dict) -> str:
    from ..gimbal.dynamics import GIMBAL_NAMES

    rows = []
    for law, s in stats.items():
        cells = "".join(f"<td>{p:.3f} / {r:.3f}</td>" for p, r in zip(s["peak_motion_deg"], s["rms_motion_deg"]))
        cells_all = "".join(f"<td>{p:.3f} / {r:.3f}</td>" for p, r in zip(s["peak_all_deg"], s["rms_all_deg"]))
        drives = "<br>".join(f"{g} {r:.1f}/{sl:.0f} rad/s, {tq:.0f}/{st:.0f} N m"
                             for g, r, sl, tq, st in zip(GIMBAL_NAMES, s["peak_rate"], s["slew"], s["peak_torque"],
                                                         s["stall"]))
        rows.append(f"<tr><td>{law}</td><td>{s['motion_s']:.1f}</td>{cells}<td>{s['peak_deg']:.3f} / "
                    f"{s['rms_deg']:.3f}</td>{cells_all}<td>{s['tiebreak_frames']}</td>"
                    f"<td style='font-size:80%'>{drives}</td></tr>")
    ratio = (f"<p class=note>Eq. (3) / Eq. (4): peak {entry['ratio_peak']:.2f}, RMS {entry['ratio_rms']:.2f}.</p>"
             if "ratio_peak" in entry else "<p class=note>The fourth gimbal never moves in this profile.</p>")
    return ("<table><tr><th>law</th><th>own motion, s</th><th colspan=3>common motion window: peak / RMS, deg "
            "(&Delta;X &Delta;Y &Delta;Z)</th><th>peak / RMS |B&minus;V0|</th><th colspan=3>whole run: peak / RMS, "
            "deg</th><th>tie-break frames</th><th>peak rate / slew, torque / stall</th></tr>"
            + "".join(rows) + "</table>" + ratio)
