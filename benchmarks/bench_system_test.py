"""Speed of the console's system test (``dualdome systest``): one station of the default scenario.

Run: ``python3 benchmarks/bench_system_test.py [--repeats N]``; prints JSON (seconds):

* ``build_station_s``: building the station from the scenario (data files, gains, the RK4 step bound);
* ``first_test_s``: the first system test in this process (numba kernels loaded from the cache);
* ``warm_test_s``: the median of ``--repeats`` further tests, with their spread;
* ``uncached_test_s``: the median of ``--repeats`` tests with the design's figures recomputed each time
  (scipy's lsim of the transfer functions' step responses; a warm test finds them kept), the first
  test of a design that no station has used yet; beside it, interleaved, the same with the design's
  step responses at response_metrics' default 20001 samples instead of the 4001 the test uses;
* ``goal_s``: 3 s a station.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    t0 = time.perf_counter()
    from dualdome.hardware import system_test as st
    from dualdome.sim.build import make_station
    from dualdome.sim.scenario import load_scenario

    scenario = load_scenario(None)
    name = scenario.station_names[0]
    t1 = time.perf_counter()
    station = make_station(name, scenario.station(name), scenario)
    twin = st.TwinConfig.from_station(station)
    t2 = time.perf_counter()
    first = st.system_test(twin, station=name)
    t3 = time.perf_counter()

    warm = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        st.system_test(twin, station=name)
        warm.append(time.perf_counter() - start)
    uncached, fine = [], []
    for _ in range(args.repeats):          # interleaved: the machine's load falls on both alike
        for samples, into in ((4001, uncached), (20001, fine)):
            st.DESIGN_STEP_SAMPLES = samples
            st._design_figures.cache_clear()
            start = time.perf_counter()
            st.system_test(twin, station=name)
            into.append(time.perf_counter() - start)
    st.DESIGN_STEP_SAMPLES = 4001
    print(json.dumps({
        "imports_and_scenario_s": t1 - t0, "build_station_s": t2 - t1, "first_test_s": t3 - t2,
        "first_passed": first.passed, "warm_test_s": statistics.median(warm),
        "warm_test_min_max_s": [min(warm), max(warm)], "uncached_test_s": statistics.median(uncached),
        "uncached_test_min_max_s": [min(uncached), max(uncached)],
        "uncached_test_20001_samples_s": statistics.median(fine),
        "uncached_ratio_4001_to_20001": statistics.median(u / f for u, f in zip(uncached, fine)),
        "warm_to_uncached": statistics.median(warm) / statistics.median(uncached),
        "repeats": args.repeats, "goal_s": 3.0,
    }, indent=1))


if __name__ == "__main__":
    main()
