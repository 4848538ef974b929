"""ControlLoop with vehicles that report out of phase, as independent autopilots do: each fresh
pose is answered within ``period / ANSWER_SPLIT``, the stream stays within its rate bounds and
the controller steps at most ``ANSWER_SPLIT`` times a period (lock-step clock, no sockets)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from gcs.mission.control_loop import ANSWER_SPLIT, BURST_SPLIT, FAST_BOUND, MIN_GAP_SPLIT
from gcs.pose.mock import Script, ScriptPose
from tests.test_mission_control_loop import EPS, Rig, gaps_within_bounds

SLOTS = 4  # the pose source publishes at 4x the vehicles' rate; each vehicle owns one slot


def _phased(rig_names: list[str], pose_hz: float, starts: Mapping[str, np.ndarray]) -> Script:
    """Each vehicle at ``pose_hz`` in its own slot of the period (out of phase)."""

    def script(t: float) -> Mapping[str, ScriptPose]:
        slot = round(t * pose_hz * SLOTS) % SLOTS
        return {n: (starts[n], None) for i, n in enumerate(rig_names) if i % SLOTS == slot}

    return script


def _phased_rig() -> Rig:
    """A rig with the controller whose vehicles report out of phase (``_phased``)."""
    probe = Rig()
    rate = probe.mission.flight.rate_hz
    starts = {n: np.array([*probe.mission.start_ne(n), -1.2]) for n in probe.names}
    return Rig(pose_hz=rate * SLOTS, poses=_phased(probe.names, rate, starts), with_controller=True)


def _hover_recording_poses(rig: Rig, until: float, drive: bool = False) -> dict[str, list[float]]:
    """Fly ``rig`` until ``until``: the stream from 0.5 s (every vehicle heard before it
    starts), with the controller if ``drive``; each vehicle's pose arrival times."""
    pose_times: dict[str, list[float]] = {n: [] for n in rig.names}
    rig.poses.on_pose(lambda name, s: pose_times[name].append(s.t_received))

    async def run(r: Rig) -> None:
        await r.clock.run_until(0.5)
        r.loop.hover(r.names)
        if drive:
            r.loop.start()
        await r.clock.run_until(until)

    rig.fly(run)
    return pose_times


def _steps_per_period(
    rig: Rig, charge: Callable[[], None], until: float, window: tuple[float, float]
) -> np.ndarray:
    """Fly ``rig`` (the stream from 0.5 s, with the controller) until ``until``, ``charge()``
    running in every controller step (what a step costs the loop's clocks); check the stream's
    bounds and return the controller's steps per period over ``window`` (clock s)."""
    assert rig.loop.controller is not None
    step = rig.loop.controller.step
    steps: list[float] = []

    def costed(t: float, *a: Any, **kw: Any) -> Any:
        charge()
        steps.append(t)
        return step(t, *a, **kw)

    rig.loop.controller.step = costed  # type: ignore[method-assign]

    async def run(r: Rig) -> None:
        await r.clock.run_until(0.5)
        r.loop.hover(r.names)
        r.loop.start()
        await r.clock.run_until(until)

    rig.fly(run)
    for veh in rig.vehicles.values():
        gaps_within_bounds(veh.times(), rig.period)  # the stream keeps its rate bounds
    return np.histogram(steps, bins=np.arange(window[0], window[1], rig.period))[0]


def _answered_within(
    rig: Rig,
    pose_times: Mapping[str, list[float]],
    window: tuple[float, float],
    bound: float,
    at_least: int,
) -> None:
    """Every vehicle's stream keeps its bounds, and each of its poses that arrived within
    ``window`` (clock s), more than ``at_least`` of them, was answered within ``bound`` s."""
    for name, veh in rig.vehicles.items():
        sent = veh.times()
        gaps_within_bounds(sent, rig.period)
        lo, hi = window
        waits = [sent[sent >= p - EPS][0] - p for p in pose_times[name] if lo <= p <= hi]
        assert len(waits) > at_least, name
        assert max(waits) <= bound + EPS, (name, max(waits))


