"""A ``PoseSource`` fed by a motion-capture backend: body names -> vehicles, axes -> NED.

Capture times: servers stamp frames on their own clock. ``ServerClockMap`` maps them onto the
GCS clock with the smallest offset seen so far (``t_received - t_server``), the usual
one-way estimate: the fastest frame is taken as zero-latency, so reported latency is the
delay *above* the fastest delivery (queueing, jitter), which is what grows when the link or
the GCS falls behind. The offset creeps up by at most 200 ppm so clock drift does not
accumulate; a server restart (timestamps going backwards) resets the map. Frames without a
server timestamp are stamped on arrival. A frame that says how old it was when it left the
server (``MocapFrame.latency_s``, NatNet) is mapped by its transmit time instead, and its
capture time is that minus its age: then only the fastest network delivery is taken as zero,
not the mocap system's own processing, so ``t_received - t_capture`` is the whole mocap leg.
Mocap measures poses only: each sample's velocity is the positions differentiated over these
capture times (``differentiated_velocity``).

``make_pose_source(config, clock)`` is what the mission runner calls: a ``MockPoseSource``
for ``system: mock``, otherwise a ``MocapPoseSource`` over the configured backend. Once
started, a watchdog reconnects when the server drops the connection (a QTM restart, a
network blip); until then the bodies go stale and the control loop's failsafe acts.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math

import numpy as np

from gcs.config.mocap import MocapConfig
from gcs.mocap.backends import MocapBackend, MocapConnectError, MocapFrame, make_backend
from gcs.pose.mock import MockPoseSource, ScriptPose, static_script
from gcs.pose.source import (
    BufferedPoseSource,
    PoseBuffer,
    PoseSample,
    PoseSource,
    differentiated_velocity,
)
from spacetime.clock import Clock
from spacetime.frames import FrameConverter

LOG = logging.getLogger(__name__)
WATCHDOG_PERIOD_S = 0.25  # how often the connection is checked (wall seconds)
RECONNECT_BACKOFF_S = 1.0  # pause after a failed reconnect attempt


class ServerClockMap:
    """Maps server timestamps (s) to local clock seconds via the minimum observed offset.

    The offset may creep up by ``drift`` (s/s) between frames so that a server clock running
    slower than ours (crystal drift, tens of ppm) does not make capture times fall further
    and further behind over a long flight day.
    """

    def __init__(self, drift: float = 2e-4) -> None:
        self._drift = drift
        self._offset = math.inf
        self._last_server = -math.inf
        self._last_rx = -math.inf

    def to_local(self, t_server: float, t_received: float) -> float:
        if t_server < self._last_server:
            self._offset = math.inf  # server restarted its clock
        elif math.isfinite(self._offset):
            self._offset += self._drift * max(0.0, t_received - self._last_rx)
        self._last_server = t_server
        self._last_rx = t_received
        self._offset = min(self._offset, t_received - t_server)
        return t_server + self._offset


class MocapPoseSource(BufferedPoseSource):
    """Poses of the configured vehicles from a mocap server, in NED."""

    def __init__(
        self, config: MocapConfig, clock: Clock, backend: MocapBackend | None = None
    ) -> None:
        super().__init__(PoseBuffer(config.bodies.keys(), frozen_after=config.frozen_after_s))
        self.config = config
        self._clock = clock
        self.backend = backend if backend is not None else make_backend(config)
        self._conv = FrameConverter(config.up_axis, config.forward_axis)
        self._vehicle_of_body = config.vehicle_of_body
        self._clock_map = ServerClockMap()
        self.frames_received = 0
        self.bad_bodies = 0
        self.server_bodies: list[str] | None = None
        self._started = False
        self._watchdog: asyncio.Task[None] | None = None
        self.reconnects = 0

    @property
    def connected(self) -> bool:
        return self._started and self.backend.connected

    async def _connect(self) -> None:
        names = await self.backend.connect(self.config.connect_timeout_s)
        self.server_bodies = names
        if names is not None:
            missing = [
                f"{body!r} (vehicle {veh})"
                for veh, body in self.config.bodies.items()
                if body not in names
            ]
            if missing:
                await self.backend.close()
                raise MocapConnectError(
                    f"{self.backend.address}: rigid bodies {', '.join(missing)} are not defined "
                    f"on the server (it has: {', '.join(names) or 'none'}); check mocap.bodies"
                )
        await self.backend.start(self.handle_frame)

    async def start(self) -> None:
        """Connect (raising a clear error if that fails), then keep the connection up."""
        if self._started:
            return
        await self._connect()
        self._started = True
        self._watchdog = asyncio.create_task(self._keep_connected(), name="mocap-watchdog")

    async def _keep_connected(self) -> None:
        """Reconnect after the server drops us; meanwhile the bodies simply go stale."""
        while True:
            await asyncio.sleep(WATCHDOG_PERIOD_S)
            if self.backend.connected:
                continue
            self.reconnects += 1
            LOG.warning("%s: connection lost, reconnecting", self.backend.address)
            try:
                await self.backend.close()
                await self._connect()
            except (MocapConnectError, OSError) as exc:
                LOG.warning("%s: reconnect failed: %s", self.backend.address, exc)
                await asyncio.sleep(RECONNECT_BACKOFF_S)

    async def stop(self) -> None:
        self._started = False
        task, self._watchdog = self._watchdog, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        await self.backend.close()

    def handle_frame(self, frame: MocapFrame) -> None:
        """Convert and publish one frame (called by the backend in the event loop)."""
        t_rx = self._clock.now()
        self.frames_received += 1
        if frame.timestamp_s is None:
            t_cap = t_rx
        elif frame.latency_s is not None:
            age = frame.latency_s
            t_cap = self._clock_map.to_local(frame.timestamp_s + age, t_rx) - age
        else:
            t_cap = self._clock_map.to_local(frame.timestamp_s, t_rx)
        for body in frame.bodies:
            vehicle = self._vehicle_of_body.get(body.name)
            if vehicle is None:
                continue  # a rigid body that is not one of ours
            if not np.all(np.isfinite(body.position_m)) or (
                body.rotation is not None and not np.all(np.isfinite(body.rotation))
            ):
                self.bad_bodies += 1
                continue  # an untracked or corrupt body: skip it, it goes stale
            pos = self._conv.position_to_ned(body.position_m)
            quat = None if body.rotation is None else self._conv.rotation_to_ned(body.rotation)
            vel = differentiated_velocity(self.buffer.latest(vehicle), pos, t_cap)
            sample = PoseSample(pos, quat, t_cap, t_rx, frame.frame_number, velocity_ned_m_s=vel)
            self.buffer.publish(vehicle, sample)


def mock_source(config: MocapConfig, clock: Clock) -> MockPoseSource:
    """The ``system: mock`` source: the configured fixed poses, at ``stream_hz`` (100 Hz)."""
    poses: dict[str, ScriptPose] = {}
    for vehicle, body in config.bodies.items():
        mp = config.mock[body]
        half = math.radians(mp.yaw_deg) / 2
        poses[vehicle] = (
            np.array(mp.position, dtype=np.float64),
            np.array([math.cos(half), 0.0, 0.0, math.sin(half)]),
        )
    return MockPoseSource(
        config.bodies.keys(),
        static_script(poses),
        clock,
        rate_hz=config.stream_hz or 100.0,
        frozen_after=None,
    )


def make_pose_source(config: MocapConfig, clock: Clock) -> PoseSource:
    """The pose source for a ``mocap:`` section (not started)."""
    if config.system == "mock":
        return mock_source(config, clock)
    return MocapPoseSource(config, clock)
