"""Run log -> CSV, for those who want a spreadsheet.

One CSV per top-level group of the log (one per vehicle/station name, e.g. ``A.csv``,
``B.csv``), one row per frame. The first column is ``time [s]``; a scalar channel is one
column ``<path> [<unit>]``, a vector channel one column per component,
``<path>.<component> [<unit>]`` (path relative to the group, e.g.
``vehicle/omega_body.p [rad/s]``); a text channel (the pilot's phase) is ``<path> [text]``.
Numbers are written with full double precision (Python's shortest round-trip repr).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import DualdomeInputError, LogWriteError
from ..sim.recorder import channel_paths, n_frames, open_log


ROWS_PER_BLOCK = 1000     # frames read and written at a time: memory stays flat in the log's length


def _header(log, path: str, rel: str) -> list[str]:
    ds = log[path]
    unit = ds.attrs.get("unit", "")
    if ds.dtype.kind == "S":            # text (the pilot's phase): written as text
        return [f"{rel} [text]"]
    if ds.ndim == 1:
        return [f"{rel} [{unit}]"]
    width = int(np.prod(ds.shape[1:]))
    names = [c for c in str(ds.attrs.get("components", "")).split(",") if c]
    if len(names) != width:
        names = [str(i) for i in range(width)]
    return [f"{rel}.{c} [{unit}]" for c in names]


def _block(ds, start: int, stop: int) -> np.ndarray:
    """Rows ``start:stop`` of one channel, one column per component (text as Python str)."""
    data = ds[start:stop]
    if data.dtype.kind == "S":
        return np.array([b.decode("ascii", "replace") for b in data], dtype=object).reshape(-1, 1)
    return data.reshape(stop - start, -1).astype(float)


def export_csv(log_path, out_dir) -> list[Path]:
    """Write the CSV files of the run log ``log_path`` into ``out_dir``; return their paths.

    The log is read and written ``ROWS_PER_BLOCK`` frames at a time, so an hour-long log
    exports in the memory of a few thousand rows.
    """
    out_dir = Path(out_dir)
    written = []
    with open_log(log_path) as log:
        n = n_frames(log)
        groups: dict[str, list[str]] = {}
        for path in channel_paths(log):
            top, _, rel = path.partition("/")
            groups.setdefault(top, []).append(rel)
        if not groups:
            raise DualdomeInputError(f"log: {log_path} holds no channels")
        out_dir.mkdir(parents=True, exist_ok=True)     # only once the log is known to be one
        time = log["time"]
        for top, rels in groups.items():
            datasets = [log[f"{top}/{rel}"] for rel in rels]
            header = ["time [s]"] + [name for rel in rels for name in _header(log, f"{top}/{rel}", rel)]
            target = out_dir / f"{top}.csv"
            tmp = target.with_name(target.name + ".part")
            try:
                with open(tmp, "w", newline="") as fh:
                    writer = csv.writer(fh)
                    writer.writerow(header)
                    for start in range(0, n, ROWS_PER_BLOCK):
                        stop = min(n, start + ROWS_PER_BLOCK)
                        blocks = [time[start:stop].reshape(-1, 1)] + [_block(ds, start, stop) for ds in datasets]
                        if any(b.dtype == object for b in blocks):
                            table = np.hstack([b.astype(object) for b in blocks])
                        else:
                            table = np.hstack(blocks)
                        # tolist() gives Python floats: the csv module writes their shortest round-trip repr.
                        writer.writerows(table.tolist())
                tmp.replace(target)
            except BaseException as exc:      # a full disk, a signal: no half-written CSV is left
                tmp.unlink(missing_ok=True)
                if isinstance(exc, OSError):
                    raise LogWriteError(target, exc.errno, what="CSV file", strerror=exc.strerror or str(exc)) \
                        from None
                raise
            written.append(target)
    return written
