"""Reward components: spread, the -1 failures, the expansion criterion, dispatch per state."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.rl.rewards import (
    FAILURE,
    RewardParams,
    diffusion_reward,
    expansion_met,
    obstacle_avoidance_reward,
    reward,
    spread,
)

swarms = arrays(np.float64, st.tuples(st.integers(2, 12), st.just(3)), elements=st.floats(-50, 50))
P = RewardParams(safe_wall_distance=1.0, expansion_ratio=0.8)


def lattice(spacing: float, n: int = 4) -> np.ndarray:
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    return np.column_stack([i.ravel() * spacing, j.ravel() * spacing, np.zeros(n * n)])


@given(
    p=swarms, shift=arrays(np.float64, 3, elements=st.floats(-100, 100)), seed=st.integers(0, 99)
)
def test_spread_is_translation_and_permutation_invariant(
    p: np.ndarray, shift: np.ndarray, seed: int
) -> None:
    perm = np.random.default_rng(seed).permutation(len(p))
    assert spread(p + shift) == pytest.approx(spread(p), abs=1e-6)
    assert spread(p[perm]) == pytest.approx(spread(p), abs=1e-9)


@given(p=swarms, k=st.floats(0.1, 10))
def test_spread_scales_with_the_swarm(p: np.ndarray, k: float) -> None:
    assert spread(k * p) == pytest.approx(k * spread(p), rel=1e-6, abs=1e-6)


def test_spread_of_a_lattice_is_n_times_spacing() -> None:
    assert spread(lattice(2.0)) == pytest.approx(16 * 2.0)
    assert spread(lattice(2.0)[:1]) == 0.0


def test_obstacle_reward_is_spread_or_minus_one() -> None:
    p = lattice(2.0)
    assert obstacle_avoidance_reward(p, failed=False) == pytest.approx(spread(p))
    assert obstacle_avoidance_reward(p, failed=True) == FAILURE


def test_diffusion_needs_wall_clearance_and_expansion() -> None:
    d0 = 2.0
    wide, tight = lattice(2.0), lattice(1.0)
    far = np.full(16, 5.0)
    assert expansion_met(wide, d0, P) and not expansion_met(tight, d0, P)
    assert diffusion_reward(wide, far, d0, P, failed=False) == pytest.approx(spread(wide))
    assert diffusion_reward(tight, far, d0, P, failed=False) == FAILURE
    near = far.copy()
    near[3] = 0.5
    assert diffusion_reward(wide, near, d0, P, failed=False) == FAILURE
    assert diffusion_reward(wide, far, d0, P, failed=True) == FAILURE


def test_reward_dispatch_by_state() -> None:
    tight, far = lattice(1.0), np.full(16, 5.0)
    # Open and near-wall states use diffusion (tight fails); obstacle states do not care.
    for s in (0, 3):
        assert reward(s, tight, far, 2.0, P, failed=False) == FAILURE
    for s in (1, 2, 4):
        assert reward(s, tight, far, 2.0, P, failed=False) == pytest.approx(spread(tight))
    with pytest.raises(ValueError, match="state"):
        reward(7, tight, far, 2.0, P, failed=False)


def test_bad_arrays_are_named() -> None:
    with pytest.raises(ValueError, match="positions"):
        spread(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="wall_clearance"):
        diffusion_reward(lattice(2.0), np.ones(3), 2.0, P, failed=False)


@given(swarms, st.integers(0, 4), st.booleans(), st.floats(-100, -0.01))
def test_a_failure_is_worth_failure_reward_and_nothing_else_changes(
    p: np.ndarray, state: int, failed: bool, cost: float
) -> None:
    walls = np.full(len(p), 10.0)
    paper = reward(state, p, walls, 2.0, P, failed)
    costly = reward(state, p, walls, 2.0, RewardParams(1.0, 0.8, failure_reward=cost), failed)
    assert costly == (cost if paper == FAILURE else paper)
    if failed:
        assert costly == cost


@pytest.mark.parametrize("bad", [0.0, 1.0, float("nan"), float("-inf")])
def test_failure_reward_must_be_a_finite_cost(bad: float) -> None:
    with pytest.raises(ValueError, match="failure_reward"):
        RewardParams(failure_reward=bad)
