"""The HDF5 run log: round trip of every channel with its attributes, flushing at least
once per simulated second, and a log that survives its writer being killed by SIGKILL.

Format 2 keeps each kind of value (float64, int8, text, ...) of every channel in one wide
dataset: round trips of every dtype and shape, the loop's fast path (a row filled in place)
writing the same log as ``append``, slicing a channel as h5py slices a dataset, and logs of
format 1 still read."""

import signal
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from dualdome import __version__
from dualdome.errors import DualdomeInputError
from dualdome.sim import recorder as recorder_module
from dualdome.sim.recorder import (LOG_FORMAT, Channel, Recorder, RunLog, channel_paths, is_complete, n_frames,
                                   open_log)

CHANNELS = [
    Channel("A/vehicle/omega_body", (3,), "rad/s", "body", "body rates", ("p", "q", "r"),
            (8.0, 3.0, 3.0), "paper Table 1"),
    Channel("A/geometry/range", (), "m", "", "range"),
    Channel("B/vehicle/phase", (), "1", "", "phase", dtype="i4", extra={"phase_names": "x;y"}),
]


def frame(k):
    return {"A/vehicle/omega_body": np.array([k, 2.0 * k, -k], float),
            "A/geometry/range": 1000.0 + k, "B/vehicle/phase": k % 3}


def test_round_trip_with_units_frames_and_metadata(tmp_path):
    path = tmp_path / "log.h5"
    with Recorder(path, CHANNELS, frame_dt=0.1, flush_interval_s=1.0,
                  attrs={"scenario_toml": "mode = 'x'\n"}) as rec:
        for k in range(25):
            rec.append(0.1 * k, frame(k))
    with open_log(path) as log:
        assert n_frames(log) == 25 and is_complete(log)
        assert channel_paths(log) == sorted(c.path for c in CHANNELS)
        np.testing.assert_allclose(log["time"][:], 0.1 * np.arange(25))
        np.testing.assert_array_equal(log["A/vehicle/omega_body"][:, 1], 2.0 * np.arange(25))
        np.testing.assert_array_equal(log["B/vehicle/phase"][:], np.arange(25) % 3)
        ds = log["A/vehicle/omega_body"]
        assert ds.attrs["unit"] == "rad/s" and ds.attrs["frame"] == "body"
        assert ds.attrs["components"] == "p,q,r"
        np.testing.assert_array_equal(ds.attrs["limit"], [8.0, 3.0, 3.0])
        # resizable; format 2: one chunk of the float64 record (4 columns) holds one flush of 10 frames
        assert ds.maxshape[0] is None and log["_record/f8"].chunks == (10, 4)
        assert log["B/vehicle/phase"].attrs["phase_names"] == "x;y"
        assert log.attrs["package_version"] == __version__
        assert log.attrs["scenario_toml"] == "mode = 'x'\n"


def test_flushes_at_least_every_simulated_second(tmp_path):
    path = tmp_path / "log.h5"
    rec = Recorder(path, CHANNELS, frame_dt=0.02, flush_interval_s=1.0)
    written = []
    for k in range(160):
        rec.append(0.02 * k, frame(k))
        written.append(rec.n_written)
    # After frame k the file holds every frame older than one simulated second.
    for k, n in enumerate(written):
        assert n >= k + 1 - 50
    with open_log(path) as log:          # a second reader while the writer is live
        assert n_frames(log) == 150 and not is_complete(log)
    rec.close()


def test_missing_channel_value_is_an_error(tmp_path):
    with Recorder(tmp_path / "log.h5", CHANNELS, frame_dt=0.1) as rec:
        values = frame(0)
        del values["A/geometry/range"]
        with pytest.raises(DualdomeInputError, match="A/geometry/range"):
            rec.append(0.0, values)


def test_bad_channels_rejected(tmp_path):
    with pytest.raises(DualdomeInputError, match="^channels: duplicate"):
        Recorder(tmp_path / "l.h5", CHANNELS + CHANNELS[:1], frame_dt=0.1)
    with pytest.raises(DualdomeInputError, match="^channel.components"):
        Channel("A/x", (3,), components=("a", "b"))
    with pytest.raises(DualdomeInputError, match="^frame_dt"):
        Recorder(tmp_path / "l.h5", CHANNELS, frame_dt=0.0)


