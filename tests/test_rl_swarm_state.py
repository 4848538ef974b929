"""The swarm-state extension (rows S1..S5 x swarm class) and the task action set (issue 21).

Old five-row tables must load and fly exactly as before; a fileversion 2 table must round-trip,
fly the gains of its geometric state's actions, and be read from the swarm's configuration in
training, in evaluation and in the flight controller alike.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.config.mission import load_mission
from gcs.mission.controller import Controller
from gcs.rl.actions import (
    ACTION_TABLE,
    PAPER_ACTIONS,
    STATE_RATIOS,
    TASK_ACTIONS,
    TASK_PAPER_S4_ACTIONS,
    action_table,
    gains,
)
from gcs.rl.env import SwarmEnv
from gcs.rl.kernels import available as kernels_available
from gcs.rl.layouts import generate
from gcs.rl.policies import FixedGains, TablePolicy, run_episode
from gcs.rl.qtable import Provenance, QTable, build_table_file, load_qtable, save_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.states import N_STATES, StateParams
from gcs.rl.swarm_state import (
    N_CLASSES,
    SWARM_CLASSES,
    SwarmFeatures,
    SwarmStateParams,
    geometric_state,
    row_index,
    row_labels,
    swarm_class,
    swarm_features,
)
from gcs.rl.task_training import (
    TaskTrainingParams,
    TaskTrainingResult,
    _init,
    fallback_actions,
    fly_episode,
    table_file,
)
from spacetime.loader import ConfigError

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
TEMPLATE = load_scenario(ROOT / "scenarios" / "task-32.yaml")
KERNEL = "numba" if kernels_available() else "numpy"
PARAMS = SwarmStateParams(crowded_distance_m=0.9, lag_m=5.0, contracted_spacing_m=1.2)
PROV = Provenance(source="test", date="2026-01-01")

swarms = st.integers(1, 12).flatmap(
    lambda n: arrays(np.float64, (n, 3), elements=st.floats(-50, 50, allow_subnormal=False))
)


# -- features and classes ------------------------------------------------------------------------
@given(swarms, arrays(np.float64, 3, elements=st.floats(-50, 50)), st.floats(-20, 20))
@example(np.zeros((2, 3)), np.zeros(3), 0.0)  # coincident agents: distance 0, not NaN
def test_features_are_distances_that_move_with_the_swarm(
    p: np.ndarray, leader: np.ndarray, shift: float
) -> None:
    f = swarm_features(p, leader)
    assert f.lag_m >= 0
    if len(p) == 1:
        assert f.nearest_m == f.spread_m == float("inf")
    else:
        assert 0 <= f.nearest_m <= f.spread_m + 1e-9  # the smallest is at most the mean
    g = swarm_features(p + shift, leader + shift)
    assert g.nearest_m == pytest.approx(f.nearest_m, abs=1e-6)
    assert g.lag_m == pytest.approx(f.lag_m, abs=1e-6)


def test_lag_is_the_centroids_horizontal_distance_from_the_leader() -> None:
    p = np.array([[0.0, 0.0, -5.0], [2.0, 0.0, -5.0]])
    assert swarm_features(p, [1.0, 0.0, -5.0]).lag_m == 0.0
    assert swarm_features(p, [1.0, 3.0, 40.0]).lag_m == pytest.approx(3.0)  # height ignored
    with pytest.raises(ValueError, match="positions"):
        swarm_features(np.array([[np.nan, 0.0, 0.0]]), [0, 0])


@given(st.floats(0, 3), st.floats(0, 3), st.floats(0, 10))
def test_classes_follow_the_rules_in_order(nearest: float, spread: float, lag: float) -> None:
    c = swarm_class(SwarmFeatures(nearest, max(spread, nearest), lag), PARAMS)
    if nearest < PARAMS.crowded_distance_m:
        assert c == 1
    elif lag > PARAMS.lag_m:
        assert c == 2
    elif max(spread, nearest) < PARAMS.contracted_spacing_m:
        assert c == 3
    else:
        assert c == 0


def test_rows_and_labels() -> None:
    labels = row_labels(True)
    assert len(labels) == N_STATES * N_CLASSES and labels[:5] == row_labels(False)
    for s in range(N_STATES):
        for c in range(N_CLASSES):
            r = row_index(s, c)
            assert geometric_state(r) == s
            assert labels[r] == (f"S{s + 1}" if c == 0 else f"S{s + 1}/{SWARM_CLASSES[c - 1]}")
    with pytest.raises(ValueError):
        row_index(5, 0)
    with pytest.raises(ValueError, match="lag_m"):
        SwarmStateParams(1.0, 0.0, 1.0)


# -- the action sets -------------------------------------------------------------------------------
def test_the_paper_action_set_is_figure_3a_unchanged() -> None:
    assert action_table() == ACTION_TABLE == action_table(action_set=PAPER_ACTIONS)
    for s, row in enumerate(ACTION_TABLE):
        assert tuple(a.ratio for a in row[:5]) == STATE_RATIOS[s]


def test_the_task_set_is_milder_in_s2_to_s4_and_the_paper_elsewhere() -> None:
    task = action_table(action_set=TASK_ACTIONS)
    for s in (0, 4):
        assert task[s] == ACTION_TABLE[s]
    for s in (1, 2, 3):
        # the mildest contraction and expansion offered are milder than the paper set's
        # mildest there (k_coh = 8 k_rep in S2), and the steps still grow
        ratios = [a.ratio for a in task[s][:5]]
        assert ratios[0] < min(a.ratio for a in ACTION_TABLE[s][:10]) and ratios == sorted(ratios)
        assert [a.ratio for a in task[s][5:10]] == ratios
        assert [a.dominant for a in task[s]] == [a.dominant for a in ACTION_TABLE[s]]
    kc, kr = gains(1, 0, 2.0, action_set=TASK_ACTIONS)
    assert (kc, kr) == pytest.approx((2.0, 2.0 / 1.5))
    # The task set with the paper's S4 row: near a wall the paper's steps, elsewhere the task's.
    s4 = action_table(action_set=TASK_PAPER_S4_ACTIONS)
    assert s4[3] == ACTION_TABLE[3]
    assert all(s4[s] == task[s] for s in (0, 1, 2, 4))
    with pytest.raises(ValueError, match="action_set"):
        gains(1, 0, 2.0, action_set="other")  # type: ignore[arg-type]


# -- the table file --------------------------------------------------------------------------------
def _v2(values: np.ndarray, **kw: Any) -> QTable:
    return QTable.from_file(
        build_table_file("t", values, 2.0, StateParams(), PROV, swarm_state=PARAMS, **kw)
    )


def test_a_fileversion_2_table_round_trips_and_flies_its_states_actions(tmp_path: Path) -> None:
    values = np.random.default_rng(4).normal(size=(20, 11))
    f = build_table_file(
        "t", values, 2.0, StateParams(), PROV, swarm_state=PARAMS, action_set=TASK_ACTIONS
    )
    assert f.fileversion == 2
    t = load_qtable(save_qtable(f, tmp_path / "t.yaml"))
    assert t.swarm_params == PARAMS and t.n_rows == 20
    assert np.allclose(t.values, values, atol=1e-6)
    for row in range(20):
        a = t.greedy_action(row)
        assert a == int(np.argmax(values[row]))
        s = geometric_state(row)
        assert t.gains(row, 2.0) == pytest.approx(gains(s, a, 2.0, action_set=TASK_ACTIONS))
        assert t.rule(row, a) == t.rule(s, a)
    # Features pick the row; no features (or no extension) pick the plain state row.
    crowded = SwarmFeatures(0.5, 2.0, 0.0)
    assert t.row(3, crowded) == row_index(3, 1)
    assert t.row(3, None) == 3


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "qtables").glob("*.yaml")))
def test_a_five_row_table_reads_the_same_row_whatever_the_swarm(name: str) -> None:
    t = load_qtable(ROOT / "qtables" / name)
    if t.swarm_params is not None:
        assert t.file.fileversion == 2 and t.n_rows == 20
        return
    assert t.file.fileversion == 1 and t.values.shape == (5, 11)
    for s in range(5):
        assert t.row(s, SwarmFeatures(0.1, 0.1, 99.0)) == s


def _write(tmp_path: Path, mutate: Any) -> Path:
    values = np.zeros((20, 11))
    f = build_table_file("t", values, 2.0, StateParams(), PROV, swarm_state=PARAMS)
    data = yaml.safe_load(save_qtable(f, tmp_path / "ok.yaml").read_text())
    mutate(data)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d.update(fileversion=1), "swarm_state: Value error, the swarm-state extension"),
        (lambda d: d.pop("swarm_state"), "fileversion 2 needs a swarm_state"),
        (lambda d: d["swarm_state"].update(lag_m=-1), "swarm_state.lag_m"),
        (lambda d: d["swarm_state"]["classes"].pop(), "expected the classes crowded, lagging"),
        (lambda d: d["values"].pop("S3/lagging"), "values: Value error"),
        (lambda d: d["values"]["S2/crowded"].pop(), "S2/crowded: expected 11 values"),
        (lambda d: d.update(fallback={"S2/wide": "A1"}), "unknown row label 'S2/wide'"),
        (lambda d: d.update(fileversion=3), "fileversion"),
    ],
)
def test_a_bad_fileversion_2_table_names_the_key(
    tmp_path: Path, mutate: Any, expected: str
) -> None:
    path = _write(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_qtable(path)
    assert expected in str(info.value) and str(path) in str(info.value)


def test_an_unmet_swarm_row_falls_back_to_its_plain_states_action() -> None:
    q = np.zeros((20, 11))
    q[3, 6] = 5.0  # S4 -> A7
    q[1, 2] = 2.0  # S2 -> A3
    visits = np.zeros((20, 11), dtype=int)
    visits[[1, 3, row_index(1, 1)]] = 1
    fb = fallback_actions(q, visits)
    assert fb["S4/contracted"] == "A7" and fb["S2/lagging"] == "A3"
    assert "S2/crowded" not in fb and "S4" not in fb
    t = QTable.from_file(
        table_file(
            TEMPLATE,
            TaskTrainingResult(q, visits),
            TaskTrainingParams(swarm_state=PARAMS),
            0,
            [0],
            "t",
            "2026-01-01",
        )
    )
    assert t.greedy_action(row_index(3, 3)) == 6


# -- environment, evaluation and flight ------------------------------------------------------------
@settings(max_examples=5, deadline=None)
@given(st.integers(0, 300))
def test_the_environment_hands_out_rows_whose_state_is_the_geometry(seed: int) -> None:
    sc = generate(seed, TEMPLATE).scenario
    plain = SwarmEnv(sc, field="last-resort", kernel=KERNEL)
    ext = SwarmEnv(sc, field="last-resort", kernel=KERNEL, swarm_state=PARAMS)
    assert plain.n_states == 5 and ext.n_states == 20
    x, y = plain.reset(np.random.default_rng(seed)), ext.reset(np.random.default_rng(seed))
    for _ in range(15):
        assert x == plain.state and geometric_state(y) == ext.state == plain.state
        assert ext.swarm is not None
        assert y == row_index(ext.state, swarm_class(ext.swarm, PARAMS))
        _, x, over = plain.step_gains(2.0, 1.0)
        _, y, _ = ext.step_gains(2.0, 1.0)  # same gains: the same flight, only rows differ
        if over:
            break


def test_an_exploring_episode_with_swarm_rows_learns_only_valid_rows() -> None:
    _init(TEMPLATE)
    q, v = np.zeros((20, 11)), np.zeros((20, 11), dtype=int)
    ep = fly_episode(3, "last-resort", q, v, 1.0, (0, 0), KERNEL, 1.0, PARAMS, TASK_ACTIONS)
    rows = {x for x, *_ in ep.transitions}
    assert rows <= set(range(20)) and any(r >= 5 for r in rows)


def test_run_episode_reads_the_rows_of_the_policy_it_flies() -> None:
    sc = generate(7, TEMPLATE).scenario
    values = np.zeros((20, 11))
    values[:, 10] = 1.0  # everything A11 ...
    values[5:10, 10], values[5:10, 5] = 0.0, 1.0  # ... except crowded rows: A6 (k_rep = 10 k_coh)
    env = SwarmEnv(sc, field="last-resort", kernel=KERNEL)
    run_episode(
        sc, TablePolicy(_v2(values), 2.0), np.random.default_rng(0), coverage=False, env=env
    )
    seen = {(d.row, d.action) for d in env.timeline}
    assert all(a == (5 if 5 <= r < 10 else 10) for r, a in seen)
    # The same environment then flies a fixed gain with the plain rows again.
    run_episode(sc, FixedGains(2.0, 1.0), np.random.default_rng(0), coverage=False, env=env)
    assert env.swarm_state is None and all(d.row == d.state for d in env.timeline)


def test_run_episode_classifies_with_the_thresholds_of_the_table_it_flies() -> None:
    """A table flies the states it was trained with (as in flight), not the scenario's."""
    sc = generate(7, TEMPLATE).scenario
    plain = FixedGains(2.0, 1.0)
    env = SwarmEnv(sc, field="last-resort", kernel=KERNEL)
    run_episode(sc, plain, np.random.default_rng(0), coverage=False, env=env)
    assert len({d.state for d in env.timeline}) > 1  # the scenario's thresholds see several
    # A classifier whose narrow width is wider than any arena sees a narrow passage everywhere.
    wide = StateParams(narrow_width=1e4)
    table = QTable.from_file(build_table_file("t", np.zeros((5, 11)), 2.0, wide, PROV))
    run_episode(sc, TablePolicy(table, 2.0), np.random.default_rng(0), coverage=False, env=env)
    assert {d.state for d in env.timeline} == {1}
    # The same environment flies a fixed gain with the scenario's thresholds again.
    run_episode(sc, plain, np.random.default_rng(0), coverage=False, env=env)
    assert env.state_params == sc.state_params() and len({d.state for d in env.timeline}) > 1


