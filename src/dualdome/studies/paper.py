"""``dualdome study paper``: the paper's Section 8.4 studies in one command.

Part (a), :mod:`dualdome.studies.table2`: the Table 2 constant-rate cases over a grid of
initial alpha and pitch attitude, the optimum gain of drive laws Eq. (3) (the paper's) and
Eq. (4), and the design check of the worst runs.

Part (b), :mod:`dualdome.studies.maneuver_errors`: the maneuver profiles through one
station with Eq. (3) and with Eq. (4), the projection errors side by side (Figs. 11, 12).

Part (c), :mod:`dualdome.studies.drive_sizing`: the default Eq. (4) gain from the maneuvers,
the drives' margins at it, and Table 2 at it.

The study writes ``index.html`` (self-contained), ``summary.json`` and the PNG plots into
its output folder, and returns the summary.
"""

from __future__ import annotations

import html
import json
import math
import time
from pathlib import Path

import numpy as np

from ..gimbal.dynamics import GIMBAL_NAMES
from ..outputs.figures import figure_png, img_tag
from .table2 import DesignCheck, GainSweep, Table2Grid, design_check, sweep_gain

# The original design specification the paper's finding is measured against: a gimbal set
# away from lock needs no more than the vehicle's own rates, Table 1 (p 8, q and r 3 rad/s).
TABLE1_MAX_RATE = 8.0  # rad/s


