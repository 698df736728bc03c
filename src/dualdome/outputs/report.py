"""The run report: one self-contained HTML page per run, computed from the run log.

Everything in the report is read back from the log file (never from the simulator's
memory), so the report says what the log holds. The page has:

* a table of maxima: per station the peak |Delta X|, |Delta Y|, |Delta Z| (the paper's
  component differences B - V0, deg and inches on the screen), the peak of each component
  of the rotation vector V0 -> B, the frames on which the drive law's phi = 0 tie-break
  decided its direction, the peak |rate|, |acceleration| and |drive torque| of every sky-Earth
  gimbal against its design limit (where the log carries one), and per vehicle the Table 1
  quantities (body rates and accelerations, load factors, rate of climb, range and range
  rate) against Table 1;
* per station, the vehicle it shows (its target), the gimbal angles, rates, accelerations and torques against their limits,
  and Delta X, Y, Z (component differences, with the rotation vector beside them) in
  degrees with an inch scale, maneuver phases labelled on the time
  axis and the periods of fourth-gimbal motion shaded (as in Figs. 11-12);
* the trajectories of every aircraft;
* the run's events (ground impacts, fuel starvation: :mod:`dualdome.sim.events`), a table of
  time, vehicle, kind and message.

A failed run (stopped on a non-finite value) is reported from the frames its log
holds, under a "run failed: ..." banner (an interrupted one under "run interrupted by
SIGINT at t = ..."); a figure that cannot be drawn is replaced by
a note. Writing the report never raises on what a log contains.

The peaks are also embedded as JSON (``<script id="dualdome-peaks">``, SI units) so
a program can check them against the log.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..facility.sphere import Sphere
from .figures import figure_png
from ..units import FOOT
from ..sim.channels import (DELTA_COMPONENTS, DELTA_DIFFERENCES, DELTA_ROTATION, DRIVE_TIEBREAK, GIMBALS, PHASE, RANGE, RANGE_RATE,
                       SES_ACCELS, SES_ANGLES, SES_RATES, SES_TORQUES, TABLE1_RANGE_RATE,
                       TABLE1_RANGE, TABLE1_RELATIVE_RATE_OF_CLIMB, TABLE1_SOURCE, station_path)
from ..sim.events import events_from_log
from ..sim.recorder import failure, interruption, is_complete, n_frames, open_log, read_blocks
from ..sim.runfolder import write_replacing

INCH_PER_DEG = Sphere().inches_per_degree       # 4.19 in on the 40-ft sphere; the paper (Sec. 8.4) says 4 in
ALPHA_MOVING = 1e-9                              # |alpha_dot| above this, rad/s: fourth gimbal moving

# How each unit is shown to people: (display unit, factor from the SI unit).
# The paper's units: Tables 1 and 2 give rates in rad/sec and accelerations in rad/sec^2, ranges
# in ft; Figs. 11-12 give the errors in degrees. The CLI's summary and the report use these alike.
_DISPLAY = {"rad": ("deg", math.degrees(1.0)), "rad/s": ("rad/s", 1.0),
            "rad/s^2": ("rad/s²", 1.0), "m": ("ft", 1.0 / FOOT),
            "m/s": ("ft/s", 1.0 / FOOT), "N m": ("N m", 1.0), "g": ("g", 1.0), "1": ("", 1.0)}


@dataclass
class Peak:
    """The extremes of one component of one channel against its limits, SI units.

    ``peak`` is the largest magnitude (what the tables show); ``minimum`` and ``maximum`` are
    the signed extremes, checked against the signed bounds ``lower`` and ``upper`` (Table 1's
    are not all symmetric: n_z from -3 to +10 g). A channel with only a magnitude limit has
    ``lower = -limit``, ``upper = +limit``.

    Attributes
    ----------
    channel : str
        Log path of the channel.
    component : str
        Component name ("" for a scalar).
    label : str
        What a person reads.
    unit : str
        The SI unit of every number below (a name, e.g. "rad/s").
    peak : float
        Largest magnitude max |x| over the log, in ``unit``.
    t_peak : float
        Time of the peak, s.
    limit : float or None
        Magnitude limit, same unit as ``peak`` (None: none recorded).
    limit_source : str
        Where the limit comes from (Table 1, a design bound), a name.
    minimum, maximum : float
        Signed extremes over the log, same unit as ``peak`` (NaN for a derived magnitude).
    t_minimum, t_maximum : float
        Times of the extremes, s.
    lower, upper : float or None
        Signed bounds, same unit as ``peak`` (None: unbounded on that side).
    """

    channel: str          # log path
    component: str        # component name ("" for a scalar)
    label: str            # what a person reads
    unit: str             # SI unit
    peak: float           # max |x| over the log
    t_peak: float         # time of the peak, s
    limit: float | None   # magnitude limit, same unit (None: none recorded)
    limit_source: str
    minimum: float = math.nan
    t_minimum: float = math.nan
    maximum: float = math.nan
    t_maximum: float = math.nan
    lower: float | None = None     # signed bounds (None: unbounded on that side)
    upper: float | None = None

    @property
    def exceeded(self) -> bool:
        """Whether any bound is crossed (:meth:`violations` is not empty)."""
        return bool(self.violations())

    def violations(self) -> list[tuple[str, float, float, float]]:
        """Each bound crossed: ``(side, extreme value, bound, time)``, side "above" or "below"."""
        out = []
        upper = self.upper if self.upper is not None else self.limit
        lower = self.lower if self.lower is not None else (None if self.limit is None else -self.limit)
        if self.upper is None and self.lower is None and self.limit is not None and math.isnan(self.maximum):
            # A derived magnitude (no signed extremes): compare the peak with the limit.
            return [("above", self.peak, self.limit, self.t_peak)] if self.peak > self.limit else []
        if upper is not None and self.maximum > upper:
            out.append(("above", self.maximum, upper, self.t_maximum))
        if lower is not None and self.minimum < lower:
            out.append(("below", self.minimum, lower, self.t_minimum))
        return out


def display_value(value: float, unit: str) -> tuple[float, str]:
    """``value`` (SI ``unit``) in the unit a person reads (deg, deg/s, ft, ...), and that unit."""
    shown, factor = _DISPLAY.get(unit, (unit, 1.0))
    return value * factor, shown


# The report reads the log this many frames at a time and draws at most this many points per
# line, so its memory and time stay flat in the length of the run (an hour is 180,000 frames).
# The figures are made at the dpi they are saved at: tight_layout's text extents are then the ones
# the drawing reuses (matplotlib caches them per dpi), not measured twice.
REPORT_DPI = 90
BLOCK_ROWS = 16384
PLOT_POINTS = 4000


def _blocks(ds, n: int, rows: int = BLOCK_ROWS):
    """``(start, block)`` of rows ``start:start+rows`` of ``ds`` as float, up to row ``n``."""
    for start, block in read_blocks(ds, n, rows):
        yield start, block.astype(float, copy=False)


def envelope(ds, n: int, time_ds, points: int = PLOT_POINTS) -> list[tuple[np.ndarray, np.ndarray]]:
    """What a plot of the first ``n`` rows of ``ds`` against time shows, in at most ``points``
    points per component: per bin of rows its minimum and its maximum, in time order.

    Every extreme of the data is kept (a peak never disappears from a figure); returns one
    ``(t, y)`` per component (the rows themselves when there are few enough).

    Parameters
    ----------
    ds : h5py dataset
        A log channel, one row per frame (SI units).
    n : int
        The number of rows (frames) to read.
    time_ds : h5py dataset
        The log's ``time`` channel, s.
    points : int
        The largest number of points per component returned (a count).
    """
    width = int(np.prod(ds.shape[1:])) if ds.ndim > 1 else 1
    if n <= points:
        t = np.asarray(time_ds[:n], dtype=float)
        y = np.asarray(ds[:n], dtype=float).reshape(n, width)
        return [(t, y[:, i]) for i in range(width)]
    per_bin = -(-2 * n // points)                        # rows per bin, two points out of each
    rows = per_bin * max(1, BLOCK_ROWS // per_bin)
    ts, ys = [[] for _ in range(width)], [[] for _ in range(width)]
    for start, block in _blocks(ds, n, rows):
        t = np.asarray(time_ds[start:start + block.shape[0]], dtype=float)
        m = block.shape[0]
        bins = -(-m // per_bin)
        pad = bins * per_bin - m
        y = np.pad(block.reshape(m, width), ((0, pad), (0, 0)), mode="edge").reshape(bins, per_bin, width)
        tt = np.pad(t, (0, pad), mode="edge").reshape(bins, per_bin)
        low = np.argmin(np.where(np.isnan(y), np.inf, y), axis=1)
        high = np.argmax(np.where(np.isnan(y), -np.inf, y), axis=1)
        for i in range(width):
            first, second = np.minimum(low[:, i], high[:, i]), np.maximum(low[:, i], high[:, i])
            idx = np.stack([first, second], axis=1)                     # time order within the bin
            rows_of = np.arange(bins)[:, None]
            ys[i].append(y[rows_of, idx, i].ravel())
            ts[i].append(tt[rows_of, idx].ravel())
    return [(np.concatenate(ts[i]), np.concatenate(ys[i])) for i in range(width)]


def _peaks_of(log, path: str, label: str, t, n: int) -> list[Peak]:
    """The peaks of every component of channel ``path`` over its first ``n`` rows (``t``: the
    time dataset or array), read ``BLOCK_ROWS`` at a time."""
    ds = log[path]
    comps = [c for c in str(ds.attrs.get("components", "")).split(",") if c] or [""]
    width = len(comps)
    # (value, row) of the largest |x|, the minimum and the maximum per component. A NaN (a log
    # written before runs stopped on non-finite values) is the peak: inf.
    peak = np.full(width, -1.0)
    low, high = np.full(width, np.inf), np.full(width, -np.inf)
    k_peak, k_low, k_high = np.zeros(width, int), np.zeros(width, int), np.zeros(width, int)
    for start, block in _blocks(ds, n):
        block = block.reshape(block.shape[0], width)
        bad = np.isnan(block)
        mag = np.where(bad, np.inf, np.abs(block))
        for values, best, rows, better, pick in (
                (mag, peak, k_peak, np.greater, np.argmax),
                (np.where(bad, -np.inf, block), low, k_low, np.less, np.argmin),
                (np.where(bad, np.inf, block), high, k_high, np.greater, np.argmax)):
            k = pick(values, axis=0)
            v = values[k, np.arange(width)]
            take = better(v, best)
            best[take], rows[take] = v[take], start + k[take]
    if n == 0:
        peak[:], low[:], high[:] = 0.0, 0.0, 0.0
    times = t if n else np.zeros(1)

    def per_component(name):
        value = ds.attrs.get(name)
        return None if value is None else np.broadcast_to(np.asarray(value, float), (width,))

    limits, lowers, uppers = per_component("limit"), per_component("limit_lower"), per_component("limit_upper")
    out = []
    for i, comp in enumerate(comps):
        limit = None if limits is None else float(limits[i])
        lower = float(lowers[i]) if lowers is not None else (None if limit is None else -limit)
        upper = float(uppers[i]) if uppers is not None else limit
        out.append(Peak(path, comp, f"{label} {comp}".strip(), str(ds.attrs.get("unit", "")),
                        float(peak[i]), float(times[k_peak[i]]), limit, str(ds.attrs.get("limit_source", "")),
                        float(low[i]), float(times[k_low[i]]), float(high[i]), float(times[k_high[i]]),
                        lower, upper))
    return out


def stations_in(log) -> list[str]:
    """Names of the stations recorded in ``log`` (those with a Delta X, Y, Z channel)."""
    return [k for k in log if k not in ("time", "status", "events") and station_path(k, DELTA_DIFFERENCES) in log]


def vehicles_in(log) -> list[str]:
    """Names of the vehicles recorded in ``log``."""
    return [k for k in log if k not in ("time", "status", "events") and f"{k}/vehicle" in log]


def station_targets_in(log) -> dict[str, str]:
    """Station name -> the vehicle it shows, for every station of ``log``.

    From the root attribute ``station_targets`` (JSON, written by the run job); a log without
    it (written by a bare :class:`~dualdome.sim.recorder.Recorder`, or by dualdome before
    N vehicles) has two vehicles, each station showing the other; otherwise the station is left out.
    """
    try:
        given = json.loads(str(log.attrs.get("station_targets", "{}")))
    except json.JSONDecodeError:
        given = {}
    given = given if isinstance(given, dict) else {}
    vehicles = vehicles_in(log)
    out = {}
    for s in stations_in(log):
        target = given.get(s)
        if target is None and len(vehicles) == 2 and s in vehicles:
            target = vehicles[1] if s == vehicles[0] else vehicles[0]
        if isinstance(target, str) and target in vehicles:
            out[s] = target
    return out


def peaks_from_log(log_path) -> list[Peak]:
    """Every peak the report tabulates, computed from the log file at ``log_path``."""
    with open_log(log_path) as log:
        n = n_frames(log)
        t = log["time"][:n]
        peaks: list[Peak] = []
        for s in stations_in(log):
            peaks += _peaks_of(log, station_path(s, DELTA_DIFFERENCES),
                               f"station {s} error (component difference B - V0)", t, n)
            peaks += _peaks_of(log, station_path(s, DELTA_ROTATION), f"station {s} error (rotation V0 -> B)", t, n)
            for name, label in ((SES_RATES, "rate"), (SES_ACCELS, "acceleration"),
                                (SES_TORQUES, "drive torque")):
                if station_path(s, name) in log:
                    peaks += _peaks_of(log, station_path(s, name), f"station {s} gimbal {label}", t, n)
        for v in vehicles_in(log):
            g = f"{v}/vehicle"
            for name, label in (("omega_body", "body rate"), ("omega_dot_body", "body acceleration"),
                                ("load_factor_normal", "normal load factor"),
                                ("load_factor_lateral", "lateral load factor"),
                                ("rate_of_climb", "rate of climb")):
                peaks += _peaks_of(log, f"{g}/{name}", f"vehicle {v} {label}", t, n)
            if station_path(v, RANGE_RATE) in log:
                p = _peaks_of(log, station_path(v, RANGE_RATE), f"vehicle {v} range rate", t, n)[0]
                p.limit, p.limit_source = TABLE1_RANGE_RATE, TABLE1_SOURCE
                p.lower, p.upper = -TABLE1_RANGE_RATE, TABLE1_RANGE_RATE
                peaks.append(p)
            if station_path(v, RANGE) in log:
                # Table 1's simulated range, 300 to 45,000 ft: outside it the target image is clamped.
                p = _peaks_of(log, station_path(v, RANGE), f"vehicle {v} range", t, n)[0]
                p.limit, p.limit_source = TABLE1_RANGE[1], TABLE1_SOURCE + " (300-45,000 ft)"
                p.lower, p.upper = TABLE1_RANGE
                peaks.append(p)
        vs = vehicles_in(log)
        if len(vs) == 2:
            peaks.append(_relative_climb_peak(log, vs, t, n))
        else:
            # Table 1's relative rate of climb is a pair's: each station's own vehicle and its target.
            seen = set()
            for s, target in station_targets_in(log).items():
                if frozenset((s, target)) not in seen:
                    seen.add(frozenset((s, target)))
                    peaks.append(_relative_climb_peak(log, [s, target], t, n, f"relative rate of climb {s} - {target}"))
    return peaks


def _relative_climb_peak(log, vehicles, t, n, label: str = "relative rate of climb") -> Peak:
    # A derived quantity: its "channel" names both datasets, first minus second.
    a, b = (f"{v}/vehicle/rate_of_climb" for v in vehicles)
    diff = np.asarray(log[a][:n] - log[b][:n], dtype=float) if n else np.zeros(1)
    t = t if n else np.zeros(1)
    bad = np.isnan(diff)
    k = int(np.argmax(np.where(bad, np.inf, np.abs(diff))))
    k_min, k_max = int(np.argmin(np.where(bad, -np.inf, diff))), int(np.argmax(np.where(bad, np.inf, diff)))
    return Peak(f"{a}-{b}", "", label, "m/s", float(abs(diff[k])) if not bad[k] else math.inf,
                float(t[k]), TABLE1_RELATIVE_RATE_OF_CLIMB, TABLE1_SOURCE, float(diff[k_min]), float(t[k_min]),
                float(diff[k_max]), float(t[k_max]), -TABLE1_RELATIVE_RATE_OF_CLIMB, TABLE1_RELATIVE_RATE_OF_CLIMB)


def lock_frames_from_log(log_path) -> dict[str, int]:
    """Per station, the number of logged frames whose commands were within the gimbal-lock margin,
    read from the log at ``log_path``."""
    from ..sim.station import SES_LOCK_FLAG

    with open_log(log_path) as log:
        n = n_frames(log)
        return {s: int(np.count_nonzero(log[station_path(s, SES_LOCK_FLAG)][:n]))
                for s in stations_in(log) if station_path(s, SES_LOCK_FLAG) in log}


def range_extent(log, station: str, n: int) -> tuple[float, float] | None:
    """(min, max) range seen by ``station``, m, or None if not recorded; from the open ``log``, its
    first ``n`` frames (a count)."""
    path = station_path(station, RANGE)
    if path not in log or n == 0:
        return None
    r = log[path][:n]
    return float(np.min(r)), float(np.max(r))


# ---------------------------------------------------------------------- phases


def phase_intervals(log, vehicle: str, n: int) -> list[tuple[str, float, float]]:
    """The maneuver phases of ``vehicle``'s pilot: (name, start s, end s), from the open ``log``, its
    first ``n`` frames (a count)."""
    path = f"{vehicle}/{PHASE}"
    if path not in log or n == 0:
        return []
    phase = log[path][:n]
    t = log["time"][:n]
    out = []
    start = 0
    for k in range(1, n + 1):
        if k == n or phase[k] != phase[start]:
            name = phase[start].decode("ascii", "replace")
            if name:
                out.append((name, float(t[start]), float(t[k - 1])))
            start = k
    return out


def _motion_intervals(t: np.ndarray, alpha_rate: np.ndarray) -> list[tuple[float, float]]:
    moving = np.abs(alpha_rate) > ALPHA_MOVING
    out = []
    k = 0
    n = len(t)
    while k < n:
        if moving[k]:
            j = k
            while j + 1 < n and moving[j + 1]:
                j += 1
            out.append((float(t[k]), float(t[j])))
            k = j + 1
        else:
            k += 1
    return out


def fourth_gimbal_motion(log, station: str, n: int) -> list[tuple[float, float]]:
    """Intervals (s) during which the commanded alpha rate of ``station`` is nonzero, from the open
    ``log``, its first ``n`` frames (a count)."""
    path = station_path(station, "ses/commanded_rates")
    if path not in log:
        return []
    return _motion_intervals(log["time"][:n], log[path][:n, 0])


# ---------------------------------------------------------------------- plots


def _png(fig) -> str:
    """``fig`` as base64 PNG at ``REPORT_DPI``, then closed."""
    return base64.b64encode(figure_png(fig, dpi=REPORT_DPI)).decode("ascii")


def maneuvers_of(phases) -> list[tuple[str, float, float]]:
    """Phases merged by maneuver (the part of ``"loop: pull-up"`` before the colon); ``phases`` are
    ``(name, start s, end s)`` as :func:`phase_intervals` gives them, and so is the result."""
    out: list[list] = []
    for name, t0, t1 in phases:
        head = name.split(":")[0].strip()
        if out and out[-1][0] == head:
            out[-1][2] = t1
        else:
            out.append([head, t0, t1])
    return [tuple(m) for m in out]


def _label_phases(ax, phases, top=True):
    # Every phase boundary as a line; the maneuver names above the top axes (the phase
    # names themselves are listed in a table of the page, they would overlap here).
    for _, t0, _ in phases:
        ax.axvline(t0, color="0.6", lw=0.6, ls="--")
    if top:
        for name, t0, t1 in maneuvers_of(phases):
            ax.axvline(t0, color="0.2", lw=1.0)
            ax.text(0.5 * (t0 + t1), 1.01, name, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=9)


def _shade(ax, intervals):
    for t0, t1 in intervals:
        ax.axvspan(t0, max(t1, t0 + 1e-9), color="orange", alpha=0.15, lw=0)


def _gimbal_figure(log, s: str, n: int, t, phases, motion) -> str:
    import matplotlib.pyplot as plt

    rows = [(SES_ANGLES, "angle"), (SES_RATES, "rate"), (SES_ACCELS, "acceleration"),
            (SES_TORQUES, "drive torque")]
    rows = [(name, label) for name, label in rows if station_path(s, name) in log]
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 2.6 * len(rows)), sharex=True, squeeze=False,
                             dpi=REPORT_DPI)
    for ax, (name, label) in zip(axes[:, 0], rows):
        ds = log[station_path(s, name)]
        unit = str(ds.attrs.get("unit", ""))
        shown, factor = _DISPLAY.get(unit, (unit, 1.0))
        limits = ds.attrs.get("limit")
        peak = 0.0
        for i, (g, (tc, yc)) in enumerate(zip(GIMBALS, envelope(ds, n, log["time"]))):
            ax.plot(tc, yc * factor, lw=1.0, label=g, color=f"C{i}")
            finite = np.abs(yc[np.isfinite(yc)]) * factor
            peak = max(peak, float(np.max(finite)) if finite.size else 0.0)
        if limits is not None:
            lims = np.broadcast_to(np.asarray(limits, float), (4,)) * factor
            top = max(peak * 1.15, 1e-12)
            off = []
            for i, g in enumerate(GIMBALS):
                if lims[i] <= 1.5 * top:
                    for sign in (1, -1):
                        ax.axhline(sign * lims[i], color=f"C{i}", ls=":", lw=0.9)
                    top = max(top, lims[i] * 1.05)
                else:
                    off.append(f"{g} ±{lims[i]:.4g}")
            ax.set_ylim(-top, top)
            if off:
                ax.text(0.01, 0.03, "limits off scale: " + ", ".join(off) + f" {shown}",
                        transform=ax.transAxes, fontsize=8, color="0.3")
        ax.set_ylabel(f"{label}, {shown}")
        ax.grid(True, alpha=0.3)
        _shade(ax, motion)
        _label_phases(ax, phases, top=ax is axes[0, 0])
    axes[0, 0].legend(ncol=4, loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time, s")
    fig.suptitle(f"Station {s}: sky-Earth gimbals (dotted: limits; shaded: fourth-gimbal motion)")
    fig.tight_layout()
    return _png(fig)


def _delta_figure(log, s: str, n: int, t, phases, motion) -> str:
    import matplotlib.pyplot as plt

    data = envelope(log[station_path(s, DELTA_DIFFERENCES)], n, log["time"])
    rot = envelope(log[station_path(s, DELTA_ROTATION)], n, log["time"])
    fig, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True, dpi=REPORT_DPI)
    for i, (ax, comp) in enumerate(zip(axes, DELTA_COMPONENTS)):
        ax.plot(rot[i][0], np.degrees(rot[i][1]), lw=0.8, color="tab:blue", alpha=0.6,
                label="rotation vector V0 -> B, component")
        ax.plot(data[i][0], np.degrees(data[i][1]), lw=1.0, color="k", label="component difference B - V0 (the paper's)")
        ax.set_ylabel(f"Δ{comp[1]}, deg")
        ax.grid(True, alpha=0.3)
        inch = ax.secondary_yaxis("right", functions=(lambda d: d * INCH_PER_DEG,
                                                      lambda x: x / INCH_PER_DEG))
        inch.set_ylabel("in. on screen")
        _shade(ax, motion)
        _label_phases(ax, phases, top=i == 0)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time, s")
    fig.suptitle(f"Station {s}: projection errors ΔX, ΔY, ΔZ (1 deg = {INCH_PER_DEG:.2f} in. "
                 "on the 40-ft sphere)")
    fig.tight_layout()
    return _png(fig)


def _trajectory_figure(log, vehicles, n: int, t) -> str:
    import matplotlib.pyplot as plt

    fig, (plan, side, alt) = plt.subplots(1, 3, figsize=(14, 4.5), dpi=REPORT_DPI)
    # A flight path is smooth: every k-th frame draws it (PLOT_POINTS points in all).
    stride = max(1, -(-n // PLOT_POINTS))
    t = np.asarray(log["time"][0:n:stride])
    for v in vehicles:
        p = log[f"{v}/vehicle/position_ned"][0:n:stride] / FOOT
        h = log[f"{v}/vehicle/altitude"][0:n:stride] / FOOT
        (line,) = plan.plot(p[:, 1], p[:, 0], lw=1.2, label=v)
        plan.plot(p[0, 1], p[0, 0], "o", color=line.get_color())
        side.plot(p[:, 0], h, lw=1.2, label=v, color=line.get_color())
        side.plot(p[0, 0], h[0], "o", color=line.get_color())
        alt.plot(t, h, lw=1.2, label=v, color=line.get_color())
    plan.set_xlabel("east, ft")
    plan.set_ylabel("north, ft")
    plan.set_aspect("equal", adjustable="datalim")
    plan.set_title("plan view (o: start)")
    side.set_xlabel("north, ft")
    side.set_ylabel("altitude, ft")
    side.set_aspect("equal", adjustable="datalim")
    side.set_title("side view, looking west")
    alt.set_xlabel("time, s")
    alt.set_ylabel("altitude, ft")
    for ax in (plan, side, alt):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    return _png(fig)


# ---------------------------------------------------------------------- HTML


def _fmt(x: float | None, factor: float) -> str:
    return "—" if x is None or math.isnan(x) else f"{x * factor:.4g}"


def _table(peaks: list[Peak]) -> str:
    head = ("<tr><th>quantity</th><th>peak |x|</th><th>min</th><th>max</th><th>limits</th><th>unit</th>"
            "<th>peak at t, s</th><th>limit source</th><th></th></tr>")
    rows = []
    for p in peaks:
        shown, factor = _DISPLAY.get(p.unit, (p.unit, 1.0))
        if DELTA_DIFFERENCES in p.channel or DELTA_ROTATION in p.channel:
            shown = f"deg ({p.peak * math.degrees(1.0) * INCH_PER_DEG:.3g} in.)"
        bounds = "—" if p.lower is None and p.upper is None else \
            f"{_fmt(p.lower, factor)} to {_fmt(p.upper, factor)}"
        flag = "<b class='over'>exceeded</b>" if p.exceeded else ""
        rows.append(f"<tr><td>{html.escape(p.label)}</td><td>{_fmt(p.peak, factor)}</td>"
                    f"<td>{_fmt(p.minimum, factor)}</td><td>{_fmt(p.maximum, factor)}</td>"
                    f"<td>{bounds}</td><td>{html.escape(shown)}</td>"
                    f"<td>{p.t_peak:.2f}</td><td>{html.escape(p.limit_source)}</td><td>{flag}</td></tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def exceedance_lines(peaks: list[Peak]) -> list[str]:
    """One line per Table 1 or design bound crossed among ``peaks``: signed value, bound, unit a person
    reads, time."""
    lines = []
    for p in peaks:
        for side, value, bound, t in p.violations():
            shown, unit = display_value(value, p.unit)
            limit, _ = display_value(bound, p.unit)
            op = ">" if side == "above" else "<"
            lines.append(f"{p.label}: {shown:.4g} {op} {limit:.4g} {unit} at t = {t:.2f} s ({p.limit_source})")
    return lines


CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px}
th{background:#eee}.over{color:#b00}.banner{background:#b00;color:#fff;padding:.6em;font-weight:bold}img{max-width:100%}pre{background:#f6f6f6;padding:1em;
font-size:12px;overflow-x:auto}"""


