"""The run log: every channel of a run in one HDF5 file, written in chunks as the run goes.

Layout of a log (format ``dualdome-run-log/2``)::

    /                       attrs: format, package_version, scenario_toml, title,
                                   frame_rate_hz, created_utc, ...
    /time                   (N,) simulation time, s; its length N is the log's frame count
                            (written last at every flush: a frame counts once all of it is in)
    /_record/f8             (>= N, W) float64: the frames of every float64 channel, each
                            channel in consecutive columns, in channel order; one HDF5 chunk
                            holds one flush. Rows from N on are not frames (the dataset is
                            grown ahead of the writes, whole flushes at a time)
    /_record/i1, /_record/S the same for the int8 channels and for the text channels (fixed-
                            length bytes as long as the longest text channel); one dataset
                            per kind of value (``i4`` ... when a channel has that dtype)
    /_record/channels       (C,) compound, channel order: path, kind, start, stop (the
                            channel's columns start:stop of its kind's dataset), shape, dtype
    /<group>/<channel>      one HDF5 group per channel, no data: attrs unit, frame,
                            description, components, limit and limit_source (optional), and
                            the channel's extra attributes
    /status                 (1,) int8: 0 while running, 1 when the run finished cleanly,
                            2 when it failed (stopped on a non-finite value); a failed
                            log has the root attrs run_status = "failed" and failure
                            (the one-line reason), and is readable up to its last frame;
                            3 when SIGINT or SIGTERM ended it: root attrs run_status =
                            "interrupted", interrupted_by ("SIGINT") and interruption
                            (the one-line reason); every frame before the signal is in it
    /events                 (M,) compound (t, source, kind, message): the run's events
                            (:mod:`dualdome.sim.events`), written with the frames of each flush

A frame is one row of each kind's buffer: the loop either fills the row in place
(:meth:`Recorder.next_row`, :meth:`Recorder.columns`, then :meth:`Recorder.commit`) or
gives a dict of values by channel path (:meth:`Recorder.append`). Nothing touches the file
in the hot loop; whenever the buffers hold ``flush_interval_s`` of simulated time, each
kind's rows go out in one write, then ``time``, each followed by a flush to disk. The file
is written in HDF5's single-writer/multiple-reader (SWMR) mode, whose ordered metadata
writes keep the file readable whenever the writer is killed; a run killed midway (even by
SIGKILL) leaves every channel readable up to its last flush. A write that fails (a full
disk) stops the recorder at once: it makes no more writes, closes the file as it was at the
last good flush (status stays 0, incomplete) and raises
:class:`~dualdome.errors.LogWriteError`.

Read a log with :func:`open_log`: ``log[channel_path]`` is an array-like of shape
``(N, *shape)`` (slicing gives numpy arrays; ``attrs`` the channel's unit, frame ...), as
each channel's own dataset was in format ``dualdome-run-log/1``, which :func:`open_log`
still reads (as the plain h5py file). It also opens a log left by a killed run, whose SWMR
flag is still set (plain HDF5 readers refuse it: ``h5py.File(path, "r", swmr=True)`` or
``h5clear -s`` get past it).
"""

from __future__ import annotations

import collections
import datetime as _dt
import math
import operator
import os
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import DualdomeInputError, LogWriteError, require_positive
from ..interrupt import Interrupted
from .events import EVENT_DTYPE, EVENTS_DATASET, Event, to_records

LOG_FORMAT = "dualdome-run-log/2"
LOG_FORMAT_1 = "dualdome-run-log/1"     # one dataset per channel: still read by open_log
RECORD_GROUP = "_record"                # the wide datasets and the channels' table
RESERVED_FLUSHES = 64           # the record datasets are grown this many flushes ahead of the writes
_RESERVED = ("time", "status", EVENTS_DATASET, RECORD_GROUP)    # root names that are not channels
_FIXED_KINDS = ("f8", "i1", "S")        # next_row's first three rows, always (empty when unused)
STATUS_RUNNING, STATUS_COMPLETE, STATUS_FAILED, STATUS_INTERRUPTED = 0, 1, 2, 3
# A reader holds a kind's whole record in memory when it is at most this large (one read,
# then numpy slices: reading a channel costs a copy); a larger one READ_BLOCK_BYTES of whole
# rows at a time, so a reader's memory stays flat in the log's length.
READ_WHOLE_BYTES = 32 * 2**20
READ_BLOCK_BYTES = 8 * 2**20


