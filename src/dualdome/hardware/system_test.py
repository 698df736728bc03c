"""The console's system test: a step and a sine sweep of every drive of a station's hardware twin.

The paper's console "provides complete system test capability and full-time metering of all servo
positions and tracking errors" (Sec. 2.5). :func:`system_test` runs, for each drive the twin models,
the tests a servo engineer runs at a console, and judges each figure against the design's own number,
computed independently of the simulation (a transfer function, :mod:`scipy.signal`):

* **sky-Earth gimbals** alpha, phi, theta, psi: the rate-augmented position servo of
  :mod:`dualdome.hardware.servo` (torque lag, stall torque, torque-speed curve, friction), RK4 at the
  twin's hardware step, on the axis's design inertia (:func:`~dualdome.hardware.servo.single_axis_run_nb`);
  and the same small-signal tests through the coupled four-gimbal twin
  (:func:`~dualdome.hardware.ses_gimbals.ses_run_nb`) at the design angles (all zero) with the other
  three axes held on zero by their servos.

  - *linear step* (the position command alone: a step's rate is an impulse no drive takes, and the
    twin clips rate commands to the slew rate): size ``A`` with ``Kp A`` = half the design stall torque,
    so no limit acts and the Coulomb friction's static error ``T_c / Kp`` stays near 1 % of the step.
    Rise time 10-90 %, overshoot and 2 % settling time, all relative to the commanded step, against
    :func:`~dualdome.hardware.servo.closed_loop_transfer_function` with ``k_r = 0``.
  - *large step* ``2 omega_slew^2 J / T_stall`` (twice the bang-bang distance to the slew rate): the
    saturation, peak drive torque against the stall torque and peak rate against the slew rate.
  - *sine sweep* at 1, 2, 3, 4 Hz (:data:`DEFAULT_FREQS_HZ`), the position command with its consistent
    rate command, amplitude ``min(0.4 T_stall / (J w_max^2), 0.4 omega_slew / w_max)`` (under half the
    stall torque and the slew rate at the highest frequency): gain (dB) and phase (deg) of the
    least-squares sinusoid fitted to the response after :data:`SETTLE_S` against the full design
    transfer function (with ``k_r``: the 25 rad/s, 0.7 reference on the design inertia).

  The coupled tests are judged against the coupled linear design: the twelve-state linearisation of
  the four servos on the mass matrix at the design angles (Coulomb friction left out, as the
  single-axis design leaves it out).
* **lamp drive** x, y, z (m) and **target mirror** azimuth, elevation (rad): the twin's ideal
  second-order servo (:class:`~dualdome.hardware.servo.IdealSecondOrderServo`, exact for any step),
  step and sweep against the analytic ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` at the design's 25 rad/s,
  0.7 (paper Sec. 8.2); no limits are modelled, so no large step.
* **target model gimbals, zoom and focus**: the twin has no servo model for them (the optics use the
  commands), reported "not modelled: commanded = actual". With ``servos = "perfect"`` every drive is so.

The test signals update at the twin's hardware step (``frame_dt / substeps``), the position command
ramping at its rate command within each step as the twin's commands ramp within a frame: the test
sees the servo, not the frame rate's reconstruction of a 4 Hz command. Tolerances and their reasons:
:data:`TOLERANCES`. The result (:class:`SystemTestResult`) is a JSON-able record, saved atomically.
A test takes 0.3 s to 2 s of one core and holds the GIL throughout (numba kernels, scipy): a real-time
loop should run it in another process (:class:`TwinConfig` pickles; the result is plain data).

Units: SI (rad, m, s, N m, kg m^2); the figures' units are in their names (``_s``, ``_pct``, ``_db``,
``_deg``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import DualdomeInputError, require_positive
from ..gimbal.dynamics import mass_matrix_bias_nb
from .servo import (
    FLAG_SLEW,
    FLAG_STALL,
    REFERENCE_WN,
    REFERENCE_ZETA,
    IdealSecondOrderServo,
    closed_loop_transfer_function,
    reference_transfer_function,
    response_metrics,
    servo_row,
    servo_torque_command_nb,
    single_axis_run_nb,
)
from .servo_models import servo_model
from .ses_gimbals import I_FLAGS, STATE_SIZE, SesGimbalParams, check_params_array, check_step, ses_run_nb

FORMAT = "dualdome-systest-1"
GIMBALS = ("alpha", "phi", "theta", "psi")
LAMP = ("lamp_x", "lamp_y", "lamp_z")
MIRROR = ("mirror_azimuth", "mirror_elevation")
NOT_MODELLED = ("model_alpha", "model_phi", "model_theta", "model_psi", "camera_zoom", "projector_zoom",
                "focus")
DRIVES = GIMBALS + LAMP + MIRROR + NOT_MODELLED

DEFAULT_FREQS_HZ = (1.0, 2.0, 3.0, 4.0)
SETTLE_S = 0.5           # s: the sweep's transient (slowest design pole 1/(zeta wn) = 57 ms) is gone by then
FIT_CYCLES = 2           # whole cycles fitted after SETTLE_S
STEP_RECORD_S = 1.0      # s: the step responses' length (design settling about 0.25 s)
STEP_TORQUE_FRACTION = 0.5   # linear step: Kp A = this fraction of the design stall torque
SINE_FRACTION = 0.4          # sweep: peak inertial torque and rate under this fraction of stall and slew
DESIGN_ANGLES = (0.0, 0.0, 0.0, 0.0)   # rad: where the gains are designed and the coupled test runs
# Samples of the design's step response over STEP_RECORD_S (0.25 ms: 0.3 % of the 85 ms rise time; scipy's
# lsim costs 7 us a sample) and of its sweep call (whose step is not read: the gain and phase are exact).
DESIGN_STEP_SAMPLES = 4001
DESIGN_SWEEP_SAMPLES = 201
# Step and sine sizes of the ideal drives (linear, no limits modelled): a few per cent of their travel.
IDEAL_SIZES = {"lamp": (0.01, 0.005, "m"), "mirror": (0.05, 0.02, "rad")}

# name: (kind, value, unit, reason). kind "relative": |measured/design - 1| <= value; "absolute":
# |measured - design| <= value; "range": value[0] <= measured/design <= value[1].
TOLERANCES = {
    "rise_time_s": ("relative", 0.10, "fraction",
                    "the twin's Coulomb friction and RK4 step move it by under 3 % on the default drives; a "
                    "loop tuned 20 % off in natural frequency moves it by 25 %"),
    "overshoot_pct": ("absolute", 3.0, "percentage points",
                      "the smoothed Coulomb friction damps the peak by about 1 point on the default drives"),
    "settling_time_s": ("relative", 0.25, "fraction",
                        "the 2 % time jumps with the friction's 1 % static error and the RK4 step; it flags a "
                        "loop that rings or creeps"),
    "gain_db": ("absolute", 1.0, "dB", "friction moves it by under 0.2 dB on the default drives"),
    "phase_deg": ("absolute", 5.0, "deg", "friction moves it by under 2 deg; 5 deg at 4 Hz is 3.5 ms of delay"),
    "limit_samples": ("absolute", 0.0, "samples",
                      "the linear tests are sized to stay inside every limit: a flag means the drive is weaker "
                      "than its design"),
    "peak_torque_fraction": ("range", (0.8, 1.0 + 1e-9), "of the design stall torque",
                             "the torque lag keeps the peak at 88-100 % of the stall torque on the default drives"),
    "peak_rate_fraction": ("range", (0.8, 1.0 + 1e-9), "of the design slew rate",
                           "the large step is sized to reach 89-95 % of the slew rate on the default drives"),
}


# ----------------------------------------------------------------------------
# What is tested
# ----------------------------------------------------------------------------


@dataclass(frozen=True)
class TwinConfig:
    """The hardware twin of one station, as a system test sees it.

    Attributes
    ----------
    ses_params : SesGimbalParams
        Inertias (kg m^2), beta (rad), drives and gains of the sky-Earth gimbals.
    frame_dt : float
        The simulator's frame period, s.
    substeps : int
        Hardware steps per frame (a count): the twin's RK4 step is ``frame_dt / substeps``.
    servos : str
        The station's servo model name (:data:`dualdome.hardware.servo_models.SERVO_MODELS`).
    ideal_wn : float
        Natural frequency of the lamp and mirror servos, rad/s.
    ideal_zeta : float
        Their damping ratio, dimensionless.
    """

    ses_params: SesGimbalParams
    frame_dt: float
    substeps: int = 4
    servos: str = "model"
    ideal_wn: float = REFERENCE_WN
    ideal_zeta: float = REFERENCE_ZETA

    def __post_init__(self):
        require_positive("frame_dt", self.frame_dt)
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) or self.substeps < 1:
            raise DualdomeInputError(f"substeps: must be an integer >= 1, got {self.substeps!r}")
        servo_model(self.servos)
        require_positive("ideal_wn", self.ideal_wn)
        require_positive("ideal_zeta", self.ideal_zeta)
        if not isinstance(self.ses_params, SesGimbalParams):
            raise DualdomeInputError("ses_params: must be a SesGimbalParams")

    @property
    def hw_dt(self) -> float:
        """The twin's hardware step, s."""
        return self.frame_dt / self.substeps

    @classmethod
    def from_station(cls, station) -> "TwinConfig":
        """The twin of ``station``, a built station (:class:`dualdome.sim.station.DomeStation`, or anything
        with its ``ses_params``, ``frame_dt`` (s), ``substeps`` (a count) and ``servo_model``)."""
        return cls(station.ses_params, float(station.frame_dt), int(station.substeps), station.servo_model.name)

    def to_dict(self) -> dict:
        """The configuration as JSON-able values (SI, units in the keys)."""
        p = self.ses_params
        return {
            "frame_dt_s": self.frame_dt, "substeps": self.substeps, "hw_dt_s": self.hw_dt, "servos": self.servos,
            "beta_rad": float(p.beta), "inertias_kg_m2": np.asarray(p.inertias, float).tolist(),
            "gimbal_drives": {g: dataclasses.asdict(d) for g, d in zip(GIMBALS, p.drives)},
            "gimbal_gains": {g: dataclasses.asdict(k) for g, k in zip(GIMBALS, p.gains)},
            "ideal_wn_rad_s": self.ideal_wn, "ideal_zeta": self.ideal_zeta,
        }


