"""The console's web server: the page, ``/api/*`` and the websocket ``/ws`` (FastAPI on uvicorn).

The server never runs simulation code: the facility process (:mod:`dualdome.console.facility`) flies
the run and publishes its latest frame in shared memory; the server reads that frame, streams it to
every client and passes the operator's commands on. Nothing a client sends can stop or slow the
loop: every message is validated (:mod:`dualdome.console.messages`), rate-limited per client, and
what reaches the facility is a small, already checked dict.

The server's asyncio tasks:

* one frame reader: :meth:`Facility.snapshot` at :data:`FRAME_POLL_HZ`; a frame that changed is
  encoded once and put in every client's latest-value slot (a slow client skips frames, nothing
  queues);
* one message drain: :meth:`Facility.messages` every :data:`MESSAGE_POLL_S`, each message broadcast;
* per client, a sender (the client's outbox of messages, then the latest frame if it is newer than
  the one it sent) and the websocket's own receive loop.

Security (docs/console.md, "Security"): a loopback bind needs no token and answers only requests
whose ``Host`` is a loopback name (no DNS rebinding); any other bind needs the token, by
``?token=``, the cookie the page gets when it was loaded with the token, or an
``Authorization: token ...`` header, on every path but ``/healthz``: without it HTTP 403, websocket
close code 1008. A websocket whose ``Origin`` is another site is closed with 1008 too.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import ipaddress
import itertools
import json
import logging
import math
import os
import secrets
import signal
import socket
import time
from pathlib import Path
from urllib.parse import urlsplit

from fastapi import FastAPI, Request, WebSocket
from fastapi.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.websockets import WebSocketDisconnect, WebSocketState

from ..errors import DualdomeInputError
from .messages import (ClaimMessage, CommandMessage, ConfigureMessage, InputMessage, MessageError,
                       ReleaseMessage, SpeedMessage, SystestMessage, parse_message)

PROTOCOL_VERSION = 1
STATIC_DIR = Path(__file__).resolve().parent / "static"
FRAME_POLL_HZ = 40.0            # Hz: the frame reader's rate (frames stream at >= 30 Hz)
MESSAGE_POLL_S = 0.02           # s: the facility-message drain's period
INPUT_RATE_HZ = 100.0           # Hz: stick inputs passed on per client (a page sends 30-50 Hz)
INPUT_BURST = 20                # inputs: the bucket's depth (a gamepad's burst after a stall)
COMMAND_RATE_HZ = 20.0          # Hz: facility-bound commands per client (a person clicks far slower)
COMMAND_BURST = 20              # commands: the bucket's depth
MESSAGE_RATE_HZ = 500.0         # Hz: any message per client; beyond it refused before parsing
MESSAGE_BURST = 1000            # messages: the bucket's depth
OUTBOX_MESSAGES = 1000          # messages queued for one client; past it the oldest are dropped
OUTBOX_HIGH = 200               # messages queued: above it the client's next message waits (backpressure)
YIELD_EVERY = 32                # messages read from one client between two yields to the event loop
MAX_CLIENTS = 16                # websocket clients at once; one more is closed with 1013
DROP_REPORT_S = 1.0             # s: a client is told of its dropped inputs at most this often
WS_MAX_BYTES = 1 << 20          # bytes: uvicorn closes a connection sending a larger message (1009)
TOKEN_COOKIE = "dualdome_console_token"
LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
DEFAULT_PORT = 8765
LOG = logging.getLogger("dualdome.console")


class TokenBucket:
    """A rate limit: at most ``rate_hz`` events a second on average, ``burst`` at once.

    Parameters
    ----------
    rate_hz : refill rate, Hz (events per second)
    burst : the bucket's depth, a count of events
    clock : monotonic time source, s (tests pass their own)
    """

    def __init__(self, rate_hz: float, burst: int, clock=time.monotonic):
        self.rate_hz = float(rate_hz)
        self.burst = float(burst)
        self._clock = clock
        self._tokens = float(burst)
        self._t = clock()

    def take(self) -> bool:
        """Whether one more event is allowed now (and count it)."""
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._t) * self.rate_hz)
        self._t = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False


class Client:
    """One websocket client: its id, outbox, latest-frame mark, rate limits and counters.

    Parameters
    ----------
    client_id : the id the server gave it (a name, shown to the other clients as a holder)
    websocket : its connection
    """

    def __init__(self, client_id: str, websocket: WebSocket):
        self.client_id = client_id
        self.websocket = websocket
        self.outbox: collections.deque[str] = collections.deque(maxlen=OUTBOX_MESSAGES)
        self.wake = asyncio.Event()
        self.frame_sent = -1                 # the hub's frame sequence number last sent
        self.messages = TokenBucket(MESSAGE_RATE_HZ, MESSAGE_BURST)
        self.commands = TokenBucket(COMMAND_RATE_HZ, COMMAND_BURST)
        self.inputs = TokenBucket(INPUT_RATE_HZ, INPUT_BURST)
        self.rejected = 0                    # messages refused (count)
        self.dropped_inputs = 0              # inputs over the rate limit (count)
        self.dropped_reported = 0            # dropped inputs already reported (count)
        self.drop_report_t = -math.inf       # s, monotonic: when they were last reported

    def post(self, text: str) -> None:
        """Queue the JSON ``text`` for this client (its sender sends it next)."""
        self.outbox.append(text)
        self.wake.set()


def encode(message: dict) -> str:
    """``message`` as compact JSON text; a non-finite float becomes ``null`` (JSON has no NaN, and
    the page's ``JSON.parse`` refuses one), a numpy value its Python value."""
    try:
        return json.dumps(message, separators=(",", ":"), allow_nan=False, default=_plain)
    except ValueError:
        return json.dumps(_finite(message), separators=(",", ":"), allow_nan=False, default=_plain)


def _plain(value):
    tolist = getattr(value, "tolist", None)      # numpy arrays and scalars
    if tolist is not None:
        return _finite(tolist())
    raise TypeError(f"{type(value).__name__} is not JSON")


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    tolist = getattr(value, "tolist", None)
    return _finite(tolist()) if tolist is not None else value


class ConsoleHub:
    """The server's state between the facility and its websocket clients.

    Parameters
    ----------
    facility : the :class:`~dualdome.console.facility.Facility` (or an object with its methods:
        ``send``, ``messages``, ``snapshot``, ``status``, ``layout``, ``scenarios``, ``laws``)
    """

    def __init__(self, facility):
        self.facility = facility
        self.clients: dict[str, Client] = {}
        self.holders: dict[str, str | None] = {}
        self.layout: dict | None = None
        self.rejected_messages = 0           # count, since the server started
        self.dropped_inputs = 0              # count, since the server started
        self.frame_text: str | None = None   # the latest frame, encoded once for every client
        self.frame_seq = 0                   # count of distinct frames read
        self._frame_key = None
        self._ids = itertools.count(1)
        self._tasks: list[asyncio.Task] = []
        self._set_layout(self._call("layout"))

    # --- the facility side -------------------------------------------------------------------

    def _call(self, name: str, *args, default=None):
        """``facility.name(*args)``; an exception is logged, never raised into the server."""
        try:
            return getattr(self.facility, name)(*args)
        except Exception as exc:          # the facility process died or answered nonsense
            LOG.warning("facility.%s failed: %s", name, exc)
            return default

    def start(self) -> None:
        """Start the frame reader and the message drain (inside the server's event loop)."""
        self._tasks = [asyncio.create_task(self._read_frames(), name="console-frames"),
                       asyncio.create_task(self._drain_messages(), name="console-messages")]

    async def stop(self) -> None:
        """Stop the hub's tasks."""
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks = []

    async def _read_frames(self) -> None:
        period = 1.0 / FRAME_POLL_HZ
        loop = asyncio.get_running_loop()
        deadline = loop.time()
        while True:
            self.poll_frame()
            # Deadline ticks: the poll's own time does not slow the rate; after a stall the next
            # tick is the next one in the future, not a burst.
            deadline += period
            now = loop.time()
            if deadline < now:
                deadline = now + period
            await asyncio.sleep(deadline - now)

    def poll_frame(self) -> bool:
        """Read the facility's latest frame; if it changed, encode it and wake every client.
        Returns whether it changed. With no client connected nothing is read (a client that
        connects gets the frame at the next poll)."""
        if not self.clients:
            self._frame_key = None
            return False
        snap = self._call("snapshot")
        if not snap:
            return False
        key = (snap.get("frame"), snap.get("t_s"), snap.get("running"), snap.get("paused"))
        if key == self._frame_key:
            return False
        self._frame_key = key
        self.frame_text = encode({"type": "frame", **snap})
        self.frame_seq += 1
        for client in self.clients.values():
            client.wake.set()
        return True

    async def _drain_messages(self) -> None:
        while True:
            self.drain_messages()
            await asyncio.sleep(MESSAGE_POLL_S)

    def drain_messages(self) -> int:
        """Broadcast every message the facility sent since the last call; returns their count."""
        messages = self._call("messages", default=[]) or []
        for message in messages:
            if isinstance(message, dict) and message.get("type") == "layout":
                self._set_layout(message)
            self.broadcast(message)
        return len(messages)

    def _set_layout(self, layout: dict | None) -> None:
        """A new run's layout: the vehicles that can be held are its vehicles; a holder of a
        vehicle the new run still has keeps it."""
        self.layout = layout
        names = [v["name"] for v in (layout or {}).get("vehicles", [])]
        holders = {name: self.holders.get(name) for name in names}
        changed = holders != self.holders
        self.holders = holders
        if changed:
            self.broadcast_holders()

    # --- the clients' side -------------------------------------------------------------------

    def broadcast(self, message: dict) -> None:
        """Send ``message`` to every client."""
        text = encode(message)
        for client in self.clients.values():
            client.post(text)

    def broadcast_holders(self) -> None:
        """Tell every client who holds which vehicle's controls."""
        self.broadcast({"type": "holders", "holders": dict(self.holders)})

    def connect(self, websocket: WebSocket) -> Client:
        """Register the client on ``websocket`` (its accepted connection) and queue its hello (and the
        present layout)."""
        client = Client(f"c{next(self._ids)}", websocket)
        self.clients[client.client_id] = client
        client.post(encode({"type": "hello", "protocol": PROTOCOL_VERSION, "client_id": client.client_id,
                            "scenarios": self._call("scenarios", default=[]),
                            "laws": self._call("laws", default=[]), "holders": dict(self.holders)}))
        if self.layout is not None:
            client.post(encode(self.layout))
        return client

    def disconnect(self, client: Client) -> None:
        """Forget ``client``; the vehicles it held are released."""
        self.clients.pop(client.client_id, None)
        released = [v for v, holder in self.holders.items() if holder == client.client_id]
        for vehicle in released:
            self.holders[vehicle] = None
        if released:
            self.broadcast_holders()

    def refuse(self, client: Client, error: str) -> None:
        """Answer ``client`` with an error message whose text is ``error`` (one line) and count it."""
        client.rejected += 1
        self.rejected_messages += 1
        client.post(encode({"type": "error", "error": error, "rejected": client.rejected}))

    def receive(self, client: Client, raw: str | bytes) -> None:
        """Act on ``raw``, one websocket message from ``client`` (text, or binary: refused)."""
        if not client.messages.take():
            self.refuse(client, f"too many messages: more than {MESSAGE_RATE_HZ:g} a second, refused unread")
            return
        try:
            message = parse_message(raw)
        except MessageError as exc:
            self.refuse(client, str(exc))
            return
        error = self._act(client, message)
        if error:
            self.refuse(client, error)

    def _act(self, client: Client, message) -> str | None:
        """Carry a valid message out; returns the error line when it is refused."""
        if isinstance(message, InputMessage):
            return self._input(client, message)
        if isinstance(message, ClaimMessage):
            return self._claim(client, message.vehicle)
        if isinstance(message, ReleaseMessage):
            return self._release(client, message.vehicle)
        command = self._facility_command(message)
        if isinstance(command, str):
            return command
        if not client.commands.take():
            return f"too many commands: more than {COMMAND_RATE_HZ:g} a second"
        self._call("send", command)
        return None

    def _facility_command(self, message) -> dict | str:
        """The facility's command dict for a command, configure, speed or systest message, or the
        error line when the present run cannot take it."""
        if isinstance(message, CommandMessage):
            command = {"command": message.command}
            if message.scenario is not None:
                names = self._call("scenarios", default=[]) or []
                if message.scenario not in names:
                    return f"scenario: unknown {message.scenario!r}; one of {', '.join(names)}"
                command["scenario"] = message.scenario
            return command
        if isinstance(message, SpeedMessage):
            return {"command": "speed", "speed": message.speed}
        if isinstance(message, ConfigureMessage):
            if (error := self._unknown_station(message.station)):
                return error
            command = {"command": "configure", "station": message.station}
            if message.drive_law is not None:
                laws = self._call("laws", default=[]) or []
                if message.drive_law not in laws:
                    return f"drive_law: unknown {message.drive_law!r}; one of {', '.join(laws)}"
                command["drive_law"] = message.drive_law
            if message.gain_rad_s is not None:
                command["gain_rad_s"] = message.gain_rad_s
            return command
        if isinstance(message, SystestMessage):
            if (error := self._unknown_station(message.station)):
                return error
            command = {"command": "systest", "station": message.station}
            if message.drive is not None:
                command["drive"] = message.drive
            return command
        return f"message type {type(message).__name__} is not handled"   # a model added without a case

    def _unknown_station(self, station: str) -> str | None:
        if self.layout is None:
            return None                   # no run yet: the facility checks it against the scenario
        names = [s["name"] for s in self.layout.get("stations", [])]
        return None if station in names else f"station: unknown {station!r}; one of {', '.join(names)}"

    def _claim(self, client: Client, vehicle: str) -> str | None:
        if vehicle not in self.holders:
            return self._no_vehicle(vehicle)
        holder = self.holders[vehicle]
        if holder == client.client_id:
            return None
        if holder is not None:
            return f"claim: vehicle {vehicle!r} is held by client {holder}"
        self.holders[vehicle] = client.client_id
        self.broadcast_holders()
        return None

    def _release(self, client: Client, vehicle: str) -> str | None:
        if vehicle not in self.holders:
            return self._no_vehicle(vehicle)
        if self.holders[vehicle] != client.client_id:
            return f"release: vehicle {vehicle!r} is not held by this client"
        self.holders[vehicle] = None
        self.broadcast_holders()
        return None

    def _no_vehicle(self, vehicle: str) -> str:
        if not self.holders:
            return f"vehicle: unknown {vehicle!r}: no run yet"
        return f"vehicle: unknown {vehicle!r}; one of {', '.join(self.holders)}"

    def _input(self, client: Client, message: InputMessage) -> str | None:
        vehicle = message.vehicle
        if vehicle not in self.holders:
            return self._no_vehicle(vehicle)
        if self.holders[vehicle] != client.client_id:
            return f"input: vehicle {vehicle!r} is not held by this client (claim it first)"
        pilot = self._pilot_kind(vehicle)
        if pilot != "human":
            return f"input: vehicle {vehicle!r} is flown by its {pilot!r} pilot, not a human one"
        if not client.inputs.take():
            client.dropped_inputs += 1
            self.dropped_inputs += 1
            self._report_drops(client)
            return None
        self._call("send", {"command": "input", "vehicle": vehicle, "pitch": message.pitch,
                            "roll": message.roll, "yaw": message.yaw, "throttle": message.throttle})
        return None

    def _pilot_kind(self, vehicle: str) -> str | None:
        for v in (self.layout or {}).get("vehicles", []):
            if v.get("name") == vehicle:
                return v.get("pilot")
        return None

    def _report_drops(self, client: Client) -> None:
        """Tell a client its inputs are being dropped, at most once every :data:`DROP_REPORT_S`."""
        now = time.monotonic()
        if now - client.drop_report_t < DROP_REPORT_S:
            return
        client.drop_report_t = now
        new = client.dropped_inputs - client.dropped_reported
        client.dropped_reported = client.dropped_inputs
        client.post(encode({"type": "error", "error": f"input: {new} inputs dropped, more than "
                            f"{INPUT_RATE_HZ:g} a second", "rejected": client.rejected,
                            "dropped_inputs": client.dropped_inputs}))

    async def send_loop(self, client: Client) -> None:
        """Send ``client`` its queued messages, then the latest frame when it has not had it;
        returns when the connection is gone."""
        websocket = client.websocket
        while True:
            await client.wake.wait()
            client.wake.clear()
            while client.outbox:
                await websocket.send_text(client.outbox.popleft())
            if self.frame_seq != client.frame_sent and self.frame_text is not None:
                seq, text = self.frame_seq, self.frame_text
                await websocket.send_text(text)
                client.frame_sent = seq

    def status(self) -> dict:
        """The ``/api/status`` body: the facility's status with the server's own counts."""
        body = dict(self._call("status", default={}) or {})
        body.update(clients=len(self.clients), rejected_messages=self.rejected_messages,
                    dropped_inputs=self.dropped_inputs)
        return body


# --- the web app -------------------------------------------------------------------------------


def _host_name(host_header: str) -> str:
    """The host name of a ``Host`` header (``name:port``, ``[v6]:port``), lower case."""
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _token_of(query: dict, cookies: dict, headers) -> list[str]:
    given = [query.get("token"), cookies.get(TOKEN_COOKIE)]
    auth = headers.get("authorization", "")
    if auth.lower().startswith("token "):
        given.append(auth[6:].strip())
    return [g for g in given if g]


def create_app(facility, *, token: str | None) -> FastAPI:
    """The console's web app on ``facility`` (a started :class:`~dualdome.console.facility.Facility`).

    Parameters
    ----------
    facility : the facility the app streams and commands
    token : the secret every request and websocket must carry (``?token=``, the cookie, or an
        ``Authorization: token ...`` header), None for a loopback bind: then no token is needed
        (one given is accepted) and only requests to a loopback host name are answered.

    Returns
    -------
    The FastAPI app; its ``state.hub`` is the :class:`ConsoleHub`.
    """
    hub = ConsoleHub(facility)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        hub.start()
        try:
            yield
        finally:
            await hub.stop()

    app = FastAPI(title="dualdome console", lifespan=lifespan, docs_url=None, redoc_url=None,
                  openapi_url=None)
    app.state.hub = hub

    def allowed(query, cookies, headers) -> str | None:
        """None when the request may go on, else why not."""
        if token is None:
            if _host_name(headers.get("host", "")) not in LOOPBACK_NAMES:
                return "this console answers only on a loopback address (localhost, 127.0.0.1, [::1])"
            return None
        if any(secrets.compare_digest(g.encode(), token.encode()) for g in _token_of(query, cookies, headers)):
            return None
        return "token missing or wrong: open the URL the console printed at start (it ends ?token=...)"

    @app.middleware("http")
    async def check_token(request: Request, call_next):
        if request.url.path != "/healthz":
            why = allowed(request.query_params, request.cookies, request.headers)
            if why:
                return PlainTextResponse(f"403 forbidden: {why}\n", status_code=403)
        response = await call_next(request)
        if token is not None and request.query_params.get("token") == token:
            # The page loaded with the token: its own requests (scripts, /api, /ws) carry the cookie.
            response.set_cookie(TOKEN_COOKIE, token, httponly=True, samesite="strict", path="/")
        return response

    @app.get("/healthz")
    async def healthz() -> dict:
        return {"ok": True}

    @app.get("/")
    async def index() -> Response:
        page = STATIC_DIR / "index.html"
        if page.is_file():
            return HTMLResponse(page.read_text(encoding="utf-8"), headers={"Cache-Control": "no-store"})
        return HTMLResponse("<!doctype html><title>dualdome console</title><p>The console's page is not "
                            "installed (static/index.html); the API is at /api/status and /ws.</p>")

    @app.get("/api/status")
    async def status() -> JSONResponse:
        return JSONResponse(_finite(hub.status()))

    @app.get("/api/layout")
    async def layout() -> JSONResponse:
        return JSONResponse(_finite(hub.layout))

    @app.get("/api/scenarios")
    async def scenarios() -> dict:
        return {"scenarios": hub._call("scenarios", default=[]), "laws": hub._call("laws", default=[])}

    app.mount("/static", StaticFiles(directory=STATIC_DIR, check_dir=False), name="static")

    @app.websocket("/ws")
    async def websocket_endpoint(websocket: WebSocket) -> None:
        await websocket.accept()
        why = allowed(websocket.query_params, websocket.cookies, websocket.headers)
        why = why or _cross_origin(websocket.headers)
        if why:
            await websocket.close(code=1008, reason=why[:120])
            return
        if len(hub.clients) >= MAX_CLIENTS:
            await websocket.close(code=1013, reason=f"more than {MAX_CLIENTS} clients")
            return
        await _serve_client(hub, websocket)

    return app


def _cross_origin(headers) -> str | None:
    """Why a websocket from another site is refused, None when it is not one: a browser always
    sends ``Origin``; it must name this server (the ``Host`` the client connected to)."""
    origin = headers.get("origin")
    if not origin:
        return None                       # not a browser (a script, a test client)
    if urlsplit(origin).netloc.lower() != headers.get("host", "").lower():
        return "cross-origin websocket refused"
    return None


async def _serve_client(hub: ConsoleHub, websocket: WebSocket) -> None:
    client = hub.connect(websocket)
    sender = asyncio.create_task(hub.send_loop(client), name=f"console-send-{client.client_id}")
    try:
        for count in itertools.count(1):
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                break
            text = message.get("text")
            hub.receive(client, text if text is not None else message.get("bytes") or b"")
            if sender.done():             # the sender met a closed connection
                break
            # A receive of a message already read does not yield to the event loop: a flood would
            # hold it, and the frame reader and the other clients with it. Yield now and then, and
            # stop reading a client whose answers pile up (its flood then waits in TCP's buffers).
            if count % YIELD_EVERY == 0:
                await asyncio.sleep(0)
            while len(client.outbox) > OUTBOX_HIGH and not sender.done():
                await asyncio.sleep(0.005)
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        hub.disconnect(client)
        sender.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await sender
        if websocket.client_state == WebSocketState.CONNECTED:
            with contextlib.suppress(Exception):
                await websocket.close()


# --- serving -----------------------------------------------------------------------------------


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is a loopback one: localhost, 127.0.0.0/8, ::1."""
    name = host.strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host``:``port`` (port 0: any free one).

    Parameters
    ----------
    host : a host name or an address (IPv4, IPv6 with or without brackets)
    port : TCP port number, dimensionless, 0 to 65535

    Raises
    ------
    DualdomeInputError
        naming the host or the port when it cannot be bound (unknown host, port in use, not allowed).
    """
    name = host.strip("[]")
    try:
        infos = socket.getaddrinfo(name, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError, OverflowError) as exc:
        raise DualdomeInputError(f"--host: cannot use {host!r}: {getattr(exc, 'strerror', None) or exc}") from None
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if family == socket.AF_INET6:
            sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 0)
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        sock.close()
        what = f"--port: port {port} on {host} is in use" if exc.errno == 98 else \
               f"--host/--port: cannot listen on {host}:{port}: {exc.strerror or exc}"
        raise DualdomeInputError(what) from None
    sock.set_inheritable(False)
    return sock


