"""The console page in a real browser: Playwright drives Debian's Chromium against the real console.

``dualdome console`` runs as a subprocess on a free loopback port (the facility process, the web server,
a run log under a temporary folder); the tests load the page and use it as the operator would: the meters
move, start / pause / step / resume / reset / stop do what they say, aircraft A is flown with key presses
(and its roll rate in the run's log answers), a system test passes, and a screenshot is taken.

Playwright's own browser download cannot work on the facility's machines: the tests use
``/usr/bin/chromium`` (``apt-get install chromium``; ``.ci/run`` installs it). Without Playwright or
Chromium the tests skip with the reason, except in CI (the ``CI`` environment variable set), where they
fail. ``DUALDOME_CONSOLE_SCREENSHOT=docs/images/console.png`` writes the user guide's screenshot.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

try:
    from playwright.sync_api import expect, sync_playwright
except ImportError:          # the reason is given by the fixture below
    sync_playwright = None

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
START_TIMEOUT_S = 240.0      # the console's first answer: imports, the facility process, numba on an empty cache
FIRST_FRAME_TIMEOUT_MS = 240_000
UI_TIMEOUT_MS = 20_000
REPO = Path(__file__).resolve().parents[2]
DEFAULT_SCENARIO = REPO / "src" / "dualdome" / "scenarios" / "default.toml"
SCREENSHOT_ENV = "DUALDOME_CONSOLE_SCREENSHOT"


def _missing() -> str | None:
    if sync_playwright is None:
        return "playwright is not installed (python3 -m pip install '.[test]')"
    if not CHROMIUM.exists():
        return f"Debian's Chromium is not installed at {CHROMIUM} (apt-get install -y chromium)"
    return None


def _skip_or_fail(reason: str):
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _scenario_text(*, human_a: bool) -> str:
    """The default scenario, shortened to a minute, no report or Tacview file (a stop is quick); with
    ``human_a`` aircraft A is flown from the console (pilot kind "human")."""
    text = DEFAULT_SCENARIO.read_text()
    title = ("Console test: A flown from the console (human pilot), B pursues" if human_a
             else "Console test: the default scenario, 60 s")
    start = text.index("\ntitle = ")
    text = text[:start] + f'\ntitle = "{title}"' + text[text.index("\n", start + 1):]
    text = text.replace("duration_s = 150.0", "duration_s = 60.0")
    text = text.replace("report = true", "report = false").replace("tacview = true", "tacview = false")
    if human_a:
        start = text.index("[vehicles.A.pilot]")
        end = text.index("[vehicles.B]")
        text = text[:start] + '[vehicles.A.pilot]\nkind = "human"\n\n' + text[end:]
    return text


def _get_json(url: str):
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.load(r)


class Console:
    """A ``dualdome console`` subprocess on a loopback port."""

    def __init__(self, folder: Path, host: str = "127.0.0.1"):
        self.folder = folder
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}/"     # a bind on any address is reached through loopback
        scenarios = folder / "scenarios"
        scenarios.mkdir()
        (scenarios / "console_test.toml").write_text(_scenario_text(human_a=False))
        (scenarios / "human_a.toml").write_text(_scenario_text(human_a=True))
        self.scenario = scenarios / "console_test.toml"
        self.out = folder / "runs"
        self.stdout = (folder / "console.out").open("w")
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "dualdome", "console", str(self.scenario), "--host", host,
             "--port", str(self.port), "--out", str(self.out)],
            cwd=folder, stdout=self.stdout, stderr=subprocess.STDOUT, env=env)

    def wait_ready(self):
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"dualdome console exited {self.proc.returncode}:\n{self.output()}")
            try:
                _get_json(self.url + "api/status")
                return
            except OSError:
                time.sleep(0.5)
        raise AssertionError(f"dualdome console did not answer in {START_TIMEOUT_S} s:\n{self.output()}")

    def wait_ready_any_status(self):
        """Wait until the server answers HTTP at all (a 403 for want of the token counts)."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"dualdome console exited {self.proc.returncode}:\n{self.output()}")
            try:
                _get_json(self.url + "api/status")
                return
            except urllib.error.HTTPError:
                return
            except OSError:
                time.sleep(0.5)
        raise AssertionError(f"dualdome console did not answer in {START_TIMEOUT_S} s:\n{self.output()}")

    def printed_token(self) -> str:
        """The token of the URL the console printed at start (``...?token=T``)."""
        for line in self.output().splitlines():
            if "?token=" in line:
                return line.split("?token=", 1)[1].split()[0].rstrip(";)")
        raise AssertionError(f"no ?token= in the console's output:\n{self.output()}")

    def status(self) -> dict:
        return _get_json(self.url + "api/status")

    def output(self) -> str:
        self.stdout.flush()
        return (self.folder / "console.out").read_text()[-4000:]

    def close(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        self.stdout.close()


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    reason = _missing()
    if reason:
        _skip_or_fail(reason)
    c = Console(tmp_path_factory.mktemp("console"))
    try:
        c.wait_ready()
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def browser(console, tmp_path_factory):
    """A Chromium of its own (fresh user data dir), headless, for the module's pages."""
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS, headless=True, viewport={"width": 1600, "height": 1000})
        try:
            yield ctx
        finally:
            ctx.close()


