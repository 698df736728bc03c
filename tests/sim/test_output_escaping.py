"""Strings a user writes (the scenario title, the aircraft name) cannot break the formats of
the outputs they land in: the Tacview replay is read back by pyacmi (an independent ACMI
reader) and the HTML report by the standard library's HTML parser."""

import subprocess
import sys
from html.parser import HTMLParser

import pyacmi

HOSTILE_TITLE = ("Evil, title\\n101,T=0|0|0|0|0|0,Name=Forged\\r\\n#999.0\\n0,Author=nobody\\\\\\n"
                 "<script>alert(1)</script> \\t end")

SCENARIO = f'''
title = "{HOSTILE_TITLE}"
mode = "noncooperative"
duration_s = 2.0
[vehicles.A]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.5, 0.0]
initial = {{mach = 0.9}}
[vehicles.B]
kind = "prescribed"
body_rates_rad_s = [0.0, 0.0, 0.0]
initial = {{north_ft = 3000.0, mach = 0.9}}
'''


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.scripts = 0
        self.h1 = []
        self._in_h1 = False

    def handle_starttag(self, tag, attrs):
        # The report's own data block is JSON, not a script that runs.
        self.scripts += tag == "script" and dict(attrs).get("type") != "application/json"
        self._in_h1 = tag == "h1"

    def handle_endtag(self, tag):
        self._in_h1 = False if tag == "h1" else self._in_h1

    def handle_data(self, data):
        if self._in_h1:
            self.h1.append(data)


def test_a_hostile_title_stays_inside_its_property(tmp_path):
    (tmp_path / "s.toml").write_text(SCENARIO)
    proc = subprocess.run([sys.executable, "-m", "dualdome", "run", "s.toml", "--out", "run", "--no-progress"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    acmi = pyacmi.Acmi()
    acmi.load_acmi(str(tmp_path / "run" / "replay.txt.acmi"))
    assert set(acmi.objects) == {"101", "102"}                    # no forged object
    assert all(obj.get_value("Name") != "Forged" for obj in acmi.objects.values())
    assert max(acmi.timeframes) <= 2.0 + 1e-9                    # no forged time frame
    assert acmi.author == "dualdome"                              # no forged global property
    title = acmi.title
    for piece in ("Evil", "Forged", "#999.0", "<script>", "end"):
        assert piece in title, (piece, title)
    # The report shows the title as text: no script element, the whole title in the heading.
    page = _Text()
    page.feed((tmp_path / "run" / "report.html").read_text(encoding="utf-8"))
    assert page.scripts == 0
    assert "<script>alert(1)</script>" in "".join(page.h1)
