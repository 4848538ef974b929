"""A dry run with the web view: snapshots over the WebSocket, Land all, and its replay.

One flight (module fixture) is watched by a WebSocket client on 127.0.0.1 that presses
"Land all" once the page has shown the swarm's state change; the tests then check what the
client saw, what the flight did, and that the recorded folder replays on the same page.
"""

from __future__ import annotations

import asyncio
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import aiohttp
import pytest

from gcs.config.mission import load_mission
from gcs.mission.dry_run import DryRunResult, dry_run
from gcs.mission.runner import RunOptions
from gcs.record import replay as rp
from gcs.web.address import WebAddress
from gcs.web.hook import LiveWeb, start_replay_web
from spacetime.clock import ElasticClock
from tests.flight_helpers import mission_variant

pytestmark = pytest.mark.slow
SPEED = 4.0
LAND = {"X-GCS-Command": "land-all"}
WATCH_TIMEOUT_S = 240.0  # wall seconds for the whole flight, generous for a loaded machine


@dataclass
class Watched:
    result: DryRunResult
    messages: list[dict[str, Any]] = field(default_factory=list)
    wall_s: float = 0.0
    land_answer: dict[str, Any] | None = None
    early_answer: dict[str, Any] | None = None


async def _watch(url: str, w: Watched) -> None:
    base = url.rstrip("/")
    async with aiohttp.ClientSession() as s:
        # Before the control loop runs there is nothing airborne to land.
        async with s.post(f"{base}/land-all", headers=LAND) as r:
            w.early_answer = {"status": r.status, **(await r.json())}
        t0 = time.monotonic()
        states: set[str] = set()
        async with asyncio.timeout(WATCH_TIMEOUT_S), s.ws_connect(f"{base}/ws") as ws:
            async for msg in ws:
                data = msg.json()
                w.messages.append(data)
                st = data.get("state")
                if st and st["state"] and st["phase"] == "formation":
                    states.add(st["state"])
                # The indoor path's situations: near the start wall, then single obstacles
                # and the obstacle field; land once the page has shown three of them.
                if len(states) >= 3 and w.land_answer is None:
                    async with s.post(f"{base}/land-all", headers=LAND) as r:
                        w.land_answer = {"status": r.status, **(await r.json())}
                if data.get("ended"):
                    break
        w.wall_s = time.monotonic() - t0


@pytest.fixture(scope="module")
def watched(tmp_path_factory: pytest.TempPathFactory) -> Watched:
    tmp = tmp_path_factory.mktemp("webflight")
    mission_path = mission_variant(tmp)
    opts = RunOptions(flight_root=tmp / "flights", notify=lambda s: None, install_signals=False)
    mission = load_mission(mission_path)
    view = LiveWeb(mission, WebAddress("127.0.0.1", 0), notify=lambda s: None)
    url = view.start()
    opts.on_tick = view.on_tick
    opts.on_start = view.on_start
    box: dict[str, Any] = {}

    def fly() -> None:
        try:
            # An elastic clock, as in the other flight tests: a moment without CPU on a loaded
            # machine must not turn into a stale pose or a link outage.
            clock = ElasticClock(SPEED)
            box["result"] = dry_run(mission_path, SPEED, opts, mission=mission, clock=clock)
        finally:
            view.finish(box["result"].report if "result" in box else None, linger_s=2.0)

    flight = threading.Thread(target=fly, name="dry-run")
    flight.start()
    w = Watched(result=None)  # type: ignore[arg-type]
    try:
        asyncio.run(_watch(url, w))
    finally:
        flight.join(WATCH_TIMEOUT_S)
    assert not flight.is_alive(), "the dry run did not end"
    w.result = box["result"]
    w.view = view  # type: ignore[attr-defined]
    return w


def _states(w: Watched) -> list[dict[str, Any]]:
    out, seen = [], set()
    for m in w.messages:
        st = m.get("state")
        if st is not None and st["t"] not in seen:
            seen.add(st["t"])
            out.append(st)
    return out


def test_page_gets_the_scene_then_moving_vehicles(watched: Watched) -> None:
    first = watched.messages[0]
    assert first["type"] == "scene" and first["mode"] == "live"
    assert first["vehicles"] == ["alpha", "bravo", "charlie"]
    assert len(first["obstacles"]) == 5 and first["land_all"] is True
    states = _states(watched)
    flying = [s for s in states if s["phase"] == "formation"]
    assert len(flying) >= 5
    a, b = flying[0], flying[-1]
    for va, vb in zip(a["vehicles"], b["vehicles"], strict=True):
        assert va["pos"] is not None and vb["pos"] is not None
        moved = sum((x - y) ** 2 for x, y in zip(va["pos"][:2], vb["pos"][:2], strict=True))
        assert moved**0.5 > 0.2, f"{va['name']} did not move on the page"
    assert all(v["mode"] == "OFFBOARD" for v in a["vehicles"])
    assert len({s["state"] for s in flying}) >= 3
    assert len({(s["k_coh"], s["k_rep"]) for s in flying}) >= 2
    assert all(s["nearest"]["m"] > 0 for s in flying)


def test_the_page_shows_the_vehicles_before_the_control_loop_runs(watched: Watched) -> None:
    early = [s for s in _states(watched) if s["phase"] in ("connecting", "preflight")]
    assert early, "no snapshot before takeoff"
    last = early[-1]
    assert [v["name"] for v in last["vehicles"]] == ["alpha", "bravo", "charlie"]
    assert all(v["armed"] is False and v["mode"] != "UNKNOWN" for v in last["vehicles"])
    assert all(v["pos"] is not None and v["pos"][2] < 0.3 for v in last["vehicles"])
    assert last["state"] is None and last["loop"]["rate_hz"] == 0.0


