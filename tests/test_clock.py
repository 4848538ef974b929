"""The elastic clock: time runs at ``speed`` while the process runs and stands still while not."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

import spacetime.clock as clock_mod
from spacetime.clock import ElasticClock


class FakeMonotonic:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@given(
    speed=st.floats(0.1, 50),
    gaps=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=40),
)
def test_time_advances_by_speed_but_never_more_than_the_gap_allows(
    speed: float, gaps: list[float]
) -> None:
    fake = FakeMonotonic()
    mp = pytest.MonkeyPatch()
    mp.setattr(clock_mod.time, "monotonic", fake)
    try:
        c = ElasticClock(speed, max_gap_s=0.05)
        last = c.now()
        for gap in gaps:
            fake.t += gap
            now = c.now()
            step = now - last
            assert step >= 0.0  # monotonic
            assert step == pytest.approx(min(gap, 0.05) * speed, abs=1e-9)
            last = now
    finally:
        mp.undo()


def test_a_starved_process_resumes_where_it_was() -> None:
    fake = FakeMonotonic()
    mp = pytest.MonkeyPatch()
    mp.setattr(clock_mod.time, "monotonic", fake)
    try:
        c = ElasticClock(4.0, max_gap_s=0.05)
        for _ in range(100):  # one second of wall time, read every 10 ms
            fake.t += 0.01
            c.now()
        assert c.now() == pytest.approx(4.0)
        fake.t += 0.5  # the process got no CPU for half a second
        assert c.now() == pytest.approx(4.2)  # 0.05 s of wall time counted, not 0.5
        with pytest.raises(ValueError):
            ElasticClock(1.0, max_gap_s=0.0)
    finally:
        mp.undo()