def _timed_rig(
    monkeypatch: pytest.MonkeyPatch,
    busy: bool = False,
    make: Callable[[], Rig] | None = None,
) -> tuple[Rig, list[float]]:
    """A rig (``make()``, else ``_phased_rig()``) whose loop does its arithmetic as on a clock
    running at wall speed (still lock-step for the test) and measures itself with the test's
    clocks: wall time is the lock-step clock's, and the thread's CPU time is what the test
    charges to ``spent[0]`` (what its steps cost), plus the clock's time when ``busy`` (a
    thread that runs all the time, its receive path)."""
    import types

    import gcs.mission.control_loop as control_loop
    from tests.test_mission_control_loop import LockStepClock

    monkeypatch.setattr(LockStepClock, "speed", property(lambda self: 1.0))
    rigs: list[Rig] = []
    spent = [0.0]

    def wall() -> float:
        return rigs[0].clock.now() if rigs else 0.0

    def thread_time() -> float:
        return (wall() if busy else 0.0) + spent[0]

    monkeypatch.setattr(
        control_loop, "time", types.SimpleNamespace(perf_counter=wall, thread_time=thread_time)
    )
    rigs.append(make() if make is not None else _phased_rig())  # its loop sees the clocks above
    return rigs[0], spent


def _charge_steps(rig: Rig, cost: Callable[[float], float], spent: list[float]) -> None:
    """Each controller step at clock time ``t`` costs ``cost(t)`` of the loop thread's CPU."""
    assert rig.loop.controller is not None
    step = rig.loop.controller.step

    def costed(t: float, *a: Any, **kw: Any) -> Any:
        spent[0] += cost(t)
        return step(t, *a, **kw)

    rig.loop.controller.step = costed  # type: ignore[method-assign]


@pytest.mark.parametrize("with_controller", [False, True])
def test_out_of_phase_poses_are_answered_within_the_split(with_controller: bool) -> None:
    probe = Rig()
    names = probe.names
    rate = probe.mission.flight.rate_hz
    starts = {n: np.array([*probe.mission.start_ne(n), -1.2]) for n in names}
    rig = Rig(
        pose_hz=rate * SLOTS,
        poses=_phased(names, rate, starts),
        with_controller=with_controller,
    )
    steps: list[float] = []
    if rig.loop.controller is not None:
        step = rig.loop.controller.step

        def counted(t: float, *a: Any, **kw: Any) -> Any:
            steps.append(t)
            return step(t, *a, **kw)

        rig.loop.controller.step = counted  # type: ignore[method-assign]
    pose_times = _hover_recording_poses(rig, 4.0, drive=with_controller)
    period = rig.period
    for name, veh in rig.vehicles.items():
        sent = veh.times()
        gaps_within_bounds(sent, period)
        waits = []
        for p in pose_times[name]:
            if p < 1.0 or p > 3.9:
                continue  # the start of the stream and the last pose
            after = sent[sent >= p - EPS]
            waits.append(after[0] - p)
        assert waits, name
        assert max(waits) <= period / ANSWER_SPLIT + EPS, (name, max(waits))
    if with_controller:
        per_period = np.histogram(steps, bins=np.arange(1.0, 3.9, period))[0]
        assert per_period.max() <= ANSWER_SPLIT, per_period.max()