@pytest.fixture
def page(browser, console):
    """The console page, connected; page errors (uncaught exceptions) fail the test."""
    pg = browser.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    sent: list[dict] = []

    def watch(ws):
        ws.on("framesent", lambda payload: sent.append(json.loads(payload)) if isinstance(payload, str) else None)

    pg.on("websocket", watch)
    pg.sent = sent
    pg.goto(console.url)
    expect(pg.get_by_test_id("conn")).to_have_text("connected", timeout=UI_TIMEOUT_MS)
    yield pg
    pg.close()
    assert not errors, f"errors on the page: {errors}"


def _select_scenario(page, stem: str):
    """Choose the scenario whose name contains ``stem`` (the facility lists file stems or names)."""
    options = page.get_by_test_id("scenario").locator("option").all_inner_texts()
    match = [o for o in options if stem in o]
    assert match, f"no scenario {stem!r} among {options}"
    page.get_by_test_id("scenario").select_option(match[0])


def _run_dir(page) -> str:
    return page.evaluate("() => { const l = window.dualdomeConsole.state.layout; return l ? l.run.run_dir : ''; }")


def _start(page, stem: str = "console_test"):
    """Start a run of scenario ``stem`` (a run going is stopped first) and wait for the new run's frames."""
    before = _run_dir(page)
    _select_scenario(page, stem)
    page.get_by_test_id("start").click()
    page.wait_for_function("(before) => { const s = window.dualdomeConsole.state; const f = s.frame; "
                           "return s.layout && s.layout.run.run_dir !== before && f && f.running && f.frame > 5 "
                           "&& f.values && Object.keys(f.values).length > 0; }",
                           arg=before, timeout=FIRST_FRAME_TIMEOUT_MS)
    expect(page.get_by_test_id("run-state")).to_have_text("running", timeout=UI_TIMEOUT_MS)


def _frame(page) -> int:
    return int(page.get_by_test_id("frame").inner_text())


def _sim_t(page) -> float:
    return page.evaluate("() => window.dualdomeConsole.state.frame.t_s")


