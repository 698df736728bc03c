"""Real-time pacing (issue 13, item 1): deadline scheduling without drift, overruns counted and
logged, no catch-up burst, pause / resume / step / stop; and `dualdome run --realtime`.

The schedule is checked on a simulated clock, where every instant is known: frame k's release
time must be exactly anchor + (k - k0) P whatever the sleeps overshoot and the frames compute
(no drift), and a stall longer than a period must not be followed by frames closer together
than the computing needs (no burst).
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from dualdome.errors import DualdomeInputError
from dualdome.sim.realtime import OVERRUN, SLIP, TIMING_CHANNELS, OperatorStop, Pacer
from dualdome.sim.recorder import n_frames, open_log


class FakeClock:
    """A clock that moves only when the code under test sleeps or computes (and 1 us a read)."""

    def __init__(self, rng, overshoot_s=(0.0, 0.002)):
        self.t = 100.0
        self.rng = rng
        self.overshoot = overshoot_s

    def __call__(self):
        self.t += 1e-6
        return self.t

    def sleep(self, seconds):
        self.t += seconds + self.rng.uniform(*self.overshoot)

    def compute(self, seconds):
        self.t += seconds


def run_frames(pacer, clock, computes, first=1):
    """Frames first.. through the pacer; returns the start and end instants of each."""
    starts, ends = [], []
    for i, c in enumerate(computes):
        k = first + i
        pacer.begin(k)
        starts.append(clock.t)
        clock.compute(c)
        pacer.end(k)
        ends.append(clock.t)
    return np.array(starts), np.array(ends)


def test_release_times_are_absolute_so_the_loop_does_not_drift():
    rng = np.random.default_rng(1)
    clock = FakeClock(rng)
    pacer = Pacer(0.02, 1.0, clock=clock, sleep=clock.sleep)
    computes = rng.uniform(0.001, 0.015, 3000)     # always inside the period, with sleep overshoots up to 2 ms
    starts, ends = run_frames(pacer, clock, computes)
    anchor = ends[0]                                 # frame 1 primes; frame 2 is released at its end
    k = np.arange(2, 3001)
    releases = anchor + (k - 2) * 0.02
    late = starts[1:] - releases
    assert np.all(late >= -1e-9)                     # never early
    assert late.max() < 0.0021 + 1e-5                # at most the sleep's overshoot (+ the clock reads)
    # After 3,000 frames the loop is where the schedule says, not 3,000 overshoots behind.
    assert starts[-1] - releases[-1] < 0.0021
    s = pacer.summary()
    assert s["overruns"] == 0 and s["slips"] == 0 and s["frames"] == 2999
    assert s["lateness_p99_ms"] <= 2.1 + 0.01


def test_an_overrun_is_counted_and_the_next_frame_starts_at_once():
    rng = np.random.default_rng(2)
    clock = FakeClock(rng, (0.0, 0.0))
    pacer = Pacer(0.02, 1.0, clock=clock, sleep=clock.sleep)
    computes = [0.005] * 5 + [0.03] + [0.005] * 5     # frame 6 takes 1.5 periods
    starts, ends = run_frames(pacer, clock, computes)
    assert pacer.overruns == 1 and pacer.slips == 0
    events = pacer.take_events()
    assert [e.kind for e in events] == [OVERRUN] and "frame 6" in events[0].message
    assert events[0].t == pytest.approx(6 * 0.02)
    # Frame 7 starts as soon as frame 6 ends (late by less than a period), frame 8 is back on the grid.
    assert starts[6] == pytest.approx(ends[5], abs=1e-5)
    anchor = ends[0]
    assert starts[7] == pytest.approx(anchor + 6 * 0.02, abs=1e-5)
    assert pacer.words[2] == 1                         # the overruns so far, for the row


def test_a_stall_longer_than_a_period_slips_the_schedule_instead_of_a_burst():
    clock = FakeClock(np.random.default_rng(3), (0.0, 0.0))
    pacer = Pacer(0.02, 1.0, clock=clock, sleep=clock.sleep)
    computes = [0.005] * 5 + [0.2] + [0.005] * 10      # a 10-period stall in frame 6
    starts, ends = run_frames(pacer, clock, computes)
    assert pacer.slips == 1 and pacer.overruns == 1
    kinds = [e.kind for e in pacer.take_events()]
    assert kinds == [OVERRUN, SLIP]
    # After the stall the frames are a full period apart again: no frames run back to back.
    gaps = np.diff(starts[6:])
    assert np.all(gaps > 0.02 - 1e-5)


def test_speed_scales_the_period():
    clock = FakeClock(np.random.default_rng(4), (0.0, 0.0))
    pacer = Pacer(0.02, 4.0, clock=clock, sleep=clock.sleep)
    starts, _ = run_frames(pacer, clock, [0.001] * 50)
    np.testing.assert_allclose(np.diff(starts[1:]), 0.005, atol=1e-5)
    assert pacer.summary()["real_time_factor"] == pytest.approx(4.0, rel=0.01)


def test_pause_resume_step_and_stop():
    clock = FakeClock(np.random.default_rng(5), (0.0, 0.0))
    script = {}

    def poll(p):                        # the console's commands, by the simulated instant
        for when in sorted(list(script)):
            if clock.t >= when:
                getattr(p, script.pop(when))()

    pacer = Pacer(0.02, 1.0, poll=poll, clock=clock, sleep=clock.sleep)
    run_frames(pacer, clock, [0.001] * 3)
    pacer.pause()
    t_paused = clock.t
    script[t_paused + 1.0] = "step"      # one frame after a second of pause
    script[t_paused + 2.0] = "resume"
    starts, _ = run_frames(pacer, clock, [0.001] * 3, first=4)
    assert starts[0] >= t_paused + 1.0 and starts[0] < t_paused + 1.01     # the step: one frame
    assert starts[1] >= t_paused + 2.0 and starts[1] < t_paused + 2.01     # then held until the resume
    assert starts[2] - starts[1] == pytest.approx(0.02, abs=1e-4)          # re-anchored: no catch-up
    assert pacer.overruns == 0 and pacer.slips == 0
    assert pacer.wall_paused == pytest.approx(2.0, abs=0.02)
    pacer.stop("reset")
    with pytest.raises(OperatorStop) as info:
        pacer.begin(7)
    assert info.value.reason == "reset" and info.value.t == pytest.approx(6 * 0.02)
    assert info.value.exit_status == 0 and "operator" in str(info.value)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf, 1e6, "2"])
def test_a_bad_speed_is_refused_by_name(speed):
    with pytest.raises(DualdomeInputError, match="speed"):
        Pacer(0.02, speed)


PRESCRIBED = """
mode = "noncooperative"
duration_s = 2.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.5, 0.3, 0.1]
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {north_ft = 3000.0}
[outputs]
report = false
tacview = false
"""


def test_dualdome_run_realtime_paces_and_logs_each_frames_timing(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(PRESCRIBED)
    out = tmp_path / "run"
    result = subprocess.run([sys.executable, "-m", "dualdome", "run", str(scenario), "--realtime", "--speed", "2",
                             "--out", str(out), "--no-progress"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "real time: lateness p50" in result.stdout
    with open_log(out / "log.h5") as log:
        n = n_frames(log)
        assert n == 101
        late = log["realtime/lateness"][:n]
        compute = log["realtime/compute"][:n]
        overruns = log["realtime/overruns"][:n]
        assert log["realtime/lateness"].attrs["unit"] == "s"
        assert np.all(late >= 0.0) and np.all(np.isfinite(late))
        assert np.all(compute[1:] > 0.0)              # frame 0 is the initial condition
        assert np.all(np.diff(overruns) >= 0)          # a count so far
        from dualdome.sim.events import events_from_log
        logged = [e for e in events_from_log(log) if e.kind == OVERRUN]
        assert len(logged) == int(overruns[-1])        # every overrun is an event
    # Wall time: at speed 2 the 100 paced frames (frame 1 primes) cannot take less than 99 periods.
    wall = float(result.stdout.split(" s in ")[1].split(" s")[0])
    assert wall >= 99 * 0.01 - 0.05


def test_speed_without_realtime_and_a_bad_speed_end_with_one_line(tmp_path):
    for args in (["--speed", "2"], ["--realtime", "--speed", "0"], ["--realtime", "--speed", "nan"]):
        result = subprocess.run([sys.executable, "-m", "dualdome", "run", *args, "--duration", "1",
                                 "--out", str(tmp_path / "r"), "--no-progress"], capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 2, (args, result.stderr)
        assert len(result.stderr.strip().splitlines()) == 1 and "speed" in result.stderr
        assert not (tmp_path / "r").exists()


def test_timing_channels_are_declared_with_units():
    assert [c.unit for c in TIMING_CHANNELS] == ["s", "s", "1"]
