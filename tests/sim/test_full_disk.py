"""A full disk (issue 10): a run whose --out fills up used to end in a segmentation fault after
three chained h5py tracebacks. Now it stops with one line ("no space left on ..., log readable up
to t = ... s"), exit status 1, and a log readable up to its last flush (marked incomplete) that
holds exactly what the same run writes to a disk with room. The report or replay failing for
lack of space: one line, exit status 1, no half-written file.

The small file system is a tmpfs the test mounts (root only). Elsewhere the test skips with the
reason; in CI (environment variable CI set) it fails instead: there it must run.
"""

import errno
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dualdome.errors import LogWriteError
from dualdome.sim.recorder import (STATUS_COMPLETE, STATUS_RUNNING, Channel, Recorder, channel_paths,
                                   is_complete, n_frames, open_log)

SRC = str(Path(__file__).resolve().parents[2] / "src")

SCENARIO = """
mode = "noncooperative"
duration_s = {duration}
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.5, 0.3, 0.1]
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {{north_ft = 3000.0}}
"""


def _cannot(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"CI: the full-disk test must run here, but {reason}")
    pytest.skip(reason)


@pytest.fixture
def small_fs(tmp_path):
    """``mount(size)`` mounts a tmpfs of ``size`` (e.g. "2m") and returns its folder; unmounted after."""
    mounted = []
    if os.geteuid() != 0 or shutil.which("mount") is None:
        _cannot("mounting a small tmpfs needs root (and the mount command)")

    def mount(size: str) -> Path:
        where = tmp_path / f"fs{len(mounted)}"
        where.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            _cannot(f"mount -t tmpfs failed: {proc.stderr.strip()}")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


def _run(args, timeout=300):
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "dualdome", "run", *args, "--no-progress"],
                          capture_output=True, text=True, timeout=timeout, env=env)


def _mount_label(where: Path) -> str:
    return f"{where} (tmpfs)"


# ---------------------------------------------------------------------- the recorder alone


def test_recorder_stops_at_the_first_failed_write_and_keeps_what_was_flushed(small_fs):
    fs = small_fs("600k")
    path = fs / "log.h5"
    channels = [Channel(f"A/c{i}", (3,), "m") for i in range(40)]
    rec = Recorder(path, channels, frame_dt=0.02, flush_interval_s=0.2)
    with pytest.raises(LogWriteError) as info:
        for k in range(100_000):
            rec.append(0.02 * k, {c.path: np.array([k, -k, 2 * k], float) for c in channels})
    err = info.value
    assert err.errno == errno.ENOSPC and err.what == "log"
    n = rec.n_written
    assert n > 0 and n % rec.rows_per_flush == 0
    assert err.readable_to_t == pytest.approx(0.02 * (n - 1))
    assert str(err) == (f"no space left on {_mount_label(fs)}, writing the log {path}; "
                        f"log readable up to t = {0.02 * (n - 1):g} s")
    rec.close()                         # no second error, no crash, nothing more written
    rec.close()
    with open_log(path) as log:
        assert n_frames(log) == n and log["status"][0] == STATUS_RUNNING and not is_complete(log)
        np.testing.assert_allclose(log["time"][:], 0.02 * np.arange(n))
        for c in channels:
            data = log[c.path][:]
            assert data.shape == (n, 3)
            np.testing.assert_array_equal(data[:, 1], -np.arange(n))


# ---------------------------------------------------------------------- dualdome run


