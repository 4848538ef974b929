"""Q-learning over generated layouts, with episodes flown in parallel processes.

Algorithm 1's update is unchanged (``gcs.rl.qlearning.td_update``); what differs from
``gcs.rl.training`` is where the episodes come from and how they are scheduled:

- **Layouts.** Episode ``i`` flies layout ``layout_seeds[i % len]`` of ``gcs.rl.layouts`` with
  the template's swarm, in the chosen potential-field mode (``gcs.rl.task``).
- **Batches.** Episodes run in rounds of ``batch`` with the table frozen at the round's start;
  their transitions are then applied in episode order. Each episode's generator is seeded by
  ``(seed, i)``, so the table depends on the seed and the batch size, never on how many worker
  processes flew the round or in which order they finished.
- **Exploration that visits every state-action pair.** With probability ``eps`` (eq 24 stretched
  over the episodes: ten steps from 1 to 0.1) an episode explores, and an exploring decision takes
  the action of the current state tried least so far (ties at random) rather than a uniform one:
  every cell of a state that is met gets tried before any is tried twice.
- **The swarm's own configuration** (optional, ``swarm_state``): the rows are S1..S5 times the
  swarm classes of ``gcs.rl.swarm_state`` (20 rows, a fileversion 2 table); ``action_set`` picks
  the ratios of ``gcs.rl.actions`` (``paper`` or the milder ``task`` set).
- **No silent defaults.** A state never met in training gets an explicit ``fallback`` in the file
  (the action that won most often in the states that were met, with a warning from ``gcs
  train``), not the A11 of an all-zero row.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from gcs.rl.actions import ACTION_LABELS, N_ACTIONS, PAPER_ACTIONS, ActionSet
from gcs.rl.env import SwarmEnv
from gcs.rl.kernels import available as kernels_available
from gcs.rl.layouts import LayoutParams, generate
from gcs.rl.qlearning import argmax_random, td_update
from gcs.rl.qtable import Provenance, QTableFile, build_table_file
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.swarm_state import SwarmStateParams, row_labels
from gcs.rl.task import FieldMode

Transition = tuple[int, int, float, int]


@dataclass(frozen=True)
class TaskTrainingParams:
    episodes: int = 1000
    alpha: float = 0.1
    gamma: float = 0.5
    batch: int = 8
    workers: int = 2
    field: FieldMode = "last-resort"
    kernel: str = "numba" if kernels_available() else "numpy"
    layout_scale: float = 1.0
    swarm_state: SwarmStateParams | None = None
    action_set: ActionSet = PAPER_ACTIONS


def stretched_epsilon(i: int, episodes: int) -> float:
    """Eq 24 over ``episodes`` instead of 100: ten equal steps from 1.0 down to 0.1."""
    step = math.floor(10 * i / max(episodes, 1))
    return max(0.1, 1.0 - 0.1 * step)


@dataclass
class EpisodeResult:
    transitions: list[Transition]
    total: float
    failures: int


# Worker-side caches: a process builds each layout's environment once.
_TEMPLATE: ScenarioConfig | None = None


@lru_cache(maxsize=64)
def _env(
    layout_seed: int,
    field_mode: str,
    kernel: str,
    scale: float = 1.0,
    swarm: SwarmStateParams | None = None,
    action_set: ActionSet = PAPER_ACTIONS,
) -> SwarmEnv:
    assert _TEMPLATE is not None
    sc = generate(layout_seed, _TEMPLATE, LayoutParams(scale=scale)).scenario
    return SwarmEnv(sc, field=field_mode, kernel=kernel, swarm_state=swarm, action_set=action_set)  # type: ignore[arg-type]


def _init(template: ScenarioConfig) -> None:
    global _TEMPLATE
    _TEMPLATE = template
    _env.cache_clear()


def fly_episode(
    layout_seed: int,
    field_mode: str,
    q: np.ndarray,
    visits: np.ndarray,
    eps: float,
    seed: tuple[int, int],
    kernel: str = "numpy",
    scale: float = 1.0,
    swarm: SwarmStateParams | None = None,
    action_set: ActionSet = PAPER_ACTIONS,
) -> EpisodeResult:
    """One episode with the frozen ``q``; least-tried exploration from ``visits``."""
    env = _env(layout_seed, field_mode, kernel, scale, swarm, action_set)
    rng = np.random.default_rng(list(seed))
    counts = visits.copy()
    x = env.reset(rng)
    out: list[Transition] = []
    total, failures = 0.0, 0
    limit = int(np.ceil(env.scenario.duration / env.scenario.decision_period)) + 1
    for _ in range(limit):
        if rng.random() < eps:
            row = counts[x]
            a = int(rng.choice(np.flatnonzero(row == row.min())))
        else:
            a = argmax_random(q[x], rng)
        r, x_next, over = env.step(a)
        counts[x, a] += 1
        out.append((x, a, r, x_next))
        total += r
        failures += r < 0
        x = x_next
        if over:
            break
    return EpisodeResult(out, total, failures)


def _fly_job(
    args: tuple[
        int,
        str,
        np.ndarray,
        np.ndarray,
        float,
        tuple[int, int],
        str,
        float,
        SwarmStateParams | None,
        ActionSet,
    ],
) -> EpisodeResult:
    return fly_episode(*args)


@dataclass
class TaskTrainingResult:
    q: np.ndarray
    visits: np.ndarray
    returns: list[float] = field(default_factory=list)
    failures: list[int] = field(default_factory=list)


def train_on_layouts(
    template: ScenarioConfig,
    layout_seeds: Sequence[int],
    params: TaskTrainingParams,
    seed: int,
    on_batch: Callable[[int, float], None] | None = None,
) -> TaskTrainingResult:
    """Batched Algorithm 1 over generated layouts; deterministic for ``seed`` and ``batch``."""
    if not layout_seeds:
        raise ValueError("layout_seeds: at least one layout is needed")
    rows = len(row_labels(params.swarm_state is not None))
    q = np.zeros((rows, N_ACTIONS))
    visits = np.zeros((rows, N_ACTIONS), dtype=int)
    result = TaskTrainingResult(q, visits)
    workers = max(1, min(params.workers, os.cpu_count() or 1))
    pool = (
        ProcessPoolExecutor(workers, initializer=_init, initargs=(template,))
        if workers > 1
        else None
    )
    if pool is None:
        _init(template)
    try:
        for start in range(0, params.episodes, params.batch):
            idx = range(start, min(start + params.batch, params.episodes))
            jobs = [
                (
                    int(layout_seeds[i % len(layout_seeds)]),
                    params.field,
                    q,
                    visits,
                    stretched_epsilon(i, params.episodes),
                    (seed, i),
                    params.kernel,
                    params.layout_scale,
                    params.swarm_state,
                    params.action_set,
                )
                for i in idx
            ]
            episodes = list(pool.map(_fly_job, jobs)) if pool else [_fly_job(j) for j in jobs]
            for ep in episodes:  # in episode order, whatever order the workers finished in
                for x, a, r, x_next in ep.transitions:
                    q = td_update(q, x, a, r, x_next, params.alpha, params.gamma)
                    visits[x, a] += 1
                result.returns.append(ep.total)
                result.failures.append(ep.failures)
            if on_batch is not None:
                on_batch(idx[-1] + 1, float(np.mean([e.total for e in episodes])))
    finally:
        if pool is not None:
            pool.shutdown()
    result.q, result.visits = q, visits
    return result


def fallback_actions(q: np.ndarray, visits: np.ndarray) -> dict[str, str]:
    """For each row never met: the action that is greedy in the most rows that were met.

    With the swarm extension (20 rows) a row never met takes the greedy action of its plain
    S1..S5 row when that row was met: the same situation ahead, without the swarm's detail.
    """
    rows = len(q)
    labels = row_labels(rows > len(row_labels(False)))
    met = visits.sum(axis=1) > 0
    if met.all():
        return {}
    greedy = [int(np.argmax(q[s])) for s in range(rows) if met[s]]
    # With nothing met at all, A11 (equal gains), the neutral action, said out loud.
    choice = max(set(greedy), key=greedy.count) if greedy else N_ACTIONS - 1
    n_plain = len(row_labels(False))
    out = {}
    for s in range(rows):
        if met[s]:
            continue
        plain = s % n_plain
        a = int(np.argmax(q[plain])) if s >= n_plain and met[plain] else choice
        out[labels[s]] = ACTION_LABELS[a]
    return out


def table_file(
    template: ScenarioConfig,
    result: TaskTrainingResult,
    params: TaskTrainingParams,
    seed: int,
    layouts: Sequence[int],
    name: str,
    date: str | None = None,
) -> QTableFile:
    provenance = Provenance(
        source=(
            "trained by gcs train --layouts (tabular Q-learning over generated layouts "
            f"{layouts[0]}..{layouts[-1]} at scale {params.layout_scale:g}, field {params.field}, "
            "least-tried exploration, "
            f"batch {params.batch}"
            + ("; swarm-state rows" if params.swarm_state is not None else "")
            + "; gcs.rl.task_training)"
        ),
        scenario=template.name,
        seed=seed,
        sessions=params.episodes,
        alpha=params.alpha,
        gamma=params.gamma,
        action_set=params.action_set if params.action_set != PAPER_ACTIONS else None,
        date=date or _dt.date.today().isoformat(),
    )
    return build_table_file(
        name,
        result.q,
        template.base_gain,
        template.state_params(),
        provenance,
        fallback=fallback_actions(result.q, result.visits) or None,
        swarm_state=params.swarm_state,
        action_set=params.action_set,
    )
