"""Input checks shared by every layer.

Every public entry point validates what a user can get wrong and raises
:class:`DualdomeInputError` (a ``ValueError``) whose message starts with the
name of the offending argument, so the CLI can print it as one line.
"""

from __future__ import annotations

import math

import numpy as np


class DualdomeInputError(ValueError):
    """Bad input from a user: the message names the argument and what is wrong."""


class NonFiniteError(RuntimeError):
    """A NaN or infinity appeared in a state during a run: the run stops at that frame.

    ``channel``: the log path (or state name) that held it; ``frame``: the frame index
    (0 = the initial frame), None until the simulator knows it; ``t``: simulated time, s;
    ``readable_to_t``: time of the last frame the log holds, s (None: no frame), set by the
    simulator. Not a :class:`DualdomeInputError`: the CLI exits 1, not 2.
    """

    def __init__(self, channel: str, t: float, frame: int | None = None,
                 readable_to_t: float | None = None):
        self.channel = channel
        self.t = float(t)
        self.frame = frame
        self.readable_to_t = readable_to_t
        super().__init__(self.message())

    def message(self) -> str:
        """The one line the CLI prints."""
        frame = "?" if self.frame is None else str(self.frame)
        if self.readable_to_t is None:
            tail = "no frame logged"
        else:
            tail = f"log readable up to t = {self.readable_to_t:g} s"
        return f"non-finite value in {self.channel} at frame {frame}, t = {self.t:g} s; {tail}"

    def locate(self, frame: int, readable_to_t: float | None) -> "NonFiniteError":
        """Fill in the ``frame`` index and ``readable_to_t``, the time of the last logged frame, s
        (None: no frame): the simulator knows them. Returns self."""
        self.frame = frame
        self.readable_to_t = readable_to_t
        self.args = (self.message(),)
        return self


class LogWriteError(RuntimeError):
    """An output of a run could not be written (a full disk, a quota, an I/O error).

    ``path``: the file being written; ``errno_``: the OS error code, kept as ``errno``
    (``errno.ENOSPC`` for a full disk; None: not an OS error); ``what``: "log", "report",
    "replay" ...; ``strerror``: the OS's words for the error; ``readable_to_t``: time of the last
    frame the log holds readable, s (None: no frame); ``note``: what else was not written.
    Not a :class:`DualdomeInputError`: the CLI exits 1. ``str()`` is the one line it prints,
    e.g. ``no space left on /mnt/runs (tmpfs), writing /mnt/runs/a/log.h5; log readable up to
    t = 12.3 s; report and replay skipped``.
    """

    def __init__(self, path, errno_: int | None, *, what: str = "log", strerror: str = "",
                 readable_to_t: float | None = None, note: str = ""):
        self.path = str(path)
        self.errno = errno_
        self.what = what
        self.strerror = strerror
        self.readable_to_t = readable_to_t
        self.note = note
        super().__init__(self.message())

    def message(self) -> str:
        """The one line the CLI prints (also ``str()``)."""
        import errno as _errno

        if self.errno == _errno.ENOSPC:
            head = f"no space left on {_device_of(self.path)}, writing the {self.what} {self.path}"
        else:
            head = f"cannot write the {self.what} {self.path}: {self.strerror or 'I/O error'}"
        parts = [head]
        if self.what == "log" or self.readable_to_t is not None:
            parts.append("no frame logged" if self.readable_to_t is None
                         else f"log readable up to t = {self.readable_to_t:g} s")
        if self.note:
            parts.append(self.note)
        return "; ".join(parts)

    def __str__(self) -> str:
        return self.message()


def _device_of(path) -> str:
    """``"MOUNT (SOURCE)"`` of the file system holding ``path`` (from /proc/mounts), or its folder."""
    import os

    folder = os.path.dirname(os.path.abspath(path))
    mount = folder
    while not os.path.ismount(mount):
        mount = os.path.dirname(mount)
    try:
        with open("/proc/mounts", encoding="utf-8", errors="replace") as f:
            rows = [line.split() for line in f]
    except OSError:
        return mount
    sources = [r[0] for r in rows if len(r) > 2 and r[1].replace("\\040", " ") == mount]
    return f"{mount} ({sources[-1]})" if sources else mount


def require_finite(name: str, value) -> np.ndarray:
    """Return ``value`` (numbers in any unit) as a float array, or raise naming ``name`` (the argument
    or field, as the message starts) if any element is NaN or infinite."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DualdomeInputError(f"{name}: must be numbers, got {_short(value)}") from None
    finite = np.isfinite(arr)
    if not np.all(finite):
        if arr.ndim == 0:
            raise DualdomeInputError(f"{name}: must be finite, got {value!r}")
        # Name the first bad element, not the whole array (a rate history has thousands).
        first = tuple(int(i) for i in np.argwhere(~finite)[0])
        index = first[0] if len(first) == 1 else list(first)
        raise DualdomeInputError(f"{name}: must be finite, element {index} is {arr[first]!r} "
                                 f"({int(np.count_nonzero(~finite))} of {arr.size} non-finite)")
    return arr


def _short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages that must stay one line."""
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def require_number(name: str, value) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise DualdomeInputError(f"{name}: must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise DualdomeInputError(f"{name}: must be finite, got {value!r}")
    return x


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``value`` (any unit) as a float; raise naming ``name`` unless it is finite and > 0
    (>= 0 with ``allow_zero``)."""
    x = require_number(name, value)
    if x < 0.0 or (x == 0.0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise DualdomeInputError(f"{name}: must be {bound}, got {x!r}")
    return x


def require_in_range(name: str, value: float, lo: float, hi: float, *,
                     lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """Return ``value`` as a float; raise naming ``name`` unless it lies in [``lo``, ``hi``] (the same
    unit as ``value``, any unit), an end open with ``lo_open``/``hi_open``. ``unit`` is the unit's
    text in the message (e.g. ``" deg"``)."""
    x = require_number(name, value)
    below = x <= lo if lo_open else x < lo
    above = x >= hi if hi_open else x > hi
    if below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        raise DualdomeInputError(f"{name}: must be in {left}{lo:g}, {hi:g}{right}{unit}, got {x:g}{unit}")
    return x


def require_rotation(name: str, matrix, tol: float = 1e-6) -> np.ndarray:
    """Return ``matrix`` (a DCM) as a 3x3 float array; raise naming ``name`` unless it is a proper rotation.

    A proper rotation has ``||C^T C - I||`` (Frobenius norm) at most ``tol`` (dimensionless) and
    ``det C = +1``.
    """
    c = require_finite(name, matrix)
    if c.shape != (3, 3):
        raise DualdomeInputError(f"{name}: must be a 3x3 matrix, got shape {c.shape}")
    err = float(np.linalg.norm(c.T @ c - np.eye(3)))
    if err > tol:
        raise DualdomeInputError(f"{name}: not orthonormal (||C^T C - I|| = {err:.3g} > {tol:g})")
    if np.linalg.det(c) < 0.0:
        raise DualdomeInputError(f"{name}: det = -1, a reflection, not a rotation")
    return c
