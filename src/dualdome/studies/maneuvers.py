"""Study: the paper's maneuvers flown by JSBSim's F-16, saved as body-rate profiles.

Section 8.4 of the paper drove the gimbal simulation with "computer-generated profiles
of the aircraft body rates ... based on typical aircraft maneuvers (e.g., split S,
spiral, or loop) in which the normal acceleration did not exceed 4g at Mach 1", and
repeated them "at twice the amplitude of p, q, and r". Here the pilots of
:mod:`dualdome.vehicle.pilots` fly those maneuvers from a trimmed start at Mach 1.0
and the histories (t, p, q, r, their derivatives, attitude, load factor, phases) are
saved in the format :class:`dualdome.vehicle.prescribed.RecordedRates` reads, so the
gimbal studies need no flight model.

Twice the amplitude is flown, not scaled: the pilot commands 8 g, twice the roll rate
and twice the g onset. JSBSim's F-16 flight-control system limits the load factor a full
aft stick gives (a pitch-rate / g blend): at Mach 1 about 8 g at 10,000 ft but only
about 6 g at 20,000 ft and 4 g at 30,000 ft, so the 8 g cases start at 10,000 ft (split
S: 15,000 ft, where the dive gains the speed the pull-through needs). The aircraft
bleeds speed in an 8 g pull, so the load factor holds 8 g only near the start of each
pull (over the top of the 8 g loop it falls to about 5 g at the stick limit). The
paper's literal doubling of p, q and r of the 4 g profile is :meth:`ManeuverRecord.scaled_rates`.

Start conditions (every case trims at Mach 1.0, straight and level, heading north):

=============  ==========  ================================
case           altitude    why
=============  ==========  ================================
loop, 4 g      10,000 ft   room above; thrust to get over the top
loop, 8 g      10,000 ft   the FCS reaches 8 g at Mach 1 here
split S, 4 g   30,000 ft   it loses about 15,000 ft
split S, 8 g   15,000 ft   it loses about 7,000 ft
spiral, 4 g    20,000 ft   a full turn at -15 deg loses about 13,000 ft
spiral, 8 g    10,000 ft   the FCS reaches 8 g; loses about 6,000 ft
sequence       30,000 ft   loop, split S, spiral back to back at 4 g
=============  ==========  ================================
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data_files import profile_index
from ..errors import DualdomeInputError, require_positive
from ..frames import euler321_from_quat
from ..units import FOOT
from ..vehicle.pilots import Loop, Phase, Pilot, Sequence, Spiral, SplitS

PROFILE_DIR = Path(__file__).resolve().parent.parent / "data" / "profiles"

# Columns of a saved profile: RecordedRates reads t_s, p/q/r and their derivatives and
# ignores the rest, so the file is both a replay input and a record of the flight.
RATE_COLUMNS = ("t_s", "p_rad_s", "q_rad_s", "r_rad_s", "p_dot_rad_s2", "q_dot_rad_s2", "r_dot_rad_s2")
EXTRA_COLUMNS = ("quat_w", "quat_x", "quat_y", "quat_z", "phi_rad", "theta_rad", "psi_rad",
                 "nz_g", "mach", "altitude_m", "true_airspeed_m_s")
PHASE_COLUMN = "phase"


@dataclass(frozen=True)
class ManeuverCase:
    """One maneuver to fly: which, at what amplitude, from which trimmed start.

    Attributes
    ----------
    kind : {"loop", "split_s", "spiral", "sequence"}
    amplitude : float
        1 for the paper's 4 g cases, 2 for twice the amplitude (8 g).
    altitude : float
        Start altitude, m.
    mach : float
        Start Mach number (trimmed level flight).
    t_max : float
        Safety stop, s: the run ends there even if the pilot has not finished.
    """

    kind: str
    amplitude: float
    altitude: float
    mach: float = 1.0
    t_max: float = 120.0

    @property
    def name(self) -> str:
        """File-friendly name, e.g. ``loop_4g``."""
        return f"{self.kind}_{4 * self.amplitude:g}g"

    def pilot(self, throttle_trim: float = 0.7) -> Pilot:
        """A fresh pilot for this case; ``throttle_trim`` is the trimmed throttle setting it holds,
        dimensionless, 0 to 1 (:func:`fly` replaces it with the trimmed vehicle's)."""
        if self.kind == "sequence":
            return Sequence.default(self.amplitude, throttle_trim=throttle_trim)
        cls = {"loop": Loop, "split_s": SplitS, "spiral": Spiral}.get(self.kind)
        if cls is None:
            raise DualdomeInputError(
                f"kind: unknown maneuver {self.kind!r}; known: loop, split_s, spiral, sequence")
        return cls.scaled(self.amplitude, throttle_trim=throttle_trim)


CASES: dict[str, ManeuverCase] = {c.name: c for c in (
    ManeuverCase("loop", 1.0, 10_000 * FOOT),
    ManeuverCase("loop", 2.0, 10_000 * FOOT),
    ManeuverCase("split_s", 1.0, 30_000 * FOOT),
    ManeuverCase("split_s", 2.0, 15_000 * FOOT),
    ManeuverCase("spiral", 1.0, 20_000 * FOOT),
    ManeuverCase("spiral", 2.0, 10_000 * FOOT),
    ManeuverCase("sequence", 1.0, 30_000 * FOOT, t_max=240.0),
)}


@dataclass
class ManeuverRecord:
    """The history of one flown maneuver, SI units, one row per step.

    Attributes
    ----------
    name : str
    t : ndarray (N,)
        Time, s.
    omega_body, omega_dot_body : ndarray (N, 3)
        Body rates (rad/s) and angular accelerations (rad/s^2), body axes.
    quat_body_from_ned : ndarray (N, 4)
        Attitude, scalar first.
    load_factor : ndarray (N,)
        Normal load factor, g.
    mach, altitude, true_airspeed : ndarray (N,)
        Mach number, altitude (m), true airspeed (m/s).
    phases : list of Phase
        Named phases with start and end times, s.
    completed : bool
        The pilot finished all its phases before ``t_max``.
    """

    name: str
    t: np.ndarray
    omega_body: np.ndarray
    omega_dot_body: np.ndarray
    quat_body_from_ned: np.ndarray
    load_factor: np.ndarray
    mach: np.ndarray
    altitude: np.ndarray
    true_airspeed: np.ndarray
    phases: list[Phase] = field(default_factory=list)
    completed: bool = True

    @property
    def euler(self) -> np.ndarray:
        """3-2-1 Euler angles (phi, theta, psi), rad, shape (N, 3)."""
        return np.array([euler321_from_quat(q) for q in self.quat_body_from_ned])

    def phase_names(self) -> list[str]:
        """Names of the phases, in order."""
        return [p.name for p in self.phases]

    def phase_mask(self, name: str) -> np.ndarray:
        """Boolean mask of the samples inside the phase ``name`` (all its occurrences)."""
        mask = np.zeros(self.t.shape, dtype=bool)
        found = False
        for p in self.phases:
            if p.name == name:
                found = True
                mask |= (self.t >= p.t_start) & (self.t <= p.t_end)
        if not found:
            raise DualdomeInputError(f"name: no phase {name!r}; phases are {self.phase_names()}")
        return mask

    def phase_at(self) -> list[str]:
        """Phase name of every sample ("" outside all phases)."""
        out = [""] * self.t.size
        for p in self.phases:
            idx = np.nonzero((self.t >= p.t_start) & (self.t < p.t_end))[0]
            for i in idx:
                out[i] = p.name
        if self.phases and self.t.size:
            out[-1] = out[-1] or self.phases[-1].name
        return out

    def peak_load_factor(self) -> float:
        """Largest normal load factor of the run, g."""
        return float(np.max(self.load_factor))

    def scaled_rates(self, factor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, omega, omega_dot)`` with the body rates multiplied by ``factor``: the paper's
        literal "twice the amplitude of p, q, and r" of a recorded profile (kinematics only).
        ``factor`` is a dimensionless ratio, > 0; the arrays are in s, rad/s and rad/s^2."""
        factor = require_positive("factor", factor)
        return self.t.copy(), factor * self.omega_body, factor * self.omega_dot_body

    def decimated(self, every: int) -> "ManeuverRecord":
        """Every ``every``-th sample (and the last), phases unchanged; ``every`` is a count of samples, >= 1."""
        if int(every) < 1:
            raise DualdomeInputError(f"every: must be >= 1, got {every!r}")
        idx = np.unique(np.r_[np.arange(0, self.t.size, int(every)), self.t.size - 1])
        return ManeuverRecord(self.name, self.t[idx], self.omega_body[idx], self.omega_dot_body[idx],
                              self.quat_body_from_ned[idx], self.load_factor[idx], self.mach[idx],
                              self.altitude[idx], self.true_airspeed[idx],
                              [Phase(p.name, p.t_start, p.t_end) for p in self.phases], self.completed)

    # ---------------------------------------------------------------- files
    def save(self, path, digits: int = 9) -> Path:
        """Write the profile as CSV (units in the column names, a text ``phase`` column)
        or NPZ (by suffix). Both are read by ``RecordedRates.from_file`` and :func:`load_profile`.

        ``path`` is the file to write (its suffix, ``.npz`` or else CSV, picks the format) and is
        returned. ``digits``: number of significant digits in the CSV (9: ample for a replay; 17
        round-trips exactly).
        """
        path = Path(path)
        if path.suffix == ".npz":
            np.savez_compressed(
                path, t=self.t, omega_body=self.omega_body, omega_dot_body=self.omega_dot_body,
                quat_body_from_ned=self.quat_body_from_ned, load_factor=self.load_factor,
                mach=self.mach, altitude=self.altitude, true_airspeed=self.true_airspeed,
                phase_names=np.array(self.phase_names()),
                phase_start=np.array([p.t_start for p in self.phases]),
                phase_end=np.array([p.t_end for p in self.phases]),
                name=np.array(self.name), completed=np.array(self.completed))
            return path
        euler = self.euler
        table = np.column_stack([self.t, self.omega_body, self.omega_dot_body,
                                 self.quat_body_from_ned, euler, self.load_factor, self.mach,
                                 self.altitude, self.true_airspeed])
        fmt = f"{{:.{int(digits)}g}}"
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow([*RATE_COLUMNS, *EXTRA_COLUMNS, PHASE_COLUMN])
            for row, phase in zip(table, self.phase_at()):
                writer.writerow([fmt.format(x) for x in row] + [phase])
        return path


def load_profile(path) -> ManeuverRecord:
    """Read a profile written by :meth:`ManeuverRecord.save` (CSV or NPZ).

    A bare name such as ``"loop_4g"`` is looked up among the shipped profiles
    (``dualdome/data/profiles/<name>.csv``). ``path``: the file (str or Path) or that bare name.
    """
    path = Path(path)
    if not path.suffix and not path.exists():
        path = PROFILE_DIR / f"{path.name}.csv"
    if not path.is_file():
        shipped = sorted(profile_index())
        raise DualdomeInputError(f"path: no such profile {str(path)!r}; shipped profiles: {shipped}")
    if path.suffix == ".npz":
        with np.load(path) as d:
            phases = [Phase(str(n), float(a), float(b))
                      for n, a, b in zip(d["phase_names"], d["phase_start"], d["phase_end"])]
            return ManeuverRecord(str(d["name"]), d["t"], d["omega_body"], d["omega_dot_body"],
                                  d["quat_body_from_ned"], d["load_factor"], d["mach"], d["altitude"],
                                  d["true_airspeed"], phases, bool(d["completed"]))
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    wanted = [*RATE_COLUMNS, *EXTRA_COLUMNS]
    missing = [c for c in (*wanted, PHASE_COLUMN) if c not in header]
    if missing:
        raise DualdomeInputError(f"path: {path.name} lacks columns {missing}")
    col = {c: header.index(c) for c in (*wanted, PHASE_COLUMN)}
    try:
        data = np.array([[float(r[col[c]]) for c in wanted] for r in rows])
    except ValueError as exc:
        raise DualdomeInputError(f"path: {path.name} has a value that is not a number ({exc})") from None
    labels = [r[col[PHASE_COLUMN]] for r in rows]
    t = data[:, 0]
    return ManeuverRecord(path.stem, t, data[:, 1:4], data[:, 4:7], data[:, 7:11], data[:, 14],
                          data[:, 15], data[:, 16], data[:, 17], _phases_from_labels(t, labels))


def _phases_from_labels(t: np.ndarray, labels: list[str]) -> list[Phase]:
    """Phases from a per-sample label column: a phase ends where the next begins."""
    phases: list[Phase] = []
    for ti, name in zip(t, labels):
        if not name:
            continue
        if phases and phases[-1].name == name:
            continue
        if phases:
            phases[-1].t_end = float(ti)
        phases.append(Phase(name, float(ti)))
    if phases:
        phases[-1].t_end = float(t[-1])
    return phases


# -------------------------------------------------------------------- flying
def fly(pilot: Pilot, *, altitude: float, mach: float = 1.0, heading: float = 0.0,
        t_max: float = 120.0, dt: float = 1 / 120, name: str = "maneuver",
        vehicle=None, aircraft: str = "f16") -> ManeuverRecord:
    """Fly ``pilot`` from trimmed level flight until it is done (or ``t_max``).

    Parameters
    ----------
    pilot : Pilot
        A fresh pilot (its memory and phase record are reset first).
    altitude : float
        Start altitude, m.
    mach : float
        Start Mach number.
    heading : float
        Start heading, rad.
    t_max : float
        Safety stop, s.
    dt : float
        Step, s.
    name : str
        Name of the record (and of the run in error messages).
    vehicle : optional
        An object with the :class:`JSBSimVehicle` interface (``initialize``, ``set_controls``,
        ``step``, ``controls``); a new JSBSim ``aircraft`` by default.
    aircraft : str
        JSBSim aircraft name, used when ``vehicle`` is None.
    """
    t_max = require_positive("t_max", t_max)
    if vehicle is None:
        from ..vehicle.jsbsim_vehicle import JSBSimVehicle

        vehicle = JSBSimVehicle(aircraft, name="A", dt=dt)
    state = vehicle.initialize(altitude=altitude, mach=mach, heading=heading)
    pilot.reset()
    if hasattr(pilot, "throttle_trim") and hasattr(vehicle, "controls"):
        pilot.throttle_trim = float(vehicle.controls()["throttle"])
    if isinstance(pilot, Sequence):
        for leg in pilot.maneuvers:
            leg.throttle_trim = float(vehicle.controls()["throttle"])
    states = [state]
    while state.t < t_max and not pilot.done:
        vehicle.set_controls(**pilot.controls(state).as_kwargs())
        state = vehicle.step()
        _check_alive(state, name)
        states.append(state)
    pilot.finish(state.t)
    return _record(name, states, pilot.phases, pilot.done)


def _check_alive(state, name: str) -> None:
    """Stop a run that has gone wrong rather than record nonsense."""
    if state.altitude < 100.0:
        raise RuntimeError(f"{name}: the aircraft fell to {state.altitude:.0f} m at t = {state.t:.1f} s")
    if not np.all(np.isfinite(state.omega_body)):
        raise RuntimeError(f"{name}: non-finite body rates at t = {state.t:.1f} s")


def _record(name, states, phases, completed) -> ManeuverRecord:
    return ManeuverRecord(
        name=name, t=np.array([s.t for s in states]),
        omega_body=np.array([s.omega_body for s in states]),
        omega_dot_body=np.array([s.omega_dot_body for s in states]),
        quat_body_from_ned=np.array([s.quat_body_from_ned for s in states]),
        load_factor=np.array([s.load_factor_normal for s in states]),
        mach=np.array([s.mach for s in states]),
        altitude=np.array([s.altitude for s in states]),
        true_airspeed=np.array([s.true_airspeed for s in states]),
        phases=[Phase(p.name, p.t_start, p.t_end) for p in phases], completed=bool(completed))


def fly_case(case: ManeuverCase | str, dt: float = 1 / 120, vehicle=None) -> ManeuverRecord:
    """Fly one of :data:`CASES` (by name or object).

    ``case`` is a :class:`ManeuverCase` or the name of one of :data:`CASES`; ``dt`` the step, s;
    ``vehicle`` as in :func:`fly` (None: a new JSBSim F-16)."""
    if isinstance(case, str):
        if case not in CASES:
            raise DualdomeInputError(f"case: unknown {case!r}; known: {', '.join(CASES)}")
        case = CASES[case]
    return fly(case.pilot(), altitude=case.altitude, mach=case.mach, t_max=case.t_max, dt=dt,
               name=case.name, vehicle=vehicle)


def summary(record: ManeuverRecord) -> list[dict]:
    """Per-phase figures of ``record``: times (s), peak and least load factor (g), Mach and altitude (m)
    ranges, one dict per phase (units in the keys)."""
    rows = []
    for p in record.phases:
        m = (record.t >= p.t_start) & (record.t <= p.t_end)
        rows.append({"phase": p.name, "t_start_s": p.t_start, "t_end_s": p.t_end,
                     "nz_max_g": float(record.load_factor[m].max()),
                     "nz_min_g": float(record.load_factor[m].min()),
                     "mach_min": float(record.mach[m].min()), "mach_max": float(record.mach[m].max()),
                     "altitude_min_m": float(record.altitude[m].min()),
                     "altitude_max_m": float(record.altitude[m].max()),
                     "max_abs_pqr_rad_s": np.abs(record.omega_body[m]).max(axis=0).tolist()})
    return rows


# -------------------------------------------------------------------- plots
def plot_record(record: ManeuverRecord, path=None):
    """Body rates (deg/s) and normal load factor (g) against time, the phases marked and
    named along the abscissa as in the paper's Figs. 11-12, for ``record``. Returns the figure;
    saves it to ``path`` if given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_rates, ax_g) = plt.subplots(2, 1, sharex=True, figsize=(10, 6))
    for k, label in enumerate(("p", "q", "r")):
        ax_rates.plot(record.t, np.degrees(record.omega_body[:, k]), label=label)
    ax_rates.set_ylabel("body rate, deg/s")
    ax_rates.legend(loc="upper right")
    ax_g.plot(record.t, record.load_factor, color="k")
    ax_g.set_ylabel("normal load factor, g")
    for ax in (ax_rates, ax_g):
        ax.grid(True, alpha=0.3)
        for p in record.phases[1:]:
            ax.axvline(p.t_start, color="0.5", lw=0.8, ls="--")
    # Phase names under the abscissa, centred on each phase (as the paper labels its figures).
    # Alternate rows keep the names of short neighbouring phases apart.
    for i, p in enumerate(record.phases):
        ax_g.annotate(p.name, xy=(0.5 * (p.t_start + p.t_end), 0.0), xycoords=("data", "axes fraction"),
                      xytext=(0, -24 - 14 * (i % 2)), textcoords="offset points", ha="center",
                      va="top", fontsize=8)
    ax_g.set_xlabel("time, s", labelpad=34)
    fig.suptitle(f"{record.name}: peak {record.peak_load_factor():.2f} g")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