def test_a_slow_tick_spaces_the_answers_out_to_about_one_a_period(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import types

    import gcs.mission.control_loop as control_loop
    from tests.test_mission_control_loop import LockStepClock

    # a clock that runs at wall speed for the loop's arithmetic (still lock-step for the test)
    monkeypatch.setattr(LockStepClock, "speed", property(lambda self: 1.0))
    # The loop's clocks (wall and CPU, what it measures a tick with) advance only by what the test says
    # a step costs: the test is about how the loop answers a slow tick, not about this machine.
    wall = [0.0]
    monkeypatch.setattr(
        control_loop,
        "time",
        types.SimpleNamespace(perf_counter=lambda: wall[0], thread_time=lambda: wall[0]),
    )
    rig = _phased_rig()
    slow_s = 0.3 * rig.period  # each tick takes this long on the wall: a starved GCS

    def slow() -> None:
        wall[0] += slow_s

    per_period = _steps_per_period(rig, slow, 2.0, (1.0, 1.9))
    # three vehicles out of phase would get up to ANSWER_SPLIT steps a period at full speed
    assert per_period.mean() <= 1.5, per_period


@pytest.mark.parametrize("starved", [False, True])
def test_the_wait_figure_is_the_oldest_answered_pose(
    monkeypatch: pytest.MonkeyPatch, starved: bool
) -> None:
    """With vehicles out of phase the newest pose in hand understates how long a pose waited:
    the loop's wait figure is from the oldest pose a tick answered, never below the latency
    figure of the same tick; at full speed never above the split the answers keep to, and
    for a starved loop (shared ticks) above the latency figure."""
    import types

    import gcs.mission.control_loop as control_loop
    from tests.test_mission_control_loop import LockStepClock

    monkeypatch.setattr(LockStepClock, "speed", property(lambda self: 1.0))
    rig = _phased_rig()
    # the loop's wall clock: the lock-step clock plus what the steps cost (nothing, or a
    # third of a period each: a starved GCS)
    spent = [0.0]
    monkeypatch.setattr(
        control_loop,
        "time",
        types.SimpleNamespace(
            perf_counter=lambda: rig.clock.now() + spent[0], thread_time=lambda: spent[0]
        ),
    )
    assert rig.loop.controller is not None
    step = rig.loop.controller.step

    def costly(t: float, *a: Any, **kw: Any) -> Any:
        spent[0] += 0.3 * rig.period if starved else 0.0
        return step(t, *a, **kw)

    rig.loop.controller.step = costly  # type: ignore[method-assign]
    figures: list[tuple[float, float]] = []
    tick = rig.loop.stats.tick

    def seen(t: float, latency: float | None, overrun: bool, wait: float | None = None) -> None:
        if latency is not None and t > 1.0:
            assert wait is not None
            figures.append((latency, wait))
        tick(t, latency, overrun, wait)

    rig.loop.stats.tick = seen  # type: ignore[method-assign]

    async def run(r: Rig) -> None:
        await r.clock.run_until(0.5)
        r.loop.hover(r.names)
        r.loop.start()
        await r.clock.run_until(3.0)

    rig.fly(run)
    lat, wait = np.array(figures).T
    assert lat.size > 20
    assert np.all(wait >= lat - EPS)
    if starved:
        assert np.any(wait > lat + 0.1 * rig.period)  # shared ticks answer earlier poses too
    else:
        assert wait.max() <= rig.period / ANSWER_SPLIT + EPS, wait.max()
    figs = rig.loop.stats.figures()
    assert figs.wait_p99_ms >= figs.latency_p99_ms - 1e-6


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_pose_a_little_late_for_its_setpoint_is_answered_not_kept_waiting(seed: int) -> None:
    """Poses at the stream rate, each up to 1.5 ms late or not (as a real autopilot's jitter),
    so that a vehicle's setpoint falls due about when its next pose arrives: the setpoint waits
    for that pose rather than repeating the last one and holding the pose back for the rate
    bound (``period / FAST_BOUND``). Every pose is answered within the split, and the stream
    keeps its bounds."""
    probe = Rig()
    names = probe.names
    rate = probe.mission.flight.rate_hz
    grid_hz = 1000.0  # the pose source's tick: a millisecond
    starts = {n: np.array([*probe.mission.start_ne(n), -1.2]) for n in names}
    rng = np.random.default_rng(seed)
    per_period = round(grid_hz / rate)
    # vehicle i reports in ms slot i of each period, plus 0 or 1 ms of jitter
    arrivals = {
        n: {k * per_period + i + int(rng.integers(0, 2)) for k in range(int(4.0 * rate))}
        for i, n in enumerate(names)
    }

    def script(t: float) -> Mapping[str, ScriptPose]:
        ms = round(t * grid_hz)
        return {n: (starts[n], None) for n in names if ms in arrivals[n]}

    rig = Rig(pose_hz=grid_hz, poses=script)
    pose_times = _hover_recording_poses(rig, 3.5)
    _answered_within(rig, pose_times, (1.0, 3.4), rig.period / ANSWER_SPLIT, 100)


@pytest.mark.parametrize("busy", [False, True])
def test_a_thread_with_no_cpu_to_spare_answers_about_once_a_period(
    monkeypatch: pytest.MonkeyPatch, busy: bool
) -> None:
    """Cheap ticks, vehicles out of phase: while the loop's thread has CPU to spare each pose
    gets its own answer (several ticks a period); when the thread is busy all the time (its
    receive path), the answers fall back to about one tick a period, and the stream keeps
    its bounds either way."""
    rig, spent = _timed_rig(monkeypatch, busy=busy)

    def cheap() -> None:  # a twentieth of a period each
        spent[0] += 0.05 * rig.period

    per_period = _steps_per_period(rig, cheap, 3.0, (2.0, 2.9))
    if busy:
        assert per_period.mean() <= 1.5, per_period
    else:
        assert per_period.mean() >= 2.5, per_period  # three vehicles, an answer each


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    pose_ms=st.sampled_from([5, 10, 20, 25, 40]),
    phases=st.lists(st.integers(0, 39), min_size=3, max_size=3),
    jitter_seed=st.integers(0, 2**16),
    jitter_ms=st.integers(0, 3),
    pause=st.tuples(st.integers(1200, 2200), st.integers(0, 250)),
)
@example(pose_ms=20, phases=[0, 0, 0], jitter_seed=0, jitter_ms=1, pause=(1500, 0))
@example(pose_ms=5, phases=[0, 1, 2], jitter_seed=1, jitter_ms=3, pause=(1500, 250))
def test_the_stream_keeps_its_bounds_whatever_the_poses_do(
    pose_ms: int,
    phases: list[int],
    jitter_seed: int,
    jitter_ms: int,
    pause: tuple[int, int],
) -> None:
    """Poses at any rate from a fifth of the stream rate to four times it, each vehicle in its
    own phase, with jitter, and one vehicle pausing for up to 0.25 s (short of the stale-pose hold): every streamed vehicle's
    setpoints stay within the bounds (never two within a third of a period, never a gap over
    1.1 periods, at most 1.5x the rate on average), and a pose that finds the vehicle's last
    setpoint at least a third of a period old is answered within ``period / ANSWER_SPLIT``
    plus its burst's wait, one sooner than that within that third, and with poses faster than
    the rate bound within ``period / FAST_BOUND`` and a pose interval (cheap ticks: a
    lock-step clock)."""
    probe = Rig()
    names = probe.names
    starts = {n: np.array([*probe.mission.start_ne(n), -1.2]) for n in names}
    rng = np.random.default_rng(jitter_seed)
    horizon_ms = 3000
    pause_at, pause_len = pause
    arrivals: dict[str, set[int]] = {}
    for i, n in enumerate(names):
        base = np.arange(phases[i] % pose_ms, horizon_ms, pose_ms)
        times = base + rng.integers(0, jitter_ms + 1, size=base.size)
        if i == 0:  # the first vehicle pauses
            times = times[(times < pause_at) | (times >= pause_at + pause_len)]
        arrivals[n] = {int(t) for t in times}

    def script(t: float) -> Mapping[str, ScriptPose]:
        ms = round(t * 1000.0)
        return {n: (starts[n], None) for n in names if ms in arrivals[n]}

    rig = Rig(pose_hz=1000.0, poses=script)
    # a pause longer than the stale-pose hold would rightly hold and land the vehicle
    assert pause_len / 1000.0 < rig.mission.safety.stale_pose_hold_s
    pose_times = _hover_recording_poses(rig, horizon_ms / 1000.0 - 0.05)
    period = rig.period
    for name, veh in rig.vehicles.items():
        sent = veh.times()
        gaps_within_bounds(sent, period)
        for p in pose_times[name]:
            if not 0.6 <= p <= horizon_ms / 1000.0 - 0.2:
                continue
            after = sent[sent >= p - EPS]
            assert after.size, (name, p)
            wait = after[0] - p
            before = sent[sent < p - EPS]
            if pose_ms / 1000.0 < period / FAST_BOUND:
                # poses faster than answers may come: the first pose the rate bound lets
                # through covers this one
                bound = period / FAST_BOUND + (pose_ms + jitter_ms) / 1000.0
                assert wait <= bound + period / BURST_SPLIT + EPS, (name, p, wait)
            elif before.size and p - before[-1] < period / MIN_GAP_SPLIT:
                # just after a setpoint: held back by the gap between two, never longer
                assert wait <= period / MIN_GAP_SPLIT + period / BURST_SPLIT + EPS, (name, p)
            else:
                assert wait <= period / ANSWER_SPLIT + period / BURST_SPLIT + EPS, (name, p, wait)


