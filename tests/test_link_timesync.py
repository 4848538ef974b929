"""TIMESYNC: the pure estimate, a known one-way delay injected into the simulator recovered
within 2 ms (with the offset of the vehicle's clock), and the GCS answering PX4's requests."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.check.run import ROW_TIMESYNC, CheckSession
from gcs.config.mission import load_mission
from gcs.link import LinkManager
from gcs.link.timesync import TimesyncSample, estimate, measure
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
