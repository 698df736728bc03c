"""The ``dualdome`` command.

Every subcommand reports a user mistake (bad argument, bad scenario, unwritable folder)
as one line on stderr and exits with status 2; tracebacks are for bugs only.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from . import interrupt
from .errors import DualdomeInputError, LogWriteError, NonFiniteError
from .hardware.servo_models import SERVO_MODEL_NAMES


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exits with status 2."""

    def error(self, message):
        """Print ``message`` (what argparse found wrong) as one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message}\n")


def bounded(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False, unit: str = ""):
    """An argparse ``type``: a finite float in [``lo``, ``hi``] (the option's own unit, any unit; an
    end open with ``lo_open``/``hi_open``).

    A value outside is a usage error naming the option, one line, exit status 2; ``unit`` is the
    unit's text shown after the interval in that message (e.g. ``" s"``).
    """
    interval = _interval(lo, hi, lo_open, hi_open) + unit

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        inside = (x > lo if lo_open else x >= lo) and (x < hi if hi_open else x <= hi)
        if not (math.isfinite(x) and inside):
            raise argparse.ArgumentTypeError(f"must be in {interval}, got {text}")
        return x

    parse.__name__ = "number"
    return parse


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def range_help(text: str, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
               unit: str = "") -> str:
    """``text`` followed by the option's range [``lo``, ``hi``] (the option's unit, any unit; an end
    open with ``lo_open``/``hi_open``, ``unit`` the unit's text after it) and default, as ``--help``
    shows them."""
    return f"{text}; {_interval(lo, hi, lo_open, hi_open)}{unit}, default %(default)s"


# Ranges of the gimbal tracker's options. Rates: 2.5 times Table 1's largest body rate; the
# step: a tenth of the 4 ms hardware bound at most, 10 us at least; steps: what the tracker's
# history (about 220 bytes a step) and its CSV hold comfortably in memory.
MAX_RATE = 20.0          # rad/s
MAX_GAIN = 1000.0        # rad/s, as a station's drive_gain_per_s
MAX_DURATION = 600.0     # s
MIN_DT, MAX_DT = 1e-5, 0.01   # s
MAX_STEPS = 1e6


def _add_gimbal(sub) -> None:
    from .gimbal.drive_laws import LAWS, default_gain, default_law_name
    from .gimbal.tracker import DEFAULT_DT, DEFAULT_LAG, TABLE2_PRESETS

    p = sub.add_parser(
        "gimbal", help="kinematic tracker of the sky-Earth offset four-gimbal for constant body rates",
        description="Track constant aircraft body rates (reached through a first-order lag) with the "
                    "offset four-axis gimbal and a fourth-axis drive law; print the maxima and write a "
                    "CSV and a PNG of the time histories.")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--rates", nargs=3, type=bounded(-MAX_RATE, MAX_RATE), metavar=("P", "Q", "R"),
                     help=f"body rates, rad/s, each in [-{MAX_RATE:g}, {MAX_RATE:g}]")
    src.add_argument("--preset", choices=sorted(TABLE2_PRESETS), default=None,
                     help="a Table 2 rate vector (default roll6pitch3 = (6, 3, 0) rad/s)")
    p.add_argument("--law", default=default_law_name(), choices=sorted(LAWS),
                   help=f"fourth-axis drive law (default {default_law_name()}, the station's)")
    p.add_argument("--gain", type=bounded(0.0, MAX_GAIN), default=default_gain(),
                   help=range_help("drive-law gain K, rad/s", 0.0, MAX_GAIN) +
                   f" (default {default_gain():g}, the station's: data/station_defaults.toml)")
    p.add_argument("--duration", type=bounded(0.0, MAX_DURATION, lo_open=True), default=10.0,
                   help=range_help("seconds", 0.0, MAX_DURATION, lo_open=True) +
                   f"; at most {MAX_STEPS:.0e} steps of --dt")
    p.add_argument("--alpha0", type=bounded(-360.0, 360.0), default=None,
                   help=range_help("initial fourth-axis angle, deg", -360.0, 360.0) +
                   " (none: the one minimising |theta| for the initial attitude)")
    p.add_argument("--pitch0", type=bounded(-90.0, 90.0), default=30.0,
                   help=range_help("initial aircraft pitch attitude, deg", -90.0, 90.0))
    p.add_argument("--lag", type=bounded(0.0, 60.0), default=DEFAULT_LAG, help=range_help("onset lag, s", 0.0, 60.0))
    p.add_argument("--dt", type=bounded(MIN_DT, MAX_DT), default=DEFAULT_DT,
                   help=range_help("integration step, s", MIN_DT, MAX_DT))
    # At 90 deg the drive laws' cone, 90 deg - beta, is 0: Eqs. (3) and (4) are not defined there.
    p.add_argument("--beta", type=bounded(0.0, 90.0, lo_open=True, hi_open=True), default=30.0,
                   help=range_help("gimbal offset, deg", 0.0, 90.0, lo_open=True, hi_open=True))
    p.add_argument("--out", type=Path, default=Path("dualdome-gimbal"), help="output folder")
    p.set_defaults(func=_run_gimbal)


def _run_gimbal(args) -> int:
    import numpy as np

    from .gimbal.drive_laws import make_law
    from .gimbal.tracker import GIMBALS, TABLE2_PRESETS, track_body_rates

    if args.rates is not None:
        rates, label = args.rates, "rates ({:g}, {:g}, {:g}) rad/s".format(*args.rates)
    else:
        name = args.preset or "roll6pitch3"
        rates, label = TABLE2_PRESETS[name], f"Table 2 preset {name} {TABLE2_PRESETS[name]} rad/s"
    if args.duration / args.dt > MAX_STEPS:
        raise DualdomeInputError(f"--duration: {args.duration:g} s at --dt {args.dt:g} s is "
                                 f"{args.duration / args.dt:.3g} steps, more than {MAX_STEPS:.0e}")
    law = make_law(args.law, args.gain, math.radians(90.0 - args.beta))
    if args.alpha0 is not None and not math.isfinite(args.alpha0):
        raise DualdomeInputError(f"--alpha0: must be finite, got {args.alpha0:g}")
    result = track_body_rates(rates, args.duration, law, dt=args.dt, lag=args.lag,
                              alpha0=None if args.alpha0 is None else math.radians(args.alpha0),
                              attitude0=(0.0, math.radians(args.pitch0), 0.0), beta=math.radians(args.beta))
    out = _make_folder(args.out)
    csv_path = result.to_csv(out / "gimbal.csv")
    png_path = result.plot(out / "gimbal.png", title=f"{label}, {law.name} K = {law.gain:g} rad/s")
    from .gimbal.kinematics import LOCK_MARGIN_COS

    m = result.maxima(skip_start=True)
    s0 = result.start_transient()
    alpha_start = math.degrees(result.angles[0, 0])
    how = "given" if args.alpha0 is not None else "min |theta| for the initial attitude"
    print(f"{label}; law {law.name}, K = {law.gain:g} rad/s; {args.duration:g} s at dt = {args.dt:g} s; "
          f"alpha0 = {alpha_start:.2f} deg ({how})")
    print(f"  max |theta|            {math.degrees(max(m['abs_theta'], s0['abs_theta'])):10.2f} deg")
    print("  peaks of the run after the start (samples t >= dt; the start transient is the last line):")
    for g in GIMBALS:
        print(f"  max |{g + '_dot|':<10}      {math.degrees(m[g + '_rate']):10.1f} deg/s"
              f"   max |{g + '_ddot|':<11} {math.degrees(m[g + '_accel']):12.1f} deg/s^2")
    print(f"  start transient (t = 0 sample and first step): theta {math.degrees(result.angles[0, 2]):.2f} deg, "
          + ", ".join(f"|{g}_dot| {math.degrees(s0[g + '_rate']):.1f}" for g in GIMBALS) + " deg/s")
    n_lock = int(np.count_nonzero(np.abs(result.cos_theta) < LOCK_MARGIN_COS))
    if n_lock:
        print(f"  {n_lock} samples within the gimbal-lock margin (|cos theta| < {LOCK_MARGIN_COS:g}): "
              "rates there from the bounded regularised inverse")
    print(f"  wrote {csv_path} and {png_path}")
    return 0


def _add_study(sub) -> None:
    p = sub.add_parser("study", help="reproduce the paper's studies",
                       description="Reproduce the paper's Section 8.4 studies: (a) the Table 2 constant-rate "
                                   "cases with the optimum drive-law gains and the design check, (b) the "
                                   "maneuver profiles through one station with Eqs. (3) and (4).")
    p.add_argument("name", choices=("paper", "occlusion"),
                   help="paper: Section 8.4 (Table 2, Figs. 11-12); occlusion: projector reach and the beta trade-off")
    p.add_argument("--out", type=Path, default=Path("dualdome-study"), help="output folder")
    p.add_argument("--quick", action="store_true", help="a reduced version (what CI runs)")
    p.add_argument("--force", action="store_true", help="write into an output folder that already has a study")
    p.set_defaults(func=_run_study)


def _run_study(args) -> int:
    if args.name == "occlusion":
        return _run_occlusion(args)
    from .studies.paper import run_paper_study

    if (args.out / "index.html").exists() and not args.force:
        raise DualdomeInputError(f"out: {str(args.out)!r} already holds a study; use --force to overwrite it")
    out = _make_folder(args.out)

    summary = run_paper_study(out, quick=args.quick, progress=lambda line: print(f"  {line}", flush=True))
    t2 = summary["table2"]
    print(f"optimum K: Eq. (3) {t2['eq3']['optimum_gain_rad_s']:g} rad/s, Eq. (4) {t2['eq4']['optimum_gain_rad_s']:g} rad/s")
    print(t2["finding"])
    if "maneuvers" in summary:
        print(summary["maneuvers"]["headline"])
    print(f"wrote {out / 'index.html'} ({summary['seconds']:.0f} s)")
    return 0


def _run_occlusion(args) -> int:
    from .studies.occlusion import pitch_hub_shadow_study, plot_occlusion, projector_reach

    target = args.out / "occlusion.png"
    if target.exists() and not args.force:
        raise DualdomeInputError(f"out: {str(args.out)!r} already holds an occlusion study; use --force to overwrite it")
    out = _make_folder(args.out)
    n = 60 if args.quick else 300
    study = pitch_hub_shadow_study(n_attitudes=n)
    reach = projector_reach()
    fig = plot_occlusion(study, reach)
    tmp = out / "occlusion.part.png"
    fig.savefig(tmp, dpi=110)
    tmp.replace(target)
    print(f"sky-Earth light blocked over {100 * reach.sky_earth_blocked_fraction:.1f} % of the field of view, "
          f"target over {100 * reach.target_blocked_fraction:.1f} %")
    print(f"pitch-gimbal hub shadow against beta ({n} random attitudes):")
    print(study.table())
    print(f"wrote {target}")
    return 0


def _add_run_export(subparsers) -> None:
    """Add ``run`` and ``export`` to the ``dualdome`` argument parser."""
    from .job import DEFAULT_OUT

    run = subparsers.add_parser(
        "run", help="fly a scenario through the dual simulator (default: the embedded one)",
        description="Fly both aircraft and both stations of a scenario; write the run log, "
                    "the report and a Tacview replay into a run folder and print a summary.")
    run.add_argument("scenario", nargs="?", type=Path, default=None, metavar="SCENARIO.toml",
                     help="scenario file (default: the embedded default scenario)")
    run.add_argument("--out", type=Path, default=DEFAULT_OUT,
                     help=f"run folder (default ./{DEFAULT_OUT})")
    run.add_argument("--force", action="store_true", help="overwrite the outputs of an existing run folder")
    run.add_argument("--servos", choices=SERVO_MODEL_NAMES, default=None,
                     help="override every station's servo model")
    run.add_argument("--duration", type=float, default=None, metavar="S",
                     help="override the scenario's duration, s; the range of duration_s: (0, 36000], "
                          "at least one frame")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--serial", action="store_true",
                     help="run the stations in this process (default on two or more CPUs: in a second "
                          "process behind the aircraft; the log is the same bit for bit)")
    run.add_argument("--realtime", action="store_true",
                     help="pace the frames to the wall clock (deadline scheduling); each frame's lateness "
                          "and computing time are logged (realtime/*), overruns are events")
    run.add_argument("--speed", type=float, default=None, metavar="X",
                     help="with --realtime: simulated seconds per wall-clock second (default 1; 0.5 runs "
                          "at half speed, 2 at twice real time)")
    run.set_defaults(func=_run_scenario_command)

    export = subparsers.add_parser("export", help="convert a run log to other formats",
                                   description="Convert the log of a run folder (or a log file).")
    export.add_argument("run", type=Path, metavar="RUN", help="run folder or log file")
    export.add_argument("--csv", action="store_true", required=True,
                        help="write one CSV per vehicle/station into RUN/csv/")
    export.set_defaults(func=_export_command)


def _run_scenario_command(args) -> int:
    try:
        # Inside the try: a signal during these imports is one during start-up, nothing written.
        from .job import format_summary, run_scenario
        from .sim.scenario import load_scenario, with_overrides

        scenario = load_scenario(args.scenario)
        if args.duration is not None:
            # Through the scenario's own validation: the same range as duration_s in a file.
            scenario = with_overrides(scenario, {"duration_s": ("--duration", args.duration)})
        if args.speed is not None and not args.realtime:
            raise DualdomeInputError("--speed: only with --realtime")
        summary = run_scenario(scenario, args.out, force=args.force, servos=args.servos,
                               progress=not args.no_progress, pipeline="serial" if args.serial else "auto",
                               speed=(1.0 if args.speed is None else args.speed) if args.realtime else None)
        interrupt.checkpoint("after the run")
    except NonFiniteError as exc:
        print(f"dualdome run: error: {exc}", file=sys.stderr)
        return 1
    except interrupt.Interrupted as exc:
        if not exc.when and exc.t is None:
            exc.when, exc.note = "during start-up", "nothing written"
        elif exc.when == "after the run":
            exc.note = "log, report and replay complete; no summary printed"
        raise
    print(format_summary(summary))
    return 0


def _export_command(args) -> int:
    from .job import CSV_DIR, LOG_NAME
    from .outputs.export import export_csv

    run = args.run
    log_path = run / LOG_NAME if run.is_dir() else run
    if not log_path.is_file():
        raise DualdomeInputError(f"RUN: no run log at {log_path}")
    files = export_csv(log_path, log_path.parent / CSV_DIR)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def _add_console(sub) -> None:
    def tcp_port(text: str) -> int:
        try:
            port = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if not 0 <= port <= 65535:
            raise argparse.ArgumentTypeError(f"must be in [0, 65535], got {port}")
        return port

    p = sub.add_parser(
        "console", help="the facility live: fly a scenario in real time, watched and flown from a browser",
        description="Start the facility process (a scenario at real time x --speed) and the control "
                    "console's web server at http://HOST:PORT/; Ctrl-C (or SIGTERM) stops both, the run's "
                    "log closed. Any host but a loopback one needs the token printed at start.")
    p.add_argument("scenario", nargs="?", default=None, metavar="SCENARIO",
                   help="scenario file (default: the embedded default scenario)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; another than loopback requires the token)")
    p.add_argument("--port", type=tcp_port, default=8765, help="TCP port (default %(default)s; 0: any free one)")
    p.add_argument("--out", type=Path, default=Path("dualdome-console"),
                   help="folder of the runs' folders (default ./dualdome-console)")
    p.add_argument("--speed", type=bounded(0.0, 100.0, lo_open=True), default=1.0,
                   help=range_help("real-time factor", 0.0, 100.0, lo_open=True))
    p.add_argument("--start", action="store_true",
                   help="start the scenario's run at once (default: when the operator presses start)")
    p.set_defaults(func=_console_command)


def _console_command(args) -> int:
    try:
        from .console.server import serve

        serve(args.scenario, args.host, args.port, args.out, args.speed, start=args.start)
    except interrupt.Interrupted as exc:
        if not exc.when and exc.t is None:
            exc.note = "facility and server stopped, the run's log closed"
        raise
    return 0


def _add_systest(sub) -> None:
    """Add ``systest``: the console's system test of every drive of a station's hardware twin."""
    p = sub.add_parser(
        "systest", help="system test: a step and a 1-4 Hz sine sweep of every drive of each station's twin",
        description="Run the console's system test on the hardware twin of each station of a scenario: per "
                    "drive a linear step, a large step and a 1-4 Hz sine sweep, judged against the design's "
                    "transfer functions; print a table and write the result as JSON. Exit status 0: every "
                    "tested drive passed; 1: a check failed; 2: bad input.")
    p.add_argument("scenario", nargs="?", type=Path, default=None, metavar="SCENARIO.toml",
                   help="scenario file (default: the embedded default scenario)")
    p.add_argument("--station", default=None, metavar="NAME", help="test this station only (default: every one)")
    p.add_argument("--out", type=Path, default=Path("dualdome-systest.json"), metavar="FILE",
                   help="the JSON result (default ./dualdome-systest.json; replaced whole)")
    p.set_defaults(func=_systest_command)


def _systest_command(args) -> int:
    from .hardware.system_test import TwinConfig, save_results, system_test
    from .sim.build import make_station
    from .sim.scenario import load_scenario

    folder = args.out.parent if str(args.out.parent) else Path(".")
    if args.out.is_dir() or not folder.is_dir():
        raise DualdomeInputError(f"out: {str(args.out)!r} must be a file in an existing folder")
    scenario = load_scenario(args.scenario)
    names = list(scenario.station_names)
    if args.station is not None and args.station not in names:
        raise DualdomeInputError(f"station: must be one of {', '.join(map(repr, names))}, got {args.station!r}")
    results = []
    for name in [args.station] if args.station is not None else names:
        station = make_station(name, scenario.station(name), scenario)
        results.append(system_test(TwinConfig.from_station(station), station=name))
        print(results[-1].table(), flush=True)
    save_results(args.out, results)
    print(f"wrote {args.out}")
    return 1 if any(r.passed is False for r in results) else 0


def _make_folder(path: Path) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DualdomeInputError(f"out: cannot create folder {str(path)!r}: {exc.strerror}") from None
    return path


def build_parser() -> argparse.ArgumentParser:
    """The ``dualdome`` argument parser with every available subcommand."""
    from . import __version__

    parser = OneLineParser(prog="dualdome", description="NASA Langley dual wide-angle visual cue simulator, "
                                                        "in software.")
    parser.add_argument("--version", action="version", version=f"dualdome {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    _add_gimbal(sub)
    _add_study(sub)
    _add_run_export(sub)
    _add_console(sub)
    _add_systest(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``dualdome`` command; returns the exit status.

    SIGINT and SIGTERM end any subcommand with one line and status 130 or 143
    (:mod:`dualdome.interrupt`); a run log that cannot be written (full disk) with one
    line and status 1. Called with ``argv`` (from a program), the previous signal handlers
    are restored on return.
    """
    restore = interrupt.install()
    command = "dualdome"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = f"dualdome {args.command}"
        status = int(args.func(args) or 0)
        interrupt.checkpoint()          # a signal whose exception something swallowed
    except interrupt.Interrupted as exc:
        interrupt.hold()
        if command == "dualdome" and not exc.when:
            exc.when, exc.note = "during start-up", "nothing written"   # build_parser()'s imports
        print(f"{command}: {exc}", file=sys.stderr)
        status = exc.exit_status
    except DualdomeInputError as exc:
        interrupt.hold()
        print(f"{command}: error: {exc}", file=sys.stderr)
        status = 2
    except LogWriteError as exc:
        interrupt.hold()
        print(f"{command}: error: {exc}", file=sys.stderr)
        status = 1
    except KeyboardInterrupt:           # no handler of ours (not the main thread)
        print(f"{command}: interrupted", file=sys.stderr)
        status = 130
    except Exception as error:
        exc = interrupt.consequence(error)   # a signal some library turned into an error of its own
        if exc is None:
            raise
        interrupt.hold()
        if command == "dualdome":
            exc.when, exc.note = "during start-up", "nothing written"   # build_parser()'s imports
        print(f"{command}: {exc}", file=sys.stderr)
        status = exc.exit_status
    else:
        interrupt.hold()
    if interrupt.REQUEST.signum is not None and status == 0:
        status = 128 + interrupt.REQUEST.signum   # landed after the last checkpoint: still not "ok"
    if restore is not None and argv is not None:
        restore()
    return status


if __name__ == "__main__":
    sys.exit(main())