def server_config(app: FastAPI, sock: socket.socket):
    """The uvicorn configuration the console runs ``app`` with on the bound ``sock``."""
    import uvicorn

    host, port = sock.getsockname()[:2]
    return uvicorn.Config(app, host=host, port=port, log_level="warning", lifespan="on",
                          ws="websockets-sansio", ws_max_size=WS_MAX_BYTES, ws_per_message_deflate=False,
                          timeout_graceful_shutdown=2)


def console_url(host: str, port: int, token: str | None) -> str:
    """The URL a browser opens: ``http://HOST:PORT/`` for ``host`` (an IPv6 address bracketed) and
    ``port`` (TCP port number, dimensionless), with ``?token=`` and the ``token`` when it is not None."""
    name = host.strip("[]")
    if ":" in name:
        name = f"[{name}]"
    return f"http://{name}:{port}/" + (f"?token={token}" if token else "")


def _server_class():
    import uvicorn

    class Server(uvicorn.Server):
        """uvicorn's server, except that a signal this process was started with ignored (``nohup``,
        a background job of a script) stays ignored, as for every dualdome command (:mod:`dualdome.interrupt`)."""

        def __init__(self, config):
            super().__init__(config)
            self.ignored = {s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is signal.SIG_IGN}

        def handle_exit(self, sig, frame):
            if sig not in self.ignored:
                super().handle_exit(sig, frame)

    return Server


