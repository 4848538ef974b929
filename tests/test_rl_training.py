"""Training end to end on a shortened paper scenario: it learns, and a seed fixes the table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.rl.policies import ArrayPolicy, RandomPolicy, run_episode
from gcs.rl.qlearning import QLearningParams
from gcs.rl.qtable import dump_qtable, load_qtable, save_qtable
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.training import train_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"


@pytest.fixture(scope="module")
def short_paper() -> ScenarioConfig:
    """paper-32 cut to its first 15 s: open space, a lone column, the obstacle field."""
    data = yaml.safe_load((SCENARIOS / "paper-32.yaml").read_text())
    data["duration"] = 15.0
    return ScenarioConfig.model_validate(data)


def test_greedy_policy_beats_random_on_reward(short_paper: ScenarioConfig, tmp_path: Path) -> None:
    trained = train_scenario(short_paper, QLearningParams(sessions=20), seed=0, date="2026-01-01")
    q = trained.result.q
    assert q.shape == (5, 11) and np.any(q != 0)
    seeds = range(100, 103)
    greedy = [
        run_episode(short_paper, ArrayPolicy(q, short_paper.base_gain), np.random.default_rng(s),
                    coverage=False).metrics.total_reward
        for s in seeds
    ]  # fmt: skip
    rng = np.random.default_rng(1)
    random = [
        run_episode(short_paper, RandomPolicy(rng, short_paper.base_gain), np.random.default_rng(s),
                    coverage=False).metrics.total_reward
        for s in seeds
    ]  # fmt: skip
    assert np.mean(greedy) > np.mean(random)
    # The file written from the result is the same table.
    table = load_qtable(save_qtable(trained.table, tmp_path / "t.yaml"))
    assert np.allclose(table.values, q, atol=1e-5)
    assert table.file.provenance.seed == 0 and table.file.provenance.sessions == 20


def test_training_is_deterministic_for_a_seed(short_paper: ScenarioConfig) -> None:
    params = QLearningParams(sessions=4)
    a = train_scenario(short_paper, params, seed=11, date="2026-01-01")
    b = train_scenario(short_paper, params, seed=11, date="2026-01-01")
    c = train_scenario(short_paper, params, seed=12, date="2026-01-01")
    assert dump_qtable(a.table) == dump_qtable(b.table)
    assert a.result.returns == b.result.returns
    assert not np.array_equal(a.result.q, c.result.q)


def test_gcs_train_writes_a_3b_table_and_a_dqn_that_load(
    short_paper: ScenarioConfig, tmp_path: Path
) -> None:
    from gcs.cli import main
    from gcs.rl.actions import ACTION_TABLE_3B

    sc = tmp_path / "short.yaml"
    sc.write_text(yaml.safe_dump(short_paper.model_dump(mode="json")))
    table = tmp_path / "t.yaml"
    argv = ["train", str(sc), "--out", str(table), "--sessions", "2", "--alpha", "1"]
    assert main([*argv, "--gamma", "0", "--column-order", "3b", "--failure-ends"]) == 0
    t = load_qtable(table)
    assert t.file.provenance.column_order == "3b" and t.file.provenance.failure_ends
    assert "--column-order 3b --failure-ends" in table.read_text().splitlines()[0]
    assert [a.rule for a in t.file.actions["S1"]] == [a.rule() for a in ACTION_TABLE_3B[0]]


def test_gcs_train_writes_a_dqn_that_loads(short_paper: ScenarioConfig, tmp_path: Path) -> None:
    pytest.importorskip("torch", reason="the [dqn] extra (PyTorch) is not installed")
    from gcs.cli import main
    from gcs.rl.dqn import load_dqn

    sc = tmp_path / "short.yaml"
    sc.write_text(yaml.safe_dump(short_paper.model_dump(mode="json")))
    net = tmp_path / "d.json"
    assert main(["train", str(sc), "--out", str(net), "--sessions", "2", "--method", "dqn"]) == 0
    f = load_dqn(net)
    assert f.provenance["sessions"] == 2 and f.net["sizes"][-1] == 11


def test_gcs_train_with_five_scenarios_trains_row_k_on_the_kth(tmp_path: Path) -> None:
    from gcs.cli import main

    names = ("s1-open", "s2-narrow", "s3-field", "s4-wall", "s5-single")
    paths = []
    for n in names:
        data = yaml.safe_load((SCENARIOS / f"table-a1-{n}.yaml").read_text())
        data["duration"] = 3.0
        paths.append(tmp_path / f"{n}.yaml")
        paths[-1].write_text(yaml.safe_dump(data))
    out = tmp_path / "t.yaml"
    argv = ["train", *map(str, paths), "--out", str(out), "--sessions", "2", "--alpha", "1"]
    assert main([*argv, "--gamma", "0", "--failure-ends", "--column-order", "3b"]) == 0
    t = load_qtable(out)
    assert t.file.provenance.scenario == " ".join(f"table-a1-{n}" for n in names)
    assert "Row k of the table was trained on the k-th scenario" in out.read_text()