# The shipped profiles: the six single maneuvers, every 6th step of 1/120 s (20 Hz),
# 7 significant digits (about 1 MB in all). The sequence is left to be flown on demand.
SHIPPED = ("loop_4g", "loop_8g", "split_s_4g", "split_s_8g", "spiral_4g", "spiral_8g")
SHIPPED_EVERY = 6
SHIPPED_DIGITS = 7


def write_profiles(out_dir=PROFILE_DIR, names=SHIPPED, every: int = SHIPPED_EVERY,
                   digits: int = SHIPPED_DIGITS, report=None) -> list[Path]:
    """Fly the named cases and write ``<name>.csv`` for each into ``out_dir``.

    ``names`` are names of :data:`CASES`. Every ``every``-th step is kept (a count of steps; 6:
    20 Hz at the default 1/120 s step); ``digits`` is the number of significant digits written.
    ``report``, if given, is called with each record (e.g. to print its summary). Returns the
    paths written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in names:
        record = fly_case(name)
        if report is not None:
            report(record)
        paths.append(record.decimated(every).save(out_dir / f"{name}.csv", digits=digits))
    return paths


def print_summary(record: ManeuverRecord) -> None:
    """Print the per-phase table of ``record`` (:func:`summary`)."""
    print(f"{record.name}: completed={record.completed}, peak {record.peak_load_factor():.2f} g, "
          f"{record.t[-1]:.1f} s")
    for row in summary(record):
        print(f"  {row['phase']:26s} {row['t_start_s']:7.2f}-{row['t_end_s']:7.2f} s  "
              f"nz {row['nz_min_g']:5.2f}..{row['nz_max_g']:5.2f} g  "
              f"Mach {row['mach_min']:.3f}-{row['mach_max']:.3f}  "
              f"alt {row['altitude_min_m']:.0f}-{row['altitude_max_m']:.0f} m")


def main(argv=None) -> None:  # pragma: no cover - a report for people
    """``python -m dualdome.studies.maneuvers [OUT_DIR] [--all] [--plots]``: fly the cases,
    print their per-phase tables and write the profiles (the shipped six, or all with
    --all) into OUT_DIR (the package's data/profiles by default); --plots also writes
    ``<name>.png`` (rates and load factor, phases named) beside each profile. ``argv``: the
    command-line arguments (None: ``sys.argv[1:]``)."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    names = tuple(CASES) if "--all" in args else SHIPPED
    dirs = [a for a in args if not a.startswith("--")]
    out_dir = Path(dirs[0]) if dirs else PROFILE_DIR

    def report(record: ManeuverRecord) -> None:
        print_summary(record)
        if "--plots" in args:
            import matplotlib.pyplot as plt

            plt.close(plot_record(record, out_dir / f"{record.name}.png"))

    write_profiles(out_dir, names=names, report=report)


if __name__ == "__main__":  # pragma: no cover
    main()
