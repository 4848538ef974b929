"""ControlLoop on its own: fake vehicles, scripted poses, a lock-step clock (no sockets, no sim).

The clock jumps to the next sleeper's wake-up only once every task is blocked, so the loop's
timing is exact clock arithmetic however loaded the machine is.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import math
from collections.abc import Callable, Coroutine, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.config.mission import MissionConfig, load_mission
from gcs.link.errors import LinkError
from gcs.link.vehicle_state import VehicleState
from gcs.mission.control_loop import (
    BURST_SPLIT,
    FAST_BOUND,
    MIN_GAP_SPLIT,
    ControlLoop,
    LoopHooks,
)
from gcs.mission.controller import Controller, load_mission_qtable
from gcs.mission.failsafe import FailsafeMonitor
from gcs.mission.takeover import TakeoverWatch
from gcs.pose.mission_frames import MissionFrames
from gcs.pose.mock import MockPoseSource, ScriptPose

MISSION = Path(__file__).resolve().parent.parent / "mission_configs/missions/indoor-px4.yaml"
EPS = 1e-9


class LockStepClock:
    """Virtual time: ``run_until`` lets every task run until blocked, then wakes the next sleeper."""

    def __init__(self) -> None:
        self._t = 0.0
        self._sleepers: list[tuple[float, int, asyncio.Future[None]]] = []
        self._seq = itertools.count()

    @property
    def speed(self) -> float:
        return math.inf

    def now(self) -> float:
        return self._t

    def wall(self) -> float:
        return 1_700_000_000.0 + self._t

    async def sleep(self, dt: float) -> None:
        fut: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        heapq.heappush(self._sleepers, (self._t + max(0.0, dt), next(self._seq), fut))
        await fut

    @staticmethod
    async def _settle() -> None:
        for _ in range(30):
            await asyncio.sleep(0)

    async def run_until(self, t_end: float) -> None:
        while True:
            await self._settle()
            while self._sleepers and self._sleepers[0][2].cancelled():
                heapq.heappop(self._sleepers)
            if not self._sleepers or self._sleepers[0][0] > t_end:
                self._t = max(self._t, t_end)
                await self._settle()
                return
            t, _, fut = heapq.heappop(self._sleepers)
            self._t = max(self._t, t)
            fut.set_result(None)


class FakeVehicle:
    """Records every setpoint (clock time, local NED m/s)."""

    def __init__(self, name: str, sysid: int, clock: LockStepClock) -> None:
        self.state = VehicleState(name, sysid)
        self.strategy: Any = None  # never asked: no heartbeat, so no takeover check
        self.clock = clock
        self.sent: list[tuple[float, np.ndarray]] = []
        self.broken = False

    def send_velocity(self, velocity_ned: np.ndarray) -> None:
        if self.broken:
            raise LinkError(f"{self.state.name}: link closed")
        self.sent.append((self.clock.now(), np.array(velocity_ned, dtype=float)))

    def times(self) -> np.ndarray:
        return np.array([t for t, _ in self.sent])


class Rig:
    """A ControlLoop over fake vehicles and a mock pose source at ``pose_hz``."""

    def __init__(
        self,
        pose_hz: float = 50.0,
        poses: Callable[[float], Mapping[str, ScriptPose]] | None = None,
        with_controller: bool = False,
    ) -> None:
        self.mission: MissionConfig = load_mission(MISSION)
        self.names = list(self.mission.vehicles)
        self.clock = LockStepClock()
        self.vehicles = {
            n: FakeVehicle(n, v.sysid, self.clock) for n, v in self.mission.vehicles.items()
        }
        self.heard_until: dict[str, float] = dict.fromkeys(self.names, math.inf)
        self.notes: list[tuple[str, bool]] = []
        self.landed: list[tuple[float, str]] = []
        starts = {n: np.array([*self.mission.start_ne(n), -1.2]) for n in self.names}
        self.script = poses or (lambda t: {n: (p, None) for n, p in starts.items()})
        self.poses = MockPoseSource(self.names, self.script, self.clock, rate_hz=pose_hz)
        self.poses.on_pose(self._heard)
        self.monitor = FailsafeMonitor(self.names, self.mission.safety)
        controller = None
        if with_controller:
            controller = Controller(self.mission, load_mission_qtable(self.mission, MISSION))
        self.loop = ControlLoop(
            self.names,
            self.mission.flight.rate_hz,
            self.mission.safety.stale_pose_hold_s,
            self.clock,
            self.vehicles.__getitem__,
            MissionFrames(self.mission),
            self.monitor,
            TakeoverWatch(),
            controller,
            LoopHooks(
                note=lambda text, fs: self.notes.append((text, fs)),
                on_land=lambda name, why: self.landed.append((self.clock.now(), name)),
            ),
        )
        self.loop.attach(self.poses)

    def _heard(self, _name: str, sample: Any) -> None:
        # Telemetry keeps coming with the poses, each vehicle's until its ``heard_until``.
        for name, veh in self.vehicles.items():
            if sample.t_received <= self.heard_until[name]:
                veh.state.stats.last_heard = sample.t_received

    @property
    def period(self) -> float:
        return 1.0 / self.mission.flight.rate_hz

    def fly(self, steps: Callable[[Rig], Coroutine[Any, Any, None]]) -> None:
        async def main() -> None:
            await self.poses.start()
            task = asyncio.ensure_future(self.loop.run())
            try:
                await steps(self)
            finally:
                task.cancel()
                await self.poses.stop()
                with pytest.raises(asyncio.CancelledError):
                    await task

        asyncio.run(main())


def gaps_within_bounds(times: np.ndarray, period: float) -> None:
    gaps = np.diff(times)
    assert gaps.size > 0
    assert gaps.min() >= period / MIN_GAP_SPLIT - EPS, "two setpoints too close together"
    # on average no faster than the rate bound: in any ten periods at most 10 FAST_BOUND + 1
    window = 10 * period
    ahead = np.searchsorted(times, times + window - EPS, side="left") - np.arange(times.size)
    assert ahead.max() <= 10 * FAST_BOUND + 1, "faster than the rate bound"
    # a setpoint due when the pose it would answer is due too waits a moment for that pose
    assert gaps.max() <= period * (1 + 1 / BURST_SPLIT) + EPS, "a setpoint came too late"


@pytest.mark.parametrize("pose_hz", [5.0, 37.0, 50.0, 200.0])
def test_hover_streams_zero_velocity_at_the_stream_rate_whatever_the_pose_rate(
    pose_hz: float,
) -> None:
    rig = Rig(pose_hz=pose_hz)

    async def steps(r: Rig) -> None:
        await r.clock.run_until(0.5)
        assert all(not v.sent for v in r.vehicles.values()), "nothing before hover()"
        r.loop.hover(r.names)
        await r.clock.run_until(5.5)

    rig.fly(steps)
    for name, veh in rig.vehicles.items():
        t = veh.times()
        assert t[0] >= 0.5 and t[0] <= 0.5 + rig.period + EPS, name
        gaps_within_bounds(t, rig.period)
        assert all(np.array_equal(v, np.zeros(3)) for _, v in veh.sent), name
        assert rig.loop.setpoint(name) is not None
    assert rig.notes == [], "a steady hover raises no failsafe"


def test_stop_means_no_further_setpoint_to_anyone() -> None:
    rig = Rig(with_controller=True)
    stopped_at: list[float] = []

    async def steps(r: Rig) -> None:
        r.loop.hover(r.names)
        await r.clock.run_until(1.0)
        r.loop.start()
        await r.clock.run_until(3.0)
        t0 = r.clock.now()
        stop = asyncio.ensure_future(r.loop.stop(hover_s=0.5))
        await r.clock.run_until(t0 + 0.5 + 1e-6)
        assert stop.done()
        stopped_at.append(r.clock.now())
        r.loop.hover(r.names)  # a stopped stream does not start again
        r.loop.start()
        await r.clock.run_until(t0 + 3.0)

    rig.fly(steps)
    t_stop = stopped_at[0]
    for name, veh in rig.vehicles.items():
        assert veh.times()[-1] <= t_stop + EPS, f"{name} got a setpoint after stop()"
        during = [v for t, v in veh.sent if t >= t_stop - 0.5 + rig.period]
        assert during and all(np.array_equal(v, np.zeros(3)) for v in during), name
        assert rig.loop.setpoint(name) is None
    flying = [v for t, v in rig.vehicles["alpha"].sent if 1.5 < t < 2.9]
    assert any(np.linalg.norm(v) > 0.05 for v in flying), "the controller's setpoints went out"
    assert rig.loop.streaming == frozenset()


def test_a_vehicle_whose_link_is_lost_gets_no_setpoint_after_the_drop() -> None:
    rig = Rig()
    lost_at = 2.0
    rig.heard_until["bravo"] = lost_at

    async def steps(r: Rig) -> None:
        r.loop.hover(r.names)
        await r.clock.run_until(6.0)

    rig.fly(steps)
    drops = [text for text, fs in rig.notes if text.startswith("bravo: DROP")]
    assert len(drops) == 1 and all(fs for _, fs in rig.notes)
    last = rig.vehicles["bravo"].times()[-1]
    heard = rig.vehicles["bravo"].state.stats.last_heard
    assert heard is not None and lost_at - rig.period < heard <= lost_at
    limit = heard + rig.mission.safety.link_lost_s
    # dropped at the first tick past the link-lost limit, and not one setpoint after it
    assert limit - rig.period - EPS <= last <= limit + EPS
    assert "bravo" not in rig.loop.streaming and rig.loop.setpoint("bravo") is None
    for name in ("alpha", "charlie"):
        gaps_within_bounds(rig.vehicles[name].times(), rig.period)
        assert rig.vehicles[name].times()[-1] > 6.0 - rig.period - EPS


def test_a_stale_pose_holds_then_lands_and_the_landing_vehicle_gets_no_more_setpoints() -> None:
    mission = load_mission(MISSION)
    starts = {n: np.array([*mission.start_ne(n), -1.2]) for n in mission.vehicles}
    gone_at = 1.0

    def script(t: float) -> dict[str, ScriptPose]:
        return {n: (p, None) for n, p in starts.items() if n != "charlie" or t < gone_at}

    rig = Rig(poses=script)

    async def steps(r: Rig) -> None:
        r.loop.hover(r.names)
        await r.clock.run_until(4.0)

    rig.fly(steps)
    safety = rig.mission.safety
    kinds = [text.split(":")[1].strip() for text, _ in rig.notes if text.startswith("charlie")]
    assert kinds == ["HOLD", "LAND"]
    ((t_land, who),) = rig.landed
    assert who == "charlie"
    assert gone_at + safety.stale_pose_land_s - 0.1 <= t_land
    assert rig.vehicles["charlie"].times()[-1] < t_land + EPS
    assert all(np.array_equal(v, np.zeros(3)) for _, v in rig.vehicles["charlie"].sent)


def test_a_send_that_fails_is_noted_and_the_others_still_get_theirs() -> None:
    rig = Rig()
    rig.vehicles["alpha"].broken = True

    async def steps(r: Rig) -> None:
        r.loop.hover(r.names)
        await r.clock.run_until(1.0)

    rig.fly(steps)
    assert rig.notes and all(t.startswith("alpha: setpoint not sent") for t, _ in rig.notes)
    for name in ("bravo", "charlie"):
        gaps_within_bounds(rig.vehicles[name].times(), rig.period)
