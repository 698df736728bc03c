"""One frame's row of the log, filled straight from the vehicles' states and the stations' records.

The recorder (:class:`dualdome.sim.recorder.Recorder`) keeps a frame as one row of three
parts: the float64 channels side by side, the int8 channels, the text channels
(``Recorder.columns(path)`` says where a channel's values go). A :class:`RowPlan` is worked
out once, before the loop: for each station, which words of its :data:`~dualdome.sim.station.FRAME`
and :data:`~dualdome.interface.cockpit.COCKPIT` records go to which columns (gathered with one
numpy take per record and part), and for each vehicle which words of its state (``VehicleState.words``) go where. Each frame
then costs a few array copies, no dict of values and no per-channel Python.

A station without ``step_words``/``log_records`` (any object with the dict ``step`` of the
:class:`~dualdome.sim.simulator.Station` protocol) is recorded through its dict, by the
columns of its channels.
"""

from __future__ import annotations

import math

import numpy as np

from .channels import PHASE, vehicle_words_map


def _columns(recorder, path: str, kind: str, size: int) -> np.ndarray:
    """The row indices of channel ``path`` (kind "f8", "i1" or "S"; ``size`` values), checked."""
    got, where = recorder.columns(path)
    idx = np.arange(where.start, where.stop)
    if got != kind or idx.size != size:
        raise ValueError(f"recorder: channel {path} is {got} x {idx.size} in the row, the source gives {kind} x {size}")
    return idx


class _RecordGather:
    """Where a record's logged fields go: float words and flag bytes, source and row indices."""

    def __init__(self, recorder, record, prefix: str):
        f8_src, f8_dst, i1_src, i1_dst = [], [], [], []
        for path, dtype, start, shape in record.log_layout(prefix):
            n = math.prod(shape)
            src = np.arange(start, start + n)
            if dtype == "f8":
                f8_src.append(src)
                f8_dst.append(_columns(recorder, path, "f8", n))
            else:
                i1_src.append(src)
                i1_dst.append(_columns(recorder, path, "i1", n))
        cat = lambda parts: np.concatenate(parts) if parts else np.empty(0, np.intp)   # noqa: E731
        self.f8_src, self.f8_dst, self.i1_src, self.i1_dst = map(cat, (f8_src, f8_dst, i1_src, i1_dst))
        self.has_i1 = self.i1_src.size > 0

    def fill(self, words: np.ndarray, f8_row: np.ndarray, i1_row: np.ndarray) -> None:
        f8_row[self.f8_dst] = words[self.f8_src]
        if self.has_i1:
            i1_row[self.i1_dst] = words.view(np.int8)[self.i1_src]


class _VehicleGather:
    """Where a vehicle's recorded state words go (float columns), and its phase (a text column)."""

    def __init__(self, recorder, name: str, paths: set):
        fuel = f"{name}/vehicle/fuel" in paths
        src, dst = [], []
        for path, words in vehicle_words_map(name, fuel=fuel):
            src.append(np.arange(words.start, words.stop))
            dst.append(_columns(recorder, path, "f8", words.stop - words.start))
        self.src, self.dst = np.concatenate(src), np.concatenate(dst)
        kind, where = recorder.columns(f"{name}/{PHASE}")
        self.phase = where.start

    def fill(self, state, phase: str, f8_row: np.ndarray, s_row: np.ndarray) -> None:
        f8_row[self.dst] = state.words[self.src]
        s_row[self.phase] = phase


class _DictGather:
    """Where a dict station's values go: ``(path, row index, columns)`` for each of its channels."""

    def __init__(self, recorder, station):
        kinds = list(recorder.kinds)
        self.places = []
        for c in station.channels():
            kind, where = recorder.columns(c.path)
            self.places.append((c.path, kinds.index(kind), where if c.shape else where.start))

    def fill(self, values: dict, row) -> None:
        for path, kind, where in self.places:
            value = values[path]
            row[kind][where] = value.ravel() if isinstance(value, np.ndarray) and value.ndim > 1 else value


class RowPlan:
    """How one frame goes into the recorder's row (module docstring).

    Parameters
    ----------
    recorder : Recorder
        The run's recorder (its ``columns``, ``kinds``, ``next_row`` and ``commit``).
    vehicle_names : sequence of str
        The vehicles, in the loop's order.
    stations : sequence of Station
        The stations, in the loop's order.
    """

    def __init__(self, recorder, vehicle_names, stations):
        from .realtime import TIMING_CHANNELS

        self.recorder = recorder
        paths = {c.path for c in recorder.channels}
        # A paced run's timing columns (lateness, compute, overruns), in TIMING_CHANNELS' order.
        self.timing = [recorder.columns(c.path)[1].start for c in TIMING_CHANNELS if c.path in paths]
        self.vehicles = [_VehicleGather(recorder, name, paths) for name in vehicle_names]
        self.stations = []
        for s in stations:
            if hasattr(s, "log_records"):
                self.stations.append(tuple(_RecordGather(recorder, r, prefix) for r, prefix in s.log_records()))
            else:
                self.stations.append(_DictGather(recorder, s))

    def write(self, t: float, states, phases, station_outputs, timing=None) -> None:
        """Record one frame at time ``t`` (s): the vehicles' ``states`` and ``phases`` (in the
        loop's order), ``station_outputs``, each station's (its ``step_words`` tuple, or its dict),
        and a paced run's ``timing`` (lateness s, compute s, overruns; None for none)."""
        row = self.recorder.next_row()
        f8_row, i1_row, s_row = row[0], row[1], row[2]      # the recorder's fixed kinds, in order
        for gather, state, phase in zip(self.vehicles, states, phases):
            gather.fill(state, phase, f8_row, s_row)
        for gathers, out in zip(self.stations, station_outputs):
            if isinstance(gathers, _DictGather):
                gathers.fill(out, row)
            else:
                for gather, words in zip(gathers, out):
                    gather.fill(words, f8_row, i1_row)
        if timing is not None:
            for column, value in zip(self.timing, timing):
                f8_row[column] = value
        self.recorder.commit(t)
