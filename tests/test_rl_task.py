"""The task of issue 21: field modes, the safe-obstacle failure, stragglers, layout training, stats."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.rl.kernels import available as kernels_available
from gcs.rl.metrics import RunMetrics
from gcs.rl.qtable import QTable, dump_qtable, load_qtable
from gcs.rl.rewards import FAILURE, RewardParams, reward
from gcs.rl.scenario import load_scenario
from gcs.rl.task import count_stragglers, field_params, last_resort_reach, straggler_distance
from gcs.rl.task_evaluation import mean_ci, paired
from gcs.rl.task_training import (
    TaskTrainingParams,
    _init,
    fallback_actions,
    fly_episode,
    table_file,
    train_on_layouts,
)

SCENARIOS = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"
TEMPLATE = load_scenario(SCENARIOS / "task-32.yaml")
KERNEL = "numba" if kernels_available() else "numpy"


def test_full_field_is_the_scenarios_own_and_last_resort_only_shortens_its_reach() -> None:
    params = TEMPLATE.controller_params()
    assert field_params(params, "full", 0.3) is params
    weak = field_params(params, "last-resort", 0.3)
    o, w = params.obstacles, weak.obstacles
    reach = last_resort_reach(params, 0.3)
    assert w.influence == pytest.approx(min(o.influence, reach))
    assert w.wall_influence == pytest.approx(min(o.wall_influence, reach))
    assert (w.gain, w.min_distance) == (o.gain, o.min_distance)  # as strong where it acts
    assert dataclasses.replace(weak, obstacles=o) == params  # nothing else changes
    with pytest.raises(ValueError, match="field mode"):
        field_params(params, "off", 0.3)  # type: ignore[arg-type]


def test_paper_32_flies_as_before_with_the_defaults() -> None:
    # task-32 differs from paper-32 only by its name, header, the new reward key and the
    # classifier thresholds tuned for it (bench/tune_states.py).
    paper = load_scenario(SCENARIOS / "paper-32.yaml")
    assert paper.reward_params().safe_obstacle_distance == 0.0
    assert TEMPLATE.reward_params().safe_obstacle_distance == 0.5
    assert TEMPLATE.state_params() != paper.state_params()
    same = TEMPLATE.model_copy(
        update={"name": paper.name, "rewards": paper.rewards, "states": paper.states}
    )
    assert same.model_dump(exclude={"description"}) == paper.model_dump(exclude={"description"})


@settings(max_examples=50, deadline=None)
@given(gap=st.floats(-1.0, 3.0), state=st.integers(0, 4))
def test_safe_obstacle_distance_fails_only_obstacle_states_that_came_too_close(
    gap: float, state: int
) -> None:
    p = np.array([[0.0, 0.0, -5.0], [2.0, 0.0, -5.0], [0.0, 2.0, -5.0]])
    walls = np.full(3, 5.0)
    on = RewardParams(safe_wall_distance=0.6, expansion_ratio=0.6, safe_obstacle_distance=0.5)
    off = dataclasses.replace(on, safe_obstacle_distance=0.0)
    r_on = reward(state, p, walls, 2.0, on, False, min_obstacle_clearance=gap)
    r_off = reward(state, p, walls, 2.0, off, False, min_obstacle_clearance=gap)
    assert r_off > 0  # a spread swarm that touched nothing
    if state in (1, 2, 4) and gap < 0.5:
        assert r_on == FAILURE
    else:
        assert r_on == r_off


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 40), dist=st.floats(0.1, 20.0))
def test_stragglers_are_the_agents_beyond_the_distance(seed: int, n: int, dist: float) -> None:
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-20, 20, (n, 2)), np.full(n, -5.0)])
    goal = np.array([1.0, -2.0, -5.0])
    k = count_stragglers(p, goal, dist)
    far = np.hypot(p[:, 0] - 1.0, p[:, 1] + 2.0) > dist
    assert k == int(far.sum())
    assert count_stragglers(p, goal, np.inf) == 0
    assert straggler_distance(2.0, n) > straggler_distance(2.0, max(n - 1, 1)) or n == 1


def test_completed_needs_arrival_and_no_straggler() -> None:
    m = RunMetrics(0.5, 0, 0, 0, 1.0, 30.0, 30.0, 10.0, 30, stragglers=0)
    assert m.completed and m.arrived
    assert not dataclasses.replace(m, stragglers=1).completed
    assert dataclasses.replace(m, stragglers=1).arrived
    assert not dataclasses.replace(m, time_to_complete=None).completed


def test_exploring_episode_tries_every_action_of_a_state_before_any_twice() -> None:
    _init(TEMPLATE)
    q, v = np.zeros((5, 11)), np.zeros((5, 11), dtype=int)
    ep = fly_episode(3, "last-resort", q, v, 1.0, (0, 0), KERNEL)
    counts = np.zeros((5, 11), dtype=int)
    for x, a, _, _ in ep.transitions:
        counts[x, a] += 1
    met = counts.sum(axis=1) > 0
    assert met.any()
    assert np.all(counts[met].max(axis=1) - counts[met].min(axis=1) <= 1)


@pytest.mark.slow
def test_layout_training_depends_on_the_seed_not_on_the_worker_count() -> None:
    p1 = TaskTrainingParams(episodes=4, batch=2, workers=1, kernel=KERNEL)
    a = train_on_layouts(TEMPLATE, [3, 4], p1, seed=5)
    b = train_on_layouts(TEMPLATE, [3, 4], dataclasses.replace(p1, workers=2), seed=5)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.visits, b.visits)
    c = train_on_layouts(TEMPLATE, [3, 4], p1, seed=6)
    assert not np.array_equal(a.q, c.q)


def test_a_state_never_met_gets_an_explicit_fallback_that_the_table_flies(tmp_path: Path) -> None:
    q = np.zeros((5, 11))
    q[0, 8], q[1, 8], q[2, 3] = 5.0, 4.0, 1.0  # A9 wins in two met states, A4 in one
    visits = np.ones((5, 11), dtype=int)
    visits[3] = 0  # S4 never met
    assert fallback_actions(q, visits) == {"S4": "A9"}
    assert fallback_actions(q, np.ones((5, 11), dtype=int)) == {}
    from gcs.rl.task_training import TaskTrainingResult

    f = table_file(
        TEMPLATE, TaskTrainingResult(q, visits), TaskTrainingParams(), 0, [0, 1], "t", "2026-01-01"
    )
    path = tmp_path / "t.yaml"
    path.write_text(dump_qtable(f))
    table = load_qtable(path)
    assert table.file.fallback == {"S4": "A9"}
    assert table.greedy_action(3) == 8  # not the A11 an all-zero row used to fly
    assert table.greedy_action(2) == 3
    # Without the key, an unlearned row still flies A11 (old files unchanged).
    plain = QTable.from_file(f.model_copy(update={"fallback": None}))
    assert plain.greedy_action(3) == 10


def test_a_fallback_with_an_unknown_label_is_refused(tmp_path: Path) -> None:
    from spacetime.loader import ConfigError

    text = (SCENARIOS.parent / "qtables" / "trained-paper-32.yaml").read_text()
    path = tmp_path / "bad.yaml"
    path.write_text(text + 'fallback: {"S4": "A12"}\n')
    with pytest.raises(ConfigError, match="A12"):
        load_qtable(path)


def test_interval_and_paired_test() -> None:
    m, half = mean_ci(np.array([1.0, 2.0, 3.0]))
    assert m == 2.0 and half == pytest.approx(4.302653 / np.sqrt(3), rel=1e-5)
    assert mean_ci(np.array([4.0])) == (4.0, 0.0)
    x = np.linspace(0.3, 0.5, 20)
    assert paired(x, x) == (0.0, 1.0)
    d, p = paired(x + 0.01, x)
    assert d == pytest.approx(0.01) and p < 1e-4  # every pair better: significant
