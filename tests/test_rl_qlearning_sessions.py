"""Algorithm 1 over whole sessions against scripted environments: every step, the last included.

A scripted environment plays fixed transitions, so the table after training is known by hand:
each number below is worked out from line 6 of Algorithm 1 with the given alpha and gamma.
"""

from __future__ import annotations

import numpy as np
import pytest

from gcs.rl.qlearning import (
    QLearningParams,
    argmax_random,
    epsilon,
    epsilon_greedy,
    td_update,
    terminal_update,
    train,
)


class Script:
    """Sessions of fixed transitions: ``sessions[k]`` = (x0, [(r, x', over), ...])."""

    def __init__(self, n_states: int, n_actions: int, sessions: list[tuple[int, list]]) -> None:
        self.n_states, self.n_actions = n_states, n_actions
        self.sessions = sessions
        self.k = -1
        self.t = 0
        self.actions: list[list[int]] = []

    def reset(self, rng: np.random.Generator) -> int:
        self.k += 1
        self.t = 0
        self.actions.append([])
        return self.sessions[self.k % len(self.sessions)][0]

    def step(self, action: int) -> tuple[float, int, bool]:
        steps = self.sessions[self.k % len(self.sessions)][1]
        out = steps[min(self.t, len(steps) - 1)]
        self.t += 1
        self.actions[-1].append(action)
        return out


def test_the_last_step_of_a_session_bootstraps_from_its_next_state() -> None:
    # session 0 from state 1: reward 4, ends in state 0; session 1 from state 0: reward 0, ends in
    # state 1, whose value (4) the final update must carry back: Q[0] = 0 + 0.5 * 4
    env = Script(2, 1, [(1, [(4.0, 0, True)]), (0, [(0.0, 1, True)])])
    res = train(env, QLearningParams(alpha=1.0, gamma=0.5, sessions=2), np.random.default_rng(0))
    assert res.q[1, 0] == pytest.approx(4.0)
    assert res.q[0, 0] == pytest.approx(2.0)


def test_a_session_of_several_steps_updates_each_in_turn() -> None:
    # 0 -> 1 -> 2 (over) with rewards 1, 2 and alpha = 0.5, gamma = 0.5, twice
    env = Script(3, 1, [(0, [(1.0, 1, False), (2.0, 2, True)])])
    res = train(env, QLearningParams(alpha=0.5, gamma=0.5, sessions=2), np.random.default_rng(0))
    # session 0: Q0 = 0.5 * 1 = 0.5, Q1 = 0.5 * 2 = 1.0
    # session 1: Q0 = 0.5 + 0.5 * (1 + 0.5 * 1.0 - 0.5) = 1.0, Q1 = 1.0 + 0.5 * (2 - 1) = 1.5
    np.testing.assert_allclose(res.q[:, 0], [1.0, 1.5, 0.0])
    assert res.returns == [3.0, 3.0]
    assert res.decisions == 4
    np.testing.assert_array_equal(res.visits[:, 0], [2, 2, 0])


def test_a_session_that_never_ends_stops_at_max_decisions() -> None:
    env = Script(1, 2, [(0, [(1.0, 0, False)])])
    params = QLearningParams(alpha=0.5, gamma=0.0, sessions=3, max_decisions=7)
    seen: list[tuple[int, float]] = []
    res = train(env, params, np.random.default_rng(1), on_session=lambda n, r: seen.append((n, r)))
    assert [len(a) for a in env.actions] == [7, 7, 7]
    assert res.decisions == 21 and res.returns == [7.0, 7.0, 7.0]
    assert seen == [(0, 7.0), (1, 7.0), (2, 7.0)]
    assert int(res.visits.sum()) == 21


def test_the_greedy_policy_is_the_argmax_of_the_learned_row() -> None:
    # one state, action 2 pays, the others cost: after training the policy is 2 in every cell seen
    class Bandit:
        n_states, n_actions = 1, 3

        def reset(self, rng: np.random.Generator) -> int:
            return 0

        def step(self, action: int) -> tuple[float, int, bool]:
            return (1.0 if action == 2 else -1.0), 0, True

    res = train(
        Bandit(), QLearningParams(alpha=0.5, gamma=0.0, sessions=40), np.random.default_rng(3)
    )
    assert res.policy[0] == 2 == int(np.argmax(res.q[0]))
    assert res.q[0, 2] > 0 > max(res.q[0, 0], res.q[0, 1])


