"""The web view's server: aiohttp on its own thread and event loop, one WebSocket per page.

It runs apart from the flight's event loop so that encoding JSON and writing to sockets never
delay a control tick: the only thing the two share is the ``Feed`` (a lock held for a reference
swap). Each client gets the scene once, then at most ``send_hz`` updates a second with the
newest state and the events it has not seen; a client whose socket does not take an update
within ``SEND_TIMEOUT_S`` is dropped rather than waited for.

Routes: ``/`` the page, ``/static/*`` its code, ``/ws`` the push channel, ``POST /land-all``
the one command (only when ``on_land_all`` is given, and only with the ``X-GCS-Command:
land-all`` header). With a token, ``/``, ``/ws`` and ``/land-all`` refuse requests that do not
carry ``?token=``; without one too, they refuse requests made by another site's page.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from collections.abc import Callable
from importlib import resources
from typing import Any

from aiohttp import WSMsgType, web

from gcs.web.address import WebAddress, WebError, authorised
from gcs.web.feed import Feed

SEND_TIMEOUT_S = 1.0
SEND_HZ = 20.0
START_TIMEOUT_S = 10.0
# A custom header makes a browser ask before sending a cross-site POST (and we never say yes).
COMMAND_HEADER = "X-GCS-Command"
STATIC_TYPES = {".js": "text/javascript", ".css": "text/css", ".html": "text/html"}

LandAll = Callable[[str], tuple[bool, str]]
"""``on_land_all(who) -> (accepted, message)``; called on the server's thread."""


def same_origin(request: web.Request) -> bool:
    """False for a request another site's page made (its Origin names another host).

    Browsers send Origin with every WebSocket handshake and cross-site POST; a page elsewhere
    must neither read the swarm's telemetry nor press Land all. Requests without Origin (not
    from a browser page) are judged by the token alone.
    """
    origin = request.headers.get("Origin")
    if origin is None:
        return True
    return origin.split("://", 1)[-1].rstrip("/") == request.host


def _static(name: str) -> bytes:
    return resources.files("gcs.web").joinpath("static", name).read_bytes()


def _json(obj: Any) -> str:
    # NaN is not JSON; snapshots hold None instead, and allow_nan=False says so loudly.
    return json.dumps(obj, separators=(",", ":"), allow_nan=False)


