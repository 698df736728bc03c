"""Part (c) of the paper's study: the default fourth-axis gain and the drives against the study.

The paper sized the sky-Earth drives on its maneuver profiles: they "generated gimbal rates
and accelerations of such a magnitude as to verify the sufficiency of the rate and torque
limits of the system" (Sec. 8.4), while the Table 2 constant-rate cases "were far more
extreme than normal flight maneuvers" and showed the psi rates and accelerations above the
original design at fourth-gimbal onset. dualdome keeps the drives of ``data/ses_servos.toml``
and checks them the same way:

1. **Default gain.** Eq. (4) is flown over every maneuver input of part (b) in which the
   fourth gimbal moves, for each gain of :data:`GAINS`. The error during fourth-gimbal motion
   grows with K (the drive whips the inner gimbals harder), the peak |theta| falls with K. The
   default K is the **smallest gain of the grid at which no maneuver input takes |theta| above
   THETA_BOUND_DEG = 70 deg** (the inner rates then stay within 1/cos 70 deg = 2.9 times the
   transparency rate, against 2 at the 60 deg cone). ``data/station_defaults.toml`` holds it;
   the study says whether the shipped value still agrees.
2. **Sizing.** At that gain, every drive's peak rate, acceleration and torque over those
   inputs against its slew rate and stall torque; the margin (limit / peak) must be at least
   SIZING_MARGIN = 2 on every drive.
3. **Table 2 at the default gain**: the worst run of each case against the same drives. No gain
   keeps the Table 2 grid within them (part (a) sweeps K): below about 20 rad/s the pitch
   gimbal reaches lock and the inner rates run to tens of rad/s, above it the fourth axis
   needs thousands of N m. Those exceedances are reported as the finding (the paper's own:
   Table 2 exceeded the original design), not designed away.
"""

from __future__ import annotations

import html
import math
import tempfile
from pathlib import Path

import numpy as np

from ..gimbal.dynamics import GIMBAL_NAMES
from .maneuver_errors import compare_laws, error_statistics, fly, scenario_for

# Maneuver inputs in which the fourth gimbal moves (part (b); the shipped spirals never move it).
MOVING = ("loop_4g", "split_s_4g", "loop_8g", "split_s_8g", "loop_4g_x2", "split_s_4g_x2", "spiral_4g_x2")
GAINS = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0)     # rad/s
QUICK_GAINS = (2.0, 5.0, 10.0)
THETA_BOUND_DEG = 70.0
SIZING_MARGIN = 2.0


def choose_gain(rows: list[dict], bound_deg: float = THETA_BOUND_DEG) -> float | None:
    """The smallest gain (rad/s) of the :func:`sweep_eq4` ``rows`` that keeps every input's peak
    |theta| at or below ``bound_deg``; None if none does."""
    ok = [r["gain"] for r in rows if r["peak_theta_deg"] <= bound_deg]
    return min(ok) if ok else None


def sweep_eq4(names=MOVING, gains=GAINS, *, duration: float | None = None, progress=None) -> list[dict]:
    """Eq. (4) over ``names`` for each gain: per gain the worst peak |theta|, the worst peak error during
    fourth-gimbal motion, and per drive the peak rate, acceleration, torque over the inputs (SI).

    ``names``: maneuver inputs (names of :data:`dualdome.studies.maneuver_errors.CASES`); ``gains``:
    the drive gains K, rad/s; ``duration``: each run's length, s (None: the whole profile);
    ``progress``: None or a function called with one line of text as the work goes on.
    """
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for k in gains:
            per = {}
            for name in names:
                log = work / f"{name}_{k:g}.h5"
                fly(scenario_for(name, "eq4", float(k), duration=duration, work_dir=work), log)
                st = error_statistics(log)
                compare_laws({"eq4": st})
                per[name] = st
            row = {"gain": float(k),
                   "peak_theta_deg": max(s["peak_abs_theta_deg"] for s in per.values()),
                   "peak_motion_error_deg": max(s["peak_deg"] for s in per.values()),
                   "peak_rate": np.max([s["peak_rate"] for s in per.values()], axis=0).tolist(),
                   "peak_accel": np.max([s["peak_accel"] for s in per.values()], axis=0).tolist(),
                   "peak_torque": np.max([s["peak_torque"] for s in per.values()], axis=0).tolist(),
                   "slew": next(iter(per.values()))["slew"], "stall": next(iter(per.values()))["stall"],
                   "tiebreak_frames": sum(s["tiebreak_frames"] for s in per.values()),
                   "theta_by_input_deg": {n: s["peak_abs_theta_deg"] for n, s in per.items()}}
            row["margin_rate"] = [lim / p if p > 0 else math.inf for lim, p in zip(row["slew"], row["peak_rate"])]
            row["margin_torque"] = [lim / p if p > 0 else math.inf for lim, p in zip(row["stall"], row["peak_torque"])]
            rows.append(row)
            if progress is not None:
                progress(f"Eq. (4) K = {k:g} rad/s over {len(names)} maneuver inputs: peak |theta| "
                         f"{row['peak_theta_deg']:.1f} deg, peak error during motion {row['peak_motion_error_deg']:.3f} deg")
    return rows


def table2_at(gain: float, grid, progress=None) -> list:
    """Design check (:func:`dualdome.studies.table2.design_check`) of each Table 2 case's worst run at
    ``gain`` (rad/s) over the Table 2 ``grid``; ``progress`` is not used (the signature of the parts)."""
    from .table2 import design_check, run_case

    return [design_check(run_case(c, "eq4", gain, grid)) for c in grid.cases]