def test_exploitation_follows_eq_24() -> None:
    # with eps = 0 past session 100 the policy is followed on every step
    class Bandit:
        n_states, n_actions = 1, 4

        def __init__(self) -> None:
            self.picks: list[int] = []

        def reset(self, rng: np.random.Generator) -> int:
            return 0

        def step(self, action: int) -> tuple[float, int, bool]:
            self.picks.append(action)
            return (1.0 if action == 1 else 0.0), 0, True

    env = Bandit()
    res = train(env, QLearningParams(alpha=1.0, gamma=0.0, sessions=130), np.random.default_rng(5))
    assert epsilon(100) == 0.0
    assert res.policy[0] == 1
    assert set(env.picks[100:]) == {1}
    assert len(set(env.picks[:10])) > 1  # eps = 1: random at first


def test_a_greedy_action_of_zero_is_followed() -> None:
    # action 0 is a real action, not "no greedy action yet" (that is -1)
    rng = np.random.default_rng(2)
    assert all(epsilon_greedy(0, 11, 0.0, rng) == 0 for _ in range(50))
    assert len({epsilon_greedy(0, 11, 1.0, rng) for _ in range(200)}) == 11


def test_the_update_leaves_its_input_alone_and_refuses_a_flat_table() -> None:
    q = np.arange(6.0).reshape(2, 3)
    before = q.copy()
    out = td_update(q, 0, 1, 2.0, 1, alpha=0.5, gamma=0.5)
    np.testing.assert_array_equal(q, before)
    assert out[0, 1] == pytest.approx(1.0 + 0.5 * (2.0 + 0.5 * 5.0 - 1.0))
    with pytest.raises(
        ValueError, match=r"q: expected a \(states, actions\) table, got shape \(6,\)"
    ):
        td_update(np.zeros(6), 0, 0, 1.0, 0, 0.5, 0.5)