@dataclass(frozen=True)
class Channel:
    """One recorded signal.

    Attributes
    ----------
    path : str
        Path inside the log, ``"<group>/<name>"`` (e.g. ``"A/vehicle/omega_body"``).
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
        ``"f8"`` (default), ``"i1"``, ``"i4"``, ``"i8"`` or fixed-length text ``"S<bytes>"``.
    extra : dict
        More attributes of the channel (strings, numbers or lists of them).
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
        if (not self.path or self.path.startswith("/") or self.path.endswith("/") or "//" in self.path
                or self.path.split("/")[0] in _RESERVED):
            raise DualdomeInputError(f"channel.path: invalid channel path {self.path!r}")
        if self.components and len(self.components) != (self.shape[-1] if self.shape else 1):
            raise DualdomeInputError(f"channel.components: {self.path} has {len(self.components)} "
                                     f"component names for shape {self.shape}")


@dataclass(frozen=True)
class _Place:
    """Where a channel lives: columns ``start:stop`` of the ``kind`` record (``shape``: one
    sample's shape, ``dtype``: the channel's own dtype)."""

    kind: str
    start: int
    stop: int
    shape: tuple
    dtype: np.dtype


def _kind_of(dtype: np.dtype) -> str:
    return "S" if dtype.kind == "S" else dtype.str.lstrip("<>|=")


def _layout(channels) -> tuple[dict[str, _Place], dict[str, np.dtype]]:
    """Each channel's place (channel order) and each kind's record dtype (text: the longest)."""
    dtypes: dict[str, np.dtype] = {}
    for c in channels:
        try:
            dt = np.dtype(c.dtype)
        except TypeError:
            dt = None
        if dt is None or dt.kind not in "biufS" or dt.itemsize == 0:
            raise DualdomeInputError(f"channel.dtype: {c.path} has dtype {c.dtype!r}; expected a number "
                                     "type (f8, i1, i4, ...) or fixed-length text (S48)")
        kind = _kind_of(dt)
        if kind not in dtypes or dt.itemsize > dtypes[kind].itemsize:
            dtypes[kind] = dt
    kinds = list(_FIXED_KINDS) + sorted(set(dtypes) - set(_FIXED_KINDS))
    record_dtypes = {k: dtypes.get(k, np.dtype("S1") if k == "S" else np.dtype(k)) for k in kinds}
    width = dict.fromkeys(kinds, 0)
    places = {}
    for c in channels:
        dt = np.dtype(c.dtype)
        kind, size = _kind_of(dt), int(np.prod(c.shape, dtype=int))
        places[c.path] = _Place(kind, width[kind], width[kind] + size, tuple(c.shape), dt)
        width[kind] += size
    return places, record_dtypes


def _column_view(buf: np.ndarray, place: _Place) -> np.ndarray:
    """The channel's columns of ``buf`` (rows, W) as an array (rows, *shape): a view, no copy."""
    cols = buf[:, place.start:place.stop]
    return cols.reshape((buf.shape[0], *place.shape), copy=False)


def _fill_value(dtype: np.dtype):
    # A row the fast path left unfilled reads NaN (a float) rather than a stale frame.
    return np.nan if dtype.kind == "f" else (b"" if dtype.kind == "S" else 0)


