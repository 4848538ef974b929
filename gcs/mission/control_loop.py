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

Timing: a fresh pose is answered at once. The loop learns when each vehicle's next pose is
due (its last arrival plus its recent interval between poses). The first pose of a burst waits
up to ``period / BURST_SPLIT`` for the poses due within that long of it (vehicles that report in
phase, a simulator's fleet, get one tick for the whole burst), and not at all when none is due
so soon (vehicles that report out of phase, as independent autopilots do, are answered one by
one, and never held for the slowest); a vehicle whose poses have no rhythm yet is always
waited for. While the CPU budget below pays for answering poses one by one, the first pose
waits only for the poses due within one answer's CPU time of it (answered first, it would keep
them a whole answer behind). The answering ticks take ``TICK_SHARE`` of the time in CPU, or
what the thread's other work leaves of ``SPARE_SHARE`` when that is more (a leaky bucket: a
small fleet's poses are answered at once, each as it comes; a GCS whose
ticks are costly, or whose thread has no CPU to spare
(``BUSY_SHARE``), answers about once a period, and also pulls vehicles out of phase into
shared ticks, ``_pull_in``); on a lock-step clock, whose ticks cost nothing, pose-driven
ticks come at most every ``period / ANSWER_SPLIT`` instead. A tick sends to each vehicle
whose new pose it answers, and to each vehicle whose last setpoint is about a period old (the
stream goes on without poses, and those sends fall into shared ticks). The poses a vehicle's
answers cover arrived at least ``period / FAST_BOUND`` apart, and no two of its setpoints come
less than ``period / MIN_GAP_SPLIT`` apart: a pose that comes on time after a late answer is
answered at once, not held back to keep the late answer's spacing; a setpoint sent along in
a shared tick counts as covering a pose arriving then. A setpoint that falls due
when the vehicle's next pose is due too waits up to ``period / BURST_SPLIT`` for that pose and
answers it. So a vehicle's setpoints average at most ``FAST_BOUND rate_hz``, never come less
than ``period / MIN_GAP_SPLIT`` or more than ``period (1 + 1 / BURST_SPLIT)`` apart whatever the
poses do (with poses at the stream rate, its rate is theirs). Every wait is on the injected
clock (on a real one, a wait shorter than a millisecond needs ``spacetime.event_loop``'s
selector to be kept).

