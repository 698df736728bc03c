"""CSV export: every channel component becomes a column holding the log's values."""

import csv

import h5py
import numpy as np

from dualdome.outputs.export import export_csv
from dualdome.sim.recorder import LogChannel, open_log


def test_csv_holds_every_channel(standin_log, tmp_path):
    files = export_csv(standin_log, tmp_path / "csv")
    assert sorted(f.name for f in files) == ["A.csv", "B.csv"]
    with open(tmp_path / "csv" / "A.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    col = {name: i for i, name in enumerate(header)}
    phase = [r[col["vehicle/phase [text]"]] for r in rows[1:]]
    body = np.array([[x for i, x in enumerate(r) if i != col["vehicle/phase [text]"]]
                     for r in rows[1:]], dtype=float)
    col = {name: i for i, name in enumerate(h for h in header if h != "vehicle/phase [text]")}
    with open_log(standin_log) as log:
        n = log["time"].shape[0]
        assert body.shape[0] == n
        np.testing.assert_array_equal(body[:, col["time [s]"]], log["time"][:])
        np.testing.assert_array_equal(body[:, col["vehicle/omega_body.q [rad/s]"]],
                                      log["A/vehicle/omega_body"][:, 1])
        np.testing.assert_array_equal(body[:, col["display/delta_rotation.dZ [rad]"]],
                                      log["A/display/delta_rotation"][:, 2])
        np.testing.assert_array_equal(body[:, col["geometry/range [m]"]], log["A/geometry/range"][:])
        assert phase == [p.decode() for p in log["A/vehicle/phase"][:]]
        n_columns = 1 + sum(int(np.prod(log["A"][p].shape[1:], dtype=int)) for p in _datasets(log["A"]))
    assert len(header) == n_columns


def _datasets(group):
    out = []
    group.visititems(lambda name, obj: out.append(name) if isinstance(obj, (h5py.Dataset, LogChannel)) else None)
    return out
