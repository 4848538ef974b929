"""Table A1 comparison, the column orders, failures that end a session, the reading's rewards."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.rl.actions import ACTION_TABLE, ACTION_TABLE_3B, actions_for_state
from gcs.rl.appendix_a import TABLE_A1, TABLE_A1_GREEDY, compare, comparison_markdown, probe
from gcs.rl.qlearning import QLearningParams, train
from gcs.rl.qtable import load_qtable
from gcs.rl.rewards import FAILURE, RewardParams, reward

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


def test_table_a1_constant_is_the_shipped_paper_table() -> None:
    t = load_qtable(ROOT / "qtables" / "paper-table-a1.yaml")
    np.testing.assert_array_equal(t.values, TABLE_A1)
    assert TABLE_A1_GREEDY == (8, 6, 9, 5, 9)  # S1 A9, S2 A7, S3 A10, S4 A6, S5 A10
    assert int((TABLE_A1 == -1).sum()) == 18


def test_table_a1_against_itself_matches_everywhere() -> None:
    c = compare(TABLE_A1)
    assert c.greedy_matches == 5 and c.failure_agree == 55
    assert c.mean_rank_correlation == pytest.approx(1.0)
    md = "\n".join(comparison_markdown(c))
    assert md.count("≠") == 0 and md.count("✓") == 5


@settings(max_examples=30)
@given(flips=st.sets(st.tuples(st.integers(0, 4), st.integers(0, 10)), max_size=20))
@example(flips={(1, 7), (4, 9)})
def test_each_flipped_failure_cell_costs_exactly_one_agreement(flips: set[tuple[int, int]]) -> None:
    q = TABLE_A1.copy()
    for s, a in flips:
        q[s, a] = 50.0 if q[s, a] < 0 else -1.0
    c = compare(q)
    assert c.failure_agree == 55 - len(flips)
    assert "\n".join(comparison_markdown(c)).count("≠") == len(flips)


def test_a_constant_row_is_not_learned_and_greedy_is_a11() -> None:
    q = TABLE_A1.copy()
    q[3] = 0.0
    c = compare(q)
    assert c.rows[3].greedy_ours == 10 and not np.isfinite(c.rows[3].rank_correlation)


@pytest.mark.parametrize("state", range(5))
def test_figure_3b_order_is_a_permutation_of_3a_from_contraction_to_expansion(state: int) -> None:
    a, b = ACTION_TABLE[state], ACTION_TABLE_3B[state]
    assert sorted(x.rule() for x in a) == sorted(x.rule() for x in b)
    # k_rep / k_coh strictly increases along 3b's columns (most contracted to most expanded) ...
    ratio = [x.relative_gains()[1] / x.relative_gains()[0] for x in b]
    assert all(p < q for p, q in itertools.pairwise(ratio))
    assert b[5].rule() == "k_rep = k_coh" and [x.label for x in b] == [x.label for x in a]
    # ... and not along 3a's (A5 to A6 jumps from most contracted to least expanded).
    ratio_a = [x.relative_gains()[1] / x.relative_gains()[0] for x in a]
    assert not all(p < q for p, q in itertools.pairwise(ratio_a))


def test_figure_3b_s1_row_as_printed() -> None:
    rules = [x.rule() for x in actions_for_state(0, "3b")]
    assert rules[:2] == ["k_coh = 50 k_rep", "k_coh = 40 k_rep"]
    assert rules[6] == "k_rep = 10 k_coh" and rules[10] == "k_rep = 50 k_coh"
    with pytest.raises(ValueError, match="order"):
        actions_for_state(0, "3c")  # type: ignore[arg-type]


class Cliff:
    """Two states; action 0 fails (-1); any other action scores its index and moves on."""

    n_states, n_actions = 2, 3

    def reset(self, rng: np.random.Generator) -> int:
        self.x, self.t = 0, 0
        return 0

    def step(self, action: int) -> tuple[float, int, bool]:
        self.t += 1
        r = FAILURE if action == 0 else float(action)
        self.x = 1 - self.x
        return r, self.x, self.t >= 4


def test_a_failure_ends_the_session_and_is_not_bootstrapped() -> None:
    params = QLearningParams(alpha=1.0, gamma=0.9, sessions=40, failure_ends=True)
    res = train(Cliff(), params, np.random.default_rng(0))
    assert res.q[0, 0] == -1.0 and res.q[1, 0] in (0.0, -1.0)  # exactly -1: terminal
    assert res.visits[:, 0].sum() > 0
    # every session with a failure stops there: returns are sums of positives then one -1
    for ret in res.returns:
        assert ret == pytest.approx(round(ret))
    lengths_ok = res.decisions <= 40 * 4
    assert lengths_ok
    again = train(
        Cliff(), QLearningParams(alpha=1.0, gamma=0.9, sessions=40), np.random.default_rng(0)
    )
    assert again.q[0, 0] > -1.0  # without failure_ends the -1 is bootstrapped from x'


def test_failure_ends_shortens_sessions() -> None:
    on = train(Cliff(), QLearningParams(sessions=30, failure_ends=True), np.random.default_rng(1))
    off = train(Cliff(), QLearningParams(sessions=30), np.random.default_rng(1))
    assert on.decisions < off.decisions == 30 * 4


POS = np.array([[0.0, 0.0, 5.0], [2.0, 0.0, 5.0], [0.0, 2.0, 5.0]])


@given(state=st.integers(0, 4), lag=st.floats(0, 50))
def test_the_extra_failure_conditions_are_off_by_default(state: int, lag: float) -> None:
    wall = np.full(3, 10.0)
    p = RewardParams()
    assert reward(state, POS, wall, 2.0, p, False, lag=lag) == reward(
        state, POS, wall, 2.0, p, False
    )


@pytest.mark.parametrize("state", range(5))
def test_lag_fails_obstacle_states_only_and_split_fails_every_state(state: int) -> None:
    wall = np.full(3, 10.0)
    lag = RewardParams(lag_failure=5.0, expansion_ratio=0.1)
    r = reward(state, POS, wall, 2.0, lag, False, lag=6.0)
    assert (r == FAILURE) == (state in (1, 2, 4))
    assert reward(state, POS, wall, 2.0, lag, False, lag=4.0) != FAILURE
    split = RewardParams(split_failure=1.5, expansion_ratio=0.1)
    assert reward(state, POS, wall, 2.0, split, False) == FAILURE
    assert (
        reward(state, POS, wall, 2.0, RewardParams(split_failure=2.5, expansion_ratio=0.1), False)
        != FAILURE
    )
    with pytest.raises(ValueError, match="lag_failure"):
        RewardParams(lag_failure=-1.0)


def test_the_reading_scenario_is_paper_32_but_for_its_rewards() -> None:
    a = yaml.safe_load((ROOT / "scenarios" / "paper-32.yaml").read_text())
    b = yaml.safe_load((ROOT / "scenarios" / "paper-32-table-a1.yaml").read_text())
    for key in ("name", "description", "rewards"):
        assert a.pop(key) != b.pop(key)
    assert a == b


def test_the_shipped_reproduction_records_its_reading() -> None:
    t = load_qtable(ROOT / "qtables" / "reproduce-table-a1.yaml")
    pv = t.file.provenance
    assert pv.column_order == "3b" and pv.failure_ends is True
    assert pv.alpha == 1.0 and pv.gamma == 0.0 and pv.scenario == "paper-32-table-a1"
    for s in range(5):
        assert [a.rule for a in t.file.actions[f"S{s + 1}"]] == [
            a.rule() for a in ACTION_TABLE_3B[s]
        ]


def test_probe_counts_every_decision() -> None:
    p = probe(Cliff(), 5, np.random.default_rng(2))
    assert int(p.tries.sum()) == 20
    assert np.all(p.failures[:, 1:] == 0) and p.failures[:, 0].sum() == p.tries[:, 0].sum()
    assert np.all(p.failure_rate[:, 0][p.tries[:, 0] > 0] == 1.0)
