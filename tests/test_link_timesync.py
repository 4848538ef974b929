"""TIMESYNC: the pure estimate, a known one-way delay injected into the simulator recovered
within 2 ms (with the offset of the vehicle's clock), and the GCS answering PX4's requests."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from gcs.check.run import ROW_TIMESYNC, CheckSession
from gcs.config.mission import load_mission
from gcs.link import LinkManager
from gcs.link.timesync import TimesyncSample, estimate, measure
from gcs.mocap.forward import PoseForwarder
from gcs.mocap.mission_source import measure_clock
from gcs.pose.source import BufferedPoseSource, PoseBuffer, PoseSample
from spacetime.clock import ScaledClock
from tests.test_check_sitl import POLICY, _fleet, _mission

ms = 1_000_000


@given(
    offset=st.integers(-(10**12), 10**12),
    one_way=st.integers(0, 500 * ms),
    extra=st.lists(st.tuples(st.integers(0, 50 * ms), st.integers(0, 50 * ms)), max_size=8),
)
def test_the_fastest_symmetric_exchange_gives_the_true_offset(
    offset: int, one_way: int, extra: list[tuple[int, int]]
) -> None:
    """Queueing adds delay to either leg of the others; the clean exchange wins."""
    sent = 10**9
    clean = TimesyncSample(sent, sent + one_way + offset, sent + 2 * one_way)
    noisy = [
        TimesyncSample(sent, sent + one_way + up + offset, sent + 2 * one_way + up + down)
        for up, down in extra
        if up + down > 0
    ]
    r = estimate([*noisy, clean])
    assert r is not None
    assert r.rtt_s == pytest.approx(2 * one_way / 1e9)
    assert r.offset_ns == pytest.approx(offset, abs=1)
    assert r.vehicle_time_ns(sent) == pytest.approx(sent + offset, abs=1)
    assert estimate([]) is None


@pytest.mark.slow
def test_an_injected_delay_is_recovered_within_2_ms(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))
    clock = ScaledClock(1.0)
    delays_ms = {"alpha": 40.0, "bravo": 15.0, "charlie": 0.0}

    async def scenario() -> dict[str, tuple[float, float]]:
        m = LinkManager.from_mission(mission, clock)
        await m.open()
        try:
            await m.wait_connected(10.0)
            out = {}
            for name in mission.vehicles:
                v = m.vehicle(name)
                r = await measure(v.link, v.state, clock, count=20)
                assert r is not None, name
                out[name] = (r.one_way_s, r.offset_ns)
            return out
        finally:
            await m.close()

    with _fleet(mission, clock) as fleet:
        for name, d in delays_ms.items():
            fleet[name].set_latency(d)
        got = asyncio.run(scenario())
        starts = {n: fleet[n].vehicle._start_time for n in mission.vehicles}
    for name, d in delays_ms.items():
        one_way, offset = got[name]
        assert abs(one_way * 1e3 - d) < 2.0, (name, one_way)
        # the simulated autopilot's clock counts from its own start, as a real one from boot
        assert abs(offset / 1e9 + starts[name]) < 2e-3, (name, offset)


@pytest.mark.slow
def test_gcs_check_shows_each_vehicles_time_sync(tmp_path: Path) -> None:
    mission = load_mission(_mission(tmp_path))
    clock = ScaledClock(5.0)

    async def scenario() -> dict[str, str]:
        async with CheckSession(mission, clock, policy=POLICY) as s:
            report = await s.check()
        return {
            n: str(v.value)
            for n, r in report.vehicles.items()
            for v in r.verdicts
            if v.parameter == ROW_TIMESYNC and v.verdict == "ok"
        }

    with _fleet(mission, clock) as fleet:
        rows = asyncio.run(scenario())
        answered = {n: fleet[n].vehicle.timesync_answers for n in mission.vehicles}
    assert set(rows) == set(mission.vehicles)
    assert all(v.endswith("ms one way") for v in rows.values())
    # and the GCS answered the simulated PX4s' own TIMESYNC requests, as PX4 needs
    assert all(n > 0 for n in answered.values()), answered


@pytest.mark.slow
def test_forwarded_stamps_and_timesync_answers_are_in_each_vehicles_own_clock(
    tmp_path: Path,
) -> None:
    """A known one-way delay on one link, a known boot time on every simulated autopilot: the
    pose stamp the GCS writes for each vehicle, and its answers to the vehicle's own TIMESYNC
    requests, read the vehicle's clock within 2 ms (so PX4's translation becomes the identity)."""
    mission = load_mission(_mission(tmp_path))
    clock = ScaledClock(1.0)
    names = list(mission.vehicles)
    delays_ms = {"alpha": 30.0, "bravo": 5.0, "charlie": 0.0}
    answers: dict[str, list[tuple[float, int]]] = {n: [] for n in names}  # (sent at, tc1)
    sampled_at = 0.0

    def tap_for(name: str) -> Callable[[str, bytes, float], None]:
        parser = mavlink.MAVLink(None)

        def tap(direction: str, raw: bytes, _t: float) -> None:
            if direction != "out" or sampled_at == 0.0:
                return
            for msg in parser.parse_buffer(raw) or []:
                if msg.get_type() == "TIMESYNC" and msg.tc1 != 0:  # an answer to the vehicle
                    answers[name].append((clock.now(), int(msg.tc1)))

        return tap

    async def scenario() -> dict[str, tuple[float, int]]:
        nonlocal sampled_at
        m = LinkManager.from_mission(mission, clock)
        await m.open()
        try:
            await m.wait_connected(10.0)
            assert not any(m.clock_of(n).known for n in names)  # UNIX time until measured
            await asyncio.gather(*(measure_clock(m, n, clock) for n in names))
            assert all(m.clock_of(n).known for n in names)
            for n in names:  # one link each: what leaves on it is for that vehicle
                m.vehicle(n).link.add_tap(tap_for(n))
            source = BufferedPoseSource(PoseBuffer(names))
            fwd = PoseForwarder(
                source,
                lambda _n, _m: None,
                clock,
                stamp=lambda n, t: m.clock_of(n).stamp_usec(t, clock),
            )
            t_capture = clock.now() - 0.040
            sample = PoseSample(
                np.zeros(3), None, t_capture, clock.now(), 1, velocity_ned_m_s=np.zeros(3)
            )
            stamps = {n: (t_capture, int(fwd.build(sample, 0, n).time_usec)) for n in names}
            sampled_at = clock.now()
            await clock.sleep(1.0)  # the simulated PX4s ask ten times a second
            return stamps
        finally:
            await m.close()

    with _fleet(mission, clock) as fleet:
        for name, d in delays_ms.items():
            fleet[name].set_latency(d)
        stamps = asyncio.run(scenario())
        boot = {n: fleet[n].vehicle._start_time for n in names}
    for name in names:
        t_capture, usec = stamps[name]
        assert abs(usec / 1e6 - (t_capture - boot[name])) < 2e-3, name
        mine = answers[name]
        assert len(mine) >= 5, (name, len(mine))
        # each answer reads the vehicle's clock when it was written; the tap sees it a little
        # later on a busy machine (the send thread), never earlier: PX4's filter, which takes
        # the exchanges' typical offset, ends up near zero
        errs = [tc1 / 1e9 - (t - boot[name]) for t, tc1 in mine]
        assert max(errs) < 2e-3 and abs(float(np.median(errs))) < 2e-3, (name, errs)
