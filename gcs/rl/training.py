"""Train a Q-table on a scenario: Algorithm 1 over ``SwarmEnv`` sessions, then the table file.

Each session flies the whole scenario once from a freshly jittered spawn (the jitter and the
exploration share one ``np.random.Generator`` seeded by ``seed``, so a seed fixes the table).
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gcs.rl.actions import ORDER_3A, ColumnOrder
from gcs.rl.dqn import DQNFile, DQNParams
from gcs.rl.dqn_torch import DQNResult, train_dqn
from gcs.rl.env import SwarmEnv
from gcs.rl.qlearning import QLearningParams, TrainingResult, train
from gcs.rl.qtable import Provenance, QTableFile, build_table_file
from gcs.rl.scenario import ScenarioConfig


@dataclass
class Trained:
    table: QTableFile
    result: TrainingResult


def train_scenario(
    scenario: ScenarioConfig,
    params: QLearningParams,
    seed: int,
    on_session: Callable[[int, float], None] | None = None,
    name: str | None = None,
    date: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> Trained:
    """Train on ``scenario``; the returned table records the scenario, seed and hyperparameters."""
    env = SwarmEnv(scenario, order=order)
    rng = np.random.default_rng(seed)
    result = train(env, params, rng, on_session)
    provenance = Provenance(
        source="trained by gcs train (tabular Q-learning, Algorithm 1, eq 24)",
        scenario=scenario.name,
        seed=seed,
        sessions=params.sessions,
        alpha=params.alpha,
        gamma=params.gamma,
        column_order=None if order == ORDER_3A else order,
        failure_ends=params.failure_ends or None,
        date=date or _dt.date.today().isoformat(),
    )
    table = build_table_file(
        name or f"trained-{scenario.name}",
        result.q,
        scenario.base_gain,
        scenario.state_params(),
        provenance,
        order=order,
    )
    return Trained(table, result)


def _torch_version() -> str:
    import torch  # train_dqn imported it already

    return f"torch {torch.__version__}"


@dataclass
class TrainedDQN:
    file: DQNFile
    result: DQNResult


def train_dqn_scenario(
    scenario: ScenarioConfig,
    params: DQNParams,
    seed: int,
    on_session: Callable[[int, float], None] | None = None,
    name: str | None = None,
    date: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> TrainedDQN:
    """Deep Q-learning on ``scenario``, same sessions, spawns and actions as the table."""
    env = SwarmEnv(scenario, order=order)
    rng = np.random.default_rng(seed)
    result = train_dqn(env, params, rng, on_session)
    f = DQNFile(
        name=name or f"dqn-{scenario.name}",
        base_gain=scenario.base_gain,
        column_order=order,
        state_params=scenario.state_params().as_dict(),
        net=result.net.to_dict(),
        provenance={
            "source": "trained by gcs train --method dqn (Deep Q-learning, gcs.rl.dqn_torch)",
            "library": _torch_version(),
            "scenario": scenario.name,
            "seed": seed,
            "sessions": params.sessions,
            "gamma": params.gamma,
            "hidden": list(params.hidden),
            "failure_ends": params.failure_ends,
            "date": date or _dt.date.today().isoformat(),
        },
    )
    return TrainedDQN(f, result)
