"""Mocap as the mission runner's pose source, with forwarding to the vehicles bundled in.

``mocap_pose_source(config, mission, forward=True)`` returns the factory the runner takes
(``Callable[[LinkManager, Clock], PoseSource]``). The source it builds connects to the mocap
server on ``start`` and, when forwarding, measures each tracked vehicle's clock with TIMESYNC
(``gcs.link.vehicle_clock``: from then on its poses are stamped in its own clock) and sends
each vehicle its own pose over the runner's links (after checking that no two tracked vehicles
share a link); ``stop`` undoes both. For a dry run, pass the config returned by
``gcs.mission.dry_run_mocap.serve_mission_mocap``.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING, Any

from gcs.config.mocap import MocapConfig
from gcs.link.timesync import measure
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
        sync: Callable[[], Awaitable[None]] | None = None,
    ) -> None:
        super().__init__(source.buffer)
        self.source = source
        self.forwarder = forwarder
        self._sync = sync

    async def start(self) -> None:
        await self.source.start()
        if self.forwarder is not None:
            if self._sync is not None:
                await self._sync()
            self.forwarder.start()

    async def stop(self) -> None:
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


async def measure_clock(manager: LinkManager, name: str, clock: Clock) -> None:
    """TIMESYNC with ``name``; its poses are stamped in its own clock when it answered."""
    v = manager.vehicle(name)
    manager.clock_measured(name, await measure(v.link, v.state, clock))
