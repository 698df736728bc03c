"""The simulator's batch loop: every vehicle and every station, frame by frame.

A run flies two or more vehicles; each station (sphere) belongs to one of them (its *own*
vehicle, whose name it bears) and shows one other vehicle, its *target*. One frame (period
``1 / frame_rate_hz``)::

    every vehicle   state_v  = vehicle.step(dt, state of its reference at the start of the frame)
    every station   values_s = station.step(own state, target's state, dt)   (hardware
                               substeps happen inside the station, at its finer step)
    recorder        the frame's row: vehicle values + station values

The stations run either in the loop's thread (``pipeline="serial"``) or in a forked child
process up to ``_LAG_FRAMES`` frames behind the vehicles (``"process"``, the default on two or
more CPUs; :class:`_ProcessStage`): the vehicles never read a station's output, and each
station does the same computations on the same states (their exact float64 words) in the same
order, so the log is bit-identical; an error in the child is raised by the loop in frame order
(frames before it recorded), as the serial loop would. The recorder stays in the loop's process.

A vehicle's *reference* is the vehicle its pilot flies against (a pursuit's target, a
formation's leader: ``vehicle.reference``, a name, or None for a vehicle that needs nobody,
such as prescribed motion or a maneuver pilot, which is then given None). Every vehicle sees
the others' states from the start of the frame, so the order in which they are stepped does
not matter (dualdome's choice; the paper does not say how its CDC 6600 program ordered the two
vehicles). A station's target is given by ``targets`` (station name -> vehicle name); with
exactly two vehicles it defaults to the other one (the dual facility), with more it must be
given.

A NaN or infinity in a vehicle state (checked here, one numba pass per vehicle) or in a
station's commands, hardware state or optics (checked by the station's kernel) stops the
run at that frame with :class:`dualdome.errors.NonFiniteError` naming the channel, the
frame and the time; the frames before it are in the recorder (flushed), the failing
frame is not.

Events (:mod:`dualdome.sim.events`) are looked for after the vehicles step, with one
comparison per vehicle and frame: the first frame a vehicle is on the ground
(``VehicleState.on_ground``) is its ``ground_impact``, the first frame its fuel is 0 its
``fuel_starvation``. Each event goes into the recorder (written with its frame) and into
:attr:`RunStats.events`. After a ground impact ``on_ground_impact`` decides: ``"stop"``
(default) records that frame, every station included, and ends the run there, cleanly (the
log is complete: a crash is an outcome of the flight, not a failure of the simulator);
``"continue"`` flies on with the crashed vehicle frozen where it hit (position and attitude
held, velocities, rates and accelerations 0, phase "on the ground"), no longer stepped (JSBSim
would integrate on underground), while the other vehicles and every station carry on (a
station whose own vehicle or target crashed shows the wreck).
A SIGINT or SIGTERM (recorded by :mod:`dualdome.interrupt`) ends the run between two
frames with :class:`dualdome.interrupt.Interrupted` (``t``: the last frame recorded): the
loop reads the stop request once per frame (one attribute read) and the handler does not
raise inside the loop.
The loop does no I/O of its own: the recorder buffers in memory and writes once per
flush interval, and the progress callback is called once per simulated second.
Real-time pacing (``pacer``, a :class:`~dualdome.sim.realtime.Pacer`) is the pacer's: the loop
calls ``pacer.begin(k)`` before frame k (it waits for the frame's release time, holds the loop
while paused, raises :class:`~dualdome.sim.realtime.OperatorStop` for the operator's stop),
``pacer.end(k)`` once the stations are done (the frame's lateness, compute time and overruns go
into its row, channels ``realtime/*``) and ``pacer.on_frame(k, recorder, events)`` after the row
is written (the console's live view: :meth:`Recorder.last_row`, the frame's new events). A paced run keeps the stations in the loop's process (``pipeline``
"serial"): the console shows each frame as it is done, not 256 frames later.

The interfaces are small on purpose: anything with these methods can be flown.

* Vehicle: ``name``, ``initialize() -> VehicleState``,
  ``step(dt, other: VehicleState | None) -> VehicleState`` (``other``: the state of the
  vehicle named by its ``reference`` at the start of the frame; None without one),
  ``phase`` (name of the pilot's present maneuver phase, "" or None for none), and
  optionally ``reference`` (str or None; absent means None).
* Station: ``name`` (its own vehicle's), ``channels() -> list[Channel]`` (full log paths),
  ``initialize(own, other) -> dict`` and ``step(own, other, dt) -> dict`` of values by
  channel path, ``other`` being the target's state.
"""

