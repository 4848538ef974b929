"""The classifier-threshold search: it finds the coordinate-wise best, scores no candidate twice."""

from __future__ import annotations

from dataclasses import asdict

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.rl.states import StateParams
from gcs.rl.threshold_search import coordinate_search

GRID = {"narrow_width": [4.0, 6.0, 8.0, 10.0], "wall_distance": [2.0, 3.0, 4.0, 5.0]}


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(GRID["narrow_width"]),
    st.sampled_from(GRID["wall_distance"]),
    st.floats(0.01, 100),
)
def test_a_separable_score_is_maximised_and_nothing_is_scored_twice(
    nw: float, wd: float, weight: float
) -> None:
    # A score with its peak at (nw, wd) on the grid; separable, so one pass finds it.
    def score(p: StateParams) -> float:
        return -weight * (p.narrow_width - nw) ** 2 - (p.wall_distance - wd) ** 2

    res = coordinate_search(StateParams(), GRID, score, passes=3)
    assert (res.best.narrow_width, res.best.wall_distance) == (nw, wd)
    assert res.best_score == score(res.best)
    params = [p for p, _ in res.scored]
    assert len(params) == len(set(params))
    # The thresholds that are not searched keep the start's values.
    assert res.best.lookahead == StateParams().lookahead
    assert res.best.samples == StateParams().samples


def test_a_tie_keeps_the_start() -> None:
    res = coordinate_search(StateParams(), GRID, lambda p: 0)
    assert res.best == StateParams()


def test_a_second_pass_follows_an_interaction() -> None:
    # A narrow width of 10 pays only with a wall distance of 5: the first pass settles the narrow
    # width at 6 (the wall distance still at its start), then moves the wall distance to 5; only
    # the second pass finds the narrow width that pays with it.
    def score(p: StateParams) -> float:
        bonus = 5.0 if (p.narrow_width, p.wall_distance) == (10.0, 5.0) else 0.0
        return -abs(p.narrow_width - 6.0) / 10 + p.wall_distance / 10 + bonus

    one = coordinate_search(StateParams(), GRID, score, passes=1)
    two = coordinate_search(StateParams(), GRID, score, passes=2)
    assert (one.best.narrow_width, one.best.wall_distance) == (6.0, 5.0)
    assert (two.best.narrow_width, two.best.wall_distance) == (10.0, 5.0)


def test_integer_thresholds_stay_integers_and_reports_arrive_in_order() -> None:
    seen: list[dict[str, float]] = []
    res = coordinate_search(
        StateParams(),
        {"samples": [2.0, 6.0]},
        lambda p: p.samples,
        on_score=lambda p, s: seen.append(asdict(p)),
    )
    assert res.best.samples == 6 and isinstance(res.best.samples, int)
    assert [d["samples"] for d in seen] == [p.samples for p, _ in res.scored]


@pytest.mark.parametrize(
    ("grid", "passes", "match"),
    [
        ({"width": [1.0]}, 1, "unknown threshold 'width'"),
        ({"narrow_width": []}, 1, "narrow_width: no values"),
        (GRID, 0, "passes"),
    ],
)
def test_bad_searches_are_refused_before_anything_is_scored(
    grid: dict[str, list[float]], passes: int, match: str
) -> None:
    calls: list[StateParams] = []

    def score(p: StateParams) -> int:
        calls.append(p)
        return 0

    with pytest.raises(ValueError, match=match):
        coordinate_search(StateParams(), grid, score, passes=passes)
    assert calls == []
