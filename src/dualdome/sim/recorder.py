"""The run log: every channel of a run in one HDF5 file, written in chunks as the run goes.

Layout of a log::

    /                       attrs: format, package_version, scenario_toml, title,
                                   frame_rate_hz, created_utc, ...
    /time                   (N,) simulation time, s
    /<group>/<channel>      (N, *shape) one dataset per channel, resizable and chunked;
                            attrs: unit, frame, description, components, limit (optional)
    /status                 (1,) int8: 0 while running, 1 when the run finished cleanly,
                            2 when it failed (stopped on a non-finite value); a failed
                            log has the root attrs run_status = "failed" and failure
                            (the one-line reason), and is readable up to its last frame;
                            3 when SIGINT or SIGTERM ended it: root attrs run_status =
                            "interrupted", interrupted_by ("SIGINT") and interruption
                            (the one-line reason); every frame before the signal is in it
    /events                 (M,) compound (t, source, kind, message): the run's events
                            (:mod:`dualdome.sim.events`), written with the frames of each flush

Frames are appended to an in-memory buffer (no file access in the hot loop) and
written out, then flushed to disk, whenever the buffer holds ``flush_interval_s`` of
simulated time. The file is written in HDF5's single-writer/multiple-reader (SWMR)
mode, whose ordered metadata writes keep the file readable whenever the writer is
killed; a run killed midway (even by SIGKILL) leaves every channel readable up to its
last flush. A write that fails (a full disk) stops the recorder at once: it makes no
more writes, closes the file as it was at the last good flush (status stays 0,
incomplete) and raises :class:`~dualdome.errors.LogWriteError`. Open such a log with :func:`open_log` (or ``h5py.File(path, "r",
swmr=True)``, or clear its flag with ``h5clear -s``): plain HDF5 readers refuse a file
that was still marked open for writing.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import DualdomeInputError, LogWriteError, require_positive
from ..interrupt import Interrupted
from .events import EVENT_DTYPE, EVENTS_DATASET, Event, to_records

LOG_FORMAT = "dualdome-run-log/1"
FLUSHES_PER_CHUNK = 10          # flushes held by one HDF5 chunk of every channel
_RESERVED = ("time", "status", EVENTS_DATASET)      # root datasets that are not channels
STATUS_RUNNING, STATUS_COMPLETE, STATUS_FAILED, STATUS_INTERRUPTED = 0, 1, 2, 3


@dataclass(frozen=True)
class Channel:
    """One recorded signal.

    Attributes
    ----------
    path : str
        HDF5 path inside the log, ``"<group>/<name>"`` (e.g. ``"A/vehicle/omega_body"``).
    shape : tuple of int
        Shape of one sample (``()`` for a scalar).
    unit : str
        SI unit of the samples (``"rad/s"``, ``"m"``, ``"1"`` for dimensionless).
    frame : str
        Reference frame / axes of a vector (``"body"``, ``"NED"``, ``"transparency"``), or "".
    description : str
        One line for the engineer who reads the log.
    components : tuple of str
        Names of the components of a vector sample (``("p", "q", "r")``).
    limit : float, tuple of float, or None
        Magnitude limit the report compares the channel's peak with (same unit); a tuple
        gives one limit per component.
    limit_source : str
        Where the limit comes from (``"paper Table 1"``, ``"servo data file"``).
    dtype : str
        ``"f8"`` (default), ``"i4"`` or ``"i1"``.
    extra : dict
        More attributes of the dataset (strings, numbers or lists of them).
    """

    path: str
    shape: tuple = ()
    unit: str = "1"
    frame: str = ""
    description: str = ""
    components: tuple = ()
    limit: float | tuple | None = None
    limit_source: str = ""
    dtype: str = "f8"
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        if not self.path or self.path.startswith("/") or self.path in _RESERVED:
            raise DualdomeInputError(f"channel.path: invalid channel path {self.path!r}")
        if self.components and len(self.components) != (self.shape[-1] if self.shape else 1):
            raise DualdomeInputError(f"channel.components: {self.path} has {len(self.components)} "
                                     f"component names for shape {self.shape}")


@dataclass
class _Buffer:
    channel: Channel
    data: np.ndarray
    dataset: h5py.Dataset = field(repr=False)


class Recorder:
    """Buffered, chunked HDF5 writer of a run log.

    Parameters
    ----------
    path : str or Path
        The log file to create (an existing file is replaced; the caller decides about that).
    channels : sequence of Channel
        Every channel the run will append; fixed at creation (SWMR needs all datasets first).
    frame_dt : float
        Frame period, s: sets how many frames one flush holds.
    flush_interval_s : float
        Simulated time between flushes, s (at most 1 s keeps the issue's promise).
    attrs : dict
        Extra root attributes (the scenario TOML, its title ...); strings and numbers only.

    Use as a context manager, or call :meth:`close`; ``append`` one frame at a time.
    """

    def __init__(self, path, channels, *, frame_dt: float, flush_interval_s: float = 1.0,
                 attrs: dict | None = None):
        frame_dt = require_positive("frame_dt", frame_dt)
        flush_interval_s = require_positive("flush_interval_s", flush_interval_s)
        self.path = Path(path)
        self.channels = list(channels)
        names = [c.path for c in self.channels]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise DualdomeInputError(f"channels: duplicate channel paths {dup}")
        # Frames per flush: never more than flush_interval_s of simulated time in memory.
        self.rows_per_flush = max(1, int(math.floor(flush_interval_s / frame_dt + 1e-9)))
        self.n_written = 0
        self.last_t: float | None = None     # time of the last frame flushed, s (None: none)
        self._n_buffered = 0
        self._error: LogWriteError | None = None   # set by a failed write: no more writes
        self._error_raised = False
        self._closed = True
        # No chunk cache: every flush writes whole chunks straight to the file. HDF5's default
        # cache kept each written chunk, so memory and the time of each flush (which walks the
        # cache) grew with the run: 0.6 ms a flush at the start, 29 ms after 1,500 s.
        try:
            self._file = h5py.File(self.path, "w", libver="latest", rdcc_nbytes=0, rdcc_nslots=1)
        except OSError as exc:
            raise LogWriteError(self.path, _errno_of(exc), strerror=_strerror_of(exc)) from None
        self._closed = False
        try:
            self._write_root_attrs(attrs or {}, frame_dt, flush_interval_s)
            self._time = np.empty(self.rows_per_flush)
            self._time_ds = self._make_dataset("time", (), "f8")
            self._time_ds.attrs.update(unit="s", frame="", description="simulation time")
            self._status = self._file.create_dataset("status", data=np.zeros(1, dtype="i1"))
            self._events_ds = self._file.create_dataset(EVENTS_DATASET, shape=(0,), maxshape=(None,),
                                                        chunks=(16,), dtype=EVENT_DTYPE)
            self._events: list[Event] = []       # not yet written
            self.n_events = 0
            self._buffers = {c.path: self._make_buffer(c) for c in self.channels}
            self._slots = [(path, buf.data) for path, buf in self._buffers.items()]
            self._file.swmr_mode = True
        except _H5_WRITE_ERRORS as exc:
            self._fail(exc)
            self._error_raised = True
            self.close()
            raise self._error from None

    # ------------------------------------------------------------------ setup

    def _write_root_attrs(self, attrs: dict, frame_dt: float, flush_interval_s: float) -> None:
        root = self._file.attrs
        root["format"] = LOG_FORMAT
        root["package_version"] = __version__
        root["created_utc"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        root["frame_dt_s"] = frame_dt
        root["flush_interval_s"] = flush_interval_s
        for key, value in attrs.items():
            root[key] = value

    def _make_dataset(self, path: str, shape: tuple, dtype: str) -> h5py.Dataset:
        # A chunk holds FLUSHES_PER_CHUNK flushes: the last chunk is rewritten as it fills (SWMR
        # allows it), and HDF5's index of chunks, which readers and the writer keep in memory,
        # is that many times smaller. Measured on 130 channels over 3,600 s: flushes 3.6 ms
        # instead of 4.4, memory +1 MB instead of +5, reading the log back 7 times faster.
        return self._file.create_dataset(path, shape=(0, *shape), maxshape=(None, *shape),
                                         chunks=(self.rows_per_flush * FLUSHES_PER_CHUNK, *shape), dtype=dtype)

    def _make_buffer(self, channel: Channel) -> _Buffer:
        ds = self._make_dataset(channel.path, tuple(channel.shape), channel.dtype)
        ds.attrs["unit"] = channel.unit
        ds.attrs["frame"] = channel.frame
        ds.attrs["description"] = channel.description
        ds.attrs["components"] = ",".join(channel.components)
        if channel.limit is not None:
            ds.attrs["limit"] = np.asarray(channel.limit, dtype=float)
            ds.attrs["limit_source"] = channel.limit_source
        for key, value in channel.extra.items():
            ds.attrs[key] = value
        data = np.zeros((self.rows_per_flush, *channel.shape), dtype=channel.dtype)
        return _Buffer(channel, data, ds)

    # ------------------------------------------------------------------ hot path

    def append(self, t: float, values: dict) -> None:
        """Buffer one frame: time ``t`` (s) and a value for every channel path.

        A channel missing from ``values`` is an error (a silent zero would lie in the log).
        """
        row = self._n_buffered
        self._time[row] = t
        try:
            for path, data in self._slots:
                data[row] = values[path]
        except KeyError as exc:
            raise DualdomeInputError(f"values: no value for channel {exc.args[0]!r} at t = {t:g} s") \
                from None
        self._n_buffered = row + 1
        if self._n_buffered == self.rows_per_flush:
            self.flush()

    def add_event(self, event: Event) -> None:
        """Keep ``event`` for the next flush (it is written with the frames buffered with it)."""
        self._events.append(event)

    def flush(self) -> None:
        """Write the buffered frames (and events) to the file and flush it to disk.

        A write that fails (OSError from HDF5: a full disk ...) raises
        :class:`~dualdome.errors.LogWriteError`; the recorder makes no more writes.
        """
        if self._error is not None:
            self._raise_error()
        n = self._n_buffered
        if n == 0:
            if self._events:
                try:
                    self._write_events()
                    self._file.flush()
                except _H5_WRITE_ERRORS as exc:
                    self._fail(exc)
                    self._raise_error()
            return
        start, end = self.n_written, self.n_written + n
        # Data first, time last: a reader that trusts len(time) never sees a missing sample.
        # The low-level calls skip h5py's per-call selection machinery (this runs for every
        # channel once per flush); one H5Fflush at the end makes it all durable for readers.
        try:
            for buf in self._buffers.values():
                _append_rows(buf.dataset, buf.data[:n], start)
            if self._events:
                self._write_events()
            _append_rows(self._time_ds, self._time[:n], start)
            self._file.flush()
        except _H5_WRITE_ERRORS as exc:
            self._fail(exc)
            self._raise_error()
        self.n_written = end
        self.last_t = float(self._time[n - 1])
        self._n_buffered = 0

    def _write_events(self) -> None:
        rows = to_records(self._events)
        start = self.n_events
        self._events_ds.resize((start + len(rows),))
        self._events_ds[start:] = rows
        self.n_events = start + len(rows)
        self._events = []

    @property
    def error(self) -> LogWriteError | None:
        """The write error that stopped the recorder, or None."""
        return self._error

    def _fail(self, exc: Exception) -> None:
        """Remember a failed write; shrink every dataset back to the last good flush.

        The extents set by the failed flush live in HDF5's metadata cache; the close that
        follows writes them out, so they are put back first (``time`` would otherwise
        claim frames whose samples never reached the disk).
        """
        self._error = LogWriteError(self.path, _errno_of(exc), strerror=_strerror_of(exc),
                                    readable_to_t=self.last_t)
        shrink = [(b.dataset, self.n_written) for b in getattr(self, "_buffers", {}).values()]
        if hasattr(self, "_time_ds"):
            shrink.append((self._time_ds, self.n_written))
        if hasattr(self, "_events_ds"):
            shrink.append((self._events_ds, self.n_events))
        for ds, rows in shrink:
            try:
                ds.id.set_extent((rows, *ds.shape[1:]))
            except Exception:                   # noqa: BLE001 -- best effort; the file is failing
                pass

    def _raise_error(self):
        self._error_raised = True
        raise self._error from None

    # ------------------------------------------------------------------ end

    def close(self, *, complete: bool = True, failure: str | None = None,
              interrupted: Interrupted | None = None) -> None:
        """Flush what is left, mark the log complete (unless ``complete=False``), close.

        ``failure`` (a one-line reason) marks the log failed instead: status 2, and the
        root attributes ``run_status = "failed"`` and ``failure``, written after the SWMR
        session is closed (SWMR forbids new attributes). ``interrupted`` (the signal's
        exception) marks it interrupted: status 3, ``run_status = "interrupted"``,
        ``interrupted_by`` (the signal's name) and ``interruption`` (the one-line reason).

        After a failed write nothing more is written: the file is closed as it was at the
        last good flush (status 0), and the :class:`~dualdome.errors.LogWriteError` is
        raised here unless it was raised already.
        """
        if self._closed:
            return
        if self._error is None:
            try:
                self.flush()
                if failure is not None:
                    self._status[0] = STATUS_FAILED
                elif interrupted is not None:
                    self._status[0] = STATUS_INTERRUPTED
                elif complete:
                    self._status[0] = STATUS_COMPLETE
            except LogWriteError:
                pass
            except _H5_WRITE_ERRORS as exc:     # the status write itself
                self._fail(exc)
        if self._error is not None:
            self._close_failed()
            if not self._error_raised:
                self._raise_error()
            return
        self._file.close()
        self._closed = True
        attrs = {}
        if failure is not None:
            attrs = {"run_status": "failed", "failure": str(failure)}
        elif interrupted is not None:
            attrs = {"run_status": "interrupted", "interrupted_by": interrupted.signal_name,
                     "interruption": str(interrupted)}
        if attrs:
            try:
                with h5py.File(self.path, "r+") as f:
                    f.attrs.update(attrs)
            except OSError:
                pass        # the status is written; only the reason's text is missing

    def _close_failed(self) -> None:
        """Close the file of a recorder whose write failed, without a crash.

        HDF5 writes its dirty metadata on close (the extents were put back to the last good
        flush, so what it writes matches what the file holds). That close may fail too (HDF5
        2.0 on a full tmpfs: "slist already enabled?" after a failed SWMR start); a second
        call then releases the file. A file left open instead is closed by h5py when the
        interpreter exits, and that crashed the process (SIGSEGV, exit status 139): measured
        on a 20 kB-3 MB tmpfs, a failed file closed here once or twice never did.
        """
        self._closed = True
        for _ in range(2):
            try:
                self._file.close()
                return
            except Exception:                   # noqa: BLE001 -- the disk is failing; try once more
                pass

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        from ..errors import NonFiniteError

        if isinstance(exc, NonFiniteError):
            self.close(complete=False, failure=str(exc))
        elif isinstance(exc, Interrupted):
            self.close(complete=False, interrupted=exc)
        else:
            self.close(complete=exc_type is None)
        return False


# What h5py raises when HDF5 cannot write: OSError mostly, RuntimeError from some calls
# (start_swmr_write, a metadata-cache flush) with the OS error in the message.
_H5_WRITE_ERRORS = (OSError, RuntimeError)


def _errno_of(exc: Exception) -> int | None:
    """The OS error number of an h5py OSError (h5py often leaves ``errno`` unset and puts
    HDF5's ``errno = 28`` in the message)."""
    import re

    if getattr(exc, "errno", None):
        return exc.errno
    m = re.search(r"errno = (\d+)", str(exc))
    return int(m.group(1)) if m else None


def _strerror_of(exc: Exception) -> str:
    if getattr(exc, "strerror", None):
        return exc.strerror
    code = _errno_of(exc)
    return os.strerror(code) if code else " ".join(str(exc).split())[:200]


def _append_rows(ds: h5py.Dataset, rows: np.ndarray, start: int) -> None:
    """Grow ``ds`` along its first axis and write ``rows`` at ``start`` (low-level h5py)."""
    rows = np.ascontiguousarray(rows)
    n = rows.shape[0]
    shape = (start + n, *rows.shape[1:])
    ds.id.set_extent(shape)
    file_space = ds.id.get_space()
    file_space.select_hyperslab((start,) + (0,) * (rows.ndim - 1), rows.shape)
    mem_space = h5py.h5s.create_simple(rows.shape)
    ds.id.write(mem_space, file_space, rows)


# ---------------------------------------------------------------------- reading


def open_log(path) -> h5py.File:
    """Open the run log at ``path`` read-only, including one left by a killed run (SWMR flag still set)."""
    path = Path(path)
    if not path.is_file():
        raise DualdomeInputError(f"log: no such file {path}")
    if not h5py.is_hdf5(path):
        raise DualdomeInputError(f"log: {path} is not a dualdome run log (not an HDF5 file)")
    # No chunk cache, as in the writer: a reader that walks an hour-long log block by block
    # (export) otherwise keeps every chunk it has read (380 MB for a 3,600 s log).
    nocache = {"rdcc_nbytes": 0, "rdcc_nslots": 1}
    try:
        log = h5py.File(path, "r", **nocache)
    except OSError as exc:
        if "truncated file" in str(exc):
            # Cut short (a copy that stopped, a full disk): HDF5's SWMR reader would retry the
            # missing metadata for minutes. Fail at once instead.
            raise DualdomeInputError(f"log: {path} is truncated ({path.stat().st_size} bytes, the file says "
                                     "it is longer); it cannot be read") from None
        # A writer killed before close leaves the "open for write" flag; SWMR readers
        # are allowed through, and see everything up to the last flush.
        try:
            log = h5py.File(path, "r", swmr=True, **nocache)
        except OSError as exc:
            raise DualdomeInputError(f"log: cannot open {path}: {exc}") from None
    if not (isinstance(log.get("time"), h5py.Dataset) and isinstance(log.get("status"), h5py.Dataset)):
        log.close()
        raise DualdomeInputError(f"log: {path} is an HDF5 file but not a dualdome run log "
                                 "(no time and status datasets)")
    return log


def read_blocks(ds, n: int, rows: int):
    """``(start, rows start:start+rows of ds)`` for the dataset ``ds``, blocks of ``rows`` rows
    (a count) up to row ``n`` (an index, exclusive): how a long log is read without holding a
    whole channel in memory (the report, the replay)."""
    for start in range(0, n, rows):
        yield start, np.asarray(ds[start:min(n, start + rows)])


def channel_paths(log: h5py.File) -> list[str]:
    """Paths of every recorded channel in ``log`` (not ``time``, ``status`` or ``events``), sorted."""
    found: list[str] = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and name not in _RESERVED:
            found.append(name)

    log.visititems(visit)
    return sorted(found)


def n_frames(log: h5py.File) -> int:
    """Number of complete frames in ``log`` (time is written last at each flush)."""
    return int(log["time"].shape[0])


def is_complete(log: h5py.File) -> bool:
    """Whether the run that wrote ``log`` finished and closed it."""
    return bool(log["status"][0] == STATUS_COMPLETE)


def interruption(log: h5py.File) -> str | None:
    """Why the interrupted run of the open ``log`` stopped ("interrupted by SIGINT at t = ..."), or None."""
    if log["status"][0] != STATUS_INTERRUPTED:
        return None
    return str(log.attrs.get("interruption", "interrupted (no reason recorded)"))


def failure(log: h5py.File) -> str | None:
    """The reason the failed run of the open ``log`` stopped (one line), or None if it did not fail."""
    if log["status"][0] != STATUS_FAILED:
        return None
    return str(log.attrs.get("failure", "run failed (no reason recorded)"))
