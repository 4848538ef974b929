"""The web view's server on 127.0.0.1 (free ports only): page, push channel, token, Land all."""

from __future__ import annotations

import asyncio
import base64
import os
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import aiohttp
import pytest

from gcs.web.address import WebAddress, WebError
from gcs.web.feed import Feed
from gcs.web.server import WebServer
from sitl.testing import wait_until

SCENE = {"mode": "live", "title": "t", "vehicles": ["a", "b"], "land_all": True}
LAND = {"X-GCS-Command": "land-all"}
LOCAL = WebAddress("127.0.0.1", 0)  # port 0: the system picks a free one


@pytest.fixture
def served() -> Iterator[tuple[WebServer, Feed, list[str]]]:
    feed = Feed()
    presses: list[str] = []

    def land(who: str) -> tuple[bool, str]:
        presses.append(who)
        return True, "landing every vehicle"

    server = WebServer(LOCAL, SCENE, feed, on_land_all=land, notify=lambda s: None)
    server.start()
    try:
        yield server, feed, presses
    finally:
        server.stop()


def run(coro: Any) -> Any:
    return asyncio.run(asyncio.wait_for(coro, 60))


def test_serves_the_page_and_its_code(served: tuple[WebServer, Feed, list[str]]) -> None:
    server, _, _ = served
    assert server.url == f"http://127.0.0.1:{server.port}/" and server.port

    async def go() -> list[tuple[int, str, str]]:
        out = []
        async with aiohttp.ClientSession() as s:
            for path in ("", "static/app.js", "static/style.css", "static/nope.js", "static/x.py"):
                async with s.get(server.url + path) as r:
                    out.append((r.status, r.content_type, await r.text()))
        return out

    page, js, css, missing, other = run(go())
    assert page[0] == 200 and page[1] == "text/html" and "static/app.js" in page[2]
    assert js[0] == 200 and "WebSocket" in js[2] and css[0] == 200
    assert missing[0] == 404 and other[0] == 404


def test_push_channel_sends_scene_then_newest_state_and_each_event(
    served: tuple[WebServer, Feed, list[str]],
) -> None:
    server, feed, _ = served

    async def go() -> list[dict[str, Any]]:
        got: list[dict[str, Any]] = []
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            got.append(await ws.receive_json())
            feed.add_event({"text": "one"})
            for i in range(50):  # far faster than the server sends: only the newest matters
                feed.put({"type": "state", "t": float(i)})
            feed.add_event({"text": "two"})
            while True:
                msg = await ws.receive_json()
                got.append(msg)
                if msg.get("state") and msg["state"]["t"] == 49.0:
                    break
            feed.end({"outcome": "completed"})
            while "ended" not in got[-1]:
                got.append(await ws.receive_json())
        return got

    got = run(go())
    assert got[0]["type"] == "scene" and got[0]["vehicles"] == ["a", "b"]
    assert got[0]["token_required"] is False
    updates = got[1:]
    events = [e["text"] for u in updates for e in u["events"]]
    assert events == ["one", "two"]
    assert len(updates) < 50  # latest-value: the stale snapshots were never sent
    assert got[-1]["ended"] == {"outcome": "completed"}


def test_land_all_is_a_post_and_reports_the_answer(
    served: tuple[WebServer, Feed, list[str]],
) -> None:
    server, _, presses = served

    async def go() -> tuple[int, int, dict[str, Any]]:
        async with aiohttp.ClientSession() as s:
            async with s.get(server.url + "land-all") as r:
                get_status = r.status
            async with s.post(server.url + "land-all") as r:
                bare_status = r.status
            async with s.post(server.url + "land-all", headers=LAND) as r:
                return get_status, bare_status, r.status, await r.json()

    get_status, bare_status, status, body = run(go())
    assert get_status == 405  # a GET (a link, a prefetch) never lands anything
    assert bare_status == 403  # a plain form POST (what another site can make) neither
    assert (status, body) == (200, {"ok": True, "message": "landing every vehicle"})
    assert presses == ["127.0.0.1"]


def test_another_sites_page_can_neither_watch_nor_land(
    served: tuple[WebServer, Feed, list[str]],
) -> None:
    server, _, presses = served
    evil = {"Origin": "http://example.org"}
    own = {"Origin": f"http://127.0.0.1:{server.port}"}

    async def go() -> dict[str, int]:
        out = {}
        async with aiohttp.ClientSession() as s:
            async with s.post(server.url + "land-all", headers={**LAND, **evil}) as r:
                out["land"] = r.status
            try:
                async with s.ws_connect(server.url + "ws", headers=evil):
                    out["ws"] = 101
            except aiohttp.WSServerHandshakeError as exc:
                out["ws"] = exc.status
            async with s.ws_connect(server.url + "ws", headers=own) as ws:
                out["ws-own"] = 101 if (await ws.receive_json())["type"] == "scene" else 0
        return out

    assert run(go()) == {"land": 403, "ws": 403, "ws-own": 101}
    assert presses == []