def sizing_part(grid, *, quick: bool = False, progress=None) -> tuple[dict, list, str]:
    """Run part (c); returns (summary, [(file name, png bytes)], html fragment).

    ``grid``: the Table 2 grid of the design check; ``quick``: one input and three gains (a smoke
    test); ``progress``: None or a function called with one line of text as the work goes on.
    """
    from ..sim.build import station_defaults

    names = ("split_s_4g",) if quick else MOVING
    gains = QUICK_GAINS if quick else GAINS
    rows = sweep_eq4(names, gains, duration=20.0 if quick else None, progress=progress)
    chosen = choose_gain(rows)
    shipped = float(station_defaults()["drive_gain_per_s"])
    at = next((r for r in rows if r["gain"] == chosen), None)
    margin = min(min(at["margin_rate"]), min(at["margin_torque"])) if at else float("nan")
    checks = table2_at(shipped, grid, progress)
    t2 = [{"case": c.case, "kinematic_rate_rad_s": c.kinematic_rate.tolist(),
           "kinematic_accel_rad_s2": c.kinematic_accel.tolist(), "inverse_torque_N_m": c.inverse_torque.tolist(),
           "exceedances": c.exceeded()} for c in checks]
    summary = {"inputs": list(names), "gains_rad_s": list(gains), "theta_bound_deg": THETA_BOUND_DEG,
               "rows": rows, "chosen_gain_rad_s": chosen, "shipped_gain_rad_s": shipped,
               "shipped_agrees": chosen == shipped, "margin_at_chosen": margin, "required_margin": SIZING_MARGIN,
               "drives_sufficient": bool(margin >= SIZING_MARGIN), "table2_at_shipped_gain": t2}
    png = _plot(rows, chosen)
    frag = _html(summary, at, checks, png)
    return summary, [("default_gain.png", png)], frag


def _plot(rows, chosen) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..outputs.figures import figure_png

    k = [r["gain"] for r in rows]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    a1.semilogx(k, [r["peak_theta_deg"] for r in rows], "o-")
    a1.axhline(THETA_BOUND_DEG, color="r", ls=":", lw=0.8)
    a1.set_ylabel("peak |theta| over the inputs, deg")
    a2.semilogx(k, [r["peak_motion_error_deg"] for r in rows], "o-")
    a2.set_ylabel("peak |B - V0| component during\nfourth-gimbal motion, deg")
    for ax in (a1, a2):
        ax.set_xlabel("Eq. (4) gain K, rad/s")
        ax.grid(True, which="both", alpha=0.3)
        if chosen is not None:
            ax.axvline(chosen, color="k", ls="--", lw=0.8)
    fig.tight_layout()
    return figure_png(fig)


def _html(summary, at, checks, png) -> str:
    from ..outputs.figures import img_tag

    chosen, shipped = summary["chosen_gain_rad_s"], summary["shipped_gain_rad_s"]
    head = "".join(f"<th>{g}</th>" for g in GIMBAL_NAMES)
    sizing = ""
    if at is not None:
        cells = "".join(f"<td>{r:.2f} / {s:.0f} (x{mr:.0f})<br>{a:.1f}<br>{t:.1f} / {st:.0f} (x{mt:.0f})</td>"
                        for r, s, mr, a, t, st, mt in zip(at["peak_rate"], at["slew"], at["margin_rate"],
                                                          at["peak_accel"], at["peak_torque"], at["stall"],
                                                          at["margin_torque"]))
        sizing = (f"<table><tr><th></th>{head}</tr><tr><td>maneuvers, K = {chosen:g}</td>{cells}</tr></table>"
                  "<p class=note>Each cell: peak rate / slew rate, rad/s (margin); peak acceleration, rad/s&sup2;; "
                  "peak drive torque / stall torque, N m (margin); over every maneuver input.</p>")
    rows = []
    for c in checks:
        cells = "".join(f"<td{' class=over' if c.kinematic_rate[i] > c.slew_limit[i] or c.inverse_torque[i] > c.stall_limit[i] else ''}>"
                        f"{c.kinematic_rate[i]:.1f} / {c.slew_limit[i]:.0f}<br>{c.inverse_torque[i]:.0f} / "
                        f"{c.stall_limit[i]:.0f}</td>" for i in range(4))
        rows.append(f"<tr><td>{html.escape(c.case)}</td>{cells}</tr>")
    verdict = ("agrees with" if summary["shipped_agrees"] else "DOES NOT agree with")
    return (f"<h2>(c) The default gain and the drives</h2>"
            f"<p>Eq. (4) over the maneuver inputs in which the fourth gimbal moves ({html.escape(', '.join(summary['inputs']))}), "
            f"K = {', '.join(f'{g:g}' for g in summary['gains_rad_s'])} rad/s. The error during fourth-gimbal motion "
            f"grows with K and the peak |theta| falls with it; the default K is the smallest gain that keeps |theta| "
            f"&le; {THETA_BOUND_DEG:g}&deg; in every input: <b>K = {chosen} rad/s</b>, which {verdict} "
            f"data/station_defaults.toml (K = {shipped:g} rad/s).</p>{img_tag(png)}"
            f"<p>At that gain every drive has a margin of at least <b>{summary['margin_at_chosen']:.1f}</b> "
            f"(required {SIZING_MARGIN:g}): the drives of data/ses_servos.toml are "
            f"{'sufficient' if summary['drives_sufficient'] else 'NOT sufficient'} for the maneuvers.</p>{sizing}"
            f"<h3>Table 2 at the default K = {shipped:g} rad/s</h3><table><tr><th>case</th>{head}</tr>{''.join(rows)}"
            "</table><p class=note>Commanded peak rate / slew (rad/s); torque to follow exactly / stall (N m). "
            "Red: exceeded. No gain keeps the Table 2 grid within these drives (part (a)): the finding, as the "
            "paper's Table 2 cases exceeded its original design.</p>")
