"""Mocap as the mission runner's pose source, with forwarding to the vehicles bundled in.

``mocap_pose_source(config, mission, forward=True)`` returns the factory the runner takes
(``Callable[[LinkManager, Clock], PoseSource]``). The source it builds connects to the mocap
server on ``start`` and, when forwarding, measures each tracked vehicle's clock with TIMESYNC
once it is heard, in the background (``gcs.link.vehicle_clock``: from then on its poses are
stamped in its own clock; until then in UNIX time) and sends
each vehicle its own pose over the runner's links (after checking that no two tracked vehicles
share a link); ``stop`` undoes both. For a dry run, pass the config returned by
``gcs.mission.dry_run_mocap.serve_mission_mocap``.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable, Coroutine
from typing import TYPE_CHECKING, Any

from gcs.config.mocap import MocapConfig
from gcs.link.timesync import measure
from gcs.link.waiting import wait_until
from gcs.mocap.forward import PoseForwarder, check_forwarding_links
from gcs.mocap.source import make_pose_source
from gcs.pose.source import BufferedPoseSource, PoseSource
from spacetime.clock import Clock

if TYPE_CHECKING:
    from gcs.link.manager import LinkManager


class ForwardingPoseSource(BufferedPoseSource):
    """A mocap pose source whose samples are also forwarded to the vehicles."""

    def __init__(
        self,
        source: BufferedPoseSource,
        forwarder: PoseForwarder | None,
        sync: Callable[[], Coroutine[Any, Any, None]] | None = None,
    ) -> None:
        super().__init__(source.buffer)
        self.source = source
        self.forwarder = forwarder
        self._sync = sync
        self._sync_task: asyncio.Task[None] | None = None

    async def start(self) -> None:
        await self.source.start()
        if self.forwarder is not None:
            self.forwarder.start()
            if self._sync is not None:  # in the background: the vehicles may not be heard yet
                self._sync_task = asyncio.create_task(self._sync(), name="mocap-timesync")

    async def stop(self) -> None:
        task, self._sync_task = self._sync_task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        if self.forwarder is not None:
            self.forwarder.stop()
        await self.source.stop()


def mocap_pose_source(
    config: MocapConfig, mission: Any, *, forward: bool = True
) -> Callable[[LinkManager, Clock], PoseSource]:
    """The runner's pose-source factory for ``config`` (usually ``mission.mocap``)."""
    config.check_vehicles(mission.vehicles)
    links_of = {n: v.link for n, v in mission.vehicles.items()}
    sysids = {n: v.sysid for n, v in mission.vehicles.items()}
    if forward:
        check_forwarding_links(config.bodies, links_of, sysids)

    def make(manager: LinkManager, clock: Clock) -> PoseSource:
        source = make_pose_source(config, clock)
        assert isinstance(source, BufferedPoseSource)
        if not forward:
            return ForwardingPoseSource(source, None)

        def send(name: str, msg: Any) -> None:
            manager.vehicle(name).send(msg)

        def stamp(name: str, t_capture: float) -> int:
            return manager.clock_of(name).stamp_usec(t_capture, clock)

        async def sync() -> None:
            await asyncio.gather(*(measure_clock(manager, n, clock) for n in config.bodies))

        forwarder = PoseForwarder.from_config(
            config, source, send, clock, sysids=sysids, stamp=stamp
        )
        return ForwardingPoseSource(source, forwarder, sync)

    return make


HEARD_WITHIN_S = 60.0  # how long the background TIMESYNC waits for a vehicle to be heard


async def measure_clock(
    manager: LinkManager, name: str, clock: Clock, heard_within_s: float = HEARD_WITHIN_S
) -> None:
    """TIMESYNC with ``name`` once it is heard; from then on its poses are stamped in its own
    clock (when it answered: else they stay in UNIX time)."""
    v = manager.vehicle(name)
    if not await wait_until(clock, lambda: v.state.heartbeat is not None, heard_within_s):
        return
    manager.clock_measured(name, await measure(v.link, v.state, clock))