def test_the_flight_controller_reads_the_swarm_row_of_the_vehicles_flying() -> None:
    mission = load_mission(ROOT / "missions" / "indoor-px4.yaml")
    values = np.zeros((20, 11))
    values[:5, 10] = 1.0  # plain rows: A11
    values[5:10, 0] = 1.0  # crowded rows: A1
    wide = SwarmStateParams(crowded_distance_m=100.0, lag_m=100.0, contracted_spacing_m=0.01)
    t = QTable.from_file(build_table_file("t", values, 2.0, StateParams(), PROV, swarm_state=wide))
    c = Controller(mission, t)
    alt = mission.flight.altitude
    p = np.array([[*v.start, -alt] for v in mission.vehicles.values()])
    c.step(0.0, p, np.zeros_like(p), np.ones(len(p), bool))
    assert c.action == 0  # every pair is "crowded" under a 100 m threshold
    tight = SwarmStateParams(crowded_distance_m=1e-3, lag_m=100.0, contracted_spacing_m=1e-3)
    c2 = Controller(
        mission,
        QTable.from_file(
            build_table_file("t", values, 2.0, StateParams(), PROV, swarm_state=tight)
        ),
    )
    c2.step(0.0, p, np.zeros_like(p), np.ones(len(p), bool))
    assert c2.action == 10  # nobody crowded: the plain row
