"""The simulator's batch loop: every vehicle and every station, frame by frame.

A run flies two or more vehicles; each station (sphere) belongs to one of them (its *own*
vehicle, whose name it bears) and shows one other vehicle, its *target*. One frame (period
``1 / frame_rate_hz``)::

    every vehicle   state_v  = vehicle.step(dt, state of its reference at the start of the frame)
    every station   values_s = station.step(own state, target's state, dt)   (hardware
                               substeps happen inside the station, at its finer step)
    recorder        the frame's row: vehicle values + station values

The stations and the recorder run either in the loop's thread (``pipeline="serial"``) or in a
worker thread up to two frames behind the vehicles (``"thread"``, the default on two or more
cores): the vehicles never read a station's output, the station kernels release the GIL, and
each station does the same computations on the same states in the same order, so the log is
bit-identical; an error in the worker is raised by the loop in frame order (frames before it
recorded), as the serial loop would.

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
Real-time pacing is a separate concern and lives outside this loop.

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

import math
import os
import queue
import sys
import threading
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
PIPELINES = ("auto", "thread", "serial")        # Simulator(pipeline=...): where the stations run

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
    pipeline : {"auto", "thread", "serial"}
        Where the stations and the recorder run: ``"thread"`` in a worker thread a frame
        behind the vehicles (a second core; the log is bit-identical), ``"serial"`` in the
        loop's thread, ``"auto"`` (default) the worker where there are stations and two or
        more cores.
    """

    def __init__(self, vehicles: Sequence[Vehicle], stations: Sequence[Station], *,
                 frame_rate_hz: float, duration_s: float, on_ground_impact: str = "stop",
                 targets: dict[str, str] | None = None, pipeline: str = "auto"):
        if pipeline not in PIPELINES:
            raise DualdomeInputError(f"pipeline: must be one of {', '.join(PIPELINES)}, got {pipeline!r}")
        self.pipeline = pipeline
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
        """Every channel one frame records: every vehicle's, then every station's."""
        out: list[Channel] = []
        for v in self.vehicles:
            out.extend(vehicle_channels(v.name, fuel=getattr(v, "has_fuel", False)))
        for s in self.stations:
            out.extend(s.channels())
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
        self._record(recorder, 0.0, states, values)
        frames_per_report = max(1, int(round(self.frame_rate_hz)))
        self._reported: set = set()    # (vehicle, kind) already reported
        events: list[Event] = []
        stopped_by = None
        k_last = self.n_steps
        stage = self._station_stage(recorder, names)
        try:
            for k in range(1, self.n_steps + 1):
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
                stage.submit(k, states, [v.phase or "" for v in flying], new_events)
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
        serial = _StationStage(self._pairs, self.dt, recorder, names)
        if not self._pipelined():
            return serial
        return _PipelinedStage(serial)

    def _pipelined(self) -> bool:
        if self.pipeline == "auto":
            return bool(self.stations) and (os.cpu_count() or 1) >= 2
        return self.pipeline == "thread"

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

    def __init__(self, pairs, dt: float, recorder, names):
        self.pairs, self.dt, self.recorder, self.names = pairs, dt, recorder, names
        fast = recorder is not None and hasattr(recorder, "next_row")
        self.stepper = [s.step_words if (fast and hasattr(s, "step_words")) else s.step for s, _, _ in pairs]
        self.plan = RowPlan(recorder, names, [s for s, _, _ in pairs]) if fast else None
        self.values: dict = {}

    def submit(self, k: int, states, phases, events) -> None:
        dt = self.dt
        try:
            outputs = [step(states[own], states[target], dt)
                       for step, (_, own, target) in zip(self.stepper, self.pairs)]
        except NonFiniteError as exc:
            raise _StationFailed(k, exc) from None
        recorder = self.recorder
        if recorder is None:
            return
        for event in events:
            recorder.add_event(event)
        if self.plan is not None:
            self.plan.write(k * dt, states, phases, outputs)
            return
        values = self.values
        for out in outputs:
            values.update(out)
        for name, state, phase in zip(self.names, states, phases):
            vehicle_values(name, state, phase, values)
        recorder.append(k * dt, values)

    def finish(self) -> None:
        """Every submitted frame is done (here at once)."""

    def close(self) -> None:
        """Nothing to stop."""


# GIL switch interval while the worker runs, s: the worker's Python parts (a few microseconds a
# frame) wait for the loop thread to let go of the GIL, which CPython asks of it only every
# switch interval (5 ms by default: a frame's whole budget would be lost waiting).
_SWITCH_INTERVAL_S = 20e-6
_LAG_FRAMES = 2          # frames the stations may fall behind the vehicles (memory: a few states)


class _PipelinedStage:
    """:class:`_StationStage` in a worker thread, up to ``_LAG_FRAMES`` frames behind the vehicles.

    The vehicles never read the stations' outputs, so the stations of frame k can run while the
    vehicles fly frame k + 1. The station kernels release the GIL (numba ``nogil``), so the two
    threads use two cores; every computation is the serial one, on the same values, in the same
    order per station: the log is bit-identical to the serial loop's. A worker's error stops it;
    the loop raises it at its next ``submit`` or ``finish`` (the frames before it recorded), so
    errors surface in frame order as in the serial loop.
    """

    def __init__(self, serial: _StationStage):
        self.serial = serial
        self.queue: queue.SimpleQueue = queue.SimpleQueue()
        self.slots = threading.Semaphore(_LAG_FRAMES)
        self.error: BaseException | None = None
        self.switch = sys.getswitchinterval()
        sys.setswitchinterval(_SWITCH_INTERVAL_S)
        self.thread = threading.Thread(target=self._work, name="dualdome-stations", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        get, release, submit = self.queue.get, self.slots.release, self.serial.submit
        while True:
            item = get()
            if item is None:
                return
            try:
                submit(*item)
            except BaseException as exc:            # handed to the loop thread, raised there
                self.error = exc
                release()
                return
            release()

    def submit(self, k: int, states, phases, events) -> None:
        self._raise_error()
        self.slots.acquire()
        self._raise_error()
        self.queue.put((k, states, phases, events))

    def finish(self) -> None:
        """Wait until the worker has done every submitted frame; raise its error, if any."""
        if self.thread.is_alive():
            self.queue.put(None)
            self.thread.join()
        self._raise_error()

    def close(self) -> None:
        """Stop the worker (after the frames already submitted) and restore the switch interval."""
        if self.thread.is_alive():
            self.queue.put(None)
            self.thread.join()
        sys.setswitchinterval(self.switch)

    def _raise_error(self) -> None:
        if self.error is not None:
            error, self.error = self.error, None
            raise error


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