@pytest.mark.parametrize("size", ["1200k", "2m", "3m"])
def test_a_run_that_fills_its_disk_ends_with_one_line_and_a_readable_log(tmp_path, small_fs, size):
    scenario = tmp_path / "run.toml"
    scenario.write_text(SCENARIO.format(duration=40.0))
    fs = small_fs(size)
    out = fs / "run"
    proc = _run([str(scenario), "--out", str(out)])
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])   # not -11 (segfault)
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    log_path = out / "log.h5"
    m = re.fullmatch(rf"dualdome run: error: no space left on {re.escape(_mount_label(fs))}, writing the log "
                     rf"{re.escape(str(log_path))}; log readable up to t = (\S+) s; report and replay skipped",
                     lines[0])
    assert m, lines[0]
    assert sorted(p.name for p in out.iterdir()) == ["log.h5"]      # no report, replay, .part or lock
    # The same run on a disk with room: the full disk's log is its first n frames, exactly.
    ref_out = tmp_path / "ref"
    ref = _run([str(scenario), "--out", str(ref_out)])
    assert ref.returncode == 0, ref.stderr
    with open_log(log_path) as log, open_log(ref_out / "log.h5") as full:
        n = n_frames(log)
        assert not is_complete(log) and log["status"][0] == STATUS_RUNNING
        assert 0 < n < n_frames(full) and n % 50 == 0                  # whole flushes (1 s at 50 Hz)
        assert log["time"][n - 1] == pytest.approx(float(m.group(1)), abs=1e-9)
        assert channel_paths(log) == channel_paths(full)
        for path in channel_paths(full):
            assert log[path].shape[0] == n, path
            np.testing.assert_array_equal(log[path][:], full[path][:n], err_msg=path)


@pytest.mark.parametrize("size", ["40k", "90k", "160k"])
def test_no_room_for_the_log_itself_ends_with_one_line_not_a_crash(tmp_path, small_fs, size):
    # The log's datasets and the SWMR start (h5py: RuntimeError "Unable to start swmr writing",
    # "File optional failed") do not fit: this is where the process used to die of SIGSEGV
    # when h5py closed the failed file at exit. A log of format 2 starts at about 95 kB and
    # grows by one flush of about 100 kB (format 1: 76 kB, then 1 MB), so 200k held a frame:
    # 90k stops it near the SWMR start, 160k at its first flush.
    scenario = tmp_path / "run.toml"
    scenario.write_text(SCENARIO.format(duration=10.0))
    fs = small_fs(size)
    out = fs / "run"
    proc = _run([str(scenario), "--out", str(out)])
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    assert proc.stderr == (f"dualdome run: error: no space left on {_mount_label(fs)}, writing the log "
                           f"{out / 'log.h5'}; no frame logged; report and replay skipped\n")
    assert not (out / ".dualdome-run.lock").exists() and not list(out.glob("*.part"))


def test_no_room_for_the_report_ends_with_one_line_and_no_part_file(tmp_path, small_fs):
    # Sized from the same run on a roomy disk: room for the log and half its report.
    scenario = tmp_path / "run.toml"
    scenario.write_text(SCENARIO.format(duration=5.0))
    roomy = tmp_path / "roomy"
    assert _run([str(scenario), "--out", str(roomy)]).returncode == 0
    log_bytes, report_bytes = (roomy / "log.h5").stat().st_size, (roomy / "report.html").stat().st_size
    fs = small_fs(f"{(log_bytes + report_bytes // 2) // 1024 + 8}k")
    out = fs / "run"
    proc = _run([str(scenario), "--out", str(out)])
    assert proc.returncode == 1, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert lines[0] == (f"dualdome run: error: no space left on {_mount_label(fs)}, writing the report "
                        f"{out / 'report.html'}; the log is complete; report and replay not written")
    assert sorted(p.name for p in out.iterdir()) == ["log.h5"]
    with open_log(out / "log.h5") as log:
        assert log["status"][0] == STATUS_COMPLETE and n_frames(log) == 251


def test_no_room_for_the_csv_export_ends_with_one_line_and_no_part_file(small_fs, capsys):
    from dualdome.cli import main

    fs = small_fs("1m")
    path = fs / "log.h5"
    channels = [Channel(f"A/c{i}", (3,), "m") for i in range(10)]
    with Recorder(path, channels, frame_dt=0.02, flush_interval_s=1.0) as rec:
        for k in range(1500):     # about 0.4 MB of HDF5; its CSV (text, 17 digits a number) over 1 MB
            rec.append(0.02 * k, {c.path: np.array([k / 7.0, -k / 3.0, k / 9.0]) for c in channels})
    assert main(["export", str(path), "--csv"]) == 1
    err = capsys.readouterr().err
    assert err == (f"dualdome export: error: no space left on {_mount_label(fs)}, writing the CSV file "
                   f"{fs / 'csv' / 'A.csv'}\n")
    assert list((fs / "csv").iterdir()) == []                   # no A.csv.part left behind
    with open_log(path) as log:
        assert is_complete(log) and n_frames(log) == 1500
