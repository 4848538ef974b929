"""The web view in a real browser: Debian's Chromium, headless, watching a dry run.

It asserts what an operator relies on: the page connects, three vehicles appear and move as
the flight goes on, the state and gains change when the swarm's situation does, and "Land
all" (behind its confirmation) lands everything; then that flight's folder replays on the same
page, where the slider, play and pause move through it. It saves screenshots of both (also to
``$GCS_WEB_SCREENSHOT_DIR`` when set, which is how the pictures in docs/ are made).

Skipped, with the reason, where Chromium is not installed (``.ci/run`` installs it).
"""

from __future__ import annotations

import asyncio
import shutil
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from gcs.config.mission import load_mission
from gcs.mission.dry_run import dry_run
from gcs.mission.runner import RunOptions
from gcs.record import replay as rp
from gcs.web.address import WebAddress
from gcs.web.hook import LiveWeb, start_replay_web
from spacetime.clock import ElasticClock
from tests.cdp import Browser, chromium_path, screenshot_dir
from tests.flight_helpers import mission_variant

CHROMIUM = chromium_path()
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does this)",
    ),
]
SPEED = 2.0
TIMEOUT_S = 240.0  # wall seconds for the whole flight on a loaded machine

SEEN_JS = """(() => {
  const v = window.gcsView;
  if (!v) return { connected: false, drawn: {}, rows: [] };  // still loading
  const s = v.current;
  return {
    connected: v.connected, updates: v.updates,
    rows: [...document.querySelectorAll('#vehicles tbody tr')].map(r => r.dataset.vehicle),
    drawn: v.drawn, phase: s && s.phase, state: s && s.state,
    gains: s && [s.k_coh, s.k_rep], shownState: document.getElementById('s-state').textContent,
    shownGains: document.getElementById('s-gains').textContent,
    armed: s ? s.vehicles.map(x => x.armed) : [],
    ended: v.ended, events: v.events.map(e => e.text),
  };
})()"""


FLIGHT: dict[str, Any] = {}


def _check_flight() -> None:
    """Stop watching at once if the dry run itself failed (say, its ports were taken)."""
    err = FLIGHT.get("error")
    if err is not None:
        raise AssertionError(f"the dry run failed: {err!r}")


async def _until(b: Browser, pred: Any, what: str, timeout_s: float = TIMEOUT_S) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        seen = await b.eval(SEEN_JS)
        if pred(seen):
            return dict(seen)
        _check_flight()
        if time.monotonic() > deadline:
            raise AssertionError(f"the page never showed {what}; last: {seen}")
        await asyncio.sleep(0.1)


async def _drive(url: str, shot: Path) -> dict[str, Any]:
    assert CHROMIUM is not None
    out: dict[str, Any] = {}
    async with Browser(CHROMIUM) as b:
        await b.open(url)
        first = await _until(
            b, lambda s: s["connected"] and len(s["drawn"]) == 3, "three vehicles on the map"
        )
        assert first["rows"] == ["alpha", "bravo", "charlie"]
        states: set[str] = set()
        gains: set[tuple[float, float]] = set()
        shown: set[str] = set()
        start: dict[str, Any] | None = None
        # Watch the formation until the page has shown three situations of the indoor path.
        deadline = time.monotonic() + TIMEOUT_S
        while len(states) < 3:
            seen = await b.eval(SEEN_JS)
            if seen["phase"] == "formation" and seen["state"]:
                start = start or seen
                states.add(seen["state"])
                gains.add(tuple(seen["gains"]))
                shown.add(seen["shownState"].split(" ")[0])
            _check_flight()
            assert time.monotonic() < deadline, f"states seen: {states}"
            await asyncio.sleep(0.1)
        assert start is not None
        await b.screenshot(shot)
        out.update(states=states, gains=gains, shown=shown, start=start, moved=seen)
        # Land all: the first click only asks; the confirmation sends it.
        await b.eval("document.getElementById('land-ask').click()")
        asked = await b.eval(
            "[document.getElementById('land-confirm').hidden, window.gcsView.current.abort]"
        )
        assert asked == [False, None], "the first click must only ask for confirmation"
        await b.eval("document.getElementById('land-yes').click()")
        end = await _until(b, lambda s: s["ended"] is not None, "the end of the flight")
        out["end"] = end
        out["result_text"] = await b.eval("document.getElementById('conn').textContent")
    return out


REPLAY_JS = """(() => {
  const v = window.gcsView;
  if (!v || !v.replay) return null;
  return { frames: v.replay.frames.length, t: v.current && v.current.t,
           first: v.replay.frames[0].t, last: v.replay.frames[v.replay.frames.length - 1].t,
           drawn: Object.keys(v.drawn).length, land: !document.getElementById('land').hidden,
           footer: !document.getElementById('replay').hidden, playing: v.replay.playing };
})()"""


