"""``dualdome systest``: prints one line per drive, writes the JSON it says; 0 pass, 1 fail, 2 bad input."""

import pytest

from dualdome.cli import main
from dualdome.hardware import system_test as st


def test_systest_prints_the_table_and_writes_the_result(tmp_path, capsys):
    out = tmp_path / "systest.json"
    assert main(["systest", "--station", "B", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    for name in st.DRIVES:
        assert sum(line.split()[0] == name for line in printed if line.strip()) == 1
    assert any(line.startswith("station B: PASS") for line in printed)
    results = st.load_results(out)
    assert [r.station for r in results] == ["B"] and results[0].passed is True
    assert results[0].config["twin"]["hw_dt_s"] == pytest.approx(0.02 / 4)   # the default scenario's twin
    assert sorted(p.name for p in tmp_path.iterdir()) == ["systest.json"]


def test_a_failed_check_exits_1(tmp_path, capsys, monkeypatch):
    # A tolerance no real drive can meet: the command must say FAIL and exit 1, the result still written.
    monkeypatch.setitem(st.TOLERANCES, "phase_deg", ("absolute", 0.0, "deg", "test"))
    out = tmp_path / "r.json"
    assert main(["systest", "--station", "A", "--out", str(out)]) == 1
    assert "station A: FAIL" in capsys.readouterr().out
    assert st.load_results(out)[0].passed is False


@pytest.mark.parametrize("args, field", [
    (["--station", "C"], "station"),
    (["--out", "/nonexistent-folder/x.json"], "out"),
    (["/nonexistent-scenario.toml"], "scenario"),
])
def test_bad_input_is_one_line_exit_2(args, field, tmp_path, capsys):
    assert main(["systest", *args] + ([] if "--out" in args else ["--out", str(tmp_path / "x.json")])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "x.json").exists()
