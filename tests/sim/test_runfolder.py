"""A run owns its output folder: a second live run is refused, a killed run's lock is taken
over, an unwritable folder is one line before any work, and a refused run writes nothing."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from dualdome.sim.runfolder import LOCK_NAME

SCENARIO = """
title = "owner"
mode = "noncooperative"
duration_s = {duration}
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.0, {q}, 0.0]
initial = {{mach = 0.9}}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {{north_ft = 3000.0, mach = 0.9}}
[outputs]
report = false
tacview = false
"""


def _start(tmp_path, name, out, duration, q):
    path = tmp_path / f"{name}.toml"
    path.write_text(SCENARIO.format(duration=duration, q=q))
    return subprocess.Popen([sys.executable, "-m", "dualdome", "run", str(path), "--out", str(out), "--force",
                             "--no-progress"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for_frames(log: Path, proc, timeout=120.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        if log.is_file():
            try:
                with h5py.File(log, "r", swmr=True) as f:
                    if f["time"].shape[0] > 0:
                        return
            except (OSError, KeyError):
                pass
        time.sleep(0.05)
    raise AssertionError("the first run never wrote a frame")


def test_a_second_live_run_into_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    first = _start(tmp_path, "first", out, 600.0, 0.5)
    try:
        _wait_for_frames(out / "log.h5", first)
        second = _start(tmp_path, "second", out, 2.0, 1.5)
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "in use by a live run" in lines[0] and f"process {first.pid}" in lines[0], err
        # The first run's log is still its own (its scenario, growing).
        with h5py.File(out / "log.h5", "r", swmr=True) as f:
            assert "[0.0, 0.5, 0.0]" in str(f.attrs["scenario_toml"])
    finally:
        first.kill()
        first.wait()


def test_a_killed_runs_lock_is_taken_over(tmp_path):
    out = tmp_path / "out"
    first = _start(tmp_path, "first", out, 600.0, 0.5)
    _wait_for_frames(out / "log.h5", first)
    first.send_signal(signal.SIGKILL)
    first.wait()
    assert (out / LOCK_NAME).is_file()           # left behind, but no longer held
    second = _start(tmp_path, "second", out, 1.0, 1.5)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 0, err
    with h5py.File(out / "log.h5", "r") as f:
        assert f["status"][0] == 1 and f["time"].shape[0] == 51
        assert "[0.0, 1.5, 0.0]" in str(f.attrs["scenario_toml"])


def test_a_stale_lock_file_alone_does_not_block(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_text("999999\n")      # a pid from a run long gone, nobody holds the lock
    run = _start(tmp_path, "run", out, 1.0, 1.0)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    assert not (out / LOCK_NAME).exists()          # taken over, then removed at the end


def _mount_readonly_tmpfs(where: Path) -> bool:
    if os.geteuid() != 0:
        return False
    where.mkdir()
    ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(where)], capture_output=True)
    if ok.returncode != 0:
        return False
    (where / "old").mkdir()
    (where / "old" / "log.h5").write_text("an earlier run")
    subprocess.run(["mount", "-o", "remount,ro", str(where)], check=True)
    return True


def test_read_only_out_is_one_line_before_any_work(tmp_path):
    mnt = tmp_path / "ro"
    if not _mount_readonly_tmpfs(mnt):
        if os.environ.get("CI"):
            pytest.fail("CI runs as root and must be able to mount a read-only tmpfs for this test")
        pytest.skip("needs root to mount a read-only tmpfs")
    try:
        for out, force in ((mnt / "new", False), (mnt / "old", True)):
            run = _start(tmp_path, "run", out, 1.0, 1.0) if force else None
            if run is None:
                path = tmp_path / "plain.toml"
                path.write_text(SCENARIO.format(duration=1.0, q=1.0))
                run = subprocess.Popen([sys.executable, "-m", "dualdome", "run", str(path), "--out", str(out),
                                        "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            _, err = run.communicate(timeout=120)
            assert run.returncode == 2, err
            assert len(err.strip().splitlines()) == 1 and "--out" in err, err
            assert "read-only file system" in err or "cannot create folder" in err, err
        assert (mnt / "old" / "log.h5").read_text() == "an earlier run"
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)