from __future__ import annotations

import collections
import math
import mmap
import os
import pickle
import signal
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Protocol, Sequence

import numpy as np
from numba import njit

from .. import interrupt
from ..errors import DualdomeInputError, NonFiniteError, require_positive
from ..units import FOOT, POUND_MASS
from ..vehicle.state import VehicleState
from .channels import vehicle_channels, vehicle_values
from .events import FUEL_STARVATION, GROUND_IMPACT, Event
from .realtime import TIMING_CHANNELS
from .recorder import Channel, Recorder
from .rows import RowPlan


class Vehicle(Protocol):
    """What the loop flies as a vehicle (see the module docstring): a ``name``, its
    :meth:`initialize`, :meth:`step` and :attr:`phase`, optionally a ``reference`` (another
    vehicle's name, or None)."""

    name: str

    def initialize(self) -> VehicleState:
        """The vehicle's state at t = 0 (the run's first recorded frame)."""

    def step(self, dt: float, other: VehicleState | None) -> VehicleState:
        """Advance one frame of ``dt`` (s) and return the new state; ``other`` is the state, at the
        start of the frame, of the vehicle named by ``reference`` (None without one)."""

    @property
    def phase(self) -> str | None:
        """Name of the pilot's present maneuver phase ("" or None for none)."""


class Station(Protocol):
    """What the loop drives as a station (sphere): a ``name`` (its own vehicle's), its log
    :meth:`channels`, :meth:`initialize` and :meth:`step` (see the module docstring)."""

    name: str

    def channels(self) -> list[Channel]:
        """The station's log channels, with full log paths."""

    def initialize(self, own: VehicleState, other: VehicleState) -> dict:
        """Values by channel path at t = 0, given the ``own`` vehicle's initial state and its target
        ``other``'s."""

    def step(self, own: VehicleState, other: VehicleState, dt: float) -> dict:
        """Advance one frame of ``dt`` (s), the ``own`` vehicle's and the target ``other``'s states
        given at the end of the vehicles' step; values by channel path."""


ProgressCallback = Callable[[int, int], None]   # (frames done, frames in all)
PIPELINES = ("auto", "process", "serial")        # Simulator(pipeline=...): where the stations run

# The VehicleState fields _first_nonfinite_nb checks, in its argument order.
_CHECKED_FIELDS = ("position_ned", "velocity_ned", "velocity_body", "quat_body_from_ned", "omega_body",
                   "omega_dot_body", "eye_body", "latitude", "longitude", "altitude", "load_factor_normal",
                   "load_factor_lateral", "mach", "true_airspeed", "angle_of_attack", "sideslip",
                   "rate_of_climb")


@njit(cache=True)
def _finite_array_nb(a) -> bool:
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


@njit(cache=True)
def _first_nonfinite_nb(a0, a1, a2, a3, a4, a5, a6, s0, s1, s2, s3, s4, s5, s6, s7, s8, s9) -> int:
    """Index into ``_CHECKED_FIELDS`` of the first field holding a NaN or infinity, or -1.

    Each array is checked on its own (its type may differ from the others'); no copies.
    """
    if not _finite_array_nb(a0):
        return 0
    if not _finite_array_nb(a1):
        return 1
    if not _finite_array_nb(a2):
        return 2
    if not _finite_array_nb(a3):
        return 3
    if not _finite_array_nb(a4):
        return 4
    if not _finite_array_nb(a5):
        return 5
    if not _finite_array_nb(a6):
        return 6
    scalars = (float(s0), float(s1), float(s2), float(s3), float(s4), float(s5), float(s6), float(s7),
               float(s8), float(s9))
    for k in range(10):
        if not math.isfinite(scalars[k]):
            return 7 + k
    return -1