def test_no_land_all_without_a_command() -> None:
    with WebServer(LOCAL, {**SCENE, "land_all": False}, Feed(), notify=lambda s: None) as server:

        async def go() -> int:
            async with aiohttp.ClientSession() as s, s.post(server.url + "land-all") as r:
                return r.status

        assert run(go()) == 404


def test_with_a_token_nothing_is_served_without_it() -> None:
    # The check itself, on loopback: the CLI gives a token exactly when the address is not
    # loopback (tests/test_web_units.py); binding such an address is not needed to test this.
    presses: list[str] = []
    token = "s3cret-token"
    server = WebServer(
        LOCAL,
        SCENE,
        Feed(),
        token=token,
        on_land_all=lambda who: (presses.append(who) or True, "ok"),
        notify=lambda s: None,
    )
    with server:
        assert server.url.endswith(f"/?token={token}")
        base = f"http://127.0.0.1:{server.port}/"

        async def go() -> dict[str, int]:
            out = {}
            async with aiohttp.ClientSession() as s:
                for name, path in (
                    ("page", ""),
                    ("page-wrong", "?token=nope"),
                    ("page-ok", f"?token={token}"),
                    ("land", "land-all"),
                    ("land-ok", f"land-all?token={token}"),
                ):
                    if name.startswith("land"):
                        req = s.post(base + path, headers=LAND)
                    else:
                        req = s.get(base + path)
                    async with req as r:
                        out[name] = r.status
                try:
                    async with s.ws_connect(base + "ws"):
                        out["ws"] = 101
                except aiohttp.WSServerHandshakeError as exc:
                    out["ws"] = exc.status
                async with s.ws_connect(base + f"ws?token={token}") as ws:
                    out["ws-ok"] = 101 if (await ws.receive_json())["token_required"] else 0
            return out

        got = run(go())
    assert got == {
        "page": 403,
        "page-wrong": 403,
        "page-ok": 200,
        "land": 403,
        "land-ok": 200,
        "ws": 403,
        "ws-ok": 101,
    }
    assert len(presses) == 1


def test_a_taken_port_is_an_error_naming_it() -> None:
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        server = WebServer(WebAddress("127.0.0.1", port), SCENE, Feed(), notify=lambda s: None)
        with pytest.raises(WebError, match=f"127.0.0.1:{port}: cannot listen"):
            server.start()
        server.stop()


def _stalled_client(port: int) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads."""
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall(
        (
            f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    return sock


def test_a_client_that_does_not_read_is_dropped_and_never_slows_the_writer() -> None:
    feed = Feed()
    notes: list[str] = []
    server = WebServer(LOCAL, SCENE, feed, notify=notes.append, send_timeout_s=0.3)
    with server:
        assert server.port is not None
        stalled = _stalled_client(server.port)
        try:
            big = {"type": "state", "pad": "x" * 200_000}
            stop = threading.Event()
            puts = 0

            def write() -> None:  # the control loop's side: it only ever swaps a reference
                nonlocal puts
                while not stop.is_set():
                    feed.put({**big, "n": puts})
                    puts += 1
                    time.sleep(0.01)

            writer = threading.Thread(target=write)
            writer.start()
            try:
                assert wait_until(lambda: server.dropped >= 1, timeout=60.0)
            finally:
                stop.set()
                writer.join(10)
            assert puts > 0 and any("did not keep up" in n for n in notes)
            assert wait_until(lambda: server.clients == 0, timeout=10.0)

            # Other pages are still served after the drop.
            async def fresh() -> str:
                async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
                    return str((await ws.receive_json())["type"])

            assert run(fresh()) == "scene"
        finally:
            stalled.close()


# -- the commands' --web errors: one line, exit 2, nothing flown -----------------------------------
@pytest.mark.parametrize("command", ["dry-run", "fly"])
def test_a_bad_web_address_stops_before_anything_flies(
    command: str, tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from gcs.cli import main
    from tests.flight_helpers import mission_variant

    mission = mission_variant(tmp_path)
    flights = tmp_path / "flights"
    extra = ["--yes"] if command == "fly" else []
    # refused by the option's type, at parse time
    code = main([command, str(mission), *extra, "--flights", str(flights), "--web", "80a"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().splitlines() == [
        f"gcs {command}: argument --web: '80a': expected [HOST:]PORT, and '80a' is no port "
        f"(see 'gcs {command} --help')"
    ]
    assert not flights.exists()


def test_a_taken_web_port_stops_the_dry_run_before_it_starts(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from gcs.cli import main
    from tests.flight_helpers import mission_variant

    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        flights = tmp_path / "flights"
        code = main(
            [
                "dry-run",
                str(mission_variant(tmp_path)),
                "--flights",
                str(flights),
                "--web",
                str(port),
            ]
        )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"127.0.0.1:{port}: cannot listen" in err[0]
    assert not flights.exists()