@pytest.mark.parametrize("step_cost_periods", [0.01, 0.02])
def test_a_loop_with_cpu_to_spare_answers_poses_a_millisecond_apart_at_once(
    monkeypatch: pytest.MonkeyPatch, step_cost_periods: float
) -> None:
    """Vehicles reporting a millisecond apart (in phase, but not in one instant), cheap steps:
    while the budget pays for answering them one by one, each pose is answered when it comes,
    neither waiting for the rest of its burst nor spaced ``period / ANSWER_SPLIT`` behind the
    answer before it."""
    probe = Rig()
    names = probe.names
    rate = probe.mission.flight.rate_hz
    grid_hz = 1000.0
    per_period = round(grid_hz / rate)
    starts = {n: np.array([*probe.mission.start_ne(n), -1.2]) for n in names}

    def script(t: float) -> Mapping[str, ScriptPose]:
        slot = round(t * grid_hz) % per_period  # vehicle i reports in ms slot i
        return {n: (starts[n], None) for i, n in enumerate(names) if i == slot}

    rig, spent = _timed_rig(
        monkeypatch, make=lambda: Rig(pose_hz=grid_hz, poses=script, with_controller=True)
    )
    _charge_steps(rig, lambda t: step_cost_periods * rig.period, spent)
    pose_times = _hover_recording_poses(rig, 3.0, drive=True)
    period = rig.period
    for name, veh in rig.vehicles.items():
        sent = veh.times()
        gaps_within_bounds(sent, period)
        waits = [sent[sent >= p - EPS][0] - p for p in pose_times[name] if 1.5 <= p <= 2.9]
        assert len(waits) > 50, name
        assert max(waits) <= 1e-3 / 4, (name, max(waits))