# ----------------------------------------------------------------------------
# The result
# ----------------------------------------------------------------------------


@dataclass
class SystemTestResult:
    """A station's system test: per drive, its figures, the design's, the checks; the verdict.

    Attributes
    ----------
    station : str
        The station's name.
    passed : bool or None
        True if every check of every tested drive passed; None if no drive was tested.
    drives : list of dict
        One record per drive (:data:`DRIVES` order, those asked for): ``drive``, ``group``, ``model``,
        ``unit``, ``status`` ("tested" or "not modelled"), ``note``, the tests' figures and ``checks``
        (``metric``, ``test``, ``measured``, ``design``, ``tolerance``, ``passed``) and ``passed``.
    config : dict
        The twin's configuration (:meth:`TwinConfig.to_dict`), the design's if it differs, the test
        settings and :data:`TOLERANCES`.
    seconds : float
        Wall time the test took, s.
    """

    station: str
    passed: bool | None
    drives: list
    config: dict
    seconds: float = 0.0

    def to_dict(self) -> dict:
        """The result as a JSON-able dict (what :meth:`save` writes)."""
        return {"format": FORMAT, "station": self.station, "passed": self.passed, "seconds": self.seconds,
                "config": self.config, "drives": self.drives}

    @classmethod
    def from_dict(cls, data: dict) -> "SystemTestResult":
        """The result of ``data``, a dict written by :meth:`to_dict` (raises naming what is missing)."""
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise DualdomeInputError(f"systest: not a {FORMAT} record")
        try:
            return cls(data["station"], data["passed"], data["drives"], data["config"], data["seconds"])
        except KeyError as exc:
            raise DualdomeInputError(f"systest: the record lacks {exc.args[0]!r}") from None

    def save(self, path) -> Path:
        """Write the result as JSON to ``path``, atomically (:func:`save_results`)."""
        return save_results(path, [self])

    def failures(self) -> list[str]:
        """``drive: metric (test)`` of every failed check."""
        return [f"{d['drive']}: {c['metric']} ({c['test']})" for d in self.drives for c in d.get("checks", [])
                if not c["passed"]]

    def table(self) -> str:
        """One line per drive: rise time, overshoot, gain/phase at each frequency, PASS/FAIL."""
        return format_table(self)


