"""Poses from the vehicles' own telemetry: LOCAL_POSITION_NED through the link layer.

Positions are in the mission frame. Indoors the local NED estimate is used as is (every
vehicle's estimator is fed the room's frame); outdoors each vehicle's LOCAL_POSITION_NED is
placed through its own EKF origin (``gcs.pose.mission_frames``). Local position plus origin,
rather than GLOBAL_POSITION_INT: LOCAL_POSITION_NED is the estimate the autopilot's own
position controller flies on, comes at the higher rate, in float metres (GLOBAL_POSITION_INT is
quantised to 1e-7 deg and mm), and with its velocity in the same frame; GLOBAL_POSITION_INT and
HOME_POSITION keep checking that the origin stays put. A vehicle whose origin is unknown has no
pose (it is stale, so it never flies).
LOCAL_POSITION_NED carries no capture time we can map without TIMESYNC, so ``t_capture`` is the
arrival time (zero latency as far as this source knows); the link layer's receive path is the
only delay. The velocity is the message's own (``vx, vy, vz``: the estimator's), rotated into
the mission frame with the position, so one message gives one sample. Frozen-pose detection is off by default: an autopilot's estimate of a vehicle
standing still can legitimately repeat bit for bit; staleness here means "no new message".
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gcs.link import LinkManager
from gcs.link.vehicle_state import VehicleState
from gcs.pose.mission_frames import MissionFrames
from gcs.pose.source import BufferedPoseSource, PoseBuffer, PoseSample
from spacetime.clock import Clock


class MavlinkPoseSource(BufferedPoseSource):
    """A ``PoseSource`` fed by LOCAL_POSITION_NED of the manager's vehicles."""

    def __init__(
        self,
        manager: LinkManager,
        clock: Clock,
        frozen_after: float | None = None,
        frames: MissionFrames | None = None,
    ):
        super().__init__(PoseBuffer(list(manager.vehicles), frozen_after=frozen_after))
        self.manager = manager
        self.clock = clock
        self.frames = frames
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
            # one decode per message: the vehicle state has just turned this very message into
            # arrays (subscribers run after it), and a new message gets new arrays there
            lp = state.position
            if lp is None:
                return
            pos, vel = lp.position, lp.velocity
            if self.frames is not None:
                self.frames.watch(name, state, now)
                frame = self.frames.frame(name)
                if frame is None:
                    return  # outdoors with no origin yet: no pose in the mission frame
                pos = frame.to_mission(pos)
                vel = frame.velocity_to_mission(vel)
            self._frames[name] += 1
            self.buffer.publish(
                name,
                PoseSample(
                    position_ned=pos,
                    quaternion_wxyz=None,
                    t_capture=now,
                    t_received=now,
                    frame_number=self._frames[name],
                    velocity_ned_m_s=vel,
                ),
            )

        return on_position

    async def stop(self) -> None:
        for unsub in self._unsubscribe:
            unsub()
        self._unsubscribe.clear()
