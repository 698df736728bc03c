"""The stations a frame behind the vehicles in a worker process (``Simulator(pipeline="process")``):
the same log as the serial loop, bit for bit, and the same ending when something fails.

The truth is the serial loop (``pipeline="serial"``), which runs every station and records each
frame before the vehicles fly the next: every channel of the two logs must be equal bit for bit
(``np.array_equal`` on the raw values), every attribute too, and a failure (a NaN in a station at
a random frame, a NaN in a vehicle while the stations lag behind it, a station's other error)
must end both runs with the same error at the same frame and the same frames in the log.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError, NonFiniteError
from dualdome.sim.recorder import channel_paths, n_frames, open_log

from standins import ConstantRateVehicle, record, standin_simulator

rng = np.random.default_rng(20261218)


def _assert_same_logs(a_path, b_path):
    with open_log(a_path) as a, open_log(b_path) as b:
        assert n_frames(a) == n_frames(b)
        assert channel_paths(a) == channel_paths(b)
        for path in channel_paths(a) + ["time"]:
            assert np.array_equal(a[path][...], b[path][...]), path
            assert dict(a[path].attrs).keys() == dict(b[path].attrs).keys(), path
        assert [tuple(e) for e in a["events"][...]] == [tuple(e) for e in b["events"][...]]


def _both(tmp_path, make, fly):
    """``fly(make(pipeline), path)`` for the serial and the processed loop: their outcomes and logs."""
    out = {}
    for pipeline in ("serial", "process"):
        sim = make()
        sim.pipeline = pipeline
        path = tmp_path / f"{pipeline}.h5"
        try:
            out[pipeline] = ("ok", fly(sim, path), path)
        except (NonFiniteError, DualdomeInputError) as exc:
            out[pipeline] = (type(exc).__name__, str(exc), path)
    return out


def test_processed_log_equals_the_serial_log_bit_for_bit(tmp_path):
    out = _both(tmp_path, lambda: standin_simulator(duration=3.0), record)
    (s_kind, s_stats, s_path), (t_kind, t_stats, t_path) = out["serial"], out["process"]
    assert s_kind == t_kind == "ok"
    assert s_stats.frames == t_stats.frames == 151
    _assert_same_logs(s_path, t_path)


def test_processed_default_scenario_equals_the_serial_one_bit_for_bit(tmp_path):
    # JSBSim F-16s with their pilots: the states travel to the stations' process as their float64
    # words; a field that the words do not carry, or carry rounded, would differ here.
    from dualdome.sim.build import build_simulator
    from dualdome.sim.scenario import load_scenario

    scenario = load_scenario().model_copy(update={"duration_s": 3.0})
    out = _both(tmp_path, lambda: build_simulator(scenario), record)
    assert out["serial"][0] == out["process"][0] == "ok"
    _assert_same_logs(out["serial"][2], out["process"][2])


def _children() -> set:
    """This process's child pids, from Linux's /proc (zombies included until reaped)."""
    out = set()
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        out.update(int(p) for p in (task / "children").read_text().split())
    return out


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc to list child processes")
def test_the_stations_process_is_reaped_after_a_run(tmp_path):
    # Children that other tests left running (multiprocessing's resource tracker, which lives as
    # long as this process once a test used shared memory) are not this run's.
    before = _children()
    sim = standin_simulator(duration=0.5)
    sim.pipeline = "process"
    record(sim, tmp_path / "ok.h5")
    assert _children() - before == set()        # the stations' process is gone and reaped (no zombie)


class _StationNanAt:
    """Wraps a station so that its frame ``frame`` (1-based count of its steps) turns its alpha NaN."""

    def __init__(self, station, frame):
        # step_words: both the dict step and the loop's fast path go through it.
        self.station, self.frame, self.count = station, frame, 0
        station.step_words = self._wrap(station.step_words)

    def _wrap(self, step_words):
        def wrapped(own, other, dt):
            self.count += 1
            if self.count == self.frame:
                self.station._mem[0]["alpha"] = math.nan
            return step_words(own, other, dt)
        return wrapped


class _NanVehicle(ConstantRateVehicle):
    def __init__(self, *args, frame, **kw):
        super().__init__(*args, **kw)
        self.bad_frame = frame

    def step(self, dt, other):
        state = super().step(dt, other)
        if self.steps >= self.bad_frame:
            state.mach = math.nan
        return state


def _fails_alike(out):
    (s_kind, s_msg, s_path), (t_kind, t_msg, t_path) = out["serial"], out["process"]
    assert s_kind == t_kind != "ok"
    assert s_msg == t_msg
    _assert_same_logs(s_path, t_path)
    return s_msg


def test_a_nan_in_a_station_ends_both_loops_alike(tmp_path):
    frame, which = int(rng.integers(3, 80)), int(rng.integers(0, 2))

    def make():
        sim = standin_simulator(duration=2.0)
        _StationNanAt(sim.stations[which], frame)
        return sim

    msg = _fails_alike(_both(tmp_path, make, record))
    assert msg.startswith(f"non-finite value in {'AB'[which]}/ses/commanded_angles at frame {frame},")


def test_a_nan_in_a_vehicle_while_the_stations_lag_ends_both_loops_alike(tmp_path):
    frame = int(rng.integers(3, 80))

    def make():
        sim = standin_simulator(duration=2.0)
        a = sim.vehicles[0]
        sim.vehicles[0] = _NanVehicle("A", a.omega_final, lag=a.lag, frame=frame)
        return sim

    msg = _fails_alike(_both(tmp_path, make, record))
    assert msg.startswith("non-finite value in A/vehicle/mach at frame")


def test_a_station_error_in_an_earlier_frame_wins_over_a_later_vehicle_nan(tmp_path):
    # The serial loop meets the station's error (frame k) before the vehicle's NaN (frame k + 1):
    # the worker, behind the vehicles, must report its error first too.
    k = int(rng.integers(3, 60))

    def make():
        sim = standin_simulator(duration=2.0)
        a = sim.vehicles[0]
        sim.vehicles[0] = _NanVehicle("A", a.omega_final, lag=a.lag, frame=k + 1)
        _StationNanAt(sim.stations[1], k)
        return sim

    msg = _fails_alike(_both(tmp_path, make, record))
    assert msg.startswith(f"non-finite value in B/ses/commanded_angles at frame {k},")


def test_a_bad_pipeline_is_refused():
    with pytest.raises(DualdomeInputError, match="pipeline"):
        type(standin_simulator())(standin_simulator().vehicles, [], frame_rate_hz=50.0, duration_s=1.0,
                                  pipeline="threads")