def _events_section(events) -> str:
    """The "Events" section: one row per event (time, vehicle, kind, message)."""
    if not events:
        return "<h2>Events</h2><p>none</p>"
    rows = "".join(f"<tr><td>{e.t:.2f}</td><td>{html.escape(e.source)}</td><td>{html.escape(e.kind)}</td>"
                   f"<td>{html.escape(e.message)}</td></tr>" for e in events)
    return (f"<h2>Events</h2><table id='events'><tr><th>t, s</th><th>vehicle</th><th>kind</th><th>message</th></tr>"
            f"{rows}</table>")


def _shows(targets: dict, s: str) -> str:
    """" (target C)" for station ``s``, or "" if its target is unknown."""
    return f" (target {html.escape(targets[s])})" if s in targets else ""


def _figure(draw, what: str, *args) -> str:
    """``<img>`` of ``draw(*args)``, or a visible note if it cannot be drawn (the report never raises)."""
    try:
        return f"<img alt='{html.escape(what)}' src='data:image/png;base64,{draw(*args)}'>"
    except Exception as exc:                       # noqa: BLE001 -- a report must render
        import matplotlib.pyplot as plt

        plt.close("all")
        return (f"<p class='over'>figure '{html.escape(what)}' could not be drawn: "
                f"{html.escape(type(exc).__name__)}: {html.escape(str(exc))}</p>")


