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

from ..errors import DualdomeInputError
from .recorder import channel_paths, n_frames, open_log


def _columns(log, path: str, rel: str, n: int):
    ds = log[path]
    unit = ds.attrs.get("unit", "")
    data = ds[:n]
    if data.dtype.kind == "S":          # text (the pilot's phase): written as text
        return [f"{rel} [text]"], np.array([b.decode("ascii", "replace") for b in data],
                                           dtype=object).reshape(n, 1)
    if data.ndim == 1:
        return [f"{rel} [{unit}]"], data.reshape(n, 1)
    flat = data.reshape(n, -1)
    names = [c for c in str(ds.attrs.get("components", "")).split(",") if c]
    if len(names) != flat.shape[1]:
        names = [str(i) for i in range(flat.shape[1])]
    return [f"{rel}.{c} [{unit}]" for c in names], flat


def export_csv(log_path, out_dir) -> list[Path]:
    """Write the CSV files of the run log ``log_path`` into ``out_dir``; return their paths."""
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
        t = log["time"][:n]
        for top, rels in groups.items():
            header, blocks = ["time [s]"], [t.reshape(n, 1)]
            for rel in rels:
                names, block = _columns(log, f"{top}/{rel}", rel, n)
                header += names
                blocks.append(block if block.dtype == object else block.astype(float))
            table = np.hstack([b.astype(object) for b in blocks])
            target = out_dir / f"{top}.csv"
            tmp = target.with_name(target.name + ".part")
            with open(tmp, "w", newline="") as fh:
                writer = csv.writer(fh)
                writer.writerow(header)
                writer.writerows(table.tolist())
            tmp.replace(target)
            written.append(target)
    return written