def _plot_sweeps(sweeps: list[GainSweep]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for s in sweeps:
        ax1.loglog(s.gains, s.j, "o-", label=f"{s.law}, optimum K = {s.best_gain:g} rad/s")
        ax2.semilogx(s.gains, np.degrees(s.max_theta), "o-", label=s.law)
    ax1.set_xlabel("gain K, rad/s")
    ax1.set_ylabel("J = peak |phi_dot|, |psi_dot| over the grid, rad/s")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.axhline(60.0, color="k", ls=":", lw=0.8)
    ax2.set_xlabel("gain K, rad/s")
    ax2.set_ylabel("peak |theta| over the grid, deg")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend()
    fig.tight_layout()
    return figure_png(fig)


def _check_rows(law: str, gain: float, checks: list[DesignCheck]) -> str:
    rows = []
    for c in checks:
        cells = [f"<td>{html.escape(c.case)}</td>"]
        for i in range(4):
            rate, slew = c.kinematic_rate[i], c.slew_limit[i]
            torque, stall = c.inverse_torque[i], c.stall_limit[i]
            style = ' class="over"' if rate > slew or torque > stall else ""
            cells.append(f"<td{style}>{rate:.1f} / {slew:.0f}<br>{torque:.0f} / {stall:.0f}<br>"
                         f"{c.servo_torque[i]:.0f}; {math.degrees(c.servo_error[i]):.1f}&deg;</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    head = "".join(f"<th>{g}</th>" for g in GIMBALS)
    return (f"<h3>{law}, K = {gain:g} rad/s</h3><table><tr><th>case</th>{head}</tr>{''.join(rows)}</table>"
            "<p class=note>Each cell: commanded peak rate / slew limit (rad/s); torque to follow the commands "
            "exactly / stall torque (N m); the servo model's peak drive torque (N m); its peak tracking error. "
            "Red: a limit exceeded.</p>")


GIMBALS = GIMBAL_NAMES


def table2_part(grid: Table2Grid, progress=None) -> tuple[dict, list[tuple[str, bytes]], str]:
    """Run part (a) over the Table 2 ``grid``; returns (summary, [(file name, png bytes)], html fragment).

    ``progress``: None or a function called with one line of text as the work goes on.
    """
    sweeps = [sweep_gain(law, grid, progress) for law in ("eq3", "eq4")]
    checks = {s.law: [design_check(r) for r in s.best] for s in sweeps}
    summary = {"grid": {"cases": list(grid.cases), "alpha0_deg": list(grid.alpha0_deg),
                        "pitch0_deg": list(grid.pitch0_deg), "duration_s": grid.duration, "dt_s": grid.dt,
                        "lag_s": grid.lag, "starts": len(grid.starts())},
               "criterion": "J(K) = peak |phi_dot| or |psi_dot| over every case, start and time, rad/s"}
    for s in sweeps:
        law_checks = checks[s.law]
        psi_peak = max(c.kinematic_rate[3] for c in law_checks)
        summary[s.law] = {
            "gains_rad_s": s.gains.tolist(), "J_rad_s": s.j.tolist(),
            "max_theta_deg": np.degrees(s.max_theta).tolist(), "optimum_gain_rad_s": s.best_gain,
            "J_at_optimum_rad_s": float(np.min(s.j)),
            "psi_rate_peak_rad_s": float(psi_peak),
            "psi_rate_exceeds_table1": bool(psi_peak > TABLE1_MAX_RATE),
            "exceedances": {c.case: c.exceeded() for c in law_checks},
            "tiebreak_frames": {r.case: r.tiebreak_frames for r in s.best},
            "peaks": {c.case: {"kinematic_rate_rad_s": c.kinematic_rate.tolist(),
                               "kinematic_accel_rad_s2": c.kinematic_accel.tolist(),
                               "inverse_torque_N_m": c.inverse_torque.tolist(),
                               "servo_torque_N_m": c.servo_torque.tolist(),
                               "servo_error_rad": c.servo_error.tolist()} for c in law_checks},
        }
    sweep_png = _plot_sweeps(sweeps)
    e3 = summary["eq3"]
    finding = (f"With Eq. (3) at its optimum K = {e3['optimum_gain_rad_s']:g} rad/s the psi gimbal is commanded "
               f"up to {e3['psi_rate_peak_rad_s']:.1f} rad/s, "
               f"{'above' if e3['psi_rate_exceeds_table1'] else 'within'} the {TABLE1_MAX_RATE:g} rad/s of Table 1, the "
               "largest vehicle rate, taken here as the original gimbal design rate, which the paper does not give "
               "(the paper: during fourth-gimbal onset the psi rates and accelerations exceeded the original design).")
    summary["finding"] = finding
    frag = [f"<h2>(a) Table 2 constant-rate cases</h2><p>{summary['grid']['starts']} starts per case "
            f"(alpha0 {list(grid.alpha0_deg)} deg x pitch {list(grid.pitch0_deg)} deg, starts within 5 deg of "
            f"lock left out), {grid.duration:g} s at {grid.dt * 1e3:g} ms, onset lag {grid.lag:g} s.</p>"
            f"<p>Optimum K: the gain of the sweep that minimises {html.escape(summary['criterion'])}.</p>",
            img_tag(sweep_png), f"<p><b>{html.escape(finding)}</b></p>"]
    for s in sweeps:
        tb = summary[s.law]["tiebreak_frames"]
        frag.append(f"<p>{s.law} at K = {s.best_gain:g} rad/s: the drive law's sin(phi) = 0 tie-break decided the "
                    f"direction on {sum(tb.values())} samples over every start ("
                    + ", ".join(f"{html.escape(k)} {v}" for k, v in tb.items()) + ").</p>")
    for s in sweeps:
        frag.append(_check_rows(s.law, s.best_gain, checks[s.law]))
    return summary, [("gain_sweep.png", sweep_png)], "".join(frag)


PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>dualdome: the paper's study</title>
<style>body{{font-family:sans-serif;max-width:1150px;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #bbb;padding:3px 8px;font-size:90%;text-align:right}}td.over{{background:#fdd}}
p.note{{font-size:85%;color:#555}}img{{max-width:100%}}</style></head><body>
<h1>The paper's study (Section 8.4)</h1><p>dualdome {version}, {when}, {seconds:.0f} s{quick}.</p>{body}</body></html>"""


def run_paper_study(out: Path, *, quick: bool = False, progress=None) -> dict:
    """Run the study, write ``out/index.html``, ``out/summary.json`` and the plots into the folder
    ``out``; return the summary. ``quick``: a small grid and fewer gains (a smoke test, minutes);
    ``progress``: None or a function called with one line of text as the work goes on.
    """
    from .. import __version__

    t0 = time.perf_counter()
    grid = Table2Grid.quick() if quick else Table2Grid()
    summary_a, images, frag_a = table2_part(grid, progress)
    summary = {"quick": quick, "table2": summary_a}
    body = frag_a
    from .maneuver_errors import maneuver_part

    gains = {law: summary_a[law]["optimum_gain_rad_s"] for law in ("eq3", "eq4")}
    summary_b, images_b, frag_b = maneuver_part(quick=quick, gains=gains, progress=progress)
    summary["maneuvers"] = summary_b
    images += images_b
    body += frag_b
    from .drive_sizing import sizing_part

    summary_c, images_c, frag_c = sizing_part(grid, quick=quick, progress=progress)
    summary["drive_sizing"] = summary_c
    images += images_c
    body += frag_c
    summary["seconds"] = time.perf_counter() - t0
    for name, data in images:
        (out / name).write_bytes(data)
    page = PAGE.format(version=__version__, when=time.strftime("%Y-%m-%d %H:%M"), seconds=summary["seconds"],
                       quick=" (quick: reduced grid)" if quick else "", body=body)
    tmp = out / "index.html.part"
    tmp.write_text(page)
    tmp.replace(out / "index.html")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