def draw_figures(jobs) -> list[str]:
    """The ``<img>`` (or note) of each ``(draw, what, args)`` in ``jobs``, in order (:func:`_figure`).

    Where the platform forks and more than one CPU is free, a forked child draws every other
    figure while this process draws the rest (a report's figures are independent, and drawing
    them is most of its time); anything the child does not deliver is drawn here. The child
    reads the log through the handles it inherits (HDF5 reads at explicit offsets).
    """
    if len(jobs) < 2 or not _can_fork():
        return [_figure(draw, what, *args) for draw, what, args in jobs]
    import multiprocessing

    import matplotlib.pyplot                       # noqa: F401 -- imported once, before the fork

    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    theirs = list(range(1, len(jobs), 2))
    child = ctx.Process(target=_draw_in_child, args=([jobs[i] for i in theirs], send), daemon=True)
    child.start()
    send.close()
    try:
        tags = {i: _figure(draw, what, *args) for i, (draw, what, args) in enumerate(jobs) if i % 2 == 0}
        try:
            got = receive.recv() if receive.poll(CHILD_TIMEOUT_S) else None
        except (EOFError, OSError):                # the child died: its figures are drawn here
            got = None
        if got is not None and len(got) == len(theirs):
            tags.update(zip(theirs, got))
        for i in theirs:
            if i not in tags:
                draw, what, args = jobs[i]
                tags[i] = _figure(draw, what, *args)
        return [tags[i] for i in range(len(jobs))]
    finally:
        receive.close()
        if child.is_alive():
            child.terminate()
        child.join()