def save_results(path, results) -> Path:
    """Write ``results`` (a list of :class:`SystemTestResult`) as one JSON file at ``path``.

    Through a temporary file in the same folder and a rename: a reader finds the whole file or the
    old one, never half of it. A folder that cannot be written is a :class:`DualdomeInputError`.
    """
    path = Path(path)
    data = {"format": FORMAT, "results": [r.to_dict() for r in results]}
    text = json.dumps(data, indent=1, allow_nan=False)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".part", dir=folder)
    except OSError as exc:
        raise DualdomeInputError(f"out: cannot write in {str(folder)!r}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise DualdomeInputError(f"out: cannot write {str(path)!r}: {exc.strerror}") from None
        raise
    return path


def load_results(path) -> list[SystemTestResult]:
    """The results saved at ``path`` by :func:`save_results` or :meth:`SystemTestResult.save`."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DualdomeInputError(f"systest: cannot read {str(path)!r}: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("results"), list):
        raise DualdomeInputError(f"systest: {str(path)!r} is not a {FORMAT} file")
    return [SystemTestResult.from_dict(r) for r in data["results"]]


# ----------------------------------------------------------------------------
# The test
# ----------------------------------------------------------------------------


def system_test(twin: TwinConfig, *, design: TwinConfig | None = None, drives=None, freqs_hz=DEFAULT_FREQS_HZ,
                coupled: bool = True, station: str = "") -> SystemTestResult:
    """Step and sine-sweep tests of each drive of ``twin`` against ``design`` (module docstring).

    Parameters
    ----------
    twin : TwinConfig
        The hardware twin under test (:meth:`TwinConfig.from_station` for a built station).
    design : TwinConfig or None
        The design the figures are judged against, and that sizes the test signals; None: the twin's
        own (the console's case: the twin is built to its design). A twin that differs (a halved stall
        torque, a longer torque lag, gains tuned to another natural frequency) is a fault to find.
    drives : sequence of str or None
        Names of :data:`DRIVES` to test; None: all.
    freqs_hz : sequence of float
        The sweep's frequencies, Hz (each in (0, 50]).
    coupled : bool
        Also test the sky-Earth gimbals through the coupled four-gimbal twin.
    station : str
        The station's name, for the result.
    """
    start = time.perf_counter()
    design = twin if design is None else design
    names = _drive_names(drives)
    freqs = _frequencies(freqs_hz)
    exact = servo_model(twin.servos).exact
    hw = check_params_array(twin.ses_params.to_array())
    if not exact:
        check_step(twin.hw_dt, hw)
    records, ideal = [], {}
    for name in names:
        if exact or name in NOT_MODELLED:
            records.append(_not_modelled(name, exact))
        elif name in GIMBALS:
            records.append(_gimbal_record(name, twin, design, freqs, coupled))
        else:
            # The three lamp drives (and the two mirror drives) are one model with one test signal:
            # tested once, the record copied under each drive's name.
            group = "lamp" if name in LAMP else "mirror"
            if group not in ideal:
                ideal[group] = _ideal_record(name, twin, design, freqs)
            records.append(dict(ideal[group], drive=name))
    tested = [r["passed"] for r in records if r["status"] == "tested"]
    config = {"twin": twin.to_dict(), "design": None if design is twin else design.to_dict(),
              "freqs_hz": list(freqs), "settle_s": SETTLE_S, "fit_cycles": FIT_CYCLES,
              "step_record_s": STEP_RECORD_S, "step_torque_fraction": STEP_TORQUE_FRACTION,
              "sine_fraction": SINE_FRACTION, "design_angles_rad": list(DESIGN_ANGLES),
              "tolerances": {k: {"kind": v[0], "value": v[1], "unit": v[2], "reason": v[3]}
                             for k, v in TOLERANCES.items()}}
    return SystemTestResult(station, all(tested) if tested else None, _clean(records), _clean(config),
                            time.perf_counter() - start)


def _drive_names(drives) -> list[str]:
    if drives is None:
        return list(DRIVES)
    names = [drives] if isinstance(drives, str) else list(drives)
    bad = [n for n in names if n not in DRIVES]
    if bad or not names:
        raise DualdomeInputError(f"drives: must name drives of {', '.join(DRIVES)}; got {bad or names!r}")
    return [n for n in DRIVES if n in names]


def _frequencies(freqs_hz) -> tuple[float, ...]:
    try:
        freqs = tuple(float(f) for f in np.atleast_1d(freqs_hz))
    except (TypeError, ValueError):
        raise DualdomeInputError(f"freqs_hz: must be numbers, got {freqs_hz!r}") from None
    if not freqs or not all(math.isfinite(f) and 0.0 < f <= 50.0 for f in freqs):
        raise DualdomeInputError(f"freqs_hz: each must be in (0, 50] Hz, got {freqs_hz!r}")
    return freqs


def _not_modelled(name: str, perfect: bool) -> dict:
    why = ("servos = 'perfect': every drive of the twin is put on its command" if perfect or name in GIMBALS + LAMP
           + MIRROR else "the twin has no servo model for this drive")
    return {"drive": name, "group": _group(name), "status": "not modelled", "passed": None,
            "note": f"not modelled: commanded = actual ({why})", "checks": []}


def _group(name: str) -> str:
    if name in GIMBALS:
        return "sky-Earth gimbal"
    if name in LAMP:
        return "lamp drive"
    if name in MIRROR:
        return "target mirror"
    return "target model gimbal" if name.startswith("model_") else "target optics"


# ---------------------------------------------------------------- gimbals


def _gimbal_record(name: str, twin: TwinConfig, design: TwinConfig, freqs, coupled: bool) -> dict:
    i = GIMBALS.index(name)
    d_drive, d_gains = design.ses_params.drives[i], design.ses_params.gains[i]
    h_drive, h_gains = twin.ses_params.drives[i], twin.ses_params.gains[i]
    row = servo_row(h_drive, h_gains)
    inertia = d_gains.design_inertia
    dt = twin.hw_dt
    step_size = STEP_TORQUE_FRACTION * d_drive.stall_torque / d_gains.kp
    w_max = 2.0 * math.pi * max(freqs)
    sine_amp = SINE_FRACTION * min(d_drive.stall_torque / (inertia * w_max ** 2), d_drive.slew_rate / w_max)
    large = 2.0 * d_drive.slew_rate ** 2 * inertia / d_drive.stall_torque

    def run(pos, rate):
        out = single_axis_run_nb(np.zeros(3), pos, rate, inertia, row, dt)
        return out[:, 0], out, _flag_counts(out, pos, rate, row)

    step_design = _design_step(*closed_loop_transfer_function(d_drive, d_gains, rate_command_gain=0.0),
                               freqs=freqs)
    sweep_design = _design_sweep(*closed_loop_transfer_function(d_drive, d_gains), freqs=freqs)
    single = _linear_tests(run, dt, step_size, sine_amp, freqs, step_design, sweep_design)
    big = _large_step(run, dt, large, d_drive)
    record = {"drive": name, "group": _group(name), "unit": "rad", "status": "tested",
              "model": f"rate-augmented servo ({h_drive.kind}) on its design inertia {inertia:.4g} kg m^2, "
                       f"RK4 at {dt * 1e3:.3g} ms",
              "note": "", "single_axis": single, "large_step": big,
              "checks": single["checks"] + big["checks"]}
    if coupled:
        record["coupled"] = _coupled_tests(i, twin, design, step_size, sine_amp, freqs)
        record["checks"] = record["checks"] + record["coupled"]["checks"]
    record["passed"] = all(c["passed"] for c in record["checks"])
    return record


def _flag_counts(out: np.ndarray, pos: np.ndarray, rate: np.ndarray, row: np.ndarray) -> dict:
    """How many samples' torque commands the stall torque and the slew curve clipped (the servo's own law)."""
    stall = slew = 0
    for k in range(pos.shape[0]):
        _, flag = servo_torque_command_nb(pos[k], rate[k], out[k, 0], out[k, 1], row)
        stall += flag == FLAG_STALL
        slew += flag == FLAG_SLEW
    return {"stall": int(stall), "slew": int(slew)}


def _linear_tests(run, dt, step_size, sine_amp, freqs, step_design, sweep_design, test="single axis") -> dict:
    """Linear step and sweep through ``run(pos, rate) -> (angle (N+1,), raw, flags)``; figures and checks."""
    n = int(round(STEP_RECORD_S / dt))
    y, _, flags = run(np.full(n, step_size), np.zeros(n))
    step = dict(step_figures(np.arange(n + 1) * dt, y / step_size), size=step_size)
    design_step = {"rise_time_s": step_design["rise_time"], "overshoot_pct": 100.0 * step_design["overshoot"],
                   "settling_time_s": step_design["settling_time"]}
    gains_db, phases, limit = [], [], flags["stall"] + flags["slew"]
    for f, phase_design in zip(freqs, sweep_design["phase_deg"]):
        t, pos, rate = sine_command(f, sine_amp, dt)
        y, _, flags = run(pos, rate)
        g, ph = fit_sinusoid(np.arange(y.size) * dt, y, f, sine_amp)
        gains_db.append(20.0 * math.log10(g) if g > 0 else -math.inf)
        phases.append(nearest_turn(ph, phase_design))
        limit += flags["stall"] + flags["slew"]
    design_db = [20.0 * math.log10(g) for g in sweep_design["gain"]]
    checks = [_check(m, f"{test} step", step[m], design_step[m]) for m in design_step]
    checks += [_check("gain_db", f"{test} sweep {f:g} Hz", g, gd) for f, g, gd in zip(freqs, gains_db, design_db)]
    checks += [_check("phase_deg", f"{test} sweep {f:g} Hz", p, pd)
               for f, p, pd in zip(freqs, phases, sweep_design["phase_deg"])]
    checks.append(_check("limit_samples", f"{test} linear tests", float(limit), 0.0))
    return {"step": step, "design_step": design_step, "sweep": {"freqs_hz": list(freqs), "amplitude": sine_amp,
            "gain_db": gains_db, "phase_deg": phases},
            "design_sweep": {"gain_db": design_db, "phase_deg": [float(p) for p in sweep_design["phase_deg"]]},
            "limit_samples": limit, "checks": checks}


def _large_step(run, dt, size, drive) -> dict:
    n = int(round(STEP_RECORD_S / dt))
    y, out, flags = run(np.full(n, size), np.zeros(n))
    figures = dict(step_figures(np.arange(n + 1) * dt, y / size), size=size)
    torque = float(np.max(np.abs(out[:, 2])) / drive.stall_torque)
    rate = float(np.max(np.abs(out[:, 1])) / drive.slew_rate)
    figures.update(peak_torque_fraction=torque, peak_rate_fraction=rate, stall_samples=flags["stall"],
                   slew_samples=flags["slew"], saturated_s=dt * (flags["stall"] + flags["slew"]))
    checks = [_check("peak_torque_fraction", "large step", torque, 1.0),
              _check("peak_rate_fraction", "large step", rate, 1.0)]
    return {"step": figures, "checks": checks}


def _coupled_tests(i: int, twin: TwinConfig, design: TwinConfig, step_size, sine_amp, freqs) -> dict:
    """The linear tests of gimbal ``i`` through the coupled twin, the other axes held on zero."""
    params = twin.ses_params.to_array()
    dt = twin.hw_dt

    def run(pos, rate):
        commands = np.zeros((pos.shape[0], 8))
        commands[:, i] = pos
        commands[:, 4 + i] = rate
        out = ses_run_nb(np.zeros(STATE_SIZE), commands, params, dt, 1)
        flags = out[1:, I_FLAGS:I_FLAGS + 4].astype(int)
        counts = {"stall": int(np.sum((flags & 1) > 0)), "slew": int(np.sum((flags & 2) > 0))}
        return out[:, i], out, counts

    (num_p, den), num_r = coupled_transfer_functions(design.ses_params, i)
    num = np.polyadd(num_p, np.polymul([1.0, 0.0], num_r))
    step_design = _design_step(num_p, den, freqs=freqs)
    sweep_design = _design_sweep(num, den, freqs=freqs)
    return _linear_tests(run, dt, step_size, sine_amp, freqs, step_design, sweep_design, test="coupled")


def coupled_transfer_functions(params: SesGimbalParams, axis: int, angles=DESIGN_ANGLES):
    """The coupled linear design of gimbal ``axis`` (an index of alpha, phi, theta, psi) at ``angles`` (rad).

    Twelve states (angles rad, rates rad/s, drive torques N m): ``M(angles) w' = T - b w`` (Coulomb
    friction left out, the velocity products vanish at rest) and ``tau T' = Kp (theta_c - theta) +
    Kv (k_r theta_dot_c - w) - T`` for every axis, the other axes commanded to zero.
    Returns ``((num_pos, den), num_rate)``: the transfer functions from the axis's position command and
    from its rate command to its angle, coefficients in s (rad/s), highest power first.

    Parameters
    ----------
    params : SesGimbalParams
        Inertias (kg m^2), beta (rad), drives and gains (SI).
    axis : int
        The gimbal under test, an index of (alpha, phi, theta, psi).
    angles : sequence of float
        The gimbal angles of the linearisation, rad, shape (4,).
    """
    from scipy import signal

    mass, _ = mass_matrix_bias_nb(np.asarray(angles, float), np.zeros(4), np.asarray(params.inertias, float),
                                  float(params.beta))
    mass_inv = np.linalg.inv(mass)
    a = np.zeros((12, 12))
    b = np.zeros((12, 2))
    a[0:4, 4:8] = np.eye(4)
    a[4:8, 8:12] = mass_inv
    for k, (drive, gains) in enumerate(zip(params.drives, params.gains)):
        a[4:8, 4 + k] = -mass_inv[:, k] * drive.viscous_friction
        a[8 + k, k] = -gains.kp / drive.torque_lag
        a[8 + k, 4 + k] = -gains.kv / drive.torque_lag
        a[8 + k, 8 + k] = -1.0 / drive.torque_lag
    drive, gains = params.drives[axis], params.gains[axis]
    b[8 + axis, 0] = gains.kp / drive.torque_lag
    b[8 + axis, 1] = gains.rate_command_gain * gains.kv / drive.torque_lag
    c = np.zeros((1, 12))
    c[0, axis] = 1.0
    nums, den = signal.ss2tf(a, b, c, np.zeros((1, 2)), input=0)
    num_rate, _ = signal.ss2tf(a, b, c, np.zeros((1, 2)), input=1)
    return (np.trim_zeros(nums[0], "f"), den), np.trim_zeros(num_rate[0], "f")


# ---------------------------------------------------------------- lamp and mirror


def _ideal_record(name: str, twin: TwinConfig, design: TwinConfig, freqs) -> dict:
    step_size, sine_amp, unit = IDEAL_SIZES["lamp" if name in LAMP else "mirror"]
    dt = twin.hw_dt
    servo = IdealSecondOrderServo(dt, twin.ideal_wn, twin.ideal_zeta)

    def run(pos, rate):
        p, _, _ = servo.run(np.append(pos, pos[-1]), np.append(rate, rate[-1]))
        return p, None, {"stall": 0, "slew": 0}

    reference = reference_transfer_function(design.ideal_wn, design.ideal_zeta)
    step_design = _design_step(*reference, freqs=freqs)
    sweep_design = _design_sweep(*reference, freqs=freqs)
    tests = _linear_tests(run, dt, step_size, sine_amp, freqs, step_design, sweep_design, test="ideal servo")
    tests["checks"] = [c for c in tests["checks"] if c["metric"] != "limit_samples"]
    return {"drive": name, "group": _group(name), "unit": unit, "status": "tested",
            "model": f"ideal second order, {twin.ideal_wn:g} rad/s, zeta {twin.ideal_zeta:g} (exact)",
            "note": "no limits modelled: no large step", "single_axis": tests, "checks": tests["checks"],
            "passed": all(c["passed"] for c in tests["checks"])}


def _design_step(num, den, freqs) -> dict:
    return _design_figures(tuple(map(float, num)), tuple(map(float, den)), tuple(freqs), DESIGN_STEP_SAMPLES)


def _design_sweep(num, den, freqs) -> dict:
    return _design_figures(tuple(map(float, num)), tuple(map(float, den)), tuple(freqs), DESIGN_SWEEP_SAMPLES)


@lru_cache(maxsize=256)
def _design_figures(num: tuple, den: tuple, freqs: tuple, n: int) -> dict:
    """:func:`response_metrics` of ``num/den`` (coefficients in s, rad/s), kept: the design's figures are
    the same for every station built to it and every rerun from the console (two thirds of a test's time)."""
    return response_metrics(np.array(num), np.array(den), t_end=STEP_RECORD_S, n=n, freqs_hz=freqs)


# ----------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------


def sine_command(freq_hz: float, amplitude: float, dt: float):
    """``(t, pos, rate)``: the sweep's command ``amplitude sin(2 pi f t)`` and its rate, sampled every ``dt``.

    Long enough for :data:`SETTLE_S` and :data:`FIT_CYCLES` whole cycles after it; ``t`` in s,
    ``pos`` in the drive's unit (rad or m), ``rate`` in that unit per s; ``freq_hz`` in Hz, ``amplitude``
    in the drive's unit, ``dt`` in s.
    """
    w = 2.0 * math.pi * freq_hz
    n = int(math.ceil((SETTLE_S + FIT_CYCLES / freq_hz) / dt))
    t = np.arange(n) * dt
    return t, amplitude * np.sin(w * t), amplitude * w * np.cos(w * t)


def fit_sinusoid(t, y, freq_hz: float, amplitude: float) -> tuple[float, float]:
    """``(gain, phase_deg)`` of the least-squares ``a sin(w t) + b cos(w t) + c`` fitted to ``y`` over
    the last :data:`FIT_CYCLES` whole cycles after :data:`SETTLE_S`, relative to the command.

    The offset ``c`` takes up a friction's bias. Phase in (-180, 180] deg, the gain a ratio.

    Parameters
    ----------
    t : array_like
        Sample times, s.
    y : array_like
        The response at ``t``, in the drive's unit (rad or m).
    freq_hz : float
        The command's frequency, Hz.
    amplitude : float
        The command's amplitude ``A`` of ``A sin(w t)``, in the drive's unit (rad or m).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    w = 2.0 * math.pi * freq_hz
    window = (t >= t[-1] - FIT_CYCLES / freq_hz - 1e-9) & (t >= SETTLE_S - 1e-9)
    if not np.all(np.isfinite(y[window])):
        return math.nan, math.nan
    basis = np.column_stack([np.sin(w * t[window]), np.cos(w * t[window]), np.ones(int(window.sum()))])
    (a, b, _), *_ = np.linalg.lstsq(basis, y[window], rcond=None)
    return float(math.hypot(a, b) / amplitude), float(math.degrees(math.atan2(b, a)))


def nearest_turn(phase_deg: float, reference_deg: float) -> float:
    """``phase_deg`` plus the whole turns (360 deg) that bring it nearest ``reference_deg`` (deg)."""
    if not math.isfinite(phase_deg):
        return phase_deg
    return float(phase_deg + 360.0 * round((reference_deg - phase_deg) / 360.0))


def step_figures(t, y) -> dict:
    """Rise time 10-90 % (s), overshoot (%) and 2 % settling time (s) of a step response ``y``.

    ``t`` in s; ``y`` the response divided by the commanded step (dimensionless, 1 = on the command),
    sampled at ``t``; crossings interpolated linearly between samples. A response that never reaches
    90 % has an infinite rise time; one that ends outside the band an infinite settling time.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if not np.all(np.isfinite(y)):
        return {"rise_time_s": math.nan, "overshoot_pct": math.nan, "settling_time_s": math.nan,
                "final_pct": math.nan}
    rise = _crossing(t, y, 0.9) - _crossing(t, y, 0.1)
    outside = np.nonzero(np.abs(y - 1.0) > 0.02)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == y.size - 1:
        settling = math.inf
    else:
        k = outside[-1]
        level = 1.02 if y[k] > 1.0 else 0.98
        settling = float(t[k] + (level - y[k]) / (y[k + 1] - y[k]) * (t[k + 1] - t[k]))
    return {"rise_time_s": rise, "overshoot_pct": 100.0 * max(0.0, float(y.max()) - 1.0),
            "settling_time_s": settling, "final_pct": 100.0 * float(y[-1])}


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return math.inf
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def _check(metric: str, test: str, measured: float, design: float) -> dict:
    """One pass/fail of ``measured`` against ``design`` under :data:`TOLERANCES` ``[metric]``."""
    kind, value, unit, _ = TOLERANCES[metric]
    measured, design = float(measured), float(design)
    if kind == "relative":
        passed = abs(measured / design - 1.0) <= value
        tolerance = f"within {100 * value:g} %"
    elif kind == "absolute":
        passed = abs(measured - design) <= value
        tolerance = f"within {value:g} {unit}"
    else:
        passed = value[0] <= measured / design <= value[1]
        tolerance = f"{value[0]:g} to {value[1]:.4g} {unit}"
    return {"metric": metric, "test": test, "measured": measured, "design": design, "tolerance": tolerance,
            "passed": bool(passed) and math.isfinite(measured)}


def _clean(value):
    """``value`` with numpy numbers as Python's and a NaN or infinity as None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# ----------------------------------------------------------------------------
# The table
# ----------------------------------------------------------------------------


def format_table(result: SystemTestResult) -> str:
    """The console's table of ``result``: one line per drive, the single-axis (or ideal servo) figures,
    measured/design; the verdict counts every check (coupled and large step included)."""
    freqs = result.config.get("freqs_hz", [])
    head = f"{'drive':<17}{'rise ms':>13}{'overshoot %':>13}" + "".join(
        f"{f'{f:g} Hz dB/deg':>16}" for f in freqs) + "  result"
    lines = [f"system test of station {result.station or '?'} "
             f"(measured/design; servos {result.config['twin']['servos']}, "
             f"hardware step {1e3 * result.config['twin']['hw_dt_s']:.3g} ms)", head]
    for d in result.drives:
        if d["status"] != "tested":
            lines.append(f"{d['drive']:<17}{d['note']}")
            continue
        s = d["single_axis"]
        rise = f"{_ms(s['step']['rise_time_s'])}/{_ms(s['design_step']['rise_time_s'])}"
        over = f"{_num(s['step']['overshoot_pct'], 1)}/{_num(s['design_step']['overshoot_pct'], 1)}"
        cells = "".join(f"{_num(g, 1) + '/' + _num(p, 0):>16}"
                        for g, p in zip(s["sweep"]["gain_db"], s["sweep"]["phase_deg"]))
        failed = [f"{c['metric']} ({c['test']})" for c in d["checks"] if not c["passed"]]
        more = f" and {len(failed) - 3} more" if len(failed) > 3 else ""
        verdict = "PASS" if d["passed"] else "FAIL: " + ", ".join(failed[:3]) + more
        lines.append(f"{d['drive']:<17}{rise:>13}{over:>13}{cells}  {verdict}")
    verdict = {True: "PASS", False: "FAIL", None: "NOT TESTED (no drive modelled)"}[result.passed]
    lines.append(f"station {result.station or '?'}: {verdict} ({result.seconds:.2f} s)")
    return "\n".join(lines)


def _ms(x) -> str:
    return "-" if x is None else f"{1e3 * x:.1f}"


def _num(x, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"
