"""Algorithm 1's update and loop, and the epsilon schedule of eq 24."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.rl.qlearning import (
    QLearningParams,
    argmax_random,
    epsilon,
    epsilon_greedy,
    td_update,
    train,
)


def test_epsilon_schedule_eq_24() -> None:
    eps = [epsilon(n) for n in range(100)]
    assert eps[:10] == [1.0] * 10
    assert eps[90:] == pytest.approx([0.1] * 10)
    assert all(a >= b for a, b in itertools.pairwise(eps))
    for n in range(100):
        assert eps[n] == pytest.approx(1 - 0.1 * (n // 10))
    assert epsilon(100) == pytest.approx(0.0, abs=1e-12) and epsilon(250) == 0.0
    with pytest.raises(ValueError, match="num"):
        epsilon(-1)


tables = arrays(np.float64, (5, 11), elements=st.floats(-1e3, 1e3))


@given(
    q=tables,
    x=st.integers(0, 4),
    a=st.integers(0, 10),
    x2=st.integers(0, 4),
    r=st.floats(-1e3, 1e3),
    alpha=st.floats(0.01, 1.0),
    gamma=st.floats(0.0, 0.99),
)
def test_update_rule_touches_one_cell_with_the_td_target(
    q: np.ndarray, x: int, a: int, x2: int, r: float, alpha: float, gamma: float
) -> None:
    out = td_update(q, x, a, r, x2, alpha, gamma)
    expected = q[x, a] + alpha * (r + gamma * q[x2].max() - q[x, a])
    assert out[x, a] == pytest.approx(expected)
    mask = np.ones_like(q, dtype=bool)
    mask[x, a] = False
    assert np.array_equal(out[mask], q[mask])
    # The new value lies between the old one and the TD target.
    target = r + gamma * q[x2].max()
    assert min(q[x, a], target) - 1e-9 <= out[x, a] <= max(q[x, a], target) + 1e-9


def test_full_step_with_alpha_one_is_the_target() -> None:
    q = np.zeros((2, 3))
    q[1] = [1.0, 5.0, 2.0]
    assert td_update(q, 0, 2, 3.0, 1, alpha=1.0, gamma=0.5)[0, 2] == pytest.approx(5.5)


def test_epsilon_greedy_and_tie_breaking() -> None:
    rng = np.random.default_rng(0)
    assert all(epsilon_greedy(4, 11, 0.0, rng) == 4 for _ in range(50))
    picks = {epsilon_greedy(-1, 11, 0.0, rng) for _ in range(300)}
    assert picks == set(range(11))
    assert {argmax_random(np.array([1.0, 3.0, 3.0]), rng) for _ in range(100)} == {1, 2}


class Chain:
    """Two states; action 1 in state 0 pays 1 and moves on, in state 1 action 2 pays 2."""

    n_states = 2
    n_actions = 3

    def reset(self, rng: np.random.Generator) -> int:
        self.x, self.t = 0, 0
        return 0

    def step(self, action: int) -> tuple[float, int, bool]:
        self.t += 1
        best = 1 if self.x == 0 else 2
        r = float(self.x + 1) if action == best else -1.0
        self.x = 1 - self.x
        return r, self.x, self.t >= 20


def test_training_finds_the_best_actions_and_is_deterministic() -> None:
    params = QLearningParams(alpha=0.2, gamma=0.5, sessions=60)
    a = train(Chain(), params, np.random.default_rng(7))
    b = train(Chain(), params, np.random.default_rng(7))
    c = train(Chain(), params, np.random.default_rng(8))
    assert list(a.policy) == [1, 2]
    assert np.array_equal(a.q, b.q) and a.returns == b.returns
    assert not np.array_equal(a.q, c.q)
    assert len(a.returns) == 60 and a.decisions == 60 * 20
    # Exploitation pays: the last (eps = 0.1) sessions earn more than the first (eps = 1).
    assert np.mean(a.returns[-10:]) > np.mean(a.returns[:10])


def test_params_are_checked() -> None:
    for kw in ({"alpha": 0.0}, {"gamma": 1.0}, {"sessions": 0}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            QLearningParams(**kw)