def check_vehicle_state(state: VehicleState) -> None:
    """Raise :class:`NonFiniteError` (channel ``<name>/vehicle/<field>``) if ``state`` holds a NaN or inf.

    One numba call on the state's own arrays and scalars (about a microsecond per vehicle).
    """
    s = state
    k = _first_nonfinite_nb(s.position_ned, s.velocity_ned, s.velocity_body, s.quat_body_from_ned, s.omega_body,
                            s.omega_dot_body, s.eye_body, s.latitude, s.longitude, s.altitude,
                            s.load_factor_normal, s.load_factor_lateral, s.mach, s.true_airspeed,
                            s.angle_of_attack, s.sideslip, s.rate_of_climb)
    if k >= 0:
        raise NonFiniteError(f"{state.name}/vehicle/{_CHECKED_FIELDS[k]}", state.t)


@dataclass
class RunStats:
    """What a finished (or interrupted) run took.

    Attributes
    ----------
    frames : int
        Number of frames recorded (a count), the initial one included.
    simulated_s : float
        Simulated time, s.
    wall_s : float
        Wall-clock time of the loop, s.
    events : list of Event
        The events, in the order they happened.
    stopped_by : Event or None
        The ground impact that ended the run (``on_ground_impact = "stop"``), else None.
    """

    frames: int            # frames recorded, the initial one included
    simulated_s: float     # simulated time, s
    wall_s: float          # wall-clock time of the loop, s
    events: list = field(default_factory=list)     # Event, in the order they happened
    stopped_by: Event | None = None                # the ground impact that ended the run ("stop")

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second (> 1: faster than real time)."""
        return self.simulated_s / self.wall_s if self.wall_s > 0.0 else math.inf


class Simulator:
    """Two or more vehicles and their stations, stepped at a fixed frame rate.

    Parameters
    ----------
    vehicles : sequence of Vehicle
        At least two, differently named; a vehicle's ``reference`` (if any) names another.
    stations : sequence of Station
        Any number (none included), each named after its own vehicle, at most one per vehicle.
    frame_rate_hz : float
        Frames per simulated second.
    duration_s : float
        Simulated time, s.
    on_ground_impact : {"stop", "continue"}
        What a ground impact does (module docstring).
    targets : dict of str to str, optional
        The target vehicle of each station, by station name; a station left out shows the
        other vehicle of a two-vehicle run (with more vehicles every station needs one).
    pipeline : {"auto", "process", "serial"}
        Where the stations run: ``"process"`` in a forked child process up to
        ``_LAG_FRAMES`` frames behind the vehicles (a second core; the log is bit-identical;
        POSIX), ``"serial"`` in the loop's thread, ``"auto"`` (default) the child where the
        run allows it (:class:`~dualdome.sim.station.DomeStation` stations, a
        :class:`Recorder` or none) and two or more CPUs are there; a paced run is serial.
    pacer : Pacer, optional
        Paces the loop to the wall clock (:mod:`dualdome.sim.realtime`); None: as fast as it goes.
    """

    def __init__(self, vehicles: Sequence[Vehicle], stations: Sequence[Station], *,
                 frame_rate_hz: float, duration_s: float, on_ground_impact: str = "stop",
                 targets: dict[str, str] | None = None, pipeline: str = "auto", pacer=None):
        if pipeline not in PIPELINES:
            raise DualdomeInputError(f"pipeline: must be one of {', '.join(PIPELINES)}, got {pipeline!r}")
        if pacer is not None and pipeline == "process":
            raise DualdomeInputError("pipeline: a paced (real-time) run keeps its stations in the loop's "
                                     "process: \"process\" cannot be paced")
        self.pipeline = "serial" if pacer is not None else pipeline
        self.pacer = pacer
        if on_ground_impact not in ("stop", "continue"):
            raise DualdomeInputError(f"on_ground_impact: must be \"stop\" or \"continue\", got {on_ground_impact!r}")
        self.on_ground_impact = on_ground_impact
        self.frame_rate_hz = require_positive("frame_rate_hz", frame_rate_hz)
        self.duration_s = require_positive("duration_s", duration_s)
        self.vehicles = list(vehicles)
        self.stations = list(stations)
        names = [v.name for v in self.vehicles]
        if len(names) < 2 or len(set(names)) != len(names):
            raise DualdomeInputError(f"vehicles: need at least two differently named vehicles, got {names}")
        for v in self.vehicles:
            ref = getattr(v, "reference", None)
            if ref is not None and (ref not in names or ref == v.name):
                raise DualdomeInputError(f"vehicles.{v.name}: its pilot flies against {ref!r}, which is not "
                                         f"another vehicle of the run ({', '.join(names)})")
        self.targets = dict(targets or {})
        for s in self.stations:
            if s.name not in names:
                raise DualdomeInputError(f"stations: station {s.name!r} has no vehicle of its name")
        if len({s.name for s in self.stations}) != len(self.stations):
            raise DualdomeInputError(f"stations: one station per vehicle, got {[s.name for s in self.stations]}")
        for s in self.stations:
            self.station_target(s.name)           # raises on a missing or wrong target
        self.dt = 1.0 / self.frame_rate_hz
        self.n_steps = int(math.floor(self.duration_s * self.frame_rate_hz + 1e-9))
        self._initial = None

    def station_target(self, station: str) -> str:
        """The name of the vehicle station ``station`` shows (its target)."""
        names = [v.name for v in self.vehicles]
        target = self.targets.get(station)
        if target is None:
            if len(names) != 2:
                raise DualdomeInputError(f"stations.{station}.target: required with {len(names)} vehicles "
                                         f"(one of {', '.join(n for n in names if n != station)})")
            target = names[1] if station == names[0] else names[0]
        if target not in names or target == station:
            raise DualdomeInputError(f"stations.{station}.target: must name another vehicle "
                                     f"({', '.join(n for n in names if n != station)}), got {target!r}")
        return target

    @property
    def station_targets(self) -> dict[str, str]:
        """Station name -> the name of its target vehicle, for every station."""
        return {s.name: self.station_target(s.name) for s in self.stations}

    def channels(self) -> list[Channel]:
        """Every channel one frame records: every vehicle's, every station's, then (a paced run)
        the frame's timing, ``realtime/*``."""
        out: list[Channel] = []
        for v in self.vehicles:
            out.extend(vehicle_channels(v.name, fuel=getattr(v, "has_fuel", False)))
        for s in self.stations:
            out.extend(s.channels())
        if self.pacer is not None:
            out.extend(TIMING_CHANNELS)
        return out

    def start(self) -> None:
        """Initialize every vehicle (trim) and station; :meth:`run` calls it if needed.

        Calling it first lets a caller find a failed trim before it writes anything.
        """
        index = {v.name: i for i, v in enumerate(self.vehicles)}
        # Indices, not names, in the loop: (station, own vehicle, target vehicle) and each
        # vehicle's reference (-1: none).
        self._pairs = [(s, index[s.name], index[self.station_target(s.name)]) for s in self.stations]
        refs = (getattr(v, "reference", None) for v in self.vehicles)
        self._references = [-1 if r is None else index[r] for r in refs]
        states = [v.initialize() for v in self.vehicles]
        try:
            for state in states:
                check_vehicle_state(state)
        except NonFiniteError as exc:
            raise exc.locate(0, None) from None
        values: dict = {}
        try:
            for station, own, target in self._pairs:
                values.update(station.initialize(states[own], states[target]))
        except NonFiniteError as exc:
            raise exc.locate(0, None) from None
        self._initial = (states, values)

    def run(self, recorder: Recorder | None = None,
            progress: ProgressCallback | None = None) -> RunStats:
        """Fly the whole duration; record every frame into ``recorder`` (if given).

        Returns the frames recorded and the wall-clock time of the loop. A non-finite
        value stops the run with :class:`NonFiniteError` (frame and last logged time filled
        in) after the recorder has flushed the frames before it. A SIGINT or SIGTERM
        (with :mod:`dualdome.interrupt`'s handlers installed) stops it between two frames
        with :class:`~dualdome.interrupt.Interrupted`. ``progress``, if given, is called
        as ``progress(frames done, frames in all)`` once per simulated second.
        """
        if self._initial is None:
            self.start()
        with interrupt.deferred() as stop:
            return self._loop(recorder, progress, stop)

    def _loop(self, recorder, progress, stop) -> RunStats:
        names = [v.name for v in self.vehicles]
        flying = list(self.vehicles)   # a crashed vehicle's wreck takes its place ("continue")
        steppers = list(zip(flying, self._references))
        dt = self.dt
        wall0 = time.perf_counter()     # the loop only: trims are done in start()
        states, values = self._initial
        self._initial = None
        if self.pacer is not None:       # frame 0 is the initial condition: not paced, no timing
            values.update({c.path: 0.0 for c in TIMING_CHANNELS})
        self._record(recorder, 0.0, states, values)
        frames_per_report = max(1, int(round(self.frame_rate_hz)))
        self._reported: set = set()    # (vehicle, kind) already reported
        events: list[Event] = []
        stopped_by = None
        k_last = self.n_steps
        stage = self._station_stage(recorder, names)
        pacer = self.pacer
        try:
            for k in range(1, self.n_steps + 1):
                if pacer is not None:
                    pacer.begin(k)             # waits for the frame's release; OperatorStop when asked
                if stop.signum is not None:
                    stage.finish()             # every frame before this one is recorded
                    raise interrupt.Interrupted(stop.signum, t=(k - 1) * dt)
                new_events = []
                try:
                    # Every vehicle from the start-of-frame states (``states`` is replaced, not changed).
                    states = [v.step(dt, states[r] if r >= 0 else None) for v, r in steppers]
                    ended = False
                    for state in states:
                        check_vehicle_state(state)
                        ended = ended or state.on_ground or state.fuel <= 0.0
                except NonFiniteError as exc:
                    stage.finish()             # a station's error in an earlier frame comes first
                    raise self._located(exc, k, recorder) from None
                if ended:
                    for i, state in enumerate(states):
                        for event in self._events_of(state):
                            new_events.append(event)
                            if event.kind == GROUND_IMPACT:
                                if self.on_ground_impact == "stop":
                                    stopped_by = stopped_by or event
                                else:
                                    flying[i] = _Wreck(names[i], state)
                                    steppers[i] = (flying[i], -1)
                    events.extend(new_events)
                if pacer is not None:
                    late = pacer.take_events()   # overruns and slips of the frames before
                    new_events.extend(late)
                    events.extend(late)
                stage.submit(k, states, [v.phase or "" for v in flying], new_events)
                if pacer is not None and pacer.on_frame is not None:
                    pacer.on_frame(k, recorder, new_events)
                if progress is not None and k % frames_per_report == 0:
                    progress(k, self.n_steps)
                if stopped_by is not None:
                    k_last = k
                    break
            stage.finish()
        except _StationFailed as failed:
            raise self._located(failed.error, failed.frame, recorder) from None
        finally:
            stage.close()
        if progress is not None:
            progress(self.n_steps, self.n_steps)
        wall = time.perf_counter() - wall0
        return RunStats(k_last + 1, k_last * self.dt, wall, events, stopped_by)

    def _located(self, exc: NonFiniteError, k: int, recorder) -> NonFiniteError:
        """``exc`` of frame ``k``, located, after the recorder has flushed every frame before it."""
        if recorder is not None:
            recorder.flush()
        return exc.locate(k, (k - 1) * self.dt if recorder is not None else None)

    def _station_stage(self, recorder, names):
        """The stations and the recorder: in the loop's thread, or a frame behind it in a worker."""
        serial = _StationStage(self._pairs, self.dt, recorder, names, self.pacer)
        if not self._pipelined(serial):
            return serial
        return _ProcessStage(serial, names)

    def _pipelined(self, serial: _StationStage) -> bool:
        """Whether the stations go to a second process (``pipeline``, and what the run allows)."""
        possible = (hasattr(os, "fork") and bool(self.stations) and serial.stepper_is_words
                    and (serial.recorder is None or serial.plan is not None))
        if self.pipeline == "process" and not possible:
            raise DualdomeInputError("pipeline: \"process\" needs POSIX fork and stations with step_words "
                                     "(DomeStation) recorded by a Recorder")
        if self.pipeline == "auto":
            cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
            return possible and (cpus or 1) >= 2
        return self.pipeline == "process"

    def _events_of(self, state: VehicleState) -> list[Event]:
        """The new events of one vehicle's state (each kind once per vehicle)."""
        out = []
        if state.on_ground and (state.name, GROUND_IMPACT) not in self._reported:
            self._reported.add((state.name, GROUND_IMPACT))
            v = state.velocity_ned
            speed = float(np.linalg.norm(v))
            gamma = math.degrees(math.atan2(-float(v[2]), math.hypot(float(v[0]), float(v[1]))))
            out.append(Event(state.t, state.name, GROUND_IMPACT,
                             f"ground impact at {speed:.0f} m/s ({speed / FOOT:.0f} ft/s), flight path "
                             f"{gamma:.0f} deg, CG {state.height_agl:.1f} m above the ground, "
                             f"lat {math.degrees(state.latitude):.5f} lon {math.degrees(state.longitude):.5f} deg; "
                             f"run {'stops' if self.on_ground_impact == 'stop' else 'continues, aircraft frozen'}"))
        if state.fuel <= 0.0 and (state.name, FUEL_STARVATION) not in self._reported:
            self._reported.add((state.name, FUEL_STARVATION))
            out.append(Event(state.t, state.name, FUEL_STARVATION,
                             f"fuel starvation: no fuel left ({state.fuel / POUND_MASS:.0f} lb), the engines "
                             f"flame out; altitude {state.altitude / FOOT:.0f} ft, Mach {state.mach:.2f}"))
        return out

    def _record(self, recorder, t: float, states: list, values: dict) -> None:
        if recorder is None:
            return
        for v, state in zip(self.vehicles, states):
            vehicle_values(v.name, state, v.phase or "", values)
        recorder.append(t, values)