def _wait_frame_change(page, frame: int, timeout_s: float = 10.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        now = _frame(page)
        if now != frame:
            return now
        time.sleep(0.05)
    raise AssertionError(f"the frame stayed at {frame} for {timeout_s} s")


def test_page_shows_every_servo_and_the_meters_move(page, console):
    _start(page)
    layout = page.evaluate("() => window.dualdomeConsole.state.layout")
    for station in layout["stations"]:
        name = station["name"]
        rows = page.locator(f'[data-testid="station-{name}"] tr.servo')
        assert rows.count() == len(layout["servos"][name]), "one meter per servo of the layout"
        for d in layout["servos"][name]:
            row = page.get_by_test_id(f"servo-{name}-{d['name']}")
            if d["actual"] is None:
                expect(row).to_contain_text("not modelled")
    reads = []
    for _ in range(2):
        reads.append({k: page.get_by_test_id(k).inner_text()
                      for k in ("t-s", "frame", "A-dX-deg", "A-alt", "B-alpha", "A-heading")})
        time.sleep(1.5)
    assert float(reads[1]["t-s"]) > float(reads[0]["t-s"])
    moved = [k for k in reads[0] if reads[0][k] != reads[1][k]]
    assert "A-dX-deg" in moved or "A-alt" in moved, f"the meters did not move: {reads}"
    # The page's numbers are the frame's SI values converted: altitude in ft, ΔX in deg and in.
    f = page.evaluate("() => window.dualdomeConsole.state.frame.values")
    shown_ft = float(page.get_by_test_id("A-alt").inner_text().replace(",", ""))
    assert abs(shown_ft - f["A/vehicle/altitude"] / 0.3048) < 2000.0   # a frame or a few later
    ipd = page.evaluate("() => window.dualdomeConsole.inchPerDeg()")
    assert ipd == pytest.approx(240.0 * math.pi / 180.0, rel=0.01)     # 20-ft sphere radius: 4.19 in/deg
    # Timing and status reach the page.
    assert page.get_by_test_id("overruns").inner_text() != "—"
    assert page.get_by_test_id("lat99").inner_text() != "—"


def test_attitude_on_the_page_is_frames_euler321(page):
    """The page's roll / pitch / heading from the quaternion agree with frames.euler321_from_quat."""
    from dualdome.frames import euler321_from_quat, quat_from_euler321
    rng = np.random.default_rng(13)
    for _ in range(50):
        phi, theta, psi = rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        q = quat_from_euler321(phi, theta, psi)
        want = euler321_from_quat(q)
        got = page.evaluate("(q) => window.dualdomeConsole.euler321FromQuat(q)", [float(x) for x in q])
        assert got[0] == pytest.approx(want[0], abs=1e-9)
        assert got[1] == pytest.approx(want[1], abs=1e-9)
        assert math.cos(got[2] - want[2]) == pytest.approx(1.0, abs=1e-12)   # heading shown in [0, 360)


def test_start_pause_step_resume_reset_stop(page, console):
    _start(page)
    page.get_by_test_id("pause").click()
    expect(page.get_by_test_id("run-state")).to_have_text("paused", timeout=UI_TIMEOUT_MS)
    time.sleep(0.3)
    held = _frame(page)
    time.sleep(1.0)
    assert _frame(page) == held, "a paused run's frame stays"
    page.get_by_test_id("step").click()
    assert _wait_frame_change(page, held) == held + 1, "step: one frame"
    expect(page.get_by_test_id("run-state")).to_have_text("paused")
    page.get_by_test_id("resume").click()
    expect(page.get_by_test_id("run-state")).to_have_text("running", timeout=UI_TIMEOUT_MS)
    assert _wait_frame_change(page, held + 1) > held + 1
    run_dir = page.locator("#run-dir").inner_text()
    t_before = _sim_t(page)
    time.sleep(1.0)
    page.get_by_test_id("reset").click()
    expect(page.locator("#run-dir")).not_to_have_text(run_dir, timeout=FIRST_FRAME_TIMEOUT_MS)   # a new run folder
    page.wait_for_function("(t) => { const f = window.dualdomeConsole.state.frame; "
                           "return f && f.running && f.t_s < t; }", arg=t_before + 0.5, timeout=UI_TIMEOUT_MS)
    expect(page.get_by_test_id("events")).to_contain_text("reset", timeout=UI_TIMEOUT_MS)
    page.get_by_test_id("stop").click()
    expect(page.get_by_test_id("run-state")).to_have_text("stopped", timeout=UI_TIMEOUT_MS)
    expect(page.get_by_test_id("events")).to_contain_text("stopped", timeout=UI_TIMEOUT_MS)


def test_page_passes_the_token_on(browser, console):
    """Loaded with ?token=, the page opens /ws?token= and asks /api/status?token= (loopback accepts it)."""
    pg = browser.new_page()
    urls: list[str] = []
    pg.on("websocket", lambda ws: urls.append(ws.url))
    pg.on("request", lambda r: urls.append(r.url))
    pg.goto(console.url + "?token=abc123")
    expect(pg.get_by_test_id("conn")).to_have_text("connected", timeout=UI_TIMEOUT_MS)
    pg.wait_for_timeout(2500)          # the status poll runs every 2 s
    pg.close()
    assert any("/ws?token=abc123" in u for u in urls), urls
    assert any("/api/status?token=abc123" in u for u in urls), urls


def test_reconnects_after_the_socket_drops(page):
    page.evaluate("() => window.dualdomeConsole.state.ws.close()")
    expect(page.get_by_test_id("conn")).to_contain_text("disconnected", timeout=UI_TIMEOUT_MS)
    expect(page.get_by_test_id("conn")).to_have_text("connected", timeout=UI_TIMEOUT_MS)


def test_page_with_the_token_on_a_non_loopback_bind(browser, console, tmp_path):
    """Bound to every address, the console wants its token: the page opened with the printed URL's
    ?token= connects; without it the server answers 403. (Only loopback traffic: the test connects
    through 127.0.0.1.)"""
    c = Console(tmp_path, host="0.0.0.0")
    try:
        c.wait_ready_any_status()
        token = c.printed_token()
        pg = browser.new_page()
        response = pg.goto(c.url)
        assert response.status == 403, "no token, no page"
        pg.goto(c.url + "?token=" + token)
        expect(pg.get_by_test_id("conn")).to_have_text("connected", timeout=UI_TIMEOUT_MS)
        pg.wait_for_timeout(2500)              # the page's /api/status poll carries the token too
        expect(pg.locator("#clients")).not_to_have_text("—")
        pg.close()
    finally:
        c.close()


def _inputs(page, vehicle=None):
    return [m for m in page.sent if m.get("type") == "input" and (vehicle is None or m.get("vehicle") == vehicle)]


def _roll_rates(run_dir: Path):
    from dualdome.sim.recorder import open_log
    with open_log(run_dir / "log.h5") as log:
        return log["time"][()], log["A/vehicle/omega_body"][()][:, 0]


def test_fly_a_with_the_keyboard_and_the_log_answers(page, console):
    _start(page, "human_a")
    page.keyboard.down("ArrowRight")          # not held yet: nothing may be sent
    page.wait_for_timeout(300)
    page.keyboard.up("ArrowRight")
    assert not _inputs(page), "input sent for a vehicle this page does not hold"
    page.get_by_test_id("claim-A").click()
    expect(page.get_by_test_id("claim-A")).to_have_text("release A", timeout=UI_TIMEOUT_MS)
    page.wait_for_timeout(1000)               # centred stick
    windows = {}
    for key, sign in (("ArrowRight", +1), ("a", -1)):
        t0 = _sim_t(page)
        n0 = len(_inputs(page, "A"))
        page.keyboard.down(key)
        page.wait_for_timeout(1000)
        page.keyboard.up(key)
        t1 = _sim_t(page)
        held = _inputs(page, "A")[n0:]
        assert len(held) >= 15, f"{len(held)} input messages in a second of {key}: the page sends at ~40 Hz"
        assert max(sign * m["roll"] for m in held) == pytest.approx(1.0), "full stick while the key is held"
        windows[key] = (t0, t1, sign)
        page.wait_for_timeout(1500)           # the stick returns to centre, the roll rate settles
        assert _inputs(page, "A")[-1]["roll"] == 0.0, "the stick returns to centre when the key is released"
    page.get_by_test_id("claim-A").click()    # release
    expect(page.get_by_test_id("claim-A")).to_have_text("take controls of A", timeout=UI_TIMEOUT_MS)
    run_dir = Path(page.locator("#run-dir").inner_text())
    page.get_by_test_id("stop").click()
    expect(page.get_by_test_id("run-state")).to_have_text("stopped", timeout=UI_TIMEOUT_MS)
    deadline = time.monotonic() + 30
    while True:                                # the facility closes the log as the run stops
        try:
            t, p = _roll_rates(run_dir)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)
    for key, (t0, t1, sign) in windows.items():
        during = p[(t >= t0) & (t <= t1 + 0.5)]
        assert during.size, f"no frames logged while {key} was held"
        peak = during[np.argmax(sign * during)]      # the extreme of p in the key's direction
        assert sign * peak > 0.3, f"{key}: roll rate p peaked at {peak:.3f} rad/s, want {sign:+d} x > 0.3 rad/s"


