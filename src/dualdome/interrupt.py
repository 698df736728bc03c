"""Ctrl-C (SIGINT) and SIGTERM: every one ends ``dualdome run`` promptly and cleanly.

Standard library only, so that ``python -m dualdome`` installs the handlers before any
heavy import (numpy, numba, h5py, JSBSim): start-up is covered too.

* :func:`install` sets one handler for SIGINT and SIGTERM that records the first signal in
  :data:`REQUEST` (``REQUEST.signum``); a signal the parent process set to be ignored
  (``nohup``, ``cmd &`` in a script) stays ignored.
* Outside a :func:`deferred` region the handler also raises :class:`Interrupted` (a
  ``KeyboardInterrupt``: ``except Exception`` in library code lets it through), once: a
  second signal during the clean-up does not interrupt the clean-up.
* Inside a :func:`deferred` region (the frame loop and the recorder's close) the handler only
  records; :class:`~dualdome.sim.simulator.Simulator` reads ``REQUEST.signum`` once per frame
  and ends the run there, so the log is flushed and closed between two frames.
* An exception raised inside a weakref callback, ``__del__`` or finalizer is swallowed by
  Python ("Exception ignored in ..."), so a signal landing there was lost (the issue's
  traceback from ``weakref.py``, then a run that completed with exit status 0). The
  ``sys.unraisablehook`` installed here drops that report (no traceback) and re-delivers the
  signal a few milliseconds later, from a helper thread, when the main thread has left the
  callback; :func:`checkpoint` (called between the start-up stages) raises for a recorded
  signal whatever swallowed it.

The exit status of an interrupted command is 128 + the signal number: 130 (SIGINT) or 143
(SIGTERM), what a shell reports for a process the signal killed.
"""

from __future__ import annotations

import _thread
import contextlib
import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
REDELIVER_S = 0.005      # delay of a re-delivered signal: the swallowing callback has returned by then


class Interrupted(KeyboardInterrupt):
    """A run ended by SIGINT or SIGTERM.

    ``signum``: the signal number (a code: ``signal.SIGINT``, ``signal.SIGTERM``); ``when``:
    where it landed ("during start-up", "" for the frame loop); ``t``: simulated time the run
    had reached, s (None: no frame); ``readable_to_t``: time of the last frame in the log, s
    (None: not known or no log); ``note``: what was not written. ``str()`` is the one line the
    CLI prints.
    """

    def __init__(self, signum: int, when: str = "", t: float | None = None):
        super().__init__(signum)
        self.signum = int(signum)
        self.when = when
        self.t = t
        self.readable_to_t: float | None = None
        self.note = ""

    @property
    def signal_name(self) -> str:
        """The signal's name ("SIGINT", "SIGTERM"), or "signal N" for a number Python does not name."""
        try:
            return signal.Signals(self.signum).name
        except ValueError:
            return f"signal {self.signum}"

    @property
    def exit_status(self) -> int:
        """128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum

    def message(self) -> str:
        """The one line the CLI prints (also ``str()``)."""
        head = f"interrupted by {self.signal_name}"
        if self.when:
            head += f" {self.when}"
        if self.t is not None:
            head += f" at t = {self.t:g} s"
        parts = [head]
        if self.readable_to_t is not None:
            parts.append(f"log readable up to t = {self.readable_to_t:g} s")
        if self.note:
            parts.append(self.note)
        return "; ".join(parts)

    def __str__(self) -> str:
        return self.message()


class _Request:
    """The stop request: the first signal received (None: none) and the handler's mode."""

    def __init__(self):
        self.signum: int | None = None
        self.defer = 0           # depth of deferred() regions: > 0, the handler only records
        self.raised = False      # Interrupted raised and not (known to be) swallowed


REQUEST = _Request()
_installed = False
_default_unraisablehook = sys.unraisablehook


def _handler(signum, frame) -> None:
    if REQUEST.signum is None:
        REQUEST.signum = signum
    if REQUEST.defer or REQUEST.raised:
        return
    REQUEST.raised = True
    raise Interrupted(REQUEST.signum)


def _unraisablehook(unraisable) -> None:
    if isinstance(unraisable.exc_value, Interrupted):
        # Swallowed inside a callback: no traceback; deliver the signal again once the
        # main thread is back in ordinary code.
        REQUEST.raised = False
        timer = threading.Timer(REDELIVER_S, _redeliver)
        timer.daemon = True
        timer.start()
        return
    _default_unraisablehook(unraisable)


def _redeliver() -> None:
    if REQUEST.signum is not None and not REQUEST.raised:
        _thread.interrupt_main(REQUEST.signum)


def install():
    """Install the handlers (main thread only) and clear :data:`REQUEST`.

    Returns a function that restores the previous handlers, or None when nothing was
    installed (not the main thread, or already installed).
    """
    global _installed
    if _installed or threading.current_thread() is not threading.main_thread():
        return None
    REQUEST.__init__()
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    previous_hook = sys.unraisablehook
    for s in SIGNALS:
        # An ignored signal stays ignored (nohup, a background job of a non-interactive shell).
        if previous[s] is not signal.SIG_IGN:
            signal.signal(s, _handler)
    sys.unraisablehook = _unraisablehook
    _installed = True

    def restore() -> None:
        global _installed
        for s, h in previous.items():
            signal.signal(s, h)
        sys.unraisablehook = previous_hook
        _installed = False

    return restore


def checkpoint(when: str = "") -> None:
    """Raise :class:`Interrupted` if a signal was recorded (and no deferred region is open), with
    ``when`` saying where ("during start-up", "" for the frame loop).

    Catches a signal whose exception something swallowed; a no-op (one attribute read)
    otherwise.
    """
    if REQUEST.signum is not None and not REQUEST.defer:
        REQUEST.raised = True
        raise Interrupted(REQUEST.signum, when)


def consequence(exc: BaseException) -> "Interrupted | None":
    """The :class:`Interrupted` that ``exc`` stands for, or None.

    The handler raises :class:`Interrupted` wherever the main thread is; inside a library's own
    machinery (numpy's C import, numba's compiler and cache) the library may catch it and raise
    an error of its own (an ``ImportError``, a ``RuntimeError``). Once the handler has raised,
    such an error is the signal's consequence, not a fault: the caller ends the command as
    interrupted. ``exc``: the exception caught; None when no signal was raised into the code.
    """
    if isinstance(exc, Interrupted):
        return exc
    if REQUEST.raised and REQUEST.signum is not None:
        return Interrupted(REQUEST.signum)
    return None


@contextlib.contextmanager
def deferred():
    """A region in which a signal is only recorded (read ``REQUEST.signum`` to act on it)."""
    REQUEST.defer += 1
    try:
        yield REQUEST
    finally:
        REQUEST.defer -= 1


@contextlib.contextmanager
def resumed():
    """Inside a :func:`deferred` region, a region in which the handler raises again."""
    depth, REQUEST.defer = REQUEST.defer, 0
    try:
        yield REQUEST
    finally:
        REQUEST.defer = depth


def hold() -> None:
    """From now on signals are only recorded: the command is ending (its status is decided)."""
    REQUEST.defer += 1