class _StationFailed(Exception):
    """A station's NonFiniteError at frame ``frame`` (raised out of the station stage)."""

    def __init__(self, frame: int, error: NonFiniteError):
        super().__init__(frame, error)
        self.frame, self.error = frame, error


class _StationStage:
    """Every station's frame and the frame's row in the recorder, in the caller's thread.

    ``submit(k, states, phases, events)`` steps each station on the frame's vehicle states
    and records the frame (events first: they are written with the frame's flush). A
    station's NonFiniteError leaves as :class:`_StationFailed` (with the frame); nothing of
    that frame is recorded.
    """

    def __init__(self, pairs, dt: float, recorder, names, pacer=None):
        self.pairs, self.dt, self.recorder, self.names = pairs, dt, recorder, names
        self.pacer = pacer
        fast = recorder is not None and hasattr(recorder, "next_row")
        # The dict of values only where it is recorded by path: with no recorder nothing reads it.
        words = fast or recorder is None
        self.stepper = [s.step_words if (words and hasattr(s, "step_words")) else s.step for s, _, _ in pairs]
        self.stepper_is_words = all(hasattr(s, "step_words") and hasattr(s, "log_records") for s, _, _ in pairs)
        self.plan = RowPlan(recorder, names, [s for s, _, _ in pairs]) if fast else None
        self.values: dict = {}

    def submit(self, k: int, states, phases, events) -> None:
        dt = self.dt
        try:
            outputs = [step(states[own], states[target], dt)
                       for step, (_, own, target) in zip(self.stepper, self.pairs)]
        except NonFiniteError as exc:
            raise _StationFailed(k, exc) from None
        timing = self.pacer.end(k) if self.pacer is not None else None
        recorder = self.recorder
        if recorder is None:
            return
        for event in events:
            recorder.add_event(event)
        if self.plan is not None:
            self.plan.write(k * dt, states, phases, outputs, timing)
            return
        values = self.values
        for out in outputs:
            values.update(out)
        if timing is not None:
            for channel, value in zip(TIMING_CHANNELS, timing):
                values[channel.path] = value
        for name, state, phase in zip(self.names, states, phases):
            vehicle_values(name, state, phase, values)
        recorder.append(k * dt, values)

    def finish(self) -> None:
        """Every submitted frame is done (here at once)."""

    def close(self) -> None:
        """Nothing to stop."""