class Recorder:
    """Buffered, chunked HDF5 writer of a run log.

    Parameters
    ----------
    path : str or Path
        The log file to create (an existing file is replaced; the caller decides about that).
    channels : sequence of Channel
        Every channel the run will record; fixed at creation (SWMR needs all datasets first).
    frame_dt : float
        Frame period, s: sets how many frames one flush holds.
    flush_interval_s : float
        Simulated time between flushes, s (at most 1 s keeps the issue's promise).
    attrs : dict
        Extra root attributes (the scenario TOML, its title ...); strings and numbers only.

    Use as a context manager, or call :meth:`close`. Record one frame at a time, either with
    :meth:`append` (a dict of values by channel path) or, without a dict, by filling the row
    :meth:`next_row` gives at the columns :meth:`columns` names, then :meth:`commit`.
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
        inner = sorted(set(names) & {n.rsplit("/", k)[0] for n in names for k in range(1, n.count("/") + 1)})
        if inner:
            raise DualdomeInputError(f"channels: {inner} are both channels and groups of other channels")
        self._places, self._dtypes = _layout(self.channels)
        self.kinds = tuple(self._dtypes)
        # Frames per flush: never more than flush_interval_s of simulated time in memory.
        self.rows_per_flush = max(1, int(math.floor(flush_interval_s / frame_dt + 1e-9)))
        self.n_written = 0
        self.last_t: float | None = None     # time of the last frame flushed, s (None: none)
        self._n_buffered = 0
        self._reserved = 0                   # rows the record datasets are grown to
        self._error: LogWriteError | None = None   # set by a failed write: no more writes
        self._error_raised = False
        self._closed = True
        # No chunk cache: every flush writes whole chunks straight to the file (a chunk is one
        # flush of one kind, so nothing is read back). HDF5's default cache kept each written
        # chunk, so memory and the time of each flush (which walks the cache) grew with the run.
        try:
            self._file = h5py.File(self.path, "w", libver="latest", rdcc_nbytes=0, rdcc_nslots=1)
        except OSError as exc:
            raise LogWriteError(self.path, _errno_of(exc), strerror=_strerror_of(exc)) from None
        self._closed = False
        try:
            self._write_root_attrs(attrs or {}, frame_dt, flush_interval_s)
            self._time = np.empty(self.rows_per_flush)
            self._time_ds = self._file.create_dataset("time", shape=(0,), maxshape=(None,),
                                                      chunks=(self.rows_per_flush,), dtype="f8")
            self._time_ds.attrs.update(unit="s", frame="", description="simulation time")
            self._status = self._file.create_dataset("status", data=np.zeros(1, dtype="i1"))
            self._events_ds = self._file.create_dataset(EVENTS_DATASET, shape=(0,), maxshape=(None,),
                                                        chunks=(16,), dtype=EVENT_DTYPE)
            self._events: list[Event] = []       # not yet written
            self.n_events = 0
            for channel in self.channels:
                self._write_channel_attrs(channel)
            self._write_channel_table()
            self._make_buffers()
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

    def _write_channel_attrs(self, channel: Channel) -> None:
        attrs = self._file.create_group(channel.path).attrs
        attrs["unit"] = channel.unit
        attrs["frame"] = channel.frame
        attrs["description"] = channel.description
        attrs["components"] = ",".join(channel.components)
        if channel.limit is not None:
            attrs["limit"] = np.asarray(channel.limit, dtype=float)
            attrs["limit_source"] = channel.limit_source
        for key, value in channel.extra.items():
            attrs[key] = value

    def _write_channel_table(self) -> None:
        text = h5py.string_dtype()
        table = np.array([(path, p.kind, p.start, p.stop, ",".join(map(str, p.shape)), p.dtype.str.lstrip("<>|="))
                          for path, p in self._places.items()],
                         dtype=[("path", text), ("kind", text), ("start", "i8"), ("stop", "i8"),
                                ("shape", text), ("dtype", text)])
        self._file.create_dataset(f"{RECORD_GROUP}/channels", data=table)

    def _make_buffers(self) -> None:
        """One (rows_per_flush, W) buffer and one record dataset per kind; each channel's view."""
        width = collections.Counter()
        for p in self._places.values():
            width[p.kind] = max(width[p.kind], p.stop)
        self._buffers = {k: np.full((self.rows_per_flush, width[k]), _fill_value(dt), dtype=dt)
                         for k, dt in self._dtypes.items()}
        self._records = []                   # (dataset, buffer) of each kind with columns
        for kind, buf in self._buffers.items():
            if buf.shape[1]:
                ds = self._file.create_dataset(f"{RECORD_GROUP}/{kind}", shape=(0, buf.shape[1]),
                                               maxshape=(None, buf.shape[1]), chunks=buf.shape, dtype=buf.dtype,
                                               fillvalue=_fill_value(buf.dtype))
                self._records.append((ds, buf))
        self._slots = [(path, _column_view(self._buffers[p.kind], p)) for path, p in self._places.items()
                       if p.dtype == self._dtypes[p.kind]]
        # Text shorter than the record's longest: cut to its own length as it is stored, as
        # numpy's assignment to a channel of that length would cut it.
        self._narrow = [(path, _column_view(self._buffers[p.kind], p), p.dtype) for path, p in self._places.items()
                        if p.dtype != self._dtypes[p.kind]]
        Row = collections.namedtuple("Row", self.kinds)
        self._rows = [Row(*(self._buffers[k][r] for k in self.kinds)) for r in range(self.rows_per_flush)]
        # The last frame of the last flush, kept for last_row (a flush refills the buffers).
        self._flushed_row = Row(*(self._buffers[k][0].copy() for k in self.kinds))

    # ------------------------------------------------------------------ hot path

    def columns(self, path: str) -> tuple[str, slice]:
        """Where channel ``path`` lives in the rows of :meth:`next_row`: ``(kind, columns)``.

        ``kind`` names the row (``"f8"``, ``"i1"``, ``"S"`` ...: the fields of the row tuple);
        ``columns`` is the slice of that row holding the channel's sample, flattened in C
        order (a scalar channel: one column).
        """
        try:
            p = self._places[path]
        except KeyError:
            raise DualdomeInputError(f"channel: no channel {path!r} in this recorder") from None
        return p.kind, slice(p.start, p.stop)

    def next_row(self):
        """The next frame's row, to fill in place: a named tuple of 1-D arrays, one per kind of
        :attr:`kinds` (first ``f8``, ``i1``, ``S``: float64, int8 and text, each possibly empty).

        Write every channel's columns (:meth:`columns`), then :meth:`commit` the frame. A
        column left unwritten reads NaN (float), 0 (integer) or empty text, not an older
        frame. The arrays are the recorder's buffers: valid until the :meth:`commit`.
        """
        return self._rows[self._n_buffered]

    def commit(self, t: float) -> None:
        """Close the frame filled through :meth:`next_row`, at simulation time ``t`` (s); the
        recorder writes to the file when its buffers hold a flush interval of frames."""
        row = self._n_buffered
        self._time[row] = t
        self._n_buffered = row + 1
        if self._n_buffered == self.rows_per_flush:
            self.flush()

    def last_row(self):
        """The row of the frame committed last (the :meth:`next_row` tuple; None before the first).

        The recorder's own buffers: valid until the next :meth:`commit` or :meth:`append` (the
        console copies it at once)."""
        if self._n_buffered:
            return self._rows[self._n_buffered - 1]
        return self._flushed_row if self.n_written else None

    def layout(self) -> dict:
        """Where each channel lives in a row: path -> (kind, start, stop, shape, dtype string)."""
        return {path: (p.kind, p.start, p.stop, tuple(p.shape), p.dtype.str) for path, p in self._places.items()}

    def append(self, t: float, values: dict) -> None:
        """Buffer one frame: time ``t`` (s) and a value for every channel path.

        A channel missing from ``values`` is an error (a silent zero would lie in the log).
        """
        row = self._n_buffered
        try:
            for path, data in self._slots:
                data[row] = values[path]
            for path, data, dtype in self._narrow:
                data[row] = np.asarray(values[path], dtype=dtype)
        except KeyError as exc:
            raise DualdomeInputError(f"values: no value for channel {exc.args[0]!r} at t = {t:g} s") \
                from None
        self._time[row] = t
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
        # A whole flush is one chunk of every dataset, written as it is (H5Dwrite_chunk: no
        # selection, no conversion; 0.12 ms a flush against 0.32 with hyperslab writes). A
        # flush of fewer frames (the last one, or one asked for) goes through a selection.
        whole = n == self.rows_per_flush and start % n == 0
        # The frames' data reach the file (flushed) before the count that admits them: a
        # reader that goes by len(time) never sees a frame whose samples are missing, whenever
        # the writer is killed.
        try:
            self._reserve(end)
            for ds, buf in self._records:
                if whole:
                    ds.id.write_direct_chunk((start, 0), buf)
                else:
                    _write_rows(ds, buf[:n], start)
            if self._events:
                self._write_events()
            self._file.flush()
            self._time_ds.id.set_extent((end,))
            if whole:
                self._time_ds.id.write_direct_chunk((start,), self._time)
            else:
                _write_rows(self._time_ds, self._time[:n], start)
            self._file.flush()
        except _H5_WRITE_ERRORS as exc:
            self._fail(exc)
            self._raise_error()
        self.n_written = end
        self.last_t = float(self._time[n - 1])
        self._n_buffered = 0
        for kept, k in zip(self._flushed_row, self.kinds):
            kept[:] = self._buffers[k][n - 1]
        for ds, buf in self._records:
            buf[:n] = _fill_value(buf.dtype)

    def _reserve(self, rows: int) -> None:
        """Grow the record datasets to hold ``rows`` rows (a count), RESERVED_FLUSHES flushes
        at a time: their extent changes once a minute of a 1 s flush, not at every flush."""
        if rows <= self._reserved:
            return
        step = self.rows_per_flush * RESERVED_FLUSHES
        self._reserved = -(-rows // step) * step
        for ds, buf in self._records:
            ds.id.set_extent((self._reserved, buf.shape[1]))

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
        shrink = [(ds, self.n_written) for ds, _ in getattr(self, "_records", [])]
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
        The record datasets are cut back to the frames written.

        After a failed write nothing more is written: the file is closed as it was at the
        last good flush (status 0), and the :class:`~dualdome.errors.LogWriteError` is
        raised here unless it was raised already.
        """
        if self._closed:
            return
        if self._error is None:
            try:
                self.flush()
                for ds, buf in self._records:
                    ds.id.set_extent((self.n_written, buf.shape[1]))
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


def _write_rows(ds: h5py.Dataset, rows: np.ndarray, start: int) -> None:
    """Write ``rows`` into ``ds`` from row ``start`` on, within its extent (low-level h5py)."""
    rows = np.ascontiguousarray(rows)
    file_space = ds.id.get_space()
    file_space.select_hyperslab((start,) + (0,) * (rows.ndim - 1), rows.shape)
    mem_space = h5py.h5s.create_simple(rows.shape)
    ds.id.write(mem_space, file_space, rows)


# ---------------------------------------------------------------------- reading


class RunLog:
    """An open run log of format 2, read as if each channel were its own dataset.

    ``log[path]`` is a :class:`LogChannel` for a channel, a :class:`LogGroup` for a group of
    channels (``log["A/vehicle"]``), the h5py dataset for ``time``, ``status`` and
    ``events``; ``path in log``, iteration over the top-level names, ``get``, ``keys``,
    ``visititems``, ``attrs`` (the root attributes), ``close`` and ``with`` work as on an
    h5py file. Made by :func:`open_log`.

    Parameters
    ----------
    file : h5py.File
        The log, open read-only; the RunLog closes it.
    """

    def __init__(self, file: h5py.File):
        self.file = file
        self.filename = file.filename
        self.attrs = file.attrs
        # The frame count, as of the opening (like an h5py dataset's shape in a SWMR reader).
        self.n_frames = int(file["time"].shape[0])
        self._places: dict[str, _Place] = {}
        for row in file[f"{RECORD_GROUP}/channels"][()]:
            shape = tuple(int(s) for s in _text(row["shape"]).split(",") if s)
            self._places[_text(row["path"])] = _Place(_text(row["kind"]), int(row["start"]), int(row["stop"]),
                                                      shape, np.dtype(_text(row["dtype"])))
        self._records: dict[str, _RecordReader] = {}
        self._views: dict[str, LogChannel] = {}

    @property
    def channel_paths(self) -> list[str]:
        """Every channel's path, in the order the recorder was given them."""
        return list(self._places)

    def __getitem__(self, name: str):
        key = name.strip("/")
        view = self._views.get(key)
        if view is not None:
            return view
        place = self._places.get(key)
        if place is not None:
            view = self._views[key] = LogChannel(self, key, place)
            return view
        obj = self.file[key] if key else self.file
        return LogGroup(self, key) if isinstance(obj, h5py.Group) else obj

    def __contains__(self, name: str) -> bool:
        key = name.strip("/")
        return key in self._places or (bool(key) and key in self.file)

    def __iter__(self):
        return (k for k in self.file if k != RECORD_GROUP)

    def __len__(self) -> int:
        return len(self.keys())

    def keys(self) -> list[str]:
        """The top-level names: the groups of channels, ``time``, ``status``, ``events``."""
        return [k for k in self]

    def get(self, name: str, default=None):
        """``log[name]``, or ``default`` when the log has no ``name``."""
        return self[name] if name in self else default

    def visititems(self, func):
        """Call ``func`` as ``func(name, obj)`` for every group and channel below the root (h5py's
        ``visititems``; the record's own datasets are not visited)."""
        return LogGroup(self, "").visititems(func)

    def read(self, place: _Place, lo: int, hi: int) -> np.ndarray:
        """Rows ``lo`` (an index) up to ``hi`` (an index, exclusive; ``lo <= hi <= n_frames``) of
        the channel at ``place``: a new array of shape ``(hi - lo, *place.shape)``, the channel's dtype."""
        reader = self._records.get(place.kind)
        if reader is None:
            reader = self._records[place.kind] = _RecordReader(self.file, place.kind, self.n_frames)
        cols = reader.read(lo, hi, place.start, place.stop)
        if cols.dtype != place.dtype:                   # text shorter than the record's longest
            cols = cols.astype(place.dtype)
        return cols.reshape((hi - lo, *place.shape))

    def close(self) -> None:
        """Close the file and drop what was read."""
        self._records.clear()
        self._views.clear()
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False

    def __repr__(self):
        return f"<dualdome run log {self.filename!r}: {len(self._places)} channels, {self.n_frames} frames>"


class _RecordReader:
    """Reads columns of one kind's record through blocks of whole rows held in memory: the
    whole record when it is at most READ_WHOLE_BYTES (read once), else READ_BLOCK_BYTES of
    rows at a time, aligned to whole chunks; the last two blocks are kept (a request across
    a block boundary, channel after channel, reads each block once).

    Whole-row blocks are HDF5's fast path (whole chunks, no selection inside them) and serve
    every channel of those rows; HDF5's own chunk cache is not used: on h5py 3.16 / HDF5 2.0
    a 4 MB cache grew to the whole record read through it (140 MB for 1,500 s of the
    default run), and without it each channel's columns are read from every chunk again.
    """

    def __init__(self, file: h5py.File, kind: str, n_frames: int):
        self.ds = file[f"{RECORD_GROUP}/{kind}"]
        self.n = n_frames
        row_bytes = max(1, self.ds.shape[1] * self.ds.dtype.itemsize)
        chunk_rows = self.ds.chunks[0]
        if n_frames * row_bytes <= READ_WHOLE_BYTES:
            self.block_rows = max(1, n_frames)
        else:
            self.block_rows = max(1, READ_BLOCK_BYTES // row_bytes // chunk_rows) * chunk_rows
        self._blocks: dict[int, np.ndarray] = {}     # first row -> its block, the latest last

    def _block(self, start: int) -> np.ndarray:
        block = self._blocks.pop(start, None)
        if block is None:
            stop = min(self.n, start + self.block_rows)
            if len(self._blocks) == 2:
                oldest = self._blocks.pop(next(iter(self._blocks)))
                block = oldest if oldest.shape[0] == stop - start else None
            if block is None:
                block = np.empty((stop - start, self.ds.shape[1]), dtype=self.ds.dtype)
            self.ds.read_direct(block, np.s_[start:stop])
        self._blocks[start] = block
        return block

    def read(self, lo: int, hi: int, start: int, stop: int) -> np.ndarray:
        out = np.empty((hi - lo, stop - start), dtype=self.ds.dtype)
        row = lo
        while row < hi:
            first = row - row % self.block_rows
            block = self._block(first)
            take = min(hi, first + self.block_rows) - row
            out[row - lo:row - lo + take] = block[row - first:row - first + take, start:stop]
            row += take
        return out


class LogChannel:
    """One channel of a :class:`RunLog`, read like its own h5py dataset of shape (N, *shape).

    Slicing (``ch[:]``, ``ch[a:b]``, ``ch[k]``, ``ch[:n, 0]``, ``ch[()]``) reads the frames
    asked for and returns a new numpy array; ``shape``, ``len``, ``dtype``, ``ndim``,
    ``size`` and ``attrs`` (unit, frame, description, components, limit ...) as on h5py.

    Parameters
    ----------
    log : RunLog
        The open log.
    path : str
        The channel's path (a name).
    place : _Place
        Where its samples live in the log's record.
    """

    def __init__(self, log: RunLog, path: str, place: _Place):
        self._log = log
        self._place = place
        self.path = path
        self.name = "/" + path
        self.dtype = place.dtype
        self.shape = (log.n_frames, *place.shape)
        self.ndim = len(self.shape)
        self.size = int(np.prod(self.shape, dtype=int))
        self.maxshape = (None, *place.shape)

    @property
    def attrs(self):
        """The channel's attributes (h5py attributes: unit, frame, description, components ...)."""
        return self._log.file[self.path].attrs

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        n = self.shape[0]
        if not key or key[0] is Ellipsis:
            return self._log.read(self._place, 0, n)[key]
        first, rest = key[0], key[1:]
        if isinstance(first, slice):
            rows = range(*first.indices(n))
            if not rows:
                return self._log.read(self._place, 0, 0)[(slice(None),) + rest]
            lo, hi = min(rows[0], rows[-1]), max(rows[0], rows[-1]) + 1
            stop = rows.stop - lo
            local = slice(rows.start - lo, stop if stop >= 0 else None, rows.step)
        elif isinstance(first, (list, np.ndarray)):
            index = np.asarray(first)
            if index.dtype == bool:
                if index.shape != (n,):
                    raise IndexError(f"{self.path}: a boolean row index of shape {index.shape} for {n} frames")
                index = np.flatnonzero(index)
            index = np.where(index < 0, index + n, index)
            if index.size and (index.min() < 0 or index.max() >= n):
                raise IndexError(f"{self.path}: row index out of range for {n} frames")
            lo, hi = (int(index.min()), int(index.max()) + 1) if index.size else (0, 0)
            local = index - lo
        else:
            k = operator.index(first)
            k = k + n if k < 0 else k
            if not 0 <= k < n:
                raise IndexError(f"{self.path}: frame {first} out of range for {n} frames")
            lo, hi, local = k, k + 1, 0
        return self._log.read(self._place, lo, hi)[(local,) + rest]

    def __array__(self, dtype=None, copy=None):
        data = self[()]
        return data if dtype is None else data.astype(dtype, copy=False)

    def __iter__(self):
        return iter(self[()])

    def __repr__(self):
        return f"<run log channel {self.name!r}: shape {self.shape}, dtype {self.dtype.str}>"


class LogGroup:
    """A group of channels of a :class:`RunLog` (``log["A/vehicle"]``): ``group[name]``,
    ``name in group``, iteration over its names, ``keys``, ``visititems``, ``attrs``.

    Parameters
    ----------
    log : RunLog
        The open log.
    path : str
        The group's path ("" for the root).
    """

    def __init__(self, log: RunLog, path: str):
        self._log = log
        self.path = path
        self.name = "/" + path

    def _full(self, name: str) -> str:
        return f"{self.path}/{name.strip('/')}" if self.path else name.strip("/")

    def __getitem__(self, name: str):
        return self._log[self._full(name)]

    def __contains__(self, name: str) -> bool:
        return self._full(name) in self._log

    def __iter__(self):
        return (k for k in self._h5() if self.path or k != RECORD_GROUP)

    def __len__(self) -> int:
        return len(self.keys())

    def _h5(self):
        return self._log.file[self.path] if self.path else self._log.file

    def keys(self) -> list[str]:
        """The names in the group."""
        return [k for k in self]

    @property
    def attrs(self):
        """The group's attributes (h5py attributes)."""
        return self._h5().attrs

    def visititems(self, func):
        """Call ``func`` as ``func(name, obj)`` (``name`` relative to the group) for every group
        and channel below it, as h5py's ``visititems``; stops at the first value that is not None."""
        names: list[str] = []
        self._h5().visit(names.append)
        for name in names:
            if not self.path and name.split("/")[0] == RECORD_GROUP:
                continue
            out = func(name, self[name])
            if out is not None:
                return out
        return None


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def open_log(path):
    """Open the run log at ``path`` read-only, including one left by a killed run (SWMR flag still set).

    A log of format 2 (this recorder's) comes back as a :class:`RunLog`; one of format 1 (one
    dataset per channel) as the plain h5py file. Both are read the same way: ``log[path][...]``.
    """
    path = Path(path)
    if not path.is_file():
        raise DualdomeInputError(f"log: no such file {path}")
    if not h5py.is_hdf5(path):
        raise DualdomeInputError(f"log: {path} is not a dualdome run log (not an HDF5 file)")
    # No chunk cache: a reader that walks an hour-long log block by block (export) otherwise
    # keeps every chunk it has read (format 1: 380 MB for 3,600 s); format 2 is read through
    # blocks of whole rows (_RecordReader).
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
    if _text(log.attrs.get("format", "")) != LOG_FORMAT:
        return log
    if not isinstance(log.get(f"{RECORD_GROUP}/channels"), h5py.Dataset):
        log.close()
        raise DualdomeInputError(f"log: {path} says it is a {LOG_FORMAT} log but has no channel table")
    return RunLog(log)


def read_blocks(ds, n: int, rows: int):
    """``(start, rows start:start+rows of ds)`` for the dataset ``ds``, blocks of ``rows`` rows
    (a count) up to row ``n`` (an index, exclusive): how a long log is read without holding a
    whole channel in memory (the report, the replay)."""
    for start in range(0, n, rows):
        yield start, np.asarray(ds[start:min(n, start + rows)])


def channel_paths(log) -> list[str]:
    """Paths of every recorded channel in ``log`` (not ``time``, ``status`` or ``events``), sorted."""
    if isinstance(log, RunLog):
        return sorted(log.channel_paths)
    found: list[str] = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and name not in _RESERVED:
            found.append(name)

    log.visititems(visit)
    return sorted(found)


def n_frames(log) -> int:
    """Number of complete frames in ``log`` (time is written last at each flush)."""
    return int(log["time"].shape[0])


def is_complete(log) -> bool:
    """Whether the run that wrote ``log`` finished and closed it."""
    return bool(log["status"][0] == STATUS_COMPLETE)


def interruption(log) -> str | None:
    """Why the interrupted run of the open ``log`` stopped ("interrupted by SIGINT at t = ..."), or None."""
    if log["status"][0] != STATUS_INTERRUPTED:
        return None
    return str(log.attrs.get("interruption", "interrupted (no reason recorded)"))


def failure(log) -> str | None:
    """The reason the failed run of the open ``log`` stopped (one line), or None if it did not fail."""
    if log["status"][0] != STATUS_FAILED:
        return None
    return str(log.attrs.get("failure", "run failed (no reason recorded)"))
