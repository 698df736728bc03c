"""The console's soak, short (benchmarks/bench_console_soak.py for 20 s): the real console streaming
the default scenario at real time to a client that reads every frame. Prints the figures (lateness,
overruns, frames per second, CPU); asserts only behaviour: frames advance, streamed at the
protocol's >= 30 Hz (the server aims at 40: a 25 % margin), nothing crashes, the console stops cleanly."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("websockets")

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_console_soak.py"
SOAK_S = 20.0


def _bench():
    spec = importlib.util.spec_from_file_location("bench_console_soak", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_short_soak_streams_and_advances(tmp_path):
    figures = _bench().soak(SOAK_S, out_dir=tmp_path)
    print(json.dumps(figures, indent=2))
    assert figures["console_exit_status"] == 143          # stopped by SIGTERM, cleanly
    assert figures["runs"], figures
    run = figures["runs"][0]
    assert run["frames_flown"] > 0 and run["t_s"] > 0
    assert figures["frames_received_per_s"] >= 30.0
    assert figures["messages"]["errors"] == 0
    for key in ("lateness_p50_ms", "lateness_p99_ms", "overruns", "real_time_factor"):
        assert run[key] is not None, key