async def _drive_replay(url: str, shot: Path) -> dict[str, Any]:
    assert CHROMIUM is not None
    async with Browser(CHROMIUM) as b:
        await b.open(url)
        deadline = time.monotonic() + 60
        while (r := await b.eval(REPLAY_JS)) is None:
            assert time.monotonic() < deadline, "the replay page never loaded its frames"
            await asyncio.sleep(0.1)
        out: dict[str, Any] = {"loaded": r}
        mid = round((r["first"] + r["last"]) / 2, 1)
        await b.eval(
            f"(() => {{ const s = document.getElementById('scrub'); s.value = {mid}; "
            "s.dispatchEvent(new Event('input')); })()"
        )
        out["scrubbed"] = await b.eval(REPLAY_JS)
        out["mid"] = mid
        await b.screenshot(shot)
        await b.eval(
            "(() => { const s = document.getElementById('rspeed'); s.value = '8'; "
            "s.dispatchEvent(new Event('change')); document.getElementById('play').click(); })()"
        )
        t_mid = out["scrubbed"]["t"]
        while (r := await b.eval(REPLAY_JS))["t"] <= t_mid + 1.0:
            assert time.monotonic() < deadline + 60, f"play did not move the replay on: {r}"
            await asyncio.sleep(0.1)
        await b.eval("document.getElementById('play').click()")
        paused = await b.eval(REPLAY_JS)
        await asyncio.sleep(0.5)
        out["paused"], out["later"] = paused, await b.eval(REPLAY_JS)
    return out


def test_a_dry_run_in_chromium(tmp_path: Path) -> None:
    mission_path = mission_variant(tmp_path)
    mission = load_mission(mission_path)
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    view = LiveWeb(mission, WebAddress("127.0.0.1", 0), notify=lambda s: None)
    url = view.start()
    opts.on_tick = view.on_tick
    opts.on_start = view.on_start
    box: dict[str, Any] = {}

    FLIGHT.clear()

    def fly() -> None:
        try:
            # An elastic clock, as in the other flight tests: a moment without CPU on a loaded
            # machine must not turn into a stale pose or a link outage.
            clock = ElasticClock(SPEED)
            box["result"] = dry_run(mission_path, SPEED, opts, mission=mission, clock=clock)
        except BaseException as exc:
            FLIGHT["error"] = exc
            raise
        finally:
            view.finish(box["result"].report if "result" in box else None, linger_s=3.0)

    flight = threading.Thread(target=fly, name="dry-run")
    flight.start()
    shot = tmp_path / "web-view.png"
    try:
        seen = asyncio.run(_drive(url, shot))
    finally:
        if flight.is_alive():
            view.server.stop()
        flight.join(TIMEOUT_S)
    result = box["result"]

    # Vehicles moved on the map between the start of the formation and three states later.
    for name in ("alpha", "bravo", "charlie"):
        (x0, y0), (x1, y1) = seen["start"]["drawn"][name], seen["moved"]["drawn"][name]
        assert ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5 > 10, f"{name} did not move on the map"
    assert len(seen["states"]) >= 3 and len(seen["gains"]) >= 2
    assert seen["shown"] == seen["states"], "the panel shows the state the frame carries"
    # Land all landed everything, and the page said how the flight ended.
    report = result.report
    assert report.aborted == "Land all (web page)" and report.all_landed, report.vehicles
    assert any("Land all pressed on the web page" in e for e in report.events)
    assert any("Land all pressed on the web page" in e for e in seen["end"]["events"])
    assert seen["end"]["armed"] == [False, False, False]
    assert report.outcome in seen["result_text"]
    assert shot.stat().st_size > 10_000

    # The recorded flight on the same page: it loads, the slider moves it, play and pause work.
    assert report.folder is not None
    fl = rp.load_flight(report.folder)
    server = start_replay_web(fl, rp.resolve_params(fl), WebAddress("127.0.0.1", 0), print)
    replay_shot = tmp_path / "web-replay.png"
    try:
        r = asyncio.run(_drive_replay(server.url, replay_shot))
    finally:
        server.stop()
    assert r["loaded"]["frames"] >= 10 and r["loaded"]["footer"] and not r["loaded"]["land"]
    assert r["scrubbed"]["t"] <= r["mid"] and r["scrubbed"]["t"] > r["mid"] - 0.5
    assert r["scrubbed"]["drawn"] == 3
    assert not r["paused"]["playing"] and r["later"]["t"] == r["paused"]["t"]
    out = screenshot_dir()
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        for s in (shot, replay_shot):
            shutil.copy(s, out / s.name)