class WebServer:
    """Serves ``scene`` and ``feed`` (and a whole recorded flight with ``replay``) at ``address``."""

    def __init__(
        self,
        address: WebAddress,
        scene: dict[str, Any],
        feed: Feed,
        token: str | None = None,
        replay: dict[str, Any] | None = None,
        on_land_all: LandAll | None = None,
        send_hz: float = SEND_HZ,
        notify: Callable[[str], None] = print,
        send_timeout_s: float = SEND_TIMEOUT_S,
    ) -> None:
        self.address = address
        self.scene = scene
        self.feed = feed
        self.token = token
        self.replay = replay
        self.on_land_all = on_land_all
        self.send_period_s = 1.0 / send_hz
        self.send_timeout_s = send_timeout_s
        self.notify = notify
        self.port: int | None = None
        self.clients = 0
        self.dropped = 0
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None

    # -- life cycle ------------------------------------------------------------------------------
    @property
    def url(self) -> str:
        host = self.address.host
        host = f"[{host}]" if ":" in host else host
        query = f"/?token={self.token}" if self.token else "/"
        return f"http://{host}:{self.port}{query}"

    def start(self) -> str:
        """Listen (raises WebError if that fails); returns the page's address."""
        self._thread = threading.Thread(target=self._main, name="web-view", daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT_S):
            raise WebError(f"--web {self.address.host}:{self.address.port}: server did not start")
        if self._error is not None:
            err = self._error
            reason = getattr(err, "strerror", None) or str(err)
            raise WebError(
                f"--web {self.address.host}:{self.address.port}: cannot listen ({reason})"
            )
        return self.url

    def stop(self, timeout_s: float = 5.0) -> None:
        if self._loop is not None and self._stop is not None:
            with contextlib.suppress(RuntimeError):  # its loop has ended (stopped, or never ran)
                self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)

    def __enter__(self) -> WebServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _main(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as exc:  # reported by start(); the thread must not die silently
            self._error = exc
            self._ready.set()

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        app = web.Application()
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._asset)
        app.router.add_get("/ws", self._ws)
        app.router.add_post("/land-all", self._land_all)
        runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await runner.setup()
        try:
            site = web.TCPSite(runner, self.address.host, self.address.port)
            await site.start()
            server = site._server
            sockets = getattr(server, "sockets", None) or []
            self.port = sockets[0].getsockname()[1] if sockets else self.address.port
            self._ready.set()
            await self._stop.wait()
        finally:
            await runner.cleanup()

    # -- handlers --------------------------------------------------------------------------------
    def _allowed(self, request: web.Request) -> bool:
        return authorised(self.token, request.query.get("token")) and same_origin(request)

    async def _index(self, request: web.Request) -> web.StreamResponse:
        if not self._allowed(request):
            return web.Response(status=403, text="this page needs the token printed on the console")
        return web.Response(body=_static("index.html"), content_type="text/html")

    async def _asset(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        kind = STATIC_TYPES.get(name[name.rfind(".") :] if "." in name else "")
        if kind is None or "/" in name or name.startswith("."):
            raise web.HTTPNotFound()
        try:
            body = _static(name)
        except (FileNotFoundError, IsADirectoryError):
            raise web.HTTPNotFound() from None
        return web.Response(body=body, content_type=kind)

    async def _land_all(self, request: web.Request) -> web.StreamResponse:
        if self.on_land_all is None:
            raise web.HTTPNotFound()
        if not self._allowed(request) or request.headers.get(COMMAND_HEADER) != "land-all":
            return web.json_response({"ok": False, "message": "not allowed"}, status=403)
        who = request.remote or "?"
        ok, message = self.on_land_all(who)
        return web.json_response({"ok": ok, "message": message}, status=200 if ok else 409)

    async def _ws(self, request: web.Request) -> web.StreamResponse:
        if not self._allowed(request):
            return web.Response(status=403, text="token required")
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        self.clients += 1
        dropped_before = self.dropped
        reader = asyncio.create_task(self._drain(ws))
        try:
            first = {"type": "scene", **self.scene, "token_required": self.token is not None}
            if not await self._send(ws, first, request.remote):
                return ws
            replay = {"type": "replay", **(self.replay or {})}
            if self.replay is not None and not await self._send(ws, replay, request.remote, 30.0):
                return ws
            seen_seq, seen_event = -1, 0
            while not ws.closed and not reader.done():
                r = self.feed.read(seen_event)
                if r.seq != seen_seq:
                    seen_seq, seen_event = r.seq, r.last_event_id
                    msg = {"type": "update", "state": r.snapshot, "events": r.events}
                    if r.ended is not None:
                        msg["ended"] = r.ended
                    if not await self._send(ws, msg, request.remote):
                        break
                await asyncio.sleep(self.send_period_s)
        finally:
            reader.cancel()
            self.clients -= 1
            if dropped_before != self.dropped and request.transport is not None:
                request.transport.abort()  # its buffers are full: a closing handshake would wait
            elif not ws.closed:
                with contextlib.suppress(TimeoutError):
                    async with asyncio.timeout(self.send_timeout_s):
                        await ws.close()
        return ws

    async def _drain(self, ws: web.WebSocketResponse) -> None:
        """Read (and ignore) what the page sends, so a closed page is noticed at once."""
        async for msg in ws:
            if msg.type in (WSMsgType.CLOSE, WSMsgType.ERROR):
                break

    async def _send(
        self,
        ws: web.WebSocketResponse,
        msg: dict[str, Any],
        who: str | None,
        timeout_s: float | None = None,
    ) -> bool:
        """Send ``msg``; a client that cannot take it in time is dropped (False)."""
        try:
            async with asyncio.timeout(timeout_s or self.send_timeout_s):
                await ws.send_str(_json(msg))
            return True
        except TimeoutError:
            self.dropped += 1
            self.notify(f"web view: dropped a page at {who or '?'} that did not keep up")
        except (ConnectionError, RuntimeError):
            pass  # the page went away
        return False
