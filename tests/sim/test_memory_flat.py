"""Memory stays flat in the run's length: the recorder and the CSV export hold no more for an
hour-long log than for a short one (HDF5's chunk cache used to keep every chunk written or
read: 230 MB -> 650 MB over a 3,600 s run, 2 GB to export it).

Each measurement runs in its own process and reads that process's peak resident set size
(``ru_maxrss``), so nothing of one measurement stays in another. The full-size figures (a real
1,500 s run against a 150 s run, export of a 3,600 s log) are in benchmarks/bench_memory.py.
"""

import json
import subprocess
import sys
import textwrap

import pytest

RECORD = textwrap.dedent("""
    import json, resource, sys
    import numpy as np
    from dualdome.sim.recorder import Channel, Recorder
    seconds, path = float(sys.argv[1]), sys.argv[2]
    channels = [Channel(f"S{i // 20}/c{i}", (3,), "1") for i in range(60)]
    values = {c.path: np.full(3, 0.5) for c in channels}
    with Recorder(path, channels, frame_dt=0.02, flush_interval_s=1.0) as rec:
        for k in range(int(seconds * 50)):
            values[channels[k % 60].path] = np.full(3, float(k))
            rec.append(k * 0.02, values)
    print(json.dumps({"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
""")

EXPORT = textwrap.dedent("""
    import json, resource, sys
    from dualdome.outputs.export import export_csv
    export_csv(sys.argv[1], sys.argv[2])
    print(json.dumps({"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
""")


def _measure(script, *args):
    proc = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])["maxrss_kb"] / 1024.0


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mem")
    rss = {s: _measure(RECORD, s, folder / f"log{s:g}.h5") for s in (150.0, 1500.0)}
    return folder, rss


def test_recorder_memory_is_flat_in_run_length(logs):
    _, rss = logs
    # The old recorder grew by ~130 MB over these 1,350 extra seconds (measured: 67 -> 192 MB).
    assert rss[1500.0] <= 1.10 * rss[150.0], rss


def test_export_memory_is_flat_in_log_length(logs):
    folder, _ = logs
    from dualdome.sim.recorder import open_log

    for s in (150.0, 1500.0):
        with open_log(folder / f"log{s:g}.h5") as f:
            assert f["time"].shape[0] == int(s * 50)
    short = _measure(EXPORT, folder / "log150.h5", folder / "csv150")
    long = _measure(EXPORT, folder / "log1500.h5", folder / "csv1500")
    assert long <= 1.10 * short, (short, long)
    lines = sum(1 for _ in open(folder / "csv1500" / "S0.csv"))
    assert lines == 1500 * 50 + 1
