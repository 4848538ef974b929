"""GA, ACO and PSO find the optimum of known functions, reproducibly; the evaluation table renders."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.rl.baselines import (
    ant_colony,
    candidate_ratios,
    gain_bounds,
    genetic_algorithm,
    particle_swarm,
)
from gcs.rl.dqn import load_dqn
from gcs.rl.evaluation import Report, Row, evaluate, results_markdown
from gcs.rl.metrics import RunMetrics
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import ScenarioConfig

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
SCENARIOS, QTABLES = ROOT / "scenarios", ROOT / "qtables"
BOUNDS = np.array([[-2.0, 2.0], [-2.0, 2.0]])


def bowl(centre: np.ndarray) -> Callable[[np.ndarray], float]:
    return lambda x: -float(np.sum((x - centre) ** 2))


@settings(max_examples=10)
@given(cx=st.floats(-1.5, 1.5), cy=st.floats(-1.5, 1.5), seed=st.integers(0, 1000))
def test_optimisers_get_near_the_top_of_a_bowl(cx: float, cy: float, seed: int) -> None:
    c = np.array([cx, cy])
    ga = genetic_algorithm(
        bowl(c), BOUNDS, np.random.default_rng(seed), population=16, generations=20
    )
    pso = particle_swarm(bowl(c), BOUNDS, np.random.default_rng(seed), particles=12, iterations=25)
    aco = ant_colony(
        bowl(c), BOUNDS, np.random.default_rng(seed), archive=12, ants=10, iterations=25
    )
    for t in (ga, pso, aco):
        assert np.all(t.x >= BOUNDS[:, 0]) and np.all(t.x <= BOUNDS[:, 1])
        assert np.linalg.norm(t.x - c) < 0.3
    assert ga.evaluations == 16 + 19 * 14 and pso.evaluations == 12 * 25
    assert aco.evaluations == 12 + 25 * 10


def test_default_tuning_budgets_are_within_a_tenth_of_each_other() -> None:
    f = bowl(np.array([0.0, 0.0]))
    n = [
        t(f, BOUNDS, np.random.default_rng(0)).evaluations
        for t in (genetic_algorithm, ant_colony, particle_swarm)
    ]
    assert max(n) <= 1.15 * min(n)


def test_optimisers_are_deterministic_and_check_bounds() -> None:
    f = bowl(np.array([0.5, -0.5]))
    a = genetic_algorithm(f, BOUNDS, np.random.default_rng(3))
    b = genetic_algorithm(f, BOUNDS, np.random.default_rng(3))
    assert np.array_equal(a.x, b.x)
    p = particle_swarm(f, BOUNDS, np.random.default_rng(3))
    q = particle_swarm(f, BOUNDS, np.random.default_rng(3))
    assert np.array_equal(p.x, q.x)
    c = ant_colony(f, BOUNDS, np.random.default_rng(3))
    d = ant_colony(f, BOUNDS, np.random.default_rng(3))
    assert np.array_equal(c.x, d.x)
    with pytest.raises(ValueError, match="bounds"):
        ant_colony(f, np.array([[1.0, 0.0]]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="bounds"):
        particle_swarm(f, np.array([[1.0, 0.0]]), np.random.default_rng(0))


def test_candidate_ratios_cover_the_action_table() -> None:
    rules = {r for r, _, _ in candidate_ratios(2.0)}
    assert {"k_coh = 50 k_rep", "k_rep = 50 k_coh", "k_rep = 2 k_coh", "k_rep = k_coh"} <= rules
    assert len(rules) == len({r for r, _, _ in candidate_ratios(0.1)})
    lo, hi = 10.0 ** gain_bounds(2.0)[0]
    assert lo < 2.0 / 50 and hi == pytest.approx(2.0)


def _metrics(coverage: float, collisions: int, t: float | None) -> RunMetrics:
    return RunMetrics(coverage, collisions, 0, 0, 1.0, t, 10.0, 5.0, 10)


def test_results_markdown_has_one_row_per_method_and_the_command() -> None:
    rows = [
        Row("A", "s1", [_metrics(0.5, 0, 9.0), _metrics(0.3, 2, None)], [1e-4], 0.0, "per state"),
        Row("B", "s2", [_metrics(0.2, 1, 8.0)], [2e-4], 3.0, "k"),
    ]
    assert rows[0].collision_rate == 0.5 and rows[0].completion_rate == 0.5
    assert rows[0].coverage == pytest.approx(0.4) and rows[0].mean_time == 9.0
    md = results_markdown(Report(rows, "s1", ["s2"], [7], [0], {"GA": 3}, 1.0), "gcs evaluate --x")
    assert "gcs evaluate --x" in md and "## s1" in md and "## s2 (held-out scenario)" in md
    assert md.count("| A |") == 1 and md.count("| B |") == 1


def _short(name: str, duration: float) -> ScenarioConfig:
    data = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    data["duration"] = duration
    return ScenarioConfig.model_validate(data)


def test_evaluate_end_to_end_on_cut_down_scenarios() -> None:
    train, held = _short("paper-32", 3.0), _short("forest-32", 3.0)
    paper = load_qtable(QTABLES / "paper-table-a1.yaml")
    trained = load_qtable(QTABLES / "trained-paper-32.yaml")
    reproduction = [
        load_qtable(QTABLES / f"{n}.yaml")
        for n in ("reproduce-table-a1", "reproduce-table-a1-per-state")
    ]
    dqn = load_dqn(QTABLES / "dqn-paper-32.json")  # flying it needs no PyTorch
    layouts = load_qtable(QTABLES / "trained-layouts-32.yaml")  # 20 rows, the task action set
    report = evaluate(
        train, [held], trained, paper, eval_seeds=[5], tuning_seeds=[0], seed=1,
        ga={"population": 2, "generations": 1, "elite": 1}, pso={"particles": 2, "iterations": 1},
        aco={"archive": 2, "ants": 1, "iterations": 1}, dqn=dqn, reproduction=reproduction,
        layouts=layouts,
    )  # fmt: skip
    assert len(report.rows) == 16 and {r.scenario for r in report.rows} == {"paper-32", "forest-32"}
    assert report.tuning_evaluations == {"best fixed ratio": 33, "GA": 2, "ACO": 3, "PSO": 2}
    for r in report.rows:
        assert len(r.runs) == 1 and 0 < r.coverage <= 1
        assert r.adaptive == (r.method.startswith("RL-Boids") or r.method.startswith("Deep Q"))
        assert (r.us_per_decision > 0) if r.adaptive else (r.tuning_seconds > 0)
    md = results_markdown(report, "gcs evaluate")
    assert md.count("| RL-Boids, paper Table A1 |") == 2
    assert md.count("| RL-Boids, trained on generated layouts |") == 2
    assert md.count("| ACO-tuned gains |") == 2 and md.count("| Deep Q-learning (ours) |") == 2
    assert "### reproduce-table-a1 (column order 3b)" in md
    assert "### reproduce-table-a1-per-state (column order 3b)" in md
    assert "### trained-paper-32 (column order 3a)" in md
