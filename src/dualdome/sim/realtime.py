"""Real-time operation: the frame loop paced to the wall clock (``dualdome run --realtime``).

The paper's facility computes "on a CDC 6600 computer operating in real time" (Sec. 1): frame
k, which brings the simulation to t = k dt, must be done by the wall-clock instant the pilot
sees t. A :class:`Pacer` gives the simulator's loop that schedule (deadline scheduling, period
P = dt / speed; ``speed`` > 1 runs faster than real time, < 1 slower)::

    release R_k = anchor + (k - k_anchor - 1) P      frame k may start (the end of frame k - 1's period)
    deadline D_k = R_k + P                           frame k must be done (its row written)
    lateness_k  = start_k - R_k                      how late the loop began frame k (the wake-up)
    compute_k   = end_k - start_k                    vehicles + stations + the row, its flush excluded
    overrun_k   = end_k > D_k

The schedule is absolute (release times are multiples of P from one anchor, not "sleep P after
each frame"), so the loop does not drift: sleep overshoots and frame times do not add up. A frame
that ends late is an *overrun*: counted, logged as an event (``overrun``) and shown; the next
frame then starts at once (late by less than one period, it is back on the schedule after it).
The first frame of a run *primes* the loop: the first call of each compiled kernel loads it from
numba's cache (tens of ms, once), so that frame is not paced; its computing time is logged, and
the schedule starts at its end (frame 2 is released then). When the loop is more than one period behind (a long stall: a page fault storm, a debugger), it
does not run the missed frames back to back to catch up (the burst the issue forbids): the
schedule slips, re-anchored at the present frame, and the event says by how much.

The pacer also carries the operator's controls (the console's buttons, :mod:`dualdome.console`):
pause (the loop waits before the next frame; wall time paused is not counted as lateness),
resume (re-anchored: no catch-up after a pause), single step (one frame while paused) and stop
(:class:`OperatorStop`, an :class:`~dualdome.interrupt.Interrupted`: the log is closed and marked
interrupted "by the operator", as a signal would). Reset is the console's: a stop, then a new run
from the initial conditions. ``poll`` (a callable, or None) is called once per frame and about
every 5 ms while paused; it is where the console reads its commands and applies them to the pacer.

Each frame's lateness, compute time and the overruns so far go into the log as the channels
:data:`TIMING_CHANNELS` (``realtime/lateness``, ``realtime/compute``, ``realtime/overruns``) and
are summarised by :meth:`Pacer.summary` (p50 and p99 over the run, from a fixed-size histogram:
no growing list in a long run).

Waiting: ``time.sleep`` to within :data:`SPIN_S` of the release, then a short busy wait on the
clock: a sleep alone wakes 50-1000 us late on a loaded Linux box, and the spin keeps the lateness
in microseconds for a fraction of a core (SPIN_S / P: 1.5 % at 50 Hz).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import time
from typing import Callable

import numpy as np

from ..errors import DualdomeInputError, require_positive
from ..interrupt import Interrupted
from .events import Event
from .recorder import Channel

OVERRUN = "overrun"                    # event kind: a frame ended after its deadline
SLIP = "schedule_slip"                 # event kind: the schedule was re-anchored (more than a period behind)
TIMING_SOURCE = "realtime"             # the events' source and the channels' group
TIMING_CHANNELS = (
    Channel(f"{TIMING_SOURCE}/lateness", (), "s", description="how late the frame began after its release "
            "time (deadline scheduling at dt / speed)"),
    Channel(f"{TIMING_SOURCE}/compute", (), "s", description="the frame's computing time: vehicles, stations "
            "and its row (the log's flush excluded)"),
    Channel(f"{TIMING_SOURCE}/overruns", (), "1", description="frames that ended after their deadline, so far "
            "(a count)"),
)
SPIN_S = 0.0003                        # the last part of each wait is a busy wait, s
PAUSED_POLL_S = 0.005                  # poll interval while paused, s
MAX_SPEED = 1000.0                     # the fastest pacing accepted (a multiple of real time)
_HIST_BIN_S = 1e-5                     # histogram bin of lateness and compute, s (10 us)
_HIST_BINS = 20000                     # up to 0.2 s; longer values go in the last bin


REALTIME_PRIORITY = 10                 # SCHED_FIFO priority asked for the paced loop (1-99; low on purpose)


@contextlib.contextmanager
def realtime_scheduling(priority: int = REALTIME_PRIORITY):
    """Run the paced loop under the operating system's real-time scheduler where allowed, at
    ``priority`` (SCHED_FIFO's 1 to 99, dimensionless).

    Under Linux's default scheduler a process that wakes from its sleep waits for a core behind
    whatever else is runnable (milliseconds on a busy machine); ``SCHED_FIFO`` wakes it at once.
    Allowed for root or with CAP_SYS_NICE / an rtprio limit; elsewhere (or on another OS) the
    loop runs as it is. The loop is safe at that priority: it sleeps most of each period and spins
    at most :data:`SPIN_S` per frame. The former policy is restored on exit (the report that
    follows a run must not run ahead of every other process). The environment variable
    ``DUALDOME_NO_FIFO`` (any value) keeps the default scheduler. Yields the policy in force, by name.
    """
    with _frozen_heap():
        yield from _scheduler(priority)


@contextlib.contextmanager
def _frozen_heap():
    """Everything allocated before the loop moved out of the garbage collector's sight.

    A full collection walks every tracked object (numba's, JSBSim's, h5py's: a large heap), and
    one landing in a frame is a pause of milliseconds to tens of them; ``gc.freeze`` puts what
    exists now in the permanent generation, so a collection during the run walks only what the
    run allocates. Unfrozen at the end."""
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _scheduler(priority: int):
    if not hasattr(os, "sched_setscheduler"):
        yield "default (no real-time scheduling on this OS)"
        return
    if os.environ.get("DUALDOME_NO_FIFO"):          # the operator's (or a benchmark's) choice
        yield "SCHED_OTHER (DUALDOME_NO_FIFO set)"
        return
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError):
        yield "SCHED_OTHER (SCHED_FIFO not permitted)"
        return
    try:
        yield f"SCHED_FIFO priority {priority}"
    finally:
        try:
            os.sched_setscheduler(0, before[0], before[1])
        except OSError:
            pass


class OperatorStop(Interrupted):
    """The operator ended the run (the console's stop or reset): the log is closed, marked interrupted.

    ``reason``: "stop" or "reset"; ``t``: the simulated time reached, s.
    """

    def __init__(self, reason: str = "stop", t: float | None = None):
        super().__init__(0, "", t)
        self.reason = reason

    @property
    def signal_name(self) -> str:
        """Who ended the run: "operator" (the log's ``interrupted_by``)."""
        return "operator"

    @property
    def exit_status(self) -> int:
        """0: an operator's stop is not a failure."""
        return 0

    def message(self) -> str:
        """One line: "stopped by the operator (reset) at t = 12.3 s"."""
        head = "stopped by the operator" + (" (reset)" if self.reason == "reset" else "")
        return head + (f" at t = {self.t:g} s" if self.t is not None else "")


class _Histogram:
    """Quantiles of a stream of non-negative durations (s) in constant memory (10 us bins)."""

    def __init__(self):
        self.counts = np.zeros(_HIST_BINS, dtype=np.int64)
        self.n = 0
        self.max = 0.0

    def add(self, value: float) -> None:
        i = int(value / _HIST_BIN_S) if value > 0.0 else 0
        self.counts[min(i, _HIST_BINS - 1)] += 1
        self.n += 1
        if value > self.max:
            self.max = value

    def quantile(self, q: float) -> float:
        """The ``q`` quantile (0 to 1) to the upper edge of its bin, s (nan before the first value)."""
        if self.n == 0:
            return math.nan
        rank = max(1, math.ceil(q * self.n))
        i = int(np.searchsorted(np.cumsum(self.counts), rank))
        return min((i + 1) * _HIST_BIN_S, self.max)


class Pacer:
    """Paces a frame loop to the wall clock (module docstring): the simulator calls
    :meth:`begin` before each frame and :meth:`end` when its row is about to be written.

    Parameters
    ----------
    frame_dt : float
        Simulated time per frame, s.
    speed : float
        Simulated seconds per wall-clock second (1: real time), 0 < speed <= MAX_SPEED.
    poll : callable, optional
        Called with the pacer once per frame and while paused (the console's commands).
    on_frame : callable, optional
        ``on_frame(k, recorder, events)`` after frame k's row is written (the console's live view:
        the recorder, or None, and the events recorded with the frame).
    clock : callable, optional
        Monotonic clock in s (``time.perf_counter``); tests may give another.
    sleep : callable, optional
        Sleeps for a number of seconds (``time.sleep``); tests may give another.
    """

    def __init__(self, frame_dt: float, speed: float = 1.0, *, poll: Callable | None = None,
                 on_frame: Callable | None = None, clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep):
        self.frame_dt = require_positive("frame_dt", frame_dt)
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0.0 < speed <= MAX_SPEED):
            raise DualdomeInputError(f"speed: must be a number > 0 and <= {MAX_SPEED:g} (a multiple of real "
                                     f"time), got {speed!r}")
        self.speed = float(speed)
        self.period = self.frame_dt / self.speed
        self.poll = poll
        self.on_frame = on_frame
        self.clock = clock
        self.sleep = sleep
        self.paused = False
        self._steps = 0                 # single steps asked for while paused
        self._stop: str | None = None   # "stop" or "reset" once asked
        self._anchor: float | None = None
        self._k_anchor = 0
        self._start = 0.0
        self._release = 0.0
        self.frame = 0                  # the frame under way (or last done)
        self.overruns = 0
        self.slips = 0
        self.lateness = _Histogram()
        self.compute = _Histogram()
        self.words = np.zeros(3)        # the frame's (lateness s, compute s, overruns) for its row
        self._events: list[Event] = []
        self.wall_paused = 0.0          # wall time spent paused, s
        self._wall0: float | None = None

    # ------------------------------------------------------------------ operator's controls

    def pause(self) -> None:
        """Wait before the next frame until :meth:`resume` (or one frame per :meth:`step`)."""
        self.paused = True

    def resume(self) -> None:
        """Go on at the schedule of now (re-anchored: no catch-up for the time paused)."""
        self.paused = False

    def step(self) -> None:
        """While paused: let one more frame run."""
        self._steps += 1

    def stop(self, reason: str = "stop") -> None:
        """End the run before the next frame with :class:`OperatorStop` (``reason``: "stop" or "reset")."""
        self._stop = reason

    # ------------------------------------------------------------------ the loop's side

    def begin(self, k: int) -> None:
        """Wait until frame ``k`` (a frame number, dimensionless) may start (its release time, while
        not paused), then return.

        Raises :class:`OperatorStop` when the operator has asked to stop.
        """
        if self.poll is not None:
            self.poll(self)
        now = self.clock()
        if self._anchor is None:                   # the priming frame: not paced (module docstring)
            self._check_stop(k)
            self._release = self._start = now
            self.frame = k
            return
        if self.paused and self._steps == 0:
            self._wait_paused(k)
            now = self.clock()
            self._anchor, self._k_anchor = now, k   # resumed or stepped: re-anchored, no catch-up
        elif self.paused:
            self._steps -= 1
            self._anchor, self._k_anchor = now, k
        self._check_stop(k)
        release = self._anchor + (k - self._k_anchor) * self.period
        if now > release + self.period:            # more than one period behind: slip, no burst
            self.slips += 1
            self._events.append(Event((k - 1) * self.frame_dt, TIMING_SOURCE, SLIP,
                                      f"schedule slipped by {1e3 * (now - release):.1f} ms at frame {k} "
                                      f"(more than one period of {1e3 * self.period:.1f} ms behind)"))
            self._anchor, self._k_anchor = now, k
            release = now
        elif now < release:
            self._sleep_until(release)
        self._release = release
        self._start = self.clock()
        self.frame = k

    def end(self, k: int) -> np.ndarray:
        """Frame ``k`` is computed: its (lateness s, compute s, overruns so far) for the row."""
        end = self.clock()
        late = max(0.0, self._start - self._release)
        compute = end - self._start
        if self._anchor is None:                   # the priming frame: the schedule starts at its end
            self._wall0 = end
            self._anchor, self._k_anchor = end, k + 1
            w = self.words
            w[0], w[1], w[2] = 0.0, compute, 0
            return w
        if end > self._release + self.period:
            self.overruns += 1
            self._events.append(Event(k * self.frame_dt, TIMING_SOURCE, OVERRUN,
                                      f"frame {k} overran its deadline by {1e3 * (end - self._release - self.period):.2f} "
                                      f"ms (lateness {1e3 * late:.2f} ms, computing {1e3 * compute:.2f} ms)"))
        self.lateness.add(late)
        self.compute.add(compute)
        w = self.words
        w[0], w[1], w[2] = late, compute, self.overruns
        return w

    def take_events(self) -> list[Event]:
        """The overrun and slip events since the last call (the loop records them with its next frame)."""
        out, self._events = self._events, []
        return out

    def summary(self) -> dict:
        """Lateness and compute p50/p99 (ms), overruns, slips, the real-time factor achieved."""
        # n paced frames fill n periods when on schedule: wall time to the later of now and the last
        # frame's deadline (so an on-time run reads exactly ``speed``), less the time paused.
        last_deadline = self._release + self.period
        wall = (max(self.clock(), last_deadline) - self._wall0 - self.wall_paused) if self._wall0 is not None else 0.0
        simulated = self.lateness.n * self.frame_dt
        return {"lateness_p50_ms": 1e3 * self.lateness.quantile(0.5),
                "lateness_p99_ms": 1e3 * self.lateness.quantile(0.99),
                "lateness_max_ms": 1e3 * self.lateness.max,
                "compute_p50_ms": 1e3 * self.compute.quantile(0.5),
                "compute_p99_ms": 1e3 * self.compute.quantile(0.99),
                "overruns": self.overruns, "slips": self.slips, "frames": self.lateness.n,
                "real_time_factor": simulated / wall if wall > 0.0 else math.nan}

    # ------------------------------------------------------------------ waiting

    def _wait_paused(self, k: int) -> None:
        t0 = self.clock()
        while self.paused and self._steps == 0 and self._stop is None:
            self.sleep(PAUSED_POLL_S)
            if self.poll is not None:
                self.poll(self)
        if self.paused and self._steps > 0:
            self._steps -= 1
        self.wall_paused += self.clock() - t0

    def _check_stop(self, k: int) -> None:
        if self._stop is not None:
            raise OperatorStop(self._stop, (k - 1) * self.frame_dt)

    def _sleep_until(self, release: float) -> None:
        clock = self.clock
        remaining = release - clock() - SPIN_S
        if remaining > 0.0:
            self.sleep(remaining)
        while clock() < release:
            pass