CHILD_TIMEOUT_S = 300.0                            # a child that has not answered by then is not waited for


def _can_fork() -> bool:
    """Whether forking a figure-drawing child is safe and useful here: POSIX fork, one thread (a fork
    copies no other thread, and a lock one of them held would stay held), more than one CPU."""
    import os
    import threading

    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return hasattr(os, "fork") and threading.active_count() == 1 and cpus > 1


def _draw_in_child(jobs, send) -> None:
    """The child of :func:`draw_figures`: draws ``jobs`` and sends their tags; never raises."""
    import signal

    # A signal ends the child at once (the parent, which sees it too, decides what the run does).
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    try:
        send.send([_figure(draw, what, *args) for draw, what, args in jobs])
    except BaseException:                          # noqa: BLE001 -- the parent draws what is missing
        pass
    finally:
        send.close()


def write_report(log_path, html_path) -> Path:
    """Write the HTML report of the run log ``log_path`` to ``html_path``; return the path.

    A failed run's log gets a "run failed: <reason>" banner above what it holds, an
    interrupted one a "run interrupted by SIGINT at t = ..." banner.
    """
    import matplotlib

    matplotlib.use("Agg")
    html_path = Path(html_path)
    peaks = peaks_from_log(log_path)
    parts = []
    figures = {}                                   # index in parts -> (draw, what, args): drawn at the end
    with open_log(log_path) as log:
        n = n_frames(log)
        t = log["time"][:n]
        title = str(log.attrs.get("title", "dualdome run"))
        vehicles = vehicles_in(log)
        stations = stations_in(log)
        targets = station_targets_in(log)
        complete = is_complete(log)
        failed = failure(log)
        stopped = interruption(log)
        parts.append(f"<h1>{html.escape(title)}</h1>")
        if failed is not None:
            parts.append(f"<p class='banner'>run failed: {html.escape(failed)}</p>")
        if stopped is not None:
            parts.append(f"<p class='banner'>run {html.escape(stopped)}</p>")
        state = ("complete" if complete else "<b>failed</b>" if failed is not None
                 else "<b>interrupted</b>" if stopped is not None
                 else "<b>incomplete (run did not finish)</b>")
        parts.append(f"<p>{n} frames, {t[-1] if n else 0.0:.2f} s simulated; log {state}; "
                     f"dualdome {html.escape(str(log.attrs.get('package_version', '')))}.</p>")
        over = exceedance_lines(peaks)
        parts.append(f"<p>Limit exceedances: <b>{len(over)}</b>"
                     + ("".join(f"<br>{html.escape(line)}" for line in over)) + "</p>")
        parts.append(_events_section(events_from_log(log)))
        for s in stations:
            ext = range_extent(log, s, n)
            if ext:
                ok = TABLE1_RANGE[0] <= ext[0] and ext[1] <= TABLE1_RANGE[1]
                parts.append(f"<p>Station {s}{_shows(targets, s)}: range {ext[0] / FOOT:.0f}–{ext[1] / FOOT:.0f} ft "
                             f"(Table 1: 300–45,000 ft{'' if ok else ', <b class=over>outside</b>'}).</p>")
        parts.append("<h2>Maxima</h2>" + _table(peaks))
        phases_of = {v: phase_intervals(log, v, n) for v in vehicles}
        for v, phases in phases_of.items():
            if phases:
                rows = "".join(f"<tr><td>{html.escape(name)}</td><td>{t0:.2f}</td><td>{t1:.2f}</td></tr>"
                               for name, t0, t1 in phases)
                parts.append(f"<h3>Maneuver phases of {v}</h3><table><tr><th>phase</th>"
                             f"<th>start, s</th><th>end, s</th></tr>{rows}</table>")
        for s in stations:
            phases = phases_of.get(s) or next((p for p in phases_of.values() if p), [])
            motion = fourth_gimbal_motion(log, s, n)
            parts.append(f"<h2>Station {s}</h2>")
            if s in targets:
                parts.append(f"<p class='target'>Target (the vehicle this sphere shows): "
                             f"<b>{html.escape(targets[s])}</b>.</p>")
            tb = station_path(s, DRIVE_TIEBREAK)
            if tb in log and n:
                parts.append(f"<p>Fourth-axis drive: the sin(phi) = 0 tie-break decided the direction on "
                             f"<b>{int(np.sum(log[tb][:n]))}</b> of {n} frames.</p>")
            lock = station_path(s, "ses/lock_flag")
            if lock in log and n and np.any(log[lock][:n]):
                parts.append(f"<p>{int(np.count_nonzero(log[lock][:n]))} frames within the gimbal-lock "
                             f"margin (|cos theta| < {float(log[lock].attrs.get('lock_margin_cos', 0.0)):g}).</p>")
            if n == 0:
                parts.append("<p>no frames logged</p>")
                continue
            figures[len(parts)] = (_delta_figure, f"station {s} errors", (log, s, n, t, phases, motion))
            parts.append("")
            figures[len(parts)] = (_gimbal_figure, f"station {s} gimbals", (log, s, n, t, phases, motion))
            parts.append("")
        if vehicles and n:
            figures[len(parts)] = (_trajectory_figure, "trajectories", (log, vehicles, n, t))
            parts.append("<h2>Trajectories</h2>")
        for at, tag in zip(figures, draw_figures(list(figures.values()))):
            parts[at] += tag
        parts.append("<h2>Scenario</h2><pre>"
                     f"{html.escape(str(log.attrs.get('scenario_toml', '')))}</pre>")
    # "<" written as its JSON escape: no string in the data can close the script element.
    data = json.dumps([asdict(p) for p in peaks]).replace("<", "\\u003c")
    page = ("<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
            + "\n".join(parts)
            + f"<script type='application/json' id='dualdome-peaks'>{data}</script></body></html>")
    return write_replacing(html_path, page, what="report")


def read_report_peaks(html_path) -> list[dict]:
    """The peaks embedded in the report at ``html_path`` (SI units), for programs and tests."""
    text = Path(html_path).read_text(encoding="utf-8")
    start = text.index("id='dualdome-peaks'>") + len("id='dualdome-peaks'>")
    return json.loads(text[start:text.index("</script>", start)])
