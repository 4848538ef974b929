"""The five-scenario reading of Appendix A: each scenario keeps the leader in its state, the
scenarios differ from paper-32-table-a1 only in their world, and rows assemble from the k-th."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.rl.env import SwarmEnv
from gcs.rl.per_state import assemble_rows, check_per_state, train_per_state
from gcs.rl.qlearning import QLearningParams
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import ScenarioConfig, load_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
NAMES = ("s1-open", "s2-narrow", "s3-field", "s4-wall", "s5-single")
PATHS = [ROOT / "scenarios" / f"table-a1-{n}.yaml" for n in NAMES]


@pytest.mark.parametrize("path", PATHS, ids=NAMES)
def test_each_scenario_is_the_reading_scenario_but_for_its_world(path: Path) -> None:
    a = yaml.safe_load((ROOT / "scenarios" / "paper-32-table-a1.yaml").read_text())
    b = yaml.safe_load(path.read_text())
    for key in ("name", "description", "world"):
        assert a.pop(key) != b.pop(key)
    assert a == b


@pytest.mark.parametrize("k", range(5), ids=NAMES)
def test_each_scenario_keeps_the_leader_in_its_state(k: int) -> None:
    """At equal gains, at least 75 % of the decisions along the path are in state k."""
    sc = load_scenario(PATHS[k])
    env = SwarmEnv(sc, coverage=False)
    env.reset(np.random.default_rng(0))
    seen: Counter[int] = Counter()
    for _ in range(1000):
        env.classify()
        seen[env.state] += 1
        _, _, over = env.step_gains(1.0, 1.0)
        if over:
            break
    assert sum(seen.values()) > 30
    assert seen[k] >= 0.75 * sum(seen.values()), dict(seen)


@given(arrays(float, (5, 5, 11), elements=st.floats(-5, 5)))
def test_row_k_comes_from_the_kth_table(tables: np.ndarray) -> None:
    out = assemble_rows(list(tables))
    for k in range(5):
        np.testing.assert_array_equal(out[k], tables[k][k])


def _short(path: Path, duration: float, **change: object) -> ScenarioConfig:
    data = yaml.safe_load(path.read_text())
    data["duration"] = duration
    data.update(change)
    return ScenarioConfig.model_validate(data)


def test_five_scenarios_with_one_classifier_are_required() -> None:
    scs = [_short(p, 2.0) for p in PATHS]
    with pytest.raises(ValueError, match=r"needs 5 scenarios"):
        check_per_state(scs[:4])
    other = _short(PATHS[2], 2.0, base_gain=3.0)
    with pytest.raises(ValueError, match=r"table-a1-s3-field.*base_gain"):
        check_per_state([*scs[:2], other, *scs[3:]])


def test_training_assembles_the_rows_of_the_five_trainings() -> None:
    scs = [_short(p, 4.0) for p in PATHS]
    params = QLearningParams(alpha=1.0, gamma=0.0, sessions=2, failure_ends=True)
    trained, parts = train_per_state(scs, params, seed=4, date="2026-01-01", order="3b")
    for k in range(5):
        np.testing.assert_array_equal(trained.result.q[k], parts[k].result.q[k])
    pv = trained.table.provenance
    assert pv.scenario == " ".join(sc.name for sc in scs) and pv.column_order == "3b"


def test_the_shipped_per_state_table_records_its_reading() -> None:
    t = load_qtable(ROOT / "qtables" / "reproduce-table-a1-per-state.yaml")
    pv = t.file.provenance
    assert pv.scenario == " ".join(f"table-a1-{n}" for n in NAMES)
    assert pv.alpha == 1.0 and pv.gamma == 0.0 and pv.failure_ends is True
    assert pv.column_order == "3b" and pv.sessions == 100
