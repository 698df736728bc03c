"""Security end to end: ``dualdome console --host 0.0.0.0`` (a non-loopback bind; the test connects
only through 127.0.0.1) with the real Facility. Without the token printed at start: HTTP 403 and
websocket close code 1008; with it (query, or the cookie the page gets): everything works. One client
at a time holds a vehicle's controls."""

from __future__ import annotations

import re
import time
import urllib.request

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("websockets")

from console_harness import Console, Receiver, get_json, http_get, start_run  # noqa: E402

from dualdome.console.server import TOKEN_COOKIE  # noqa: E402


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    c = Console(tmp_path_factory.mktemp("token"), host="0.0.0.0")
    try:
        yield c
    finally:
        c.stop()


def test_the_url_printed_carries_a_token(console):
    assert console.token and re.fullmatch(r"[A-Za-z0-9_-]{32}", console.token)   # token_urlsafe(24)
    assert console.url.startswith("http://0.0.0.0:")
    local = f"http://127.0.0.1:{console.port}/?token={console.token}"
    deadline = time.monotonic() + 10                 # the lines after the URL come through a reader thread
    while not any(local in line for line in console.lines) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert any(local in line for line in console.lines), console.lines


@pytest.mark.parametrize("path", ["/", "/api/status", "/api/layout", "/api/scenarios", "/static/console.js"])
def test_without_the_token_403(console, path):
    assert http_get(console.http(path, with_token=False))[0] == 403
    assert http_get(console.http(path, with_token=False) + "?token=not-it")[0] == 403


def test_websocket_without_the_token_closes_1008(console):
    for url in (console.ws(with_token=False), console.ws(with_token=False) + "?token=not-it"):
        r = Receiver(url)
        r.thread.join(10)
        assert r.closed_code == 1008
        assert r.received == []


def test_with_the_token_it_works_and_the_page_gets_the_cookie(console):
    code, _, headers = http_get(console.http("/"))
    assert code == 200
    assert headers.get("set-cookie", "").startswith(f"{TOKEN_COOKIE}={console.token}")
    assert get_json(console.http("/api/status"))["clients"] >= 0
    cookie = {"Cookie": f"{TOKEN_COOKIE}={console.token}"}
    with urllib.request.urlopen(urllib.request.Request(console.http("/api/status", with_token=False),
                                                       headers=cookie), timeout=10) as r:
        assert r.status == 200
    r = Receiver(console.ws(with_token=False), additional_headers=cookie)
    try:
        assert r.wait_for(lambda m: m["type"] == "hello")["protocol"] == 1
    finally:
        r.close()


def test_a_held_vehicle_cannot_be_claimed_by_a_second_client(console):
    first, second = Receiver(console.ws()), Receiver(console.ws())
    try:
        start_run(first)
        second.wait_for(lambda m: m["type"] == "layout")
        first_id = first.of_type("hello")[0]["client_id"]
        first.send({"type": "claim", "vehicle": "A"})
        second.wait_for(lambda m: m["type"] == "holders" and m["holders"].get("A") == first_id)
        second.send({"type": "claim", "vehicle": "A"})
        error = second.wait_for(lambda m: m["type"] == "error")
        assert f"held by client {first_id}" in error["error"]
        second.send({"type": "input", "vehicle": "A", "pitch": 0, "roll": 1, "yaw": 0, "throttle": 1})
        assert "not held by this client" in second.wait_count("error", 2)[1]["error"]
        first.send({"type": "command", "command": "stop"})
        first.wait_for(lambda m: m["type"] == "run_ended")
    finally:
        first.close()
        second.close()
