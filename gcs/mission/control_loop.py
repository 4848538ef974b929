"""The setpoint stream of a flight and its one owner, ``ControlLoop``.

The loop is the only sender of velocity setpoints and the only writer of who gets them and of
what each got last. The runner's phases steer it with three calls:

- ``hover(names)``: the stream begins (or goes on) to ``names`` at zero velocity, with the
  takeover and failsafe checks on every tick. PX4 needs this stream before OFFBOARD, ArduPilot
  is happy with it before GUIDED setpoints.
- ``start()``: the controller's setpoints go out (the formation flight).
- ``stop(hover_s)``: checks and controller off, the streamed vehicles hover ``hover_s`` clock
  seconds (an orderly stop; 0 for an immediate one), then no setpoint to anyone, ever again.

A vehicle leaves the stream for good (``drop``) when it lands, when a failsafe drops it (link
lost: its own offboard-loss failsafe takes over) and when someone takes it over; a held one
stays in the stream at zero velocity. ``hold()`` keeps the controller running (and logged) but
sends every vehicle zero (``rc.on_takeover: hold``).

Timing: a tick runs when every vehicle it waits for has a new pose (low latency; vehicles
report in bursts, so one tick answers the whole burst), but never sooner than ``period / 1.5``
after the previous one, and at the latest one period after it: the setpoint rate stays within
``[rate_hz, 1.5 rate_hz]`` whatever the poses do. Every wait is on the injected clock.

One tick reads one snapshot of the pose source: positions and velocities in the mission frame
(``PoseSample``); setpoints are mission-frame velocities, turned into each vehicle's local NED
at the moment of sending (``MissionFrames.velocity_to_local``).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gcs.link.autopilot import AutopilotStrategy
from gcs.link.errors import LinkError
from gcs.link.vehicle_state import VehicleState
from gcs.mission.controller import Controller
from gcs.mission.failsafe import Action, FailsafeMonitor, Observation, Status
from gcs.mission.loop_stats import LoopStats
from gcs.mission.takeover import Takeover, TakeoverWatch
from gcs.pose.mission_frames import MissionFrames
from gcs.pose.source import PoseSample, PoseSource
from gcs.record.controller_log import ControllerLogWriter
from spacetime.clock import Clock

FAST_BOUND = 1.5
"""Ticks come at most this many times the stream rate (a tick waits ``period / FAST_BOUND``)."""


class StreamedVehicle(Protocol):
    """What the loop needs of a vehicle (``gcs.link.vehicle.Vehicle`` has it)."""

    @property
    def state(self) -> VehicleState: ...

    @property
    def strategy(self) -> AutopilotStrategy: ...

    def send_velocity(self, velocity_ned: np.ndarray) -> None: ...


def _nothing(*_: object) -> None:
    return None


@dataclass
class LoopHooks:
    """How the loop tells the runner what it found; each must return at once."""

    note: Callable[[str, bool], None] = _nothing
    """``note(text, failsafe)``: an event for the log and the summary."""
    on_takeover: Callable[[str, Takeover, float], None] = _nothing
    """``(vehicle, takeover, now)`` after the vehicle left the stream for good."""
    on_land: Callable[[str, str], None] = _nothing
    """``(vehicle, reason)``: a failsafe lands it (the runner sends LAND and calls ``drop``)."""
    on_tick: Callable[[float], None] = _nothing
    """After every tick, with its clock time."""


class ControlLoop:
    """The setpoint stream of one flight (see the module docstring)."""

    def __init__(
        self,
        names: Iterable[str],
        rate_hz: float,
        stale_pose_hold_s: float,
        clock: Clock,
        vehicle: Callable[[str], StreamedVehicle],
        frames: MissionFrames,
        monitor: FailsafeMonitor,
        watch: TakeoverWatch,
        controller: Controller | None = None,
        hooks: LoopHooks | None = None,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz: must be > 0, got {rate_hz!r}")
        self.names = list(names)
        self.period_s = 1.0 / rate_hz
        self.stale_pose_hold_s = stale_pose_hold_s
        self.clock = clock
        self._vehicle = vehicle
        self.frames = frames
        self.monitor = monitor
        self.watch = watch
        self.controller = controller
        self.hooks = hooks or LoopHooks()
        self.stats = LoopStats()
        self._poses: PoseSource | None = None
        self._ctl_log: ControllerLogWriter | None = None
        # The stream's state: written here only.
        self._streaming: set[str] = set()
        self._last_sent: dict[str, np.ndarray] = {n: np.zeros(3) for n in self.names}
        self._checking = False  # takeover and failsafe checks each tick
        self._driving = False  # the controller's setpoints go out
        self._held = False  # the controller runs, every vehicle is sent zero
        self._stopped = False
        self._active_events: set[str] = set()
        # Wake-ups
        self._wake = asyncio.Event()
        self._pose_pending = False
        self._newest_pose_wall = 0.0
        self._seen: set[str] = set()  # vehicles with a new pose since the last tick
        self._expected: set[str] = set(self.names)  # whose new poses a tick waits for

    # -- what the phases call ----------------------------------------------------------------
    def attach(self, poses: PoseSource, controller_log: ControllerLogWriter | None = None) -> None:
        """Read poses from ``poses`` (and wake on them); log controller ticks to ``controller_log``."""
        self._poses = poses
        self._ctl_log = controller_log
        poses.on_pose(self._on_pose)

    def hover(self, names: Iterable[str]) -> None:
        """Stream zero velocity to ``names`` from the next tick on, with checks every tick."""
        if self._stopped:
            return  # a stopped stream never starts again
        self._driving = False
        for name in names:
            self._streaming.add(name)
            self._last_sent[name] = np.zeros(3)
        self._checking = True

    def start(self) -> None:
        """Send the controller's setpoints to the vehicles in the stream."""
        if self.controller is None:
            raise RuntimeError("start: this loop has no controller")
        if not self._stopped:
            self._driving = True

    def hold(self) -> None:
        """Keep the controller running and logged, but send every vehicle zero velocity."""
        self._held = True

    async def stop(self, hover_s: float = 0.0) -> None:
        """Checks and controller off; hover the stream ``hover_s`` s; then no setpoint at all."""
        self._checking = False
        self._driving = False
        try:
            if hover_s > 0 and self._streaming:
                for name in self._streaming:
                    self._last_sent[name] = np.zeros(3)
                await self.clock.sleep(hover_s)
        finally:
            self._stopped = True
            self._streaming.clear()

    def drop(self, name: str) -> None:
        """No more setpoints to ``name`` (it lands, was taken over, or is out of reach)."""
        self._streaming.discard(name)
        self._last_sent[name] = np.zeros(3)

    # -- queries -----------------------------------------------------------------------------
    @property
    def streaming(self) -> frozenset[str]:
        """The vehicles that get a setpoint every tick."""
        return frozenset(self._streaming)

    def setpoint(self, name: str) -> np.ndarray | None:
        """The last setpoint (mission-frame NED m/s) ``name`` gets, or None when it gets none."""
        if name not in self._streaming:
            return None
        return self._last_sent[name].copy()

    # -- the loop ------------------------------------------------------------------------------
    def _on_pose(self, vehicle: str, sample: PoseSample) -> None:
        self._seen.add(vehicle)
        self._newest_pose_wall = time.perf_counter()
        if self._seen >= self._expected:
            self._pose_pending = True
            self._wake.set()

    async def _alarm(self, wait_s: float) -> None:
        await self.clock.sleep(wait_s)
        self._wake.set()

    async def run(self) -> None:
        """Tick until cancelled (see the module docstring for when)."""
        period = self.period_s
        min_gap = period / FAST_BOUND
        last = self.clock.now() - period
        while True:
            wait = last + period - self.clock.now()
            if wait > 0 and not self._pose_pending:
                # A timer task and a plain await, not asyncio.wait_for: in Python 3.11 wait_for
                # can swallow the cancellation that ends this loop when its wait completes too.
                # The timer sleeps on the injected clock, so a test's clock drives it.
                timer = asyncio.ensure_future(self._alarm(wait))
                try:
                    await self._wake.wait()
                finally:
                    timer.cancel()
            self._wake.clear()
            now = self.clock.now()
            gap = now - last
            if gap < min_gap:
                await self.clock.sleep(min_gap - gap)
                now = self.clock.now()
            pose_wall = self._newest_pose_wall if self._pose_pending else None
            self._pose_pending = False
            self._seen.clear()
            overrun = now - last > 2.0 * period
            last = now
            self.tick(now)
            latency = time.perf_counter() - pose_wall if pose_wall is not None else None
            self.stats.tick(now, latency, overrun)
            self.hooks.on_tick(now)

    def tick(self, now: float) -> None:
        """One tick at clock time ``now``: read the poses, check, step, send."""
        poses = self._poses
        assert poses is not None, "attach a pose source before the loop runs"
        n = len(self.names)
        positions = np.full((n, 3), np.nan)
        velocities = np.zeros((n, 3))
        for i, name in enumerate(self.names):
            sample = poses.latest(name)
            if sample is not None:
                positions[i] = sample.position_ned
                # an unknown velocity (NaN) is taken as still, as a missing one always was
                velocities[i] = np.nan_to_num(sample.velocity_ned_m_s, nan=0.0)
        if self._checking:
            self._takeovers(now)
            self._failsafes(now)
        if self._driving:
            self._step(now, positions, velocities)
        for name in list(self._streaming):
            try:
                local = self.frames.velocity_to_local(name, self._last_sent[name])
                self._vehicle(name).send_velocity(local)
            except LinkError as exc:
                self.hooks.note(f"{name}: setpoint not sent: {exc}", False)
        hold = self.stale_pose_hold_s
        fresh = {nm for nm in self.monitor.flying() if poses.is_fresh(nm, now, hold)}
        self._expected = fresh or set(self.names)

    def _step(self, now: float, positions: np.ndarray, velocities: np.ndarray) -> None:
        assert self.controller is not None and self._poses is not None
        active = np.array(
            [
                self.monitor.status[nm] is Status.FLYING
                and self._poses.is_fresh(nm, now, self.stale_pose_hold_s)
                for nm in self.names
            ]
        )
        rec = self.controller.step(now, positions, velocities, active)
        if self._ctl_log is not None:
            self._ctl_log.write_tick(rec)
        for text in rec.events:
            if text not in self._active_events:
                self.hooks.note(text, "formed up" not in text)
        self._active_events = set(rec.events)
        for i, name in enumerate(self.names):
            self._last_sent[name] = np.zeros(3) if self._held else rec.sent[i]

    def _takeovers(self, now: float) -> None:
        """Take out of the stream every vehicle that left our control unasked."""
        for name in self.monitor.flying():
            veh = self._vehicle(name)
            st = veh.state
            if st.heartbeat is None:
                continue
            strat = veh.strategy
            found = self.watch.update(
                now, name, st.mode, strat.external_mode, st.armed, strat.land_mode
            )
            if found is None:
                continue
            self.monitor.force(name, Status.LANDING if found.landing else Status.TAKEN_OVER)
            self.drop(name)  # not one more setpoint
            self.hooks.on_takeover(name, found, now)

    def _failsafes(self, now: float) -> None:
        assert self._poses is not None
        obs = {}
        for name in self.monitor.flying():
            st = self._vehicle(name).state
            bat = st.battery.remaining_pct if st.battery is not None else None
            moved = self.frames.watch(name, st, now)
            obs[name] = Observation(
                pose_age=self._poses.pose_age(name, now),
                heard_age=st.stats.age(now),
                battery_fraction=None if bat is None else bat / 100.0,
                frame_moved_age=None if moved is None else now - moved.since,
                frame_moved_reason="" if moved is None else moved.reason,
            )
        for d in self.monitor.update(obs):
            self.hooks.note(f"{d.vehicle}: {d.action.value.upper()}: {d.reason}", True)
            if d.action is Action.HOLD:
                self._last_sent[d.vehicle] = np.zeros(3)
            elif d.action is Action.LAND:
                self.hooks.on_land(d.vehicle, d.reason)
                self.drop(d.vehicle)
            elif d.action is Action.DROP:
                # No more setpoints: the vehicle's own offboard-loss failsafe takes over.
                self.drop(d.vehicle)