def test_one_outlier_tick_does_not_keep_the_answers_waiting_to_pay_it_back(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Cheap ticks, vehicles out of phase, and one tick that costs twenty periods of CPU (a
    collection, a first call): once the thread has CPU to spare again the poses are answered
    at once, as before it, not after the budget has earned those twenty periods back."""
    rig, spent = _timed_rig(monkeypatch)
    outlier = [True]

    def cost(t: float) -> float:
        extra = 0.0
        if t >= 2.0 and outlier[0]:
            outlier[0], extra = False, 20 * rig.period
        return 0.05 * rig.period + extra

    _charge_steps(rig, cost, spent)
    pose_times = _hover_recording_poses(rig, 4.0, drive=True)
    assert not outlier[0]
    _answered_within(rig, pose_times, (3.0, 3.9), rig.period / ANSWER_SPLIT, 20)


def test_a_thread_with_cpu_to_spare_gives_costly_answers_more_than_the_tick_share(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Steps costing 0.15 of a period each, vehicles out of phase, and a thread that does
    nothing else: ``TICK_SHARE`` alone would space the answers 0.6 of a period apart (fewer
    than two a period, in shared ticks); the CPU the thread has to spare (``SPARE_SHARE``)
    pays for answering each pose when it comes."""
    from gcs.mission.control_loop import TICK_SHARE

    rig, spent = _timed_rig(monkeypatch)
    assert 0.15 / TICK_SHARE > 0.5  # what the tick share alone would allow

    _charge_steps(rig, lambda t: 0.15 * rig.period, spent)
    pose_times = _hover_recording_poses(rig, 3.0, drive=True)
    # each pose answered when it comes, not up to 0.6 of a period later
    _answered_within(rig, pose_times, (2.0, 2.9), rig.period / ANSWER_SPLIT, 20)


@pytest.mark.parametrize("cost_periods", [0.1, 0.12, 0.15, 0.2])
def test_a_starved_loop_sending_vehicles_along_keeps_the_rate_bound(
    monkeypatch: pytest.MonkeyPatch, cost_periods: float
) -> None:
    """Costly steps and no CPU to spare beyond ``TICK_SHARE``, vehicles out of phase: the
    loop sends vehicles along in shared ticks. A setpoint sent along counts for the rate
    bound, so a vehicle answered at each of its poses and sent along between them still
    averages at most ``FAST_BOUND`` times the rate (it got two setpoints a period)."""
    import gcs.mission.control_loop as control_loop

    monkeypatch.setattr(control_loop, "SPARE_SHARE", control_loop.TICK_SHARE)
    rig, spent = _timed_rig(monkeypatch)

    def costly() -> None:
        spent[0] += cost_periods * rig.period

    per_period = _steps_per_period(rig, costly, 3.0, (1.0, 2.9))  # checks the stream's bounds
    assert per_period.min() >= 1  # and the controller still steps every period


def test_a_busy_thread_whose_answers_cost_nothing_measurable_still_streams(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A thread busy all the time (its receive path) before any answer has cost measurable
    CPU (the first ticks of a large fleet, a coarse CPU clock): the loop's share of the CPU is
    zero then, and its spacing must not divide by it; the stream keeps its bounds."""
    rig, _ = _timed_rig(monkeypatch, busy=True)
    per_period = _steps_per_period(rig, lambda: None, 2.0, (1.0, 1.9))
    assert rig.loop._busy
    assert per_period.min() >= 1