WRITER = textwrap.dedent("""
    import os, signal, sys
    import numpy as np
    from dualdome.sim.recorder import Channel, Recorder
    chans = [Channel("A/x", (3,), "m", "NED"), Channel("A/y", (), "s"), Channel("A/f", (2,), dtype="i1"),
             Channel("A/p", (), dtype="S8")]
    rec = Recorder(sys.argv[1], chans, frame_dt=0.01, flush_interval_s=0.5)
    for k in range(1000):
        rec.append(0.01 * k, {"A/x": np.full(3, float(k)), "A/y": float(k), "A/f": (k % 2, -(k % 3)),
                              "A/p": str(k)})
        if k == 777:
            print(rec.n_written, flush=True)
            os.kill(os.getpid(), signal.SIGKILL)
""")


def test_sigkilled_run_leaves_a_readable_log(tmp_path):
    path = tmp_path / "killed.h5"
    proc = subprocess.run([sys.executable, "-c", WRITER, str(path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL
    flushed = int(proc.stdout.strip())
    assert flushed == 750               # flushes every 50 frames; frames 750..777 were in memory
    with open_log(path) as log:
        assert not is_complete(log)
        assert n_frames(log) == flushed
        np.testing.assert_array_equal(log["A/y"][:], np.arange(flushed))
        np.testing.assert_array_equal(log["A/x"][:, 2], np.arange(flushed))
        assert log["A/x"].attrs["unit"] == "m"
        np.testing.assert_array_equal(log["A/f"][:], np.stack([np.arange(flushed) % 2, -(np.arange(flushed) % 3)], 1))
        assert list(log["A/p"][:]) == [str(k).encode() for k in range(flushed)]
    # Any SWMR-capable reader gets the same, without the package.
    with h5py.File(path, "r", swmr=True) as log:
        assert log["time"].shape == (flushed,)


RUN_SCENARIO = """
mode = "noncooperative"
duration_s = 600.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.5, 0.3, 0.1]
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0}
"""


def test_sigkilled_dualdome_run_leaves_every_channel_up_to_the_last_flush(tmp_path):
    import time

    scenario = tmp_path / "long.toml"
    scenario.write_text(RUN_SCENARIO)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "dualdome.cli", "run", str(scenario), "--out", str(out),
                             "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log_path = out / "log.h5"
    frames = 0
    deadline = time.monotonic() + 100.0
    try:
        while frames < 150 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            if log_path.exists():
                try:
                    with open_log(log_path) as log:
                        frames = n_frames(log)
                except (OSError, DualdomeInputError):
                    pass          # the file is still being created (open_log: "cannot open")
        assert proc.poll() is None, "the run ended before it could be killed"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert frames >= 150
    with open_log(log_path) as log:
        n = n_frames(log)
        assert n >= frames and n % 50 == 0 and not is_complete(log)   # whole flushes only
        t = log["time"][:]
        np.testing.assert_allclose(t, 0.02 * np.arange(n), atol=1e-9)
        paths = channel_paths(log)
        assert len(paths) > 60
        for path in paths:
            data = log[path]
            assert data.shape[0] >= n, path
            if data.dtype.kind == "f":
                assert np.all(np.isfinite(data[:n])), path


# ----------------------------------------------------------------- format 2: every dtype and shape

EVERY_KIND = [
    Channel("A/s", (), "m"),
    Channel("A/v", (3,), "m/s", "NED", components=("n", "e", "d")),
    Channel("A/m", (2, 3), "1"),
    Channel("A/flag", (), "1", dtype="i1"),
    Channel("A/flags", (2,), "1", dtype="i1", components=("a", "b")),
    Channel("B/count", (), "1", dtype="i8"),
    Channel("B/code", (2,), "1", dtype="i4"),
    Channel("B/small", (), "1", dtype="u1"),
    Channel("B/phase", (), "1", dtype="S48"),
    Channel("B/tag", (), "1", dtype="S4", extra={"note": "text shorter than the record's longest"}),
    Channel("B/names", (2,), "1", dtype="S48"),
]


def every_kind_frame(k):
    """One frame of EVERY_KIND: values an independent formula gives for frame ``k``."""
    return {"A/s": k / 7.0, "A/v": np.array([k, -k, 0.5 * k], float), "A/m": np.arange(6.0).reshape(2, 3) * k,
            "A/flag": k % 2, "A/flags": np.array([k % 3, -(k % 5)]), "B/count": 10**12 + k,
            "B/code": np.array([k, -2 * k]), "B/small": k % 256, "B/phase": f"phase {k}",
            "B/tag": f"tag{k}", "B/names": (f"x{k}", "")}


def expected(path, frames):
    """The channel ``path`` over ``frames`` as numpy stores it in the channel's dtype (text cut
    at its length, as numpy's assignment cuts it): the round trip's truth."""
    c = next(c for c in EVERY_KIND if c.path == path)
    out = np.zeros((len(frames), *c.shape), dtype=c.dtype)
    for j, k in enumerate(frames):
        out[j] = every_kind_frame(k)[path]
    return out


def write_every_kind(path, n, *, fast: bool, flush_interval_s=0.2, frame_dt=0.02):
    with Recorder(path, EVERY_KIND, frame_dt=frame_dt, flush_interval_s=flush_interval_s,
                  attrs={"title": "every kind"}) as rec:
        where = {c.path: rec.columns(c.path) for c in EVERY_KIND}
        for k in range(n):
            values = every_kind_frame(k)
            if fast:
                row = rec.next_row()
                for c in EVERY_KIND:
                    kind, cols = where[c.path]
                    getattr(row, kind)[cols] = np.ravel(np.asarray(values[c.path], dtype=c.dtype))
                rec.commit(frame_dt * k)
            else:
                rec.append(frame_dt * k, values)
    return path


@pytest.mark.parametrize("n", [0, 1, 9, 10, 23])
def test_round_trip_of_every_dtype_and_shape(tmp_path, n):
    path = write_every_kind(tmp_path / "log.h5", n, fast=False)
    with open_log(path) as log:
        assert isinstance(log, RunLog) and log.attrs["format"] == LOG_FORMAT == "dualdome-run-log/2"
        assert n_frames(log) == n and is_complete(log)
        assert channel_paths(log) == sorted(c.path for c in EVERY_KIND)
        for c in EVERY_KIND:
            ds = log[c.path]
            truth = expected(c.path, range(n))
            assert ds.shape == (n, *c.shape) and len(ds) == n and ds.dtype == np.dtype(c.dtype), c.path
            assert ds.ndim == 1 + len(c.shape) and ds.size == truth.size
            got = ds[:]
            assert got.dtype == truth.dtype and got.shape == truth.shape, c.path
            np.testing.assert_array_equal(got, truth, err_msg=c.path)
            np.testing.assert_array_equal(ds[()], truth)
            np.testing.assert_array_equal(np.asarray(ds), truth)
            assert ds.attrs["unit"] == c.unit and ds.attrs["components"] == ",".join(c.components)
        assert log["B/tag"].attrs["note"] == "text shorter than the record's longest"
        # The record itself: its datasets are cut back to the frames at close.
        assert log["_record/f8"].shape == (n, 1 + 3 + 6) and log["_record/S"].dtype == np.dtype("S48")


def test_fast_path_and_append_write_identical_logs(tmp_path):
    a = write_every_kind(tmp_path / "append.h5", 37, fast=False)
    b = write_every_kind(tmp_path / "fast.h5", 37, fast=True)
    with open_log(a) as la, open_log(b) as lb:
        for name in ("time", "status", "_record/f8", "_record/i1", "_record/S", "_record/i4", "_record/i8",
                     "_record/u1", "_record/channels"):
            np.testing.assert_array_equal(la[name][()], lb[name][()], err_msg=name)
        for c in EVERY_KIND:
            np.testing.assert_array_equal(la[c.path][:], lb[c.path][:], err_msg=c.path)
            assert dict(la[c.path].attrs) .keys() == dict(lb[c.path].attrs).keys()


def test_fast_path_row_and_columns(tmp_path):
    with Recorder(tmp_path / "log.h5", EVERY_KIND, frame_dt=0.1) as rec:
        assert rec.kinds[:3] == ("f8", "i1", "S") and set(rec.kinds[3:]) == {"i4", "i8", "u1"}
        f8_row, i1_row, s_row, *_ = rec.next_row()
        assert f8_row.shape == (10,) and i1_row.shape == (3,) and s_row.shape == (4,)
        assert rec.columns("A/m") == ("f8", slice(4, 10)) and rec.columns("A/flags") == ("i1", slice(1, 3))
        assert rec.columns("B/names") == ("S", slice(2, 4))
        with pytest.raises(DualdomeInputError, match="no channel 'A/nope'"):
            rec.columns("A/nope")
        # Only A/s filled: the rest of the row reads NaN / 0 / empty, never an older frame.
        for k in range(25):
            row = rec.next_row()
            row.f8[0] = k
            if k < 12:
                row.f8[1:] = 5.0
            rec.commit(0.1 * k)
    with open_log(tmp_path / "log.h5") as log:
        np.testing.assert_array_equal(log["A/s"][:], np.arange(25.0))
        v = log["A/v"][:]
        assert np.all(v[:12] == 5.0) and np.all(np.isnan(v[12:]))
        assert np.all(log["A/flag"][:] == 0) and np.all(log["B/phase"][:] == b"")


def test_last_row_is_the_frame_just_committed_also_right_after_a_flush(tmp_path):
    # The console shows the last frame: after a flush the buffers are refilled (NaN, 0, empty),
    # so the last row must come from what was flushed. Truth: the file's own frame, read back.
    shown = []
    with Recorder(tmp_path / "log.h5", EVERY_KIND, frame_dt=0.1, flush_interval_s=0.5) as rec:
        assert rec.last_row() is None
        for k in range(23):                     # 5 frames a flush: 4 flushes, then 3 frames buffered
            row = rec.next_row()
            row.f8[:] = k + np.arange(row.f8.size)
            row.i1[:] = k % 7
            row.S[:] = f"k{k}".encode()
            rec.commit(0.1 * k)
            last = rec.last_row()
            shown.append((last.f8.copy(), last.i1.copy(), last.S.copy()))
    with open_log(tmp_path / "log.h5") as log:
        f8 = log["_record/f8"][:]
        i1 = log["_record/i1"][:]
        text = log["_record/S"][:]
    for k, (a, b, c) in enumerate(shown):
        np.testing.assert_array_equal(a, f8[k])
        np.testing.assert_array_equal(b, i1[k])
        np.testing.assert_array_equal(c, text[k])


def test_slicing_a_channel_as_h5py_slices_a_dataset(tmp_path):
    # The truth: the same data in a plain h5py dataset (what format 1 gave every reader).
    path = write_every_kind(tmp_path / "log.h5", 41, fast=False)
    keys = [np.s_[:], np.s_[3:17], np.s_[5], np.s_[-1], np.s_[-3:], np.s_[::4], np.s_[2:30:5], np.s_[:, 1],
            np.s_[10:20, 0], np.s_[7, 2], np.s_[...], np.s_[40:100], np.s_[30:10], np.s_[[1, 4, 9]],
            np.s_[:0]]
    with open_log(path) as log, h5py.File(tmp_path / "plain.h5", "w") as plain:
        for c in EVERY_KIND:
            ref = plain.create_dataset(c.path, data=expected(c.path, range(41)))
            for key in keys:
                try:
                    want = ref[key]
                except (IndexError, ValueError, TypeError):
                    with pytest.raises((IndexError, ValueError, TypeError)):     # too many indices, out of range
                        log[c.path][key]
                    continue
                got = log[c.path][key]
                assert np.shape(got) == np.shape(want) and np.asarray(got).dtype == np.asarray(want).dtype, (c.path, key)
                np.testing.assert_array_equal(got, want, err_msg=f"{c.path} {key}")
        ch = log["A/v"]
        np.testing.assert_array_equal(ch[::-1], expected("A/v", range(41))[::-1])
        mask = np.arange(41) % 3 == 0
        np.testing.assert_array_equal(ch[mask], expected("A/v", range(41))[mask])
        for bad in (41, -42):
            with pytest.raises(IndexError):
                ch[bad]
        assert log["A/s"][4] == pytest.approx(4 / 7.0, rel=0, abs=0)


def test_groups_membership_and_iteration_as_on_an_h5py_file(tmp_path):
    path = write_every_kind(tmp_path / "log.h5", 5, fast=False)
    with open_log(path) as log:
        assert sorted(log) == ["A", "B", "events", "status", "time"]        # not the record
        assert "A/v" in log and "A" in log and "B/phase" in log and "C" not in log and "A/nope" not in log
        group = log["B"]
        assert "phase" in group and sorted(group) == ["code", "count", "names", "phase", "small", "tag"]
        np.testing.assert_array_equal(group["phase"][:], expected("B/phase", range(5)))
        seen = []
        log.visititems(lambda name, obj: seen.append(name) if hasattr(obj, "dtype") else None)
        assert sorted(seen) == sorted([c.path for c in EVERY_KIND] + ["events", "status", "time"])
        assert log.get("A/nope") is None and log.get("time").shape == (5,)
        with pytest.raises(KeyError):
            log["A/nope"]


def test_a_large_record_is_read_from_the_file_with_the_same_values(tmp_path, monkeypatch):
    path = write_every_kind(tmp_path / "log.h5", 57, fast=False)
    with open_log(path) as log:
        small = {c.path: log[c.path][:] for c in EVERY_KIND}
    monkeypatch.setattr(recorder_module, "READ_WHOLE_BYTES", 0)     # every record "too large" to hold:
    monkeypatch.setattr(recorder_module, "READ_BLOCK_BYTES", 1)     # read one chunk (10 rows) at a time
    with open_log(path) as log:
        for c in EVERY_KIND:
            np.testing.assert_array_equal(log[c.path][:], small[c.path], err_msg=c.path)
            np.testing.assert_array_equal(log[c.path][10:30], small[c.path][10:30], err_msg=c.path)
            assert log._records[log._places[c.path].kind].block_rows < 57


def test_live_reader_counts_only_flushed_frames_though_the_record_is_grown_ahead(tmp_path):
    path = tmp_path / "log.h5"
    rec = Recorder(path, EVERY_KIND, frame_dt=0.02, flush_interval_s=0.2)   # 10 frames a flush
    for k in range(35):
        rec.append(0.02 * k, every_kind_frame(k))
    with open_log(path) as log:
        assert n_frames(log) == 30 and log["A/v"].shape == (30, 3)
        assert log["_record/f8"].shape[0] > 30                           # reserved, whole flushes
        np.testing.assert_array_equal(log["A/v"][:], expected("A/v", range(30)))
    rec.close()
    with open_log(path) as log:
        assert n_frames(log) == 35 and log["_record/f8"].shape[0] == 35


def test_bad_channel_sets_rejected(tmp_path):
    with pytest.raises(DualdomeInputError, match="^channel.dtype: A/x"):
        Recorder(tmp_path / "l.h5", [Channel("A/x", dtype="U8")], frame_dt=0.1)
    with pytest.raises(DualdomeInputError, match="both channels and groups"):
        Recorder(tmp_path / "l.h5", [Channel("A/x"), Channel("A/x/y")], frame_dt=0.1)
    for bad in ("_record/x", "time/x", "A//x", "A/"):
        with pytest.raises(DualdomeInputError, match="^channel.path"):
            Channel(bad)


def test_a_format_1_log_still_reads(tmp_path):
    # Format 1, written by hand as the recorder before format 2 wrote it: one dataset per channel.
    path = tmp_path / "v1.h5"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "dualdome-run-log/1"
        f["time"] = 0.02 * np.arange(4)
        f["status"] = np.ones(1, dtype="i1")
        f["A/x"] = np.arange(12.0).reshape(4, 3)
        f["A/x"].attrs["unit"] = "m"
        f["A/phase"] = np.array([b"a", b"b", b"c", b"d"], dtype="S48")
    with open_log(path) as log:
        assert isinstance(log, h5py.File) and n_frames(log) == 4 and is_complete(log)
        assert channel_paths(log) == ["A/phase", "A/x"]
        np.testing.assert_array_equal(log["A/x"][:, 1], [1.0, 4.0, 7.0, 10.0])
        assert log["A/x"].attrs["unit"] == "m"