def serve(scenario: str | Path | None = None, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
          out_dir: Path = Path("dualdome-console"), speed: float = 1.0, *, token: str | None = None,
          server_nice: int = 5, announce=None, start: bool = False) -> None:
    """Run the console until SIGINT or SIGTERM: the facility process, then the web server.

    Parameters
    ----------
    scenario : scenario file or name for the facility (None: the embedded default scenario)
    host : the address to listen on; a non-loopback one needs the token
    port : TCP port number, dimensionless (0: any free one; the URL printed says which)
    out_dir : folder under which each run gets its run folder
    speed : real-time factor, dimensionless (1: real time)
    token : the token a non-loopback bind requires (None: a new ``secrets.token_urlsafe(24)``);
        a loopback bind accepts one but needs none
    server_nice : niceness added to this (the server's) process once the facility process is
        started, a count: on a loaded machine the scheduler then favours the loop over the server
    announce : called with each line to print (None: ``print`` to stdout, flushed)
    start : start the scenario's run at once (else the operator's start button does)

    Raises
    ------
    DualdomeInputError
        the host or port cannot be bound (before anything starts), or the facility refuses the
        scenario.
    """
    say = announce or (lambda line: print(line, flush=True))
    loopback = is_loopback(host)
    if not loopback and token is None:
        token = secrets.token_urlsafe(24)
    sock = bind_socket(host, port)
    facility = None
    try:
        from .facility import Facility

        facility = Facility(scenario=None if scenario is None else str(scenario), out_dir=Path(out_dir),
                            speed=speed)
        facility.start_process()
        if start:
            facility.send({"command": "start"})
        if server_nice:
            with contextlib.suppress(OSError):
                os.nice(server_nice)
        app = create_app(facility, token=token)
        server = _server_class()(server_config(app, sock))
        bound_port = sock.getsockname()[1]
        say(f"dualdome console: {console_url(host, bound_port, token)}")
        if not loopback:
            say(f"  (from this machine: {console_url('127.0.0.1', bound_port, token)}; the token is needed "
                "on every other address)")
        say("  Ctrl-C stops the facility (the run's log closed) and the server")
        server.run(sockets=[sock])
    finally:
        if facility is not None:
            facility.close()
        sock.close()

