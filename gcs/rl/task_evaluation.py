"""``gcs evaluate --task``: the trained table against every fixed-gain baseline, honestly measured.

On held-out generated layouts (``gcs.rl.layouts`` seeds training never drew) and the shipped
held-out files, in both potential-field modes (``gcs.rl.task``), with at least 20 spawn seeds per
layout. Per method, layout and mode:

- coverage: mean with a 95% t-interval over the seeds;
- collisions: runs with any collision, and collisions per run;
- completion: runs that arrived *with every agent accounted for* (``RunMetrics.completed``), and
  the stragglers of every run (agents left farther than ``straggler_distance`` from the goal);
- a paired comparison with the best fixed gain on coverage over the same seeds (the same spawn
  jitter for both): the mean difference and the two-sided Wilcoxon signed-rank p-value (scipy).

Per state, pooled over every run of a mode: the action the table flies there, its mean reward per
decision, and the best fixed gain's mean reward per decision in the same state: what a fixed gain
lost (or won) there.

Baselines are tuned on training layouts (seeds the table was trained on) in the same field mode,
with the same fitness as ``gcs.rl.baselines`` (mean return) and its budgets: the best single ratio
of the action table (33), GA (50), ant colony (50), PSO (56). Episodes run in parallel processes
with the compiled kernels where numba is installed; each episode's seed fixes it.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import stats

from gcs.rl.actions import N_ACTIONS
from gcs.rl.baselines import (
    ant_colony,
    candidate_ratios,
    gain_bounds,
    genetic_algorithm,
    particle_swarm,
)
from gcs.rl.env import SwarmEnv
from gcs.rl.kernels import available as kernels_available
from gcs.rl.layouts import LayoutParams, generate
from gcs.rl.metrics import RunMetrics
from gcs.rl.policies import FixedGains, Policy, TablePolicy, run_episode
from gcs.rl.qtable import QTable
from gcs.rl.scenario import ScenarioConfig, load_scenario
from gcs.rl.states import N_STATES, STATE_LABELS, STATE_NAMES
from gcs.rl.task import FIELD_MODES, FieldMode

# A layout is a generated seed or a scenario file.
LayoutRef = tuple[str, int | str]

_TEMPLATE: ScenarioConfig | None = None
_KERNEL = "numpy"
_SCALE = 1.0


def _init(template: ScenarioConfig, kernel: str, scale: float = 1.0) -> None:
    global _TEMPLATE, _KERNEL, _SCALE
    _TEMPLATE, _KERNEL, _SCALE = template, kernel, scale
    _scenario.cache_clear()
    _env.cache_clear()


@lru_cache(maxsize=32)
def _scenario(ref: LayoutRef) -> ScenarioConfig:
    kind, what = ref
    if kind == "generated":
        assert _TEMPLATE is not None
        return generate(int(what), _TEMPLATE, LayoutParams(scale=_SCALE)).scenario
    return load_scenario(str(what))


@lru_cache(maxsize=32)
def _env(ref: LayoutRef, mode: str, coverage: bool) -> SwarmEnv:
    return SwarmEnv(_scenario(ref), coverage=coverage, field=mode, kernel=_KERNEL)  # type: ignore[arg-type]


def layout_name(ref: LayoutRef) -> str:
    return f"generated-{ref[1]}" if ref[0] == "generated" else _scenario(ref).name


@dataclass
class Flown:
    metrics: RunMetrics
    state_reward: np.ndarray  # (5,) summed reward per state
    state_decisions: np.ndarray  # (5,) decisions per state


def _fly(job: tuple[LayoutRef, str, Policy, int, bool]) -> Flown:
    ref, mode, policy, seed, coverage = job
    env = _env(ref, mode, coverage)
    ep = run_episode(env.scenario, policy, np.random.default_rng(seed), env=env)
    r, n = np.zeros(N_STATES), np.zeros(N_STATES, dtype=int)
    for d in env.timeline:
        r[d.state] += d.reward
        n[d.state] += 1
    return Flown(ep.metrics, r, n)


class Runner:
    """Flies jobs in worker processes (or in this one with ``workers == 1``)."""

    def __init__(
        self, template: ScenarioConfig, workers: int, kernel: str, scale: float = 1.0
    ) -> None:
        self.workers = max(1, min(workers, os.cpu_count() or 1))
        _init(template, kernel, scale)
        self.pool = (
            ProcessPoolExecutor(self.workers, initializer=_init, initargs=(template, kernel, scale))
            if self.workers > 1
            else None
        )

    def fly(self, jobs: Sequence[tuple[LayoutRef, str, Policy, int, bool]]) -> list[Flown]:
        if self.pool is None:
            return [_fly(j) for j in jobs]
        return list(self.pool.map(_fly, jobs, chunksize=max(1, len(jobs) // (4 * self.workers))))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


@dataclass
class Cell:
    """One method on one layout in one field mode, over the seeds."""

    method: str
    layout: str
    mode: str
    runs: list[Flown] = field(default_factory=list)

    def values(self, f: Callable[[RunMetrics], float]) -> np.ndarray:
        return np.array([f(r.metrics) for r in self.runs], dtype=float)

    @property
    def coverage(self) -> np.ndarray:
        return self.values(lambda m: m.coverage)


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Mean and the half-width of its two-sided t-interval (0 for fewer than two values)."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float(x.mean()) if len(x) else float("nan"), 0.0
    half = stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
    return float(x.mean()), float(half)


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean of ``a - b`` and the two-sided Wilcoxon signed-rank p-value (1.0 if all equal)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if np.allclose(d, 0.0):
        return 0.0, 1.0
    return float(d.mean()), float(stats.wilcoxon(a, b).pvalue)


@dataclass
class TaskReport:
    cells: list[Cell]
    gains: dict[tuple[str, str], str]  # (mode, method) -> gains
    table: QTable
    layouts: list[str]
    seeds: list[int]
    tuning_layouts: list[int]
    seconds: float
    per_state: dict[str, list[tuple[int, float, int, float, int]]] = field(default_factory=dict)


def tune(
    runner: Runner,
    refs: Sequence[LayoutRef],
    mode: str,
    seeds: Sequence[int],
    base_gain: float,
    rng: np.random.Generator,
    table: QTable | None = None,
) -> dict[str, FixedGains]:
    """The four fixed-gain baselines, tuned on ``refs`` in field ``mode`` (mean return).

    The best fixed ratio is searched over the paper set's ratios and every ratio ``table``
    can fly (a table with the milder task set must not win merely by having ratios the fixed
    baseline was never offered).
    """

    def fitness_many(points: list[tuple[float, float]]) -> list[float]:
        jobs = [
            (ref, mode, FixedGains(kc, kr), s, False)
            for kc, kr in points
            for ref in refs
            for s in seeds
        ]
        out = runner.fly(jobs)
        k = len(refs) * len(seeds)
        return [
            float(np.mean([f.metrics.total_reward for f in out[i * k : (i + 1) * k]]))
            for i in range(len(points))
        ]

    cands = candidate_ratios(base_gain)
    if table is not None:
        known = {rule for rule, _, _ in cands}
        for st in range(N_STATES):
            for a in range(N_ACTIONS):
                rule = table.rule(st, a)
                if rule not in known:
                    known.add(rule)
                    cands.append((rule, *table.action_gains(st, a, base_gain)))
    scores = fitness_many([(kc, kr) for _, kc, kr in cands])
    i = int(np.argmax(scores))
    rule, kc, kr = cands[i]
    found = {"best fixed ratio": FixedGains(kc, kr, name=f"best fixed ratio ({rule})")}

    def fit(x: np.ndarray) -> float:
        return fitness_many([(10.0 ** x[0], 10.0 ** x[1])])[0]

    bounds = gain_bounds(base_gain)
    for name, opt in (("GA", genetic_algorithm), ("ACO", ant_colony), ("PSO", particle_swarm)):
        t = opt(fit, bounds, rng)
        found[name] = FixedGains(
            float(10.0 ** t.x[0]), float(10.0 ** t.x[1]), name=f"{name}-tuned gains"
        )
    return found


def evaluate_task(
    template: ScenarioConfig,
    table: QTable,
    held_out_layouts: Sequence[int],
    files: Sequence[str],
    seeds: Sequence[int],
    tuning_layouts: Sequence[int],
    tuning_seeds: Sequence[int] = (0,),
    modes: Sequence[FieldMode] = FIELD_MODES,
    workers: int = 2,
    seed: int = 0,
    on_step: Callable[[str], None] | None = None,
    scale: float = 1.0,
) -> TaskReport:
    t0 = time.perf_counter()
    note = on_step or (lambda _m: None)
    kernel = "numba" if kernels_available() else "numpy"
    runner = Runner(template, workers, kernel, scale)
    refs: list[LayoutRef] = [("generated", s) for s in held_out_layouts] + [
        ("file", f) for f in files
    ]
    tune_refs: list[LayoutRef] = [("generated", s) for s in tuning_layouts]
    cells: list[Cell] = []
    gains: dict[tuple[str, str], str] = {}
    per_state: dict[str, list[tuple[int, float, int, float, int]]] = {}
    try:
        for mode in modes:
            note(f"tuning the baselines, field {mode}")
            rng = np.random.default_rng([seed, FIELD_MODES.index(mode)])
            baselines = tune(runner, tune_refs, mode, tuning_seeds, template.base_gain, rng, table)
            methods: list[tuple[str, Policy]] = [
                ("RL-Boids, trained table", TablePolicy(table, template.base_gain, name="table")),
                *[(p.name, p) for p in baselines.values()],
            ]
            for name, p in methods:
                if isinstance(p, FixedGains):
                    gains[(mode, name)] = f"k_coh {p.k_coh:.3f}, k_rep {p.k_rep:.3f}"
                else:
                    gains[(mode, name)] = "per state"
            note(f"flying, field {mode}")
            jobs = [(ref, mode, p, s, True) for _, p in methods for ref in refs for s in seeds]
            flown = runner.fly(jobs)
            k = 0
            for name, _ in methods:
                for ref in refs:
                    c = Cell(name, layout_name(ref), mode, flown[k : k + len(seeds)])
                    k += len(seeds)
                    cells.append(c)
            per_state[mode] = _per_state(cells, mode, table, methods[1][0])
    finally:
        runner.close()
    return TaskReport(
        cells, gains, table, [layout_name(r) for r in refs], list(seeds), list(tuning_layouts),
        time.perf_counter() - t0, per_state,
    )  # fmt: skip


def _per_state(
    cells: list[Cell], mode: str, table: QTable, fixed_name: str
) -> list[tuple[int, float, int, float, int]]:
    """Per state: (table's action, its mean reward/decision, n, fixed's mean reward/decision, n)."""

    def pool(method: str) -> tuple[np.ndarray, np.ndarray]:
        r, n = np.zeros(N_STATES), np.zeros(N_STATES)
        for c in cells:
            if c.mode == mode and c.method == method:
                for f in c.runs:
                    r += f.state_reward
                    n += f.state_decisions
        return r, n

    rt, nt = pool("RL-Boids, trained table")
    rf, nf = pool(fixed_name)
    out = []
    for s in range(N_STATES):
        out.append(
            (
                table.greedy_action(s),
                float(rt[s] / nt[s]) if nt[s] else float("nan"),
                int(nt[s]),
                float(rf[s] / nf[s]) if nf[s] else float("nan"),
                int(nf[s]),
            )
        )
    return out


def _pct(x: tuple[float, float]) -> str:
    return f"{x[0]:.1%} ± {x[1]:.1%}"


def task_markdown(report: TaskReport, command: str, context: str = "") -> str:
    lines = [
        "# RL-Boids on the task where the gains matter (issue 21)",
        "",
        "Made by:",
        "",
        "```",
        command,
        "```",
        "",
        context,
        f"Table: `{report.table.name}` ({report.table.file.provenance.source}). Held-out layouts: "
        + ", ".join(f"`{x}`" for x in report.layouts)
        + f"; {len(report.seeds)} spawn seeds each ({report.seeds[0]}..{report.seeds[-1]}). "
        f"Baselines tuned on training layouts {report.tuning_layouts[0]}..{report.tuning_layouts[-1]} "
        f"in the same field mode. Total wall time {report.seconds:.0f} s.",
        "",
        "Columns: coverage, mean ± half-width of the 95% t-interval over the seeds; collided: "
        "runs with any collision (obstacle, wall or agent), and collisions per run; completed: "
        "runs that arrived with every agent within the straggler distance of the goal; "
        "stragglers: mean per run (max); vs best fixed: the paired coverage difference over the "
        "same seeds, with the Wilcoxon signed-rank p-value.",
        "",
    ]
    modes = sorted({c.mode for c in report.cells}, key=FIELD_MODES.index)
    for mode in modes:
        lines += [f"## Field: {mode}", ""]
        fixed = next(
            c.method for c in report.cells if c.mode == mode and c.method.startswith("best fixed")
        )
        for layout in report.layouts:
            lines += [
                f"### {layout}",
                "",
                "| method | gains | coverage | collided | collisions/run | completed | stragglers | vs best fixed |",
                "|---|---|---|---|---|---|---|---|",
            ]
            here = [c for c in report.cells if c.mode == mode and c.layout == layout]
            ref = next(c for c in here if c.method == fixed)
            for c in here:
                col = c.values(lambda m: float(m.collisions))
                strag = c.values(lambda m: float(max(m.stragglers, 0)))
                done = c.values(lambda m: float(m.completed))
                if c.method == fixed:
                    vs = "-"
                else:
                    d, p = paired(c.coverage, ref.coverage)
                    vs = f"{d:+.1%} (p {p:.2g})"
                lines.append(
                    f"| {c.method} | {report.gains[(mode, c.method)]} | {_pct(mean_ci(c.coverage))} "
                    f"| {int((col > 0).sum())}/{len(col)} | {col.mean():.1f} | "
                    f"{int(done.sum())}/{len(done)} | {strag.mean():.2f} ({int(strag.max())}) | {vs} |"
                )
            lines.append("")
        lines += [
            f"### Per state, field {mode}: the table's action and what {fixed} lost there",
            "",
            "Mean reward per decision in the state, pooled over every layout and seed above "
            "(the template's training reward: -1 on failure, else the spread).",
            "",
            "| state | table's action | rule | table reward/decision (n) | fixed reward/decision (n) | fixed lost |",
            "|---|---|---|---|---|---|",
        ]
        for s, (a, rt, nt, rf, nf) in enumerate(report.per_state.get(mode, [])):
            lost = rt - rf if nt and nf else float("nan")
            lines.append(
                f"| {STATE_LABELS[s]} {STATE_NAMES[s]} | A{a + 1} | {report.table.rule(s, a)} | "
                f"{rt:.1f} ({nt}) | {rf:.1f} ({nf}) | {lost:+.1f} |"
            )
        lines.append("")
        if report.table.swarm_params is not None:
            lines += [
                "The table has the swarm-state rows (gcs.rl.swarm_state): the action above is "
                "the plain row's; the rows of the swarm classes fly "
                + ", ".join(
                    f"{report.table.row_label(r)} A{report.table.greedy_action(r) + 1}"
                    for r in range(N_STATES, report.table.n_rows)
                )
                + ".",
                "",
            ]
    return "\n".join(lines)


__all__ = ["N_ACTIONS", "TaskReport", "evaluate_task", "mean_ci", "paired", "task_markdown"]