One tick reads one snapshot of the pose source: positions and velocities in the mission frame
(``PoseSample``); setpoints are mission-frame velocities, turned into each vehicle's local NED
at the moment of sending (``MissionFrames.velocity_to_local``).
"""

from __future__ import annotations

import asyncio
import math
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
"""A vehicle's setpoints come at most this many times the stream rate, on average: the poses
its answers cover arrived at least ``period / FAST_BOUND`` apart."""
MIN_GAP_SPLIT = 3.0
"""No two setpoints to one vehicle come less than ``period / MIN_GAP_SPLIT`` apart."""
ANSWER_SPLIT = 10.0
"""On a lock-step clock (whose ticks cost no time, so no CPU budget is kept) pose-driven ticks
come at most every ``period / ANSWER_SPLIT``: a fresh pose waits at most that long, plus its
burst's wait. On a running clock the CPU budget (``TICK_SHARE``) spaces them."""
CHECK_SPLIT = 3.0
"""The takeover and failsafe checks run at most every ``period / CHECK_SPLIT`` (and at least
every period)."""
STARVED_SPLIT = 3.0
"""A loop whose ticks' CPU time spaces its answers more than ``period / STARVED_SPLIT`` apart is
short of CPU: it sends vehicles along in shared ticks and pulls them into phase (``_pull_in``)."""
TICK_SHARE = 0.25
"""The answering ticks take at most this share of the time in CPU time, so a GCS
whose ticks are costly (a large fleet, a slow computer) falls back towards one tick a period by
itself, and its receive path keeps the rest."""
BUSY_SHARE = 0.85
"""A loop thread that used more than this share of a core (reading datagrams, ticking) over
``BUSY_WINDOW_S`` is busy: its answers fall back to about one a period, in shared ticks,
until it uses less than ``IDLE_SHARE``. (Answering sooner would take the CPU its receive
path needs: the poses would queue in the socket instead.)"""
IDLE_SHARE = 0.7
BUSY_WINDOW_S = 0.5
SPARE_SHARE = 0.6
"""While the thread has CPU to spare, the answering ticks may take more than ``TICK_SHARE``:
what its other work (reading datagrams) leaves of this share of a core, measured over
``BUSY_WINDOW_S`` (``_watch_busy``). Below ``IDLE_SHARE``, so that answering more never makes
the thread busy."""
BURST_TICKS = 3.0
"""How many answers' worth of CPU the answering ticks may save up (``_budget_at``)."""
RICH_TICKS = 2.0
"""A budget holding this many answers' worth pays for answering poses one by one: a burst's
first pose waits only one answer's CPU time for the rest (``_burst_window``). Below
``BURST_TICKS``, so that a full budget stays rich while the cost of an answer (a moving
average) drifts."""
BURST_SPLIT = 10.0
"""The first pose of a burst waits up to ``period / BURST_SPLIT`` for the rest of it: the poses
due within that long of it (vehicles in phase, a simulator's fleet, arrive within a few
milliseconds)."""
RHYTHM_GAIN = 0.2
"""Weight of the newest interval between two of a vehicle's poses in its recent interval."""
RHYTHM_MAX_PERIODS = 4.0
"""A gap between two poses over this many periods is a pause, not the vehicle's rhythm."""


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
        self._checking = False  # takeover and failsafe checks, a few times a period
        self._checked_at = -math.inf  # clock time of the last checks
        self._driving = False  # the controller's setpoints go out
        self._held = False  # the controller runs, every vehicle is sent zero
        self._stopped = False
        self._active_events: set[str] = set()
        # Wake-ups
        self._wake = asyncio.Event()
        self._newest_pose_wall = 0.0
        self._expected: set[str] = set(self.names)  # whose new poses a tick may wait for
        # Each vehicle's rhythm (clock s): its last pose's arrival, its recent interval between
        # poses (absent until two poses came close enough together), and the vehicles the first
        # pending pose waits for (``_awaited``) with how many of them are in.
        self._last_pose_at: dict[str, float] = {}
        self._interval: dict[str, float] = {}
        self._awaited: frozenset[str] = frozenset()
        self._awaited_in = 0
        # Per vehicle (clock s): its first unanswered pose's arrival, and its last setpoint.
        self._pending: dict[str, float] = {}
        self._pending_wall: dict[str, float] = {}  # the same poses' arrival, wall s (the stats)
        self._oldest_answered_wall = math.inf  # the earliest of those a tick answered
        self._fresh: set[str] = set()  # flying vehicles whose poses were fresh at the last tick
        self._sent_at: dict[str, float] = dict.fromkeys(self.names, -math.inf)
        # the arrival (clock s) of the newest pose a setpoint to the vehicle has covered
        self._covered_at: dict[str, float] = dict.fromkeys(self.names, -math.inf)
        self._tick_cpu_s = 0.0  # recent CPU time of an answering tick (moving average)
        # the answering ticks' CPU budget (clock s of CPU), as of ``_budget_t`` (``_budget_at``)
        self._budget = 0.0
        self._budget_t = -math.inf
        # whether the loop's thread has no CPU to spare (``_watch_busy``), and since when
        self._busy = False
        self._busy_wall = time.perf_counter()
        self._busy_cpu = time.thread_time()
        self._answer_cpu = 0.0  # the answering ticks' CPU time in the busy window
        self._tick_share = TICK_SHARE  # the share the answers earn while not busy
        self._split = self.period_s / ANSWER_SPLIT  # the spacing of answers _next_tick last used
        self._pull: frozenset[str] = frozenset()  # vehicles to send early (``_pull_in``)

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
        self._newest_pose_wall = time.perf_counter()
        now = self.clock.now()
        self._learn_rhythm(vehicle, now)
        if now < self._covered_at.get(vehicle, -math.inf) + self.period_s / FAST_BOUND - 1e-9:
            return  # too soon after the pose its last setpoint covered: the rate bound
        pending = self._pending
        if vehicle in pending:
            return  # a newer pose of a vehicle still waiting: the same answer covers it
        pending[vehicle] = now
        self._pending_wall[vehicle] = self._newest_pose_wall
        if len(pending) == 1:
            self._await_burst(now)
        elif vehicle in self._awaited:
            self._awaited_in += 1
        # wake the loop to schedule the answer: at the first pose, and when the burst is in
        if len(pending) == 1 or self._awaited_in >= len(self._awaited):
            self._wake.set()

    def _learn_rhythm(self, vehicle: str, now: float) -> None:
        """Fold the gap since ``vehicle``'s last pose into its recent interval between poses."""
        last = self._last_pose_at.get(vehicle)
        self._last_pose_at[vehicle] = now
        if last is None:
            return
        gap = now - last
        if gap <= 0.0:
            return  # two poses in one instant (one datagram): no interval to learn
        if gap > RHYTHM_MAX_PERIODS * self.period_s:
            self._interval.pop(vehicle, None)  # a pause: learn the rhythm anew
            return
        interval = self._interval.get(vehicle)
        self._interval[vehicle] = (
            gap if interval is None else interval + RHYTHM_GAIN * (gap - interval)
        )

    def _await_burst(self, first: float) -> None:
        """The vehicles the first pending pose (arrived at ``first``) waits for: those of
        ``_expected`` not in yet whose next pose is due within the burst's window of it either
        way (a late one is still coming), and those with no rhythm yet (``_burst_window``)."""
        window = self._burst_window()
        pending = self._pending
        awaited = []
        for name in self._expected:
            if name in pending:
                continue
            expected = self._pose_due(name)
            if expected is None or abs(expected - first) <= window:
                awaited.append(name)
        self._awaited = frozenset(awaited)
        self._awaited_in = 0

    async def _alarm(self, wait_s: float) -> None:
        await self.clock.sleep(wait_s)
        self._wake.set()

    def _next_tick(self, last: float) -> float:
        """Clock time of the next tick: an answer to pending poses, or a setpoint falling due."""
        period = self.period_s
        split = period / ANSWER_SPLIT
        earliest = last + split
        speed = self._speed()
        if speed is not None:  # a lock-step clock's ticks take no time
            cost = self._tick_cpu_s * speed
            share = self._share(cost)  # 0 for a busy thread before any answer was measured
            split = min(period, max(split, cost / share)) if share > 0 else period
            # What spaces the answers is their CPU budget, not the split: a pose that comes
            # just after another vehicle's answer is answered as soon as the budget pays.
            earliest = self._budget_at(cost)
        self._split = split
        # the checks run at least every period
        due = (min(last, self._checked_at) if self._checking else last) + period
        for name in self._streaming:
            due = min(due, self._due_at(name))
        self._pull = frozenset()
        if self._starved:
            pull_at, self._pull = self._pull_in()
            due = min(due, pull_at)
        pending = self._pending
        if not pending:
            return due
        # a burst not complete yet: its first poses wait a moment (from their arrival) for the rest
        wait = 0.0 if self._awaited_in >= len(self._awaited) else self._burst_window()
        answer = math.inf
        for name, t in pending.items():
            bound = self._answer_bound(name) if name in self._streaming else t
            answer = min(answer, max(t + wait, bound))
        return min(due, max(answer, earliest))

    def _burst_window(self) -> float:
        """How long the first pose of a burst may wait for the rest of it: ``period /
        BURST_SPLIT``; while the budget pays for answering poses one by one (``RICH_TICKS``
        answers' worth), one answer's CPU time (answered first, the pose would keep those due
        that soon a whole answer behind; the others are not waited for)."""
        window = self.period_s / BURST_SPLIT
        speed = self._speed()
        if speed is None:
            return window  # a lock-step clock's ticks take no time: the budget is not kept
        cost = self._tick_cpu_s * speed
        self._refill(self.clock.now(), cost)
        return min(window, cost) if self._budget >= RICH_TICKS * cost - 1e-12 else window

    def _budget_at(self, cost: float) -> float:
        """The earliest clock time for an answer costing ``cost`` (CPU, in clock s).

        A leaky bucket: the answers earn their share of the clock's time in CPU (``_share``),
        and keep up to ``BURST_TICKS`` answers' worth. A small fleet's poses are answered at
        once; a costly tick's answers come evenly spaced, ``cost / share`` apart (never bunched
        at the start of a period with the rest of it waiting). A tick leaves at most one
        answer's worth of debt (``run``)."""
        now = self.clock.now()
        self._refill(now, cost)
        if self._budget >= cost:
            return -math.inf
        share = self._share(cost)
        return now + (cost - self._budget) / share if share > 0 else now

    def _share(self, cost: float) -> float:
        """The CPU share the answers earn: ``TICK_SHARE``, or more, what the thread's other
        work leaves of ``SPARE_SHARE`` (``_watch_busy``); one answer of ``cost`` a period (no
        more) for a thread with no CPU to spare (its receive path)."""
        return min(TICK_SHARE, cost / self.period_s) if self._busy else self._tick_share

    def _refill(self, now: float, cost: float) -> None:
        share = self._share(cost)
        earned = share * (now - self._budget_t) if math.isfinite(self._budget_t) else math.inf
        self._budget = min(BURST_TICKS * cost, self._budget + earned)
        self._budget_t = now

    def _answer_bound(self, name: str) -> float:
        """The earliest clock time ``name``'s pending pose may be answered. (Its arrival at
        least ``period / FAST_BOUND`` after the pose its last setpoint covered is checked when
        it comes, ``_on_pose``.)"""
        return self._sent_at[name] + self.period_s / MIN_GAP_SPLIT

    def _due_at(self, name: str) -> float:
        """When ``name``'s setpoint falls due without a new pose: a period after its last one,
        or up to ``period / BURST_SPLIT`` later when its next pose is due about then (its
        answer, a moment later, then replaces a repeat that would have kept that pose waiting
        ``period / MIN_GAP_SPLIT`` for its answer)."""
        period = self.period_s
        due = self._sent_at[name] + period
        window = period / BURST_SPLIT
        expected = self._pose_due(name)
        if expected is not None and name not in self._pending and abs(expected - due) <= window:
            return due + window
        return due

    def _pose_due(self, name: str) -> float | None:
        """When ``name``'s next pose is due (clock s): its last arrival plus its recent
        interval; None while its poses have no rhythm (``_learn_rhythm``)."""
        gap = self._interval.get(name)
        return None if gap is None else self._last_pose_at[name] + gap

    def _speed(self) -> float | None:
        """The clock's speed against wall time; None for a lock-step clock (whose ticks take
        no time, so CPU and wall time say nothing of the loop's pace)."""
        speed = self.clock.speed
        return speed if math.isfinite(speed) and speed > 0 else None

    @property
    def _starved(self) -> bool:
        """Answers are spaced out beyond ``period / STARVED_SPLIT`` (the ticks are costly), or
        the thread has no CPU to spare (``_busy``)."""
        return self._busy or self._split > self.period_s / STARVED_SPLIT + 1e-9

    def _pull_in(self) -> tuple[float, frozenset[str]]:
        """For a loop short of CPU: the vehicles that no other vehicle's due tick can carry and
        the clock time to send them early (``period / FAST_BOUND`` after their last setpoint);
        (inf, none) when there are none.

        A vehicle sent ``d`` after another rides on that one's due tick only if ``d`` is at most
        a third of a period, and the other rides on its tick only if ``d`` is at least two
        thirds: in between, each keeps a tick of its own every period, for good. Sending the
        earlier one once at the earliest the rate bound allows brings it within a third of a
        period of the later one; from then on they share every tick.
        """
        sent = self._sent_at
        streaming = self._streaming
        if len(streaming) < 2:
            return math.inf, frozenset()
        period = self.period_s
        newest = max(sent[n] for n in streaming)
        behind = newest - period * (1.0 - 1.0 / FAST_BOUND) - 1e-9
        pulled = frozenset(n for n in streaming if sent[n] < behind)
        if not pulled:
            return math.inf, pulled
        return min(sent[n] for n in pulled) + period / FAST_BOUND, pulled

    async def run(self) -> None:
        """Tick until cancelled (see the module docstring for when)."""
        period = self.period_s
        last = self.clock.now() - period
        while True:
            wait = self._next_tick(last) - self.clock.now()
            if wait > 0:
                # A timer task and a plain await, not asyncio.wait_for: in Python 3.11 wait_for
                # can swallow the cancellation that ends this loop when its wait completes too.
                # The timer sleeps on the injected clock, so a test's clock drives it. A pose
                # that arrives meanwhile wakes the loop to schedule its answer.
                timer = asyncio.ensure_future(self._alarm(wait))
                try:
                    await self._wake.wait()
                finally:
                    timer.cancel()
                self._wake.clear()
                continue
            self._wake.clear()
            now = self.clock.now()
            pose_wall = self._newest_pose_wall if self._pending else None
            overrun = now - last > 2.0 * period
            last = now
            cpu0 = time.thread_time()
            answered = self.tick(now)
            # What spaces answers out is what an answer costs this thread, not a check-only
            # tick, nor the time a loaded machine kept the process off the cores meanwhile
            # (measured in wall time, a busy machine made every loop look starved).
            if answered:
                used = time.thread_time() - cpu0
                self._answer_cpu += used
                self._tick_cpu_s += 0.2 * (used - self._tick_cpu_s)
                speed = self._speed()
                if speed is not None:
                    cost = self._tick_cpu_s * speed
                    self._refill(now, cost)
                    # An outlier tick (a collection, a first call, the process kept off the
                    # cores) leaves at most one answer's worth of debt: paid back in full, a
                    # 35 ms tick would keep every answer waiting 140 ms.
                    self._budget = max(self._budget - used * speed, -cost)
            done = time.perf_counter()
            self._watch_busy(done)
            latency = done - pose_wall if pose_wall is not None and answered else None
            waited = done - self._oldest_answered_wall if answered else None
            self.stats.tick(now, latency, overrun, waited)
            self.hooks.on_tick(now)

    def _watch_busy(self, wall: float) -> None:
        """Every ``BUSY_WINDOW_S``: whether this thread (the loop's, which also reads every
        datagram) used more than ``BUSY_SHARE`` of a core, until it uses under ``IDLE_SHARE``."""
        span = wall - self._busy_wall
        if span < BUSY_WINDOW_S:
            return
        if self._speed() is None:
            return  # a lock-step clock: the thread's own pace says nothing of the loop's
        cpu = time.thread_time()
        used = (cpu - self._busy_cpu) / span
        answers = self._answer_cpu / span
        self._busy_wall, self._busy_cpu, self._answer_cpu = wall, cpu, 0.0
        self._busy = used > BUSY_SHARE or (self._busy and used > IDLE_SHARE)
        # what the thread's other work leaves of SPARE_SHARE, and never less than TICK_SHARE
        self._tick_share = min(SPARE_SHARE, max(TICK_SHARE, SPARE_SHARE - (used - answers)))

    def tick(self, now: float) -> bool:
        """One tick at clock time ``now``: read the poses, check, step, send; True if it
        answered a new pose with a setpoint."""
        poses = self._poses
        assert poses is not None, "attach a pose source before the loop runs"
        n = len(self.names)
        positions = np.full((n, 3), np.nan)
        velocities = np.zeros((n, 3))
        for i, name in enumerate(self.names):
            sample = poses.latest(name)
            if sample is not None:
                positions[i] = sample.position_ned
                velocities[i] = sample.velocity_ned_m_s
        # an unknown velocity (NaN) is taken as still, as a missing one always was
        np.nan_to_num(velocities, copy=False, nan=0.0)
        if self._checking and now >= self._checked_at + self.period_s / CHECK_SPLIT - 1e-9:
            # a few times a period is all a failsafe needs (their times are tenths of seconds):
            # a fleet's answers, many ticks a period, do not pay for them every time
            self._checked_at = now
            self._takeovers(now)
            self._failsafes(now)
        if self._driving:
            self._step(now, positions, velocities)
        period = self.period_s
        eps = 1e-9
        fast = period / FAST_BOUND - eps
        pending = self._pending
        since = {name: now - self._sent_at[name] for name in self._streaming}
        overdue = {name for name in since if now >= self._due_at(name) - eps}
        # When one vehicle's setpoint falls due (no new pose for a period), every vehicle without
        # fresh poses that would fall due before the next answer goes along: their ticks are
        # shared. (One with fresh poses is not sent early: its next pose would have to wait.)
        # A GCS short of CPU, whose answers are already spaced out beyond the nominal split,
        # sends the fresh ones along too: otherwise vehicles out of phase keep a due tick each.
        due_tick = bool(overdue)
        align = max(period - self._split, period / FAST_BOUND) - eps  # never above the rate bound
        starved = self._starved
        pull = self._pull
        answered = False
        oldest = math.inf
        pending_wall = self._pending_wall
        for name, age in since.items():
            fresh = name in pending and now >= self._answer_bound(name) - eps
            # or pulled in towards the other vehicles' ticks (``_pull_in``)
            along = (due_tick and age >= align and (starved or name not in self._fresh)) or (
                name in pull and age >= fast
            )
            if not fresh and not along and name not in overdue:
                continue
            if pending.pop(name, None) is not None:
                # it covers every pose in hand, the newest too
                self._covered_at[name] = self._last_pose_at.get(name, now)
            elif along and name not in overdue:
                # sent early with no pose to answer (a shared tick): it counts for the rate
                # bound as if it covered a pose arriving now, or a vehicle answered at each pose
                # and sent along between them would get two setpoints a period
                self._covered_at[name] = now
            arrived = pending_wall.pop(name, math.inf)
            if fresh:
                answered = True
                oldest = min(oldest, arrived)
            self._sent_at[name] = now
            try:
                local = self.frames.velocity_to_local(name, self._last_sent[name])
                self._vehicle(name).send_velocity(local)
            except LinkError as exc:
                self.hooks.note(f"{name}: setpoint not sent: {exc}", False)
        self._oldest_answered_wall = oldest
        for name in list(pending):
            if name not in self._streaming:
                del pending[name]  # nothing to answer it with: the tick has read it
                pending_wall.pop(name, None)
        hold = self.stale_pose_hold_s
        fresh_poses = {nm for nm in self.monitor.flying() if poses.is_fresh(nm, now, hold)}
        self._fresh = fresh_poses
        self._expected = fresh_poses or set(self.names)
        if pending:  # poses the rate bound kept waiting: the first of them starts the next burst
            self._await_burst(min(pending.values()))
        else:
            self._awaited, self._awaited_in = frozenset(), 0
        return answered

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