def _run_systest(page, station: str = "A"):
    """Pause the run, press the station's system test button, wait for its verdict, resume."""
    page.get_by_test_id("pause").click()
    expect(page.get_by_test_id("run-state")).to_have_text("paused", timeout=UI_TIMEOUT_MS)
    page.get_by_test_id(f"systest-{station}").click()
    result = page.get_by_test_id(f"systest-result-{station}")
    expect(result).not_to_contain_text("running", timeout=FIRST_FRAME_TIMEOUT_MS)   # a verdict or a refusal
    verdict = page.get_by_test_id(f"systest-verdict-{station}").inner_text()
    page.get_by_test_id("resume").click()
    expect(page.get_by_test_id("run-state")).to_have_text("running", timeout=UI_TIMEOUT_MS)
    return verdict, result


def test_system_test_passes(page, console):
    _start(page)
    verdict, result = _run_systest(page)
    assert verdict.startswith("PASS"), verdict
    rows = result.locator("table tbody tr")
    assert rows.count() >= 4, "one row per drive"
    assert "PASS" in rows.first.inner_text()


def test_screenshot(page, console, tmp_path):
    """The page as the user guide shows it: a run under way, A flown from the keyboard, a system
    test's table."""
    _start(page, "human_a")
    page.wait_for_timeout(8000)               # some history on the strip charts
    _run_systest(page)
    page.get_by_test_id("claim-A").click()
    expect(page.get_by_test_id("claim-A")).to_have_text("release A", timeout=UI_TIMEOUT_MS)
    page.keyboard.down("ArrowRight")
    page.keyboard.down("s")
    page.wait_for_timeout(1500)
    page.evaluate("() => window.scrollTo(0, 0)")   # the sticky control bar at the top of a full-page shot
    shot = tmp_path / "console.png"
    page.screenshot(path=str(shot), full_page=True)
    page.keyboard.up("ArrowRight")
    page.keyboard.up("s")
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if os.environ.get(SCREENSHOT_ENV):
        dest = Path(os.environ[SCREENSHOT_ENV])
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, dest)


def test_page_says_disconnected_when_the_console_goes(page, console):
    """Last: the console stops; the page shows it is disconnected (and keeps trying)."""
    console.close()
    expect(page.get_by_test_id("conn")).to_contain_text("disconnected", timeout=UI_TIMEOUT_MS)
