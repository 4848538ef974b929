"""Poses from the vehicles' own telemetry: LOCAL_POSITION_NED through the link layer.

The autopilot's local NED estimate is used as is: on an indoor mission all vehicles share the
mocap (or simulator) frame, so their local frames coincide with the mission's.
LOCAL_POSITION_NED carries no capture time we can map without TIMESYNC, so ``t_capture`` is the
arrival time (zero latency as far as this source knows); the link layer's receive path is the
only delay. Frozen-pose detection is off by default: an autopilot's estimate of a vehicle
standing still can legitimately repeat bit for bit; staleness here means "no new message".
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from gcs.clock import Clock
from gcs.link import LinkManager
from gcs.link.vehicle_state import VehicleState
from gcs.pose.source import BufferedPoseSource, PoseBuffer, PoseSample


class MavlinkPoseSource(BufferedPoseSource):
    """A ``PoseSource`` fed by LOCAL_POSITION_NED of the manager's vehicles."""

    def __init__(self, manager: LinkManager, clock: Clock, frozen_after: float | None = None):
        super().__init__(PoseBuffer(list(manager.vehicles), frozen_after=frozen_after))
        self.manager = manager
        self.clock = clock
        self._unsubscribe: list[Callable[[], None]] = []
        self._frames: dict[str, int] = {}

    async def start(self) -> None:
        if self._unsubscribe:
            return
        for name, veh in self.manager.vehicles.items():
            self._frames[name] = 0
            self._unsubscribe.append(
                veh.link.subscribe("LOCAL_POSITION_NED", self._handler(name), veh.sysid)
            )

    def _handler(self, name: str) -> Callable[[VehicleState, Any], None]:
        def on_position(state: VehicleState, msg: Any) -> None:
            now = self.clock.now()
            self._frames[name] += 1
            self.buffer.publish(
                name,
                PoseSample(
                    position_ned=np.array([msg.x, msg.y, msg.z], dtype=np.float64),
                    quaternion_wxyz=None,
                    t_capture=now,
                    t_received=now,
                    frame_number=self._frames[name],
                ),
            )

        return on_position

    async def stop(self) -> None:
        for unsub in self._unsubscribe:
            unsub()
        self._unsubscribe.clear()
