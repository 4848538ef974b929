"""The glue between a flight and the web view: ``LiveWeb`` for ``gcs fly``/``gcs dry-run``,
``start_replay_web`` for ``gcs replay``.

The runner calls ``on_tick`` after every control tick (``RunOptions.on_tick``); it publishes a
snapshot at the publisher's bounded rate and returns. "Land all" comes in on the server's
thread and is handed to the flight's event loop, where it does what the first Ctrl+C does:
``Abort.request``, after noting the press as a flight event. A second press does not escalate
to "land in place now" (that stays with the keyboard).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from gcs.web.address import WebAddress, token_for
from gcs.web.feed import DEFAULT_RATE_HZ, Feed, Publisher
from gcs.web.server import WebServer
from gcs.web.snapshot import LiveSnapshots, mission_scene

if TYPE_CHECKING:
    from gcs.config.mission import MissionConfig
    from gcs.mission.runner import FlightReport, MissionRunner
    from gcs.record.controller_metrics import ReplayParams
    from gcs.record.replay import Flight

END_LINGER_S = 0.5  # wall seconds the server stays up after a flight so pages see its end


def announce(server: WebServer, notify: Callable[[str], None]) -> None:
    notify(f"web view: {server.url}")
    if server.address.host in ("0.0.0.0", "::"):
        notify("web view: from another machine, use this machine's address in place of that host")
    if server.token is not None:
        notify(
            f"web view: {server.address.host} is reachable from other machines, so the page "
            "needs the token in this address; share it only with the people at this flight"
        )


class LiveWeb:
    """The web view of one flight (start it before the flight, ``finish`` it after)."""

    def __init__(
        self,
        mission: MissionConfig,
        address: WebAddress,
        notify: Callable[[str], None] = print,
        rate_hz: float = DEFAULT_RATE_HZ,
        now: Callable[[], float] = time.monotonic,
        land_all: bool = True,
    ) -> None:
        self.feed = Feed()
        self.publisher = Publisher(self.feed, rate_hz, now)
        self.snapshots = LiveSnapshots(self.feed.add_event)
        self.notify = notify
        self.server = WebServer(
            address,
            mission_scene(mission, land_all=land_all),
            self.feed,
            token=token_for(address),
            on_land_all=self._land_all_request if land_all else None,
            notify=notify,
        )
        self._runner: MissionRunner | None = None  # set by the first control tick
        self._seen: MissionRunner | None = None  # set by on_start
        self._early: asyncio.Task[None] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ended = False

    def start(self) -> str:
        url = self.server.start()
        announce(self.server, self.notify)
        return url

    def on_start(self, runner: MissionRunner) -> None:
        """Show the vehicles while they connect and preflight, until the control loop runs."""
        self._seen = runner
        self._early = asyncio.get_running_loop().create_task(
            self._before_the_loop(runner), name="web-view-preflight"
        )

    async def _before_the_loop(self, runner: MissionRunner) -> None:
        # Only until the first control tick (which publishes from then on) or the run's end;
        # the flight's event loop cancels it at the end of the run if it still waits.
        while self._runner is None and not self._ended and runner.phase != "done":
            self.publisher.offer(lambda: self.snapshots.build(runner, runner.clock.now()))
            await asyncio.sleep(self.publisher.period_s)

    def on_tick(self, runner: MissionRunner, now: float) -> None:
        if self._runner is None:
            self._runner = runner
            self._loop = asyncio.get_running_loop()
        self.publisher.offer(lambda: self.snapshots.build(runner, now))

    def finish(self, report: FlightReport | None, linger_s: float = END_LINGER_S) -> None:
        """Tell the pages how the flight ended and stop serving (a second call does nothing)."""
        if self._ended:
            return
        self._ended = True
        r = self._runner or self._seen
        if r is not None:
            # The last events (landing, "all landed", a refused preflight) came after the last
            # snapshot.
            self.feed.put(self.snapshots.build(r, r.clock.now()))
        ended: dict[str, Any] = {"outcome": report.outcome if report else "stopped"}
        if report is not None:
            ended["ok"] = report.ok
            ended["error"] = report.error or None
        self.feed.end(ended)
        if self.server.clients:
            time.sleep(linger_s)
        self.server.stop()

    # -- Land all --------------------------------------------------------------------------------
    def _land_all_request(self, who: str) -> tuple[bool, str]:
        """On the server's thread: hand the request to the flight's loop."""
        if self._ended:
            return False, "the flight is over"
        if self._runner is None or self._loop is None:
            return False, "nothing is airborne yet (the control loop has not started)"
        if self._runner.phase == "done":
            return False, "the flight is over"
        try:
            self._loop.call_soon_threadsafe(self._land_all, who)
        except RuntimeError:  # the loop has closed: the flight just ended
            return False, "the flight is over"
        return True, "landing every vehicle"

    def _land_all(self, who: str) -> None:
        r = self._runner
        assert r is not None
        if r.phase == "done":
            return  # landed and tearing down: an abort now would only cut the teardown short
        if r.abort.level:
            r.note(f"Land all pressed on the web page ({who}): already landing ({r.abort.reason})")
            return
        r.note(f"Land all pressed on the web page ({who})")
        r.abort.request("Land all (web page)")


def start_replay_web(
    fl: Flight, params: ReplayParams, address: WebAddress, notify: Callable[[str], None] = print
) -> WebServer:
    """Serve the recorded flight ``fl`` at ``address`` (started); raises RecordingError, WebError."""
    from gcs.web.replay_frames import replay_payload, replay_scene

    payload = replay_payload(fl, params)
    server = WebServer(
        address,
        replay_scene(fl, params),
        Feed(),
        token=token_for(address),
        replay=payload,
        notify=notify,
    )
    server.start()
    announce(server, notify)
    return server