def test_a_unique_maximum_is_always_picked() -> None:
    rng = np.random.default_rng(4)
    assert {argmax_random(np.array([0.0, -1.0, 2.0, 1.9]), rng) for _ in range(50)} == {2}
    assert {argmax_random(np.array([5.0]), rng) for _ in range(5)} == {0}


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"alpha": 0.0}, "alpha: must be in"),
        ({"alpha": 1.01}, "alpha: must be in"),
        ({"gamma": -0.01}, "gamma: must be in"),
        ({"gamma": 1.0}, "gamma: must be in"),
        ({"sessions": 0}, "sessions: must be >= 1, got 0"),
        ({"max_decisions": 0}, "max_decisions: must be >= 1, got 0"),
    ],
)
def test_parameters_outside_their_range_are_named(kw: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        QLearningParams(**kw)


def test_the_edges_of_each_range_are_accepted() -> None:
    p = QLearningParams(alpha=1.0, gamma=0.0, sessions=1, max_decisions=1)
    assert (p.alpha, p.gamma, p.sessions, p.max_decisions) == (1.0, 0.0, 1, 1)
    assert QLearningParams(alpha=1e-6, gamma=0.999).gamma == 0.999


def test_epsilon_names_a_negative_session() -> None:
    with pytest.raises(ValueError, match="num: session index must be >= 0, got -1"):
        epsilon(-1)
    assert epsilon(0) == 1.0 and epsilon(9) == 1.0 and epsilon(10) == pytest.approx(0.9)


def test_an_integer_table_is_updated_in_floating_point() -> None:
    out = td_update(np.zeros((2, 2), dtype=int), 0, 0, 1.0, 1, alpha=0.5, gamma=0.5)
    assert out[0, 0] == 0.5


def test_a_state_first_met_while_exploiting_is_explored_at_random() -> None:
    # sessions 0-99 stay in state 0; from session 100 (eps = 0) each session starts in a state
    # not met before: with no greedy action yet, its first action is random, not a fixed column
    n = 40

    class Tour:
        n_states, n_actions = n + 1, 11

        def __init__(self) -> None:
            self.k = -1
            self.first: list[int] = []
            self.x = 0

        def reset(self, rng: np.random.Generator) -> int:
            self.k += 1
            self.x = 0 if self.k < 100 else self.k - 99
            return self.x

        def step(self, action: int) -> tuple[float, int, bool]:
            if self.x > 0:
                self.first.append(action)
            return 0.0, self.x, True

    env = Tour()
    train(env, QLearningParams(sessions=100 + n), np.random.default_rng(6))
    assert len(env.first) == n
    assert len(set(env.first)) > 5


def test_the_session_start_draws_from_the_training_generator() -> None:
    seen: list[object] = []

    class Random:
        n_states, n_actions = 3, 2

        def reset(self, rng: np.random.Generator) -> int:
            seen.append(rng)
            return int(rng.integers(3))

        def step(self, action: int) -> tuple[float, int, bool]:
            return 1.0, 0, True

    rng = np.random.default_rng(9)
    res = train(Random(), QLearningParams(sessions=4), rng)
    assert seen == [rng] * 4
    assert res.visits.dtype.kind == "i" and int(res.visits.sum()) == 4


def test_a_failure_ends_the_session_with_its_reward_alone() -> None:
    # session 0 from state 1 earns 4 (so Q[1] = 2 at alpha 0.5); sessions 1-2 start in state 0,
    # whose step is a failure (-1) into state 1 that would go on. With failure_ends the session
    # stops there and Q[0] moves towards -1 without the 0.5 * Q[1] a bootstrap would add.
    steps = [(-1.0, 1, False), (7.0, 0, True)]
    env = Script(2, 1, [(1, [(4.0, 0, True)]), (0, steps), (0, steps)])
    on = QLearningParams(alpha=0.5, gamma=0.5, sessions=3, failure_ends=True)
    res = train(env, on, np.random.default_rng(0))
    assert res.returns == [4.0, -1.0, -1.0]  # each failing session ended at its failure
    assert res.decisions == 3
    # alpha 0.5 towards -1 twice, from 0: -0.5, then -0.5 + 0.5 * (-1 - -0.5) = -0.75
    assert res.q[0, 0] == pytest.approx(-0.75)
    assert res.q[1, 0] == pytest.approx(2.0)  # the failing sessions never reached state 1's step
    # Algorithm 1 as written: the failure bootstraps and the session goes on to its next step.
    env = Script(2, 1, [(1, [(4.0, 0, True)]), (0, steps), (0, steps)])
    off = QLearningParams(alpha=0.5, gamma=0.5, sessions=3)
    res = train(env, off, np.random.default_rng(0))
    assert res.returns == [4.0, 6.0, 6.0] and res.decisions == 5


def test_only_the_failure_reward_ends_a_session() -> None:
    steps = [(-1.0, 1, False), (7.0, 0, True)]
    env = Script(2, 1, [(0, steps)])
    params = QLearningParams(
        alpha=1.0, gamma=0.5, sessions=1, failure_ends=True, failure_reward=-5.0
    )
    res = train(env, params, np.random.default_rng(0))
    assert res.returns == [6.0] and res.decisions == 2  # -1 is no failure here


def test_the_terminal_update_moves_one_cell_towards_the_reward_in_floating_point() -> None:
    q = [[0, 3], [2, 0]]  # an integer table: the update must not truncate
    out = terminal_update(q, 0, 1, -1, 0.25)
    assert out.dtype == float
    assert out[0, 1] == pytest.approx(3 + 0.25 * (-1 - 3))
    assert np.array_equal(np.delete(out.ravel(), 1), [0.0, 2.0, 0.0])
    assert q == [[0, 3], [2, 0]]
    with pytest.raises(ValueError, match=r"q: expected a \(states, actions\) table"):
        terminal_update(np.zeros(3), 0, 0, 1.0, 0.5)


def test_a_state_never_met_keeps_no_policy() -> None:
    env = Script(3, 2, [(0, [(1.0, 1, False), (1.0, 0, True)])])  # state 2 is never reached
    res = train(env, QLearningParams(sessions=3), np.random.default_rng(0))
    assert res.policy[2] == -1 and res.policy.dtype.kind == "i"
    assert res.visits[2].sum() == 0


def test_a_unique_maximum_draws_nothing_from_the_generator() -> None:
    # ties alone are broken at random, so a training run's draws do not depend on unique maxima
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    assert argmax_random(np.array([0.0, 2.0, 1.0]), rng) == 1
    assert rng.bit_generator.state == before


def test_a_failure_updates_only_the_cell_it_was_met_in() -> None:
    env = Script(2, 2, [(1, [(-1.0, 0, False), (3.0, 1, True)])])
    params = QLearningParams(alpha=1.0, gamma=0.5, sessions=1, failure_ends=True)
    res = train(env, params, np.random.default_rng(0))
    assert res.decisions == 1
    (a,) = env.actions[0]
    assert res.q[1, a] == -1.0
    assert res.q[1, 1 - a] == 0.0 and not res.q[0].any()