_LAG_FRAMES = 256     # frames the stations may fall behind the vehicles (5 s at 50 Hz; about 1.5 MB of slots)
_FRAME_DONE, _STOP, _FAILED = b"\x01", b"\x00", b"\x02"


class _ProcessStage:
    """:class:`_StationStage`'s stations in a forked child process, up to ``_LAG_FRAMES`` frames
    behind the vehicles; the recorder stays in the loop's process.

    The vehicles never read the stations' outputs, so the stations of frame k can run while the
    vehicles fly the next frames. (A thread cannot do it: JSBSim holds the GIL through each step,
    and every hand-over of the GIL to a worker costs the two threads an OS wake-up: measured, a
    worker thread ran no faster than the serial loop.) The loop writes each frame's vehicle
    states (their float64 words) into a ring of shared-memory slots and one byte into a pipe;
    the child, forked after :meth:`Simulator.start` (the stations initialised, the kernels
    loaded), steps the stations on those states and writes their frame and cockpit words back
    into the slot, and one byte into a second pipe; the loop records the finished frames in
    order. Every computation is the serial one on the same values (the states' words are their
    exact values): the log is bit-identical. A station's error ends the child after it has
    reported it; the loop raises it when it reaches that frame, the frames before it recorded,
    so errors surface in frame order as in the serial loop. The child ignores SIGINT and SIGTERM
    (the loop ends it), leaves with ``os._exit`` (it must not close the log it inherited), and
    ends when the loop's process does (its pipe closes).
    """

    def __init__(self, serial: _StationStage, vehicle_names):
        from ..interface.cockpit import COCKPIT
        from ..vehicle.state import VEHICLE
        from .station import FRAME

        self.serial = serial
        self.names = list(vehicle_names)
        n_v, n_s = len(self.names), len(serial.pairs)
        self.v_words, self.f_words, self.c_words = VEHICLE.words, FRAME.words, COCKPIT.words
        slot = n_v * self.v_words + n_s * (self.f_words + self.c_words)
        self.shared = mmap.mmap(-1, 8 * slot * _LAG_FRAMES)
        ring = np.frombuffer(self.shared, dtype=np.float64).reshape(_LAG_FRAMES, slot)
        self.states_in = ring[:, :n_v * self.v_words].reshape(_LAG_FRAMES, n_v, self.v_words)
        out = ring[:, n_v * self.v_words:].reshape(_LAG_FRAMES, n_s, self.f_words + self.c_words)
        self.frames_out, self.cockpits_out = out[:, :, :self.f_words], out[:, :, self.f_words:]
        self.pending: collections.deque = collections.deque()   # (k, states, phases, events) sent
        to_child_r, self.to_child = os.pipe()
        self.from_child, done_w = os.pipe()
        errors_r, errors_w = os.pipe()
        self.errors = errors_r
        self.pid = os.fork()
        if self.pid == 0:                                  # the child: never returns
            os.close(self.to_child)
            os.close(self.from_child)
            os.close(errors_r)
            self._child(to_child_r, done_w, errors_w)
        os.close(to_child_r)
        os.close(done_w)
        os.close(errors_w)
        self.blocking = True                              # os.pipe's ends start blocking
        self.alive = True

    # ------------------------------------------------------------------ the child

    def _child(self, commands: int, done: int, errors: int) -> None:
        status = 0
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            k = 0
            while True:
                got = os.read(commands, 4096)
                for byte in got:
                    if byte == _STOP[0]:
                        return
                    k += 1
                    if not self._child_frame(k, errors):
                        os.write(done, _FAILED)
                        return
                    os.write(done, _FRAME_DONE)
                if not got:                                 # the loop's process has gone
                    return
        except BaseException:                               # noqa: BLE001 -- nothing may escape a fork
            status = 1
        finally:
            os._exit(status)

    def _child_frame(self, k: int, errors: int) -> bool:
        """Step every station on frame ``k``'s states from the ring; False after reporting an error."""
        from ..vehicle.state import VehicleState

        slot = k % _LAG_FRAMES
        states = [VehicleState.from_words(self.states_in[slot, i].copy(), name) for i, name in enumerate(self.names)]
        dt = self.serial.dt
        try:
            for j, (station, own, target) in enumerate(self.serial.pairs):
                frame, cockpit = station.step_words(states[own], states[target], dt)
                self.frames_out[slot, j] = frame
                self.cockpits_out[slot, j] = cockpit
        except BaseException as exc:                        # noqa: BLE001 -- reported to the loop
            _write_all(errors, pickle.dumps(_portable(exc)))
            return False
        return True

    # ------------------------------------------------------------------ the loop's side

    def submit(self, k: int, states, phases, events) -> None:
        self._collect(block=len(self.pending) >= _LAG_FRAMES - 1)
        slot = k % _LAG_FRAMES
        for i, state in enumerate(states):
            self.states_in[slot, i] = state.words
        self.pending.append((k, states, phases, events))
        os.write(self.to_child, _FRAME_DONE)

    def _collect(self, block: bool) -> None:
        """Record the frames the child has finished (waiting for at least one if ``block``)."""
        if block != self.blocking:                        # one fcntl only when the mode changes
            os.set_blocking(self.from_child, block)
            self.blocking = block
        try:
            got = os.read(self.from_child, 4096)
        except BlockingIOError:
            return
        if not got and self.pending:
            self.alive = False
            raise RuntimeError("the stations' process ended unexpectedly")
        for byte in got:
            k, states, phases, events = self.pending.popleft()
            if byte == _FAILED[0]:
                self._raise_child_error(k)
            self._record(k, states, phases, events)

    def _record(self, k, states, phases, events) -> None:
        serial = self.serial
        if serial.recorder is None:
            return
        for event in events:
            serial.recorder.add_event(event)
        slot = k % _LAG_FRAMES
        outputs = [(self.frames_out[slot, j], self.cockpits_out[slot, j]) for j in range(len(serial.pairs))]
        serial.plan.write(k * serial.dt, states, phases, outputs)

    def _raise_child_error(self, k: int) -> None:
        with os.fdopen(self.errors, "rb", closefd=False) as f:
            kind, payload = pickle.loads(f.read())       # the child wrote it, then closed it by exiting
        self.close()
        if kind == "nonfinite":
            raise _StationFailed(k, NonFiniteError(*payload))
        raise payload

    def finish(self) -> None:
        """Wait until the child has done every frame sent, record them; raise its error, if any."""
        while self.pending:
            self._collect(block=True)

    def close(self) -> None:
        """Stop the child (after the frames already sent) and reap it."""
        if self.pid and self.alive:
            self.alive = False
            try:
                os.write(self.to_child, _STOP)
            except OSError:
                pass
            os.waitpid(self.pid, 0)
            for fd in (self.to_child, self.from_child, self.errors):
                os.close(fd)