def test_snapshots_are_bounded_to_the_publishing_rate(watched: Watched) -> None:
    states = _states(watched)
    # 10 Hz on the publisher's wall clock, whatever the control rate (25 Hz x speed 4 here).
    assert len(states) <= 10 * watched.wall_s * 1.1 + 3, (len(states), watched.wall_s)
    assert watched.view.publisher.published <= 10 * watched.wall_s * 1.1 + 3  # type: ignore[attr-defined]
    assert len(states) >= 10


def test_events_reach_the_page_once_each(watched: Watched) -> None:
    events = [e for m in watched.messages for e in m.get("events", [])]
    ids = [e["id"] for e in events]
    assert ids == sorted(set(ids)), "an event was sent twice or out of order"
    texts = [f"{e['who']}: {e['text']}" for e in events]
    assert any("preflight passed" in t for t in texts)
    assert any(e["kind"] == "mode" and "OFFBOARD" in e["text"] for e in events)
    assert any(e["kind"] == "statustext" for e in events)
    assert any("Land all pressed on the web page" in t for t in texts)


def test_land_all_lands_everything_and_is_logged(watched: Watched) -> None:
    assert watched.early_answer is not None and watched.early_answer["status"] == 409
    assert watched.land_answer == {"status": 200, "ok": True, "message": "landing every vehicle"}
    report = watched.result.report
    assert report.aborted == "Land all (web page)"
    assert report.outcome.startswith("aborted")
    assert any("Land all pressed on the web page" in e for e in report.events)
    assert report.all_landed, report.vehicles
    assert watched.result.collisions == []
    ended = watched.messages[-1]["ended"]
    assert ended["outcome"] == report.outcome
    last = _states(watched)[-1]
    assert all(not v["armed"] for v in last["vehicles"])


def test_the_recorded_flight_replays_on_the_same_page(watched: Watched) -> None:
    folder = watched.result.report.folder
    assert folder is not None
    fl = rp.load_flight(folder)
    server = start_replay_web(fl, rp.resolve_params(fl), WebAddress("127.0.0.1", 0), print)

    async def get() -> list[dict[str, Any]]:
        async with aiohttp.ClientSession() as s, s.ws_connect(server.url + "ws") as ws:
            return [(await ws.receive_json()) for _ in range(2)]

    try:
        scene, replay = asyncio.run(get())
    finally:
        server.stop()
    assert scene["mode"] == "replay" and scene["land_all"] is False
    frames = replay["frames"]
    assert len(frames) >= 10
    ts = [f["t"] for f in frames]
    assert ts == sorted(ts)
    assert all(len(f["vehicles"]) == 3 for f in frames)
    assert all(v["mode"] != "–" for v in frames[len(frames) // 2]["vehicles"])
    live = {s["state"] for s in _states(watched) if s["phase"] == "formation"}
    assert {f["state"] for f in frames} >= live - {None}
    texts = [e["text"] for e in replay["events"]]
    assert any("Land all pressed on the web page" in t for t in texts)
    # The events are on the flight clock: the press comes after the first frame.
    press = next(e for e in replay["events"] if "Land all pressed" in e["text"])
    assert frames[0]["t"] <= press["t"] <= frames[-1]["t"] + 1.0


def test_replay_web_errors_are_one_line(
    watched: Watched, capsys: pytest.CaptureFixture[str]
) -> None:
    from gcs.cli import main

    folder = watched.result.report.folder
    assert folder is not None
    assert main(["replay", str(folder), "--no-plots", "--web", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gcs replay: argument --web: 'nope'"), err
    # A bare tlog has no controller log: nothing to draw, and the command says so.
    assert main(["replay", str(folder / "mavlink.tlog"), "--no-plots", "--web", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no controller log ticks" in err[0]


def test_a_refused_preflight_is_shown_with_its_reasons(tmp_path: Any) -> None:
    def factory_defaults(d: dict[str, Any]) -> None:  # the audit refuses fresh vehicles
        for v in d["vehicles"].values():
            v["sim"].pop("params", None)

    mission_path = mission_variant(tmp_path, mutate=factory_defaults)
    mission = load_mission(mission_path)
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    view = LiveWeb(mission, WebAddress("127.0.0.1", 0), notify=lambda s: None)
    url = view.start()
    opts.on_tick, opts.on_start = view.on_tick, view.on_start
    got: list[dict[str, Any]] = []

    async def watch() -> None:
        async with aiohttp.ClientSession() as s, s.ws_connect(url + "ws") as ws:
            async with asyncio.timeout(WATCH_TIMEOUT_S):
                async for msg in ws:
                    got.append(msg.json())
                    if got[-1].get("ended"):
                        return

    def fly() -> None:
        try:
            box.append(
                dry_run(mission_path, SPEED, opts, mission=mission, clock=ElasticClock(SPEED))
            )
        finally:
            view.finish(box[0].report if box else None, linger_s=2.0)

    box: list[DryRunResult] = []
    flight = threading.Thread(target=fly)
    flight.start()
    try:
        asyncio.run(watch())
    finally:
        flight.join(WATCH_TIMEOUT_S)
    assert box[0].report.outcome == "preflight refused"
    ended = got[-1]["ended"]
    assert ended["outcome"] == "preflight refused" and "COM_RCL_EXCEPT" in ended["error"]
    last = got[-1]["state"] or next(m["state"] for m in reversed(got) if m.get("state"))
    assert all(v["armed"] is False for v in last["vehicles"])
    assert view.publisher.published >= 1  # the vehicles were on the page before the refusal
