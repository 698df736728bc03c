"""The report: its peaks are the log's (read back from both files and compared), it is
self-contained (no external resources), and it labels the maneuver phases."""

import math
import re

import h5py
import numpy as np

from dualdome.outputs.report import (INCH_PER_DEG, peaks_from_log, phase_intervals, read_report_peaks,
                                 write_report)
from dualdome.sim.recorder import open_log


def test_report_peaks_equal_the_log_peaks(standin_log, tmp_path):
    html_path = write_report(standin_log, tmp_path / "report.html")
    reported = read_report_peaks(html_path)
    assert len(reported) > 20
    with open_log(standin_log) as log:
        for p in reported:
            if "-" in p["channel"]:           # derived: first dataset minus second
                first, second = p["channel"].split("-")
                column = log[first][:] - log[second][:]
                assert p["peak"] == float(np.max(np.abs(column))), p["label"]
                continue
            data = log[p["channel"]][:]
            data = data.reshape(len(data), -1)
            comps = log[p["channel"]].attrs["components"].split(",") if data.shape[1] > 1 else [""]
            column = data[:, comps.index(p["component"])]
            assert p["peak"] == float(np.max(np.abs(column))), p["label"]
            assert p["t_peak"] == float(log["time"][int(np.argmax(np.abs(column)))])
    # Every station's Delta X, Y, Z and every gimbal rate are in the table.
    labels = {p["label"] for p in reported}
    for s in ("A", "B"):
        # both measures: the paper's component differences and the rotation vector
        assert {f"station {s} error (component difference B - V0) d{c}" for c in "XYZ"} <= labels
        assert {f"station {s} error (rotation V0 -> B) d{c}" for c in "XYZ"} <= labels
        assert {f"station {s} gimbal rate {g}" for g in ("alpha", "phi", "theta", "psi")} <= labels


def test_table1_limits_and_exceedances(standin_log):
    peaks = {p.label: p for p in peaks_from_log(standin_log)}
    p = peaks["vehicle A body rate p"]
    assert p.limit == 8.0 and p.limit_source == "paper Table 1"
    assert math.isclose(p.peak, 1.5 * (1 - math.exp(-6.0 / 0.5)), rel_tol=1e-9)
    assert not p.exceeded
    assert peaks["vehicle A body acceleration p_dot"].limit == 10.0
    rel = peaks["relative rate of climb"]
    assert math.isclose(rel.limit, 3000.0 * 0.3048) and rel.limit_source == "paper Table 1"


def test_report_is_self_contained_and_labels_phases(standin_log, tmp_path):
    text = write_report(standin_log, tmp_path / "r.html").read_text()
    assert text.count("data:image/png;base64,") == 5   # 2 per station + trajectories
    assert not re.search(r"""(src|href)=['"]https?:""", text)
    with open_log(standin_log) as log:
        phases = phase_intervals(log, "A", log["time"].shape[0])
    assert [name for name, _, _ in phases] == ["entry", "roll", "exit"]
    assert math.isclose(phases[1][1], 2.0, abs_tol=0.021)


def test_inch_scale_of_the_40_ft_sphere():
    # 1 deg of arc on a 20-ft radius: 240 in * pi / 180; the paper rounds it to 4 in.
    assert math.isclose(INCH_PER_DEG, 240.0 * math.pi / 180.0, rel_tol=1e-12)


def test_plot_envelope_keeps_every_extreme_in_few_points(tmp_path):
    # The figures of an hour-long run draw at most PLOT_POINTS points per line; what they keep
    # must be real samples, in time order, with every bin's minimum and maximum (so every peak).
    from dualdome.outputs.report import PLOT_POINTS, envelope

    rng = np.random.default_rng(3)
    n = 180_001
    t = np.arange(n) * 0.02
    y = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    y[123_457, 1] = 1e6                                   # a one-frame spike
    with h5py.File(tmp_path / "e.h5", "w") as f:
        f["time"], f["y"] = t, y
        env = envelope(f["y"], n, f["time"])
    assert len(env) == 3
    for i, (te, ye) in enumerate(env):
        assert len(te) <= PLOT_POINTS + 2 and np.all(np.diff(te) >= 0.0)
        rows = np.rint(te / 0.02).astype(int)
        np.testing.assert_array_equal(ye, y[rows, i])     # real samples
        assert ye.max() == y[:, i].max() and ye.min() == y[:, i].min()
        per_bin = -(-2 * n // PLOT_POINTS)
        for b in (0, 17, len(te) // 2 - 1):              # each bin's own extremes are there
            lo, hi = b * per_bin, min(n, (b + 1) * per_bin)
            assert {y[lo:hi, i].min(), y[lo:hi, i].max()} <= set(ye[2 * b:2 * b + 2])
    assert env[1][1].max() == 1e6


def _page_and_pixels(html_path):
    """The page's text without its images, and every embedded image decoded (RGBA arrays)."""
    import base64
    import io

    from PIL import Image

    text = open(html_path, encoding="utf-8").read()
    images = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", text)
    pixels = [np.asarray(Image.open(io.BytesIO(base64.b64decode(m)))) for m in images]
    return re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", text), pixels


def test_figures_drawn_by_a_child_equal_the_figures_drawn_here(standin_log, tmp_path, monkeypatch):
    """The second truth is the same report drawn wholly in this process (no fork)."""
    import dualdome.outputs.report as report

    monkeypatch.setattr(report, "_can_fork", lambda: True)
    forked = _page_and_pixels(write_report(standin_log, tmp_path / "forked.html"))
    monkeypatch.setattr(report, "_can_fork", lambda: False)
    here = _page_and_pixels(write_report(standin_log, tmp_path / "here.html"))
    assert forked[0] == here[0]
    assert len(forked[1]) == len(here[1]) >= 3
    for a, b in zip(forked[1], here[1]):
        assert a.shape == b.shape and np.array_equal(a, b)


def test_figures_a_dead_child_did_not_deliver_are_drawn_here(standin_log, tmp_path, monkeypatch):
    import os

    import dualdome.outputs.report as report

    parent = os.getpid()
    real = report._gimbal_figure

    def dies_in_the_child(*args):
        if os.getpid() != parent:
            os._exit(3)                          # the child vanishes without an answer
        return real(*args)

    monkeypatch.setattr(report, "_can_fork", lambda: False)
    here = _page_and_pixels(write_report(standin_log, tmp_path / "here.html"))
    monkeypatch.setattr(report, "_can_fork", lambda: True)
    monkeypatch.setattr(report, "_gimbal_figure", dies_in_the_child)
    rescued = _page_and_pixels(write_report(standin_log, tmp_path / "rescued.html"))
    assert rescued[0] == here[0] and "could not be drawn" not in rescued[0]
    for a, b in zip(rescued[1], here[1]):
        assert np.array_equal(a, b)
