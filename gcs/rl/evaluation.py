"""``gcs evaluate``: RL-Boids against offline baselines on held-out seeds and a held-out scenario.

Methods: RL-Boids with the table trained by this project, RL-Boids with the paper's Table A1, the
best single fixed gain ratio, and GA-, ant-colony- (ACO) and PSO-tuned fixed gains. The baselines are tuned on the
training scenario with tuning seeds; every method is then flown on evaluation seeds that neither
training nor tuning saw, in the training scenario and in a scenario never used for either.

Reported per method and scenario: coverage efficiency (mean), collision rate (share of runs with
at least one collision) and collisions per run, completion rate, mean time to complete, mean
return (the training reward), online compute per decision (classification plus the policy's
choice, measured) and offline tuning time (what a re-plan would cost a meta-heuristic).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gcs.rl.appendix_a import Comparison, compare, comparison_markdown
from gcs.rl.baselines import best_fixed_ratio, tune_aco, tune_ga, tune_pso
from gcs.rl.dqn import DQNFile, DQNPolicy
from gcs.rl.env import SwarmEnv
from gcs.rl.metrics import RunMetrics
from gcs.rl.policies import Policy, TablePolicy, run_episode
from gcs.rl.qtable import QTable
from gcs.rl.scenario import ScenarioConfig


@dataclass
class Row:
    method: str
    scenario: str
    runs: list[RunMetrics] = field(default_factory=list)
    decision_seconds: list[float] = field(default_factory=list)
    tuning_seconds: float = 0.0
    gains: str = ""
    adaptive: bool = False  # chooses gains per situation online (a Q-table), or one fixed pair

    def mean(self, f: Callable[[RunMetrics], float]) -> float:
        return float(np.mean([f(m) for m in self.runs]))

    @property
    def coverage(self) -> float:
        return self.mean(lambda m: m.coverage)

    @property
    def collision_rate(self) -> float:
        return self.mean(lambda m: float(m.collisions > 0))

    @property
    def collisions_per_run(self) -> float:
        return self.mean(lambda m: float(m.collisions))

    @property
    def completion_rate(self) -> float:
        return self.mean(lambda m: float(m.completed))

    @property
    def mean_time(self) -> float | None:
        t = [m.time_to_complete for m in self.runs if m.time_to_complete is not None]
        return float(np.mean(t)) if t else None

    @property
    def mean_return(self) -> float:
        return self.mean(lambda m: m.total_reward)

    @property
    def min_distance(self) -> float:
        return min(m.min_distance for m in self.runs)

    @property
    def us_per_decision(self) -> float:
        return float(np.mean(self.decision_seconds) * 1e6) if self.decision_seconds else 0.0


@dataclass
class Report:
    rows: list[Row]
    train_scenario: str
    held_out: list[str]
    eval_seeds: list[int]
    tuning_seeds: list[int]
    tuning_evaluations: dict[str, int]
    seconds: float
    table_a1: list[tuple[str, str, Comparison]] = field(default_factory=list)


def table_order(table: QTable) -> str:
    """The column order a table was learned in (``provenance.column_order``, default 3a)."""
    return table.file.provenance.column_order or "3a"


def _fly(
    scenario: ScenarioConfig, policy: Policy | DQNPolicy, seeds: Sequence[int], row: Row
) -> None:
    env = SwarmEnv(scenario, coverage=True)
    for s in seeds:
        ep = run_episode(scenario, policy, np.random.default_rng(s), env=env)
        row.runs.append(ep.metrics)
        row.decision_seconds += ep.decision_seconds


def evaluate(
    train_scenario: ScenarioConfig,
    held_out: Sequence[ScenarioConfig],
    trained: QTable,
    paper: QTable,
    eval_seeds: Sequence[int],
    tuning_seeds: Sequence[int],
    seed: int = 0,
    ga: dict[str, int] | None = None,
    pso: dict[str, int] | None = None,
    aco: dict[str, int] | None = None,
    on_step: Callable[[str], None] | None = None,
    dqn: DQNFile | None = None,
    reproduction: QTable | Sequence[QTable] | None = None,
    layouts: QTable | None = None,
) -> Report:
    """Tune the baselines, fly every method on every scenario and seed, and tabulate.

    ``layouts``: a table trained over generated layouts (``gcs train --layouts``), flown here as
    one more method: the same swarm on the paper's two scenarios, neither of which it trained on.
    """
    t0 = time.perf_counter()
    note = on_step or (lambda _msg: None)
    rng = np.random.default_rng(seed)
    note("best fixed ratio")
    fixed, t_fixed = best_fixed_ratio(train_scenario, tuning_seeds)
    note("genetic algorithm")
    ga_policy, t_ga = tune_ga(train_scenario, tuning_seeds, rng, **(ga or {}))
    note("ant colony optimisation")
    aco_policy, t_aco = tune_aco(train_scenario, tuning_seeds, rng, **(aco or {}))
    note("particle swarm optimisation")
    pso_policy, t_pso = tune_pso(train_scenario, tuning_seeds, rng, **(pso or {}))
    methods: list[tuple[Callable[[ScenarioConfig], Policy | DQNPolicy], str, float]] = [
        (
            lambda sc: TablePolicy(trained, sc.base_gain, name="RL-Boids, trained table"),
            "per state",
            0.0,
        ),
        *(
            [
                (
                    lambda sc: TablePolicy(
                        layouts, sc.base_gain, name="RL-Boids, trained on generated layouts"
                    ),
                    "per state",
                    0.0,
                )
            ]
            if layouts is not None
            else []
        ),
        (
            lambda sc: TablePolicy(paper, sc.base_gain, name="RL-Boids, paper Table A1"),
            "per state",
            0.0,
        ),
        *(
            [
                (
                    lambda sc: DQNPolicy(dqn, sc.base_gain, name="Deep Q-learning (ours)"),
                    "per decision",
                    0.0,
                )
            ]
            if dqn is not None
            else []
        ),
        (lambda sc: fixed, f"k_coh {fixed.k_coh:.3f}, k_rep {fixed.k_rep:.3f}", t_fixed.seconds),
        (
            lambda sc: ga_policy,
            f"k_coh {ga_policy.k_coh:.3f}, k_rep {ga_policy.k_rep:.3f}",
            t_ga.seconds,
        ),
        (
            lambda sc: aco_policy,
            f"k_coh {aco_policy.k_coh:.3f}, k_rep {aco_policy.k_rep:.3f}",
            t_aco.seconds,
        ),
        (
            lambda sc: pso_policy,
            f"k_coh {pso_policy.k_coh:.3f}, k_rep {pso_policy.k_rep:.3f}",
            t_pso.seconds,
        ),
    ]
    rows: list[Row] = []
    for sc in (train_scenario, *held_out):
        for make, gains, tuning in methods:
            policy = make(sc)
            note(f"{policy.name} on {sc.name}")
            row = Row(
                policy.name,
                sc.name,
                tuning_seconds=tuning,
                gains=gains,
                adaptive=isinstance(policy, TablePolicy | DQNPolicy),
            )
            _fly(sc, policy, eval_seeds, row)
            rows.append(row)
    # Table A1 against the trained table and each reproduction (one table, or several readings).
    extra = [reproduction] if isinstance(reproduction, QTable) else list(reproduction or [])
    a1 = [(t.name, table_order(t), compare(t.values)) for t in (trained, *extra)]
    return Report(
        table_a1=a1,
        rows=rows,
        train_scenario=train_scenario.name,
        held_out=[s.name for s in held_out],
        eval_seeds=list(eval_seeds),
        tuning_seeds=list(tuning_seeds),
        tuning_evaluations={
            "best fixed ratio": t_fixed.evaluations,
            "GA": t_ga.evaluations,
            "ACO": t_aco.evaluations,
            "PSO": t_pso.evaluations,
        },
        seconds=time.perf_counter() - t0,
    )


def results_markdown(report: Report, command: str, context: str = "") -> str:
    """``docs/results.md``: how it was made, then one table per scenario."""
    seeds = ", ".join(map(str, report.eval_seeds))
    lines = [
        "# RL-Boids evaluation",
        "",
        "Made by:",
        "",
        "```",
        command,
        "```",
        "",
        context,
        f"Training scenario: `{report.train_scenario}` (the trained table and all baselines were "
        f"made on it). Held out: {', '.join(f'`{h}`' for h in report.held_out)} (used by nothing "
        f"but this evaluation). Evaluation seeds (spawn jitter): {seeds}; baselines were tuned on "
        f"seeds {', '.join(map(str, report.tuning_seeds))}. Tuning budget (gain pairs tried, each "
        f"flown on every tuning seed): "
        + ", ".join(f"{k} {v}" for k, v in report.tuning_evaluations.items())
        + f". Total wall time {report.seconds:.0f} s.",
        "",
        "Columns: coverage efficiency (share of the free arena area that came within the "
        "scenario's `coverage_radius` of an agent, mean over runs); collision rate (share of runs "
        "with at least one collision with an obstacle, a wall or another agent) and collisions per "
        "run; completed (share of runs where the swarm reached the goal in the time limit); time to "
        "complete (mean over completed runs); return (the training reward summed over the run); "
        "compute per decision (online: state classification plus the table lookup, measured on "
        "this machine; fixed gains make no decision); offline (s): tuning time of the baseline, "
        "which is also what re-planning its gains for a new situation would cost. The Q-tables "
        "were trained offline once (`bench/bench_rl.py`: about 20 s for 100 sessions) and adapt "
        "per situation online at the cost of one lookup.",
        "",
        "Both scenarios here leave the avoiding to the potential field, so one strong expansion "
        "wins. The task where the gains must do it (generated layouts, a last-resort field, "
        "stragglers, 95% intervals, paired tests) is evaluated by `gcs evaluate --task` in "
        '`docs/results-task.md`. The table trained there, over generated layouts ("trained on '
        'generated layouts", its own classifier thresholds and action set), is flown here too: '
        "both scenarios are new to it.",
        "",
    ]
    for sc in [report.train_scenario, *report.held_out]:
        tag = (
            "training scenario, held-out seeds"
            if sc == report.train_scenario
            else "held-out scenario"
        )
        lines += [
            f"## {sc} ({tag})",
            "",
            "| method | gains | coverage | collision rate | collisions/run | completed | time (s) "
            "| min dist (m) | return | compute/decision (us) | offline (s) |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in report.rows:
            if r.scenario != sc:
                continue
            t = f"{r.mean_time:.1f}" if r.mean_time is not None else "-"
            us = f"{r.us_per_decision:.0f}" if r.adaptive else "none (fixed)"
            offline = "trained once" if r.adaptive else f"{r.tuning_seconds:.1f}"
            lines.append(
                f"| {r.method} | {r.gains} | {r.coverage:.1%} | {r.collision_rate:.0%} | "
                f"{r.collisions_per_run:.1f} | {r.completion_rate:.0%} | {t} | {r.min_distance:.2f} | "
                f"{r.mean_return:.0f} | {us} | {offline} |"
            )
        lines.append("")
    if report.table_a1:
        lines += [
            "## Appendix A: Table A1 against our tables, cell by cell",
            "",
            "Each cell is `Table A1 / ours`, in the column order the table was learned in (the "
            "paper's values are compared position by position); `*` marks the greedy action of "
            "the row, `≠` a cell where one table has a failure (-1, or any negative value) and "
            "the other has not. Rank corr: Spearman correlation of the row's values. The reading "
            "behind each table and the sensitivity to alpha, gamma and the session count: "
            'docs/rl-boids.md, "Appendix A reproduced".',
            "",
        ]
        for name, order, c in report.table_a1:
            lines += [f"### {name} (column order {order}): {c.summary()}", ""]
            lines += comparison_markdown(c)
            lines.append("")
    return "\n".join(lines)
