"""Compare two run logs channel by channel: ``python tools/compare_logs.py BEFORE.h5 AFTER.h5``.

For every channel both logs hold (same path, same shape, same attributes: unit, frame, ...) it prints the largest difference
relative to the channel's own scale, max |a - b| / max(|a|, tiny), and exits 1 when any
exceeds ``--rtol`` (default 1e-12) or a channel is in one log only (listed, not an error
with ``--allow-missing``). Used to show that a refactoring left the default run's log as it was.

Either log may be of format 2 (one wide dataset per kind of value) or of format 1 (one h5py
dataset per channel): :func:`dualdome.sim.recorder.open_log` reads both, channel by channel.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from dualdome.sim.recorder import channel_paths, open_log


def channels(log) -> dict:
    """Every dataset of the open ``log`` by path: its channels, and ``time``, ``status``, ``events``."""
    names = channel_paths(log) + [name for name in ("time", "status", "events") if name in log]
    return {name: log[name] for name in names}


def _attr_differences(a, b) -> str:
    """The attribute names whose values differ between two datasets ("" when none)."""
    keys = sorted(set(a) | set(b))
    out = []
    for k in keys:
        if k not in a or k not in b:
            out.append(f"{k} (in one only)")
            continue
        va, vb = a[k], b[k]
        same = np.array_equal(np.asarray(va), np.asarray(vb)) if not isinstance(va, (str, bytes)) else va == vb
        if not same:
            out.append(f"{k}: {va!r} vs {vb!r}")
    return "; ".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--allow-missing", action="store_true")
    args = ap.parse_args(argv)
    with open_log(args.before) as fa, open_log(args.after) as fb:
        ca, cb = channels(fa), channels(fb)
        worst, bad = 0.0, []
        for name in sorted(set(ca) & set(cb)):
            attr_diff = _attr_differences(ca[name].attrs, cb[name].attrs)
            if attr_diff:
                bad.append(f"{name}: attributes differ: {attr_diff}")
            a, b = ca[name][()], cb[name][()]
            if a.dtype.kind not in "fiub":
                same = np.array_equal(a, b)
                if not same:
                    bad.append(f"{name}: differs")
                continue
            if a.shape != b.shape:
                bad.append(f"{name}: shape {a.shape} vs {b.shape}")
                continue
            a = a.astype(float)
            b = b.astype(float)
            scale = max(float(np.nanmax(np.abs(a))) if a.size else 0.0, 1e-300)
            both_nan = np.isnan(a) & np.isnan(b)
            d = np.where(both_nan, 0.0, np.abs(a - b))
            rel = float(np.nanmax(d)) / scale if d.size else 0.0
            worst = max(worst, rel)
            if not rel <= args.rtol:
                bad.append(f"{name}: max |a - b| / max |a| = {rel:.3g}")
        only_a = sorted(set(ca) - set(cb))
        only_b = sorted(set(cb) - set(ca))
    print(f"{len(set(ca) & set(cb))} channels compared; worst relative difference {worst:.3g}")
    for line in bad:
        print("  DIFFERENT " + line)
    for name in only_a:
        print(f"  only in {args.before}: {name}")
    for name in only_b:
        print(f"  only in {args.after}: {name}")
    missing = (only_a or only_b) and not args.allow_missing
    return 1 if bad or missing else 0


if __name__ == "__main__":
    sys.exit(main())
