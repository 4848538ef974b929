"""A pose source with static or scripted poses (the ``mock`` backend): tests, demos, bench.

A *script* is a function of clock time returning, per vehicle, ``(position_ned (3,),
quaternion_wxyz (4,) or None)``; a vehicle missing from the returned mapping gets no sample
that tick (a dropout). ``static_script`` builds one from fixed poses. Samples are published
at ``rate_hz`` clock-Hz by a background task, or one tick at a time with ``tick()`` when the
test drives a ``ManualClock``. Frozen-pose detection is off by default because a static
mock repeats identical values on purpose. Velocities are the scripted positions differentiated
over the publishing times (``gcs.pose.source.differentiated_velocity``): zero for a static
script, NaN on a vehicle's first sample.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable, Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from gcs.pose.source import (
    BufferedPoseSource,
    FloatArray,
    PoseBuffer,
    PoseSample,
    differentiated_velocity,
)
from spacetime.clock import Clock

ScriptPose = tuple[FloatArray, FloatArray | None]
Script = Callable[[float], Mapping[str, ScriptPose]]

IDENTITY_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


def static_script(poses: Mapping[str, ArrayLike | tuple[ArrayLike, ArrayLike | None]]) -> Script:
    """A script that always returns the given poses.

    Each value is a position ``[n, e, d]`` (level, facing north) or ``(position, quat_wxyz)``.
    """
    fixed: dict[str, ScriptPose] = {}
    for name, value in poses.items():
        if isinstance(value, tuple) and len(value) == 2:
            pos, quat = value
            q = None if quat is None else np.asarray(quat, dtype=np.float64)
        else:
            pos, q = value, IDENTITY_WXYZ.copy()
        p = np.asarray(pos, dtype=np.float64)
        if p.shape != (3,):
            raise ValueError(f"poses.{name}: expected [north, east, down], got shape {p.shape}")
        if q is not None and q.shape != (4,):
            raise ValueError(f"poses.{name}: expected a (w, x, y, z) quaternion, got {q.shape}")
        fixed[name] = (p, q)

    def script(_t: float) -> Mapping[str, ScriptPose]:
        return fixed

    return script


class MockPoseSource(BufferedPoseSource):
    """Publishes ``script(now)`` for every vehicle each ``1 / rate_hz`` clock seconds."""

    def __init__(
        self,
        vehicles: Iterable[str],
        script: Script,
        clock: Clock,
        rate_hz: float = 50.0,
        frozen_after: float | None = None,
    ) -> None:
        super().__init__(PoseBuffer(vehicles, frozen_after=frozen_after))
        if not 0 < rate_hz <= 1000:
            raise ValueError(f"rate_hz: must be in (0, 1000], got {rate_hz!r}")
        self._script = script
        self._clock = clock
        self._period = 1.0 / rate_hz
        self._frame = 0
        self._task: asyncio.Task[None] | None = None

    def tick(self) -> int:
        """Publish one frame at the clock's current time; returns how many vehicles got one."""
        now = self._clock.now()
        self._frame += 1
        n = 0
        for name, (pos, quat) in self._script(now).items():
            if name not in self.buffer.vehicles:
                continue
            vel = differentiated_velocity(self.buffer.latest(name), pos, now)
            sample = PoseSample(
                pos,
                quat,
                t_capture=now,
                t_received=now,
                frame_number=self._frame,
                velocity_ned_m_s=vel,
            )
            n += int(self.buffer.publish(name, sample))
        return n

    async def _run(self) -> None:
        next_t = self._clock.now()
        while True:
            self.tick()
            next_t += self._period
            # Absolute schedule: a late tick is not made up with a burst, it just slips.
            next_t = max(next_t, self._clock.now())
            await self._clock.sleep(next_t - self._clock.now())

    async def start(self) -> None:
        if self._task is None:
            self._task = asyncio.create_task(self._run(), name="mock-pose-source")

    async def stop(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