def _portable(exc: BaseException):
    """``exc`` as something pickle carries across processes: NonFiniteError by its fields (its
    constructor is not its args), others as themselves or, failing that, a RuntimeError."""
    if isinstance(exc, NonFiniteError):
        return "nonfinite", (exc.channel, exc.t)
    try:
        pickle.loads(pickle.dumps(exc))
        return "error", exc
    except Exception:                                       # noqa: BLE001
        return "error", RuntimeError(f"{type(exc).__name__}: {exc}")


def _write_all(fd: int, data: bytes) -> None:
    while data:
        data = data[os.write(fd, data):]


class _Wreck:
    """A vehicle after its ground impact ("continue"): held where it hit, at rest, not stepped."""

    phase = "on the ground"
    reference = None

    def __init__(self, name: str, state: VehicleState):
        self.name = name
        c = state.dcm_body_from_ned
        zero = np.zeros(3)
        # At rest the specific force is -g (up): n_z = -f_z / g = C[2, 2], n_y = f_y / g = -C[1, 2].
        self._state = replace(state, velocity_ned=zero, velocity_body=zero.copy(), velocity_ecef=zero.copy(),
                              omega_body=zero.copy(), omega_dot_body=zero.copy(), mach=0.0, true_airspeed=0.0,
                              angle_of_attack=0.0, sideslip=0.0, rate_of_climb=0.0,
                              load_factor_normal=float(c[2, 2]), load_factor_lateral=float(-c[1, 2]))
        self._t = state.t

    def step(self, dt: float, other: VehicleState | None) -> VehicleState:
        self._t += dt
        return replace(self._state, t=self._t)
