"""The HDF5 run log: round trip of every channel with its attributes, flushing at least
once per simulated second, and a log that survives its writer being killed by SIGKILL."""

import signal
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from dualdome import __version__
from dualdome.errors import DualdomeInputError
from dualdome.sim.recorder import (FLUSHES_PER_CHUNK, Channel, Recorder, channel_paths, is_complete, n_frames,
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
        # resizable; a chunk holds FLUSHES_PER_CHUNK flushes of 10 frames
        assert ds.maxshape[0] is None and ds.chunks[0] == 10 * FLUSHES_PER_CHUNK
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
    chans = [Channel("A/x", (3,), "m", "NED"), Channel("A/y", (), "s")]
    rec = Recorder(sys.argv[1], chans, frame_dt=0.01, flush_interval_s=0.5)
    for k in range(1000):
        rec.append(0.01 * k, {"A/x": np.full(3, float(k)), "A/y": float(k)})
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
