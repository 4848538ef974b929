"""Gain policies and the one function that flies a scenario with a policy.

A policy maps the classified state to ``(action, k_coh, k_rep)``; ``action`` is -1 for policies
that do not choose among A1..A11 (fixed gains tuned offline). The state a policy is given is the
environment's table row (``SwarmEnv.row``): the S1..S5 index, unless a table carries the swarm-state
extension (``gcs.rl.swarm_state``), which ``run_episode`` then switches on for its run. ``run_episode`` is what
``gcs simulate`` and ``gcs evaluate`` call; it also times each decision (classification plus the
policy's choice), the online compute cost the paper compares against meta-heuristics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gcs.rl.actions import N_ACTIONS
from gcs.rl.actions import gains as action_gains
from gcs.rl.dqn import DQNPolicy, ObservingEnv
from gcs.rl.env import SwarmEnv
from gcs.rl.metrics import RunMetrics
from gcs.rl.qtable import QTable
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.swarm_state import SwarmStateParams, geometric_state


class Policy(Protocol):
    @property
    def name(self) -> str: ...

    def choose(self, state: int) -> tuple[int, float, float]:
        """``(action or -1, k_coh, k_rep)`` for ``state``."""
        ...


@dataclass(frozen=True)
class TablePolicy:
    """Greedy in a Q-table (the RL-Boids controller, as flown)."""

    table: QTable
    base_gain: float
    name: str = "rl-boids"

    @property
    def swarm_state(self) -> SwarmStateParams | None:
        return self.table.swarm_params

    def choose(self, state: int) -> tuple[int, float, float]:
        a = self.table.greedy_action(state)
        return (a, *self.table.action_gains(state, a, self.base_gain))


@dataclass(frozen=True)
class ArrayPolicy:
    """Greedy in a bare ``(5, 11)`` value array over this project's action set."""

    q: np.ndarray
    base_gain: float
    name: str = "q-array"

    def choose(self, state: int) -> tuple[int, float, float]:
        a = int(np.argmax(self.q[state]))
        return (a, *action_gains(geometric_state(state), a, self.base_gain))


@dataclass(frozen=True)
class FixedGains:
    """The same gains in every state (a fixed ratio, or gains tuned offline)."""

    k_coh: float
    k_rep: float
    name: str = "fixed"

    def choose(self, state: int) -> tuple[int, float, float]:
        return -1, self.k_coh, self.k_rep


class RandomPolicy:
    """A uniformly random action of the current state at every decision."""

    def __init__(self, rng: np.random.Generator, base_gain: float, name: str = "random") -> None:
        self.rng = rng
        self.base_gain = base_gain
        self.name = name

    def choose(self, state: int) -> tuple[int, float, float]:
        a = int(self.rng.integers(N_ACTIONS))
        return (a, *action_gains(geometric_state(state), a, self.base_gain))


@dataclass
class Episode:
    metrics: RunMetrics
    env: SwarmEnv
    decision_seconds: list[float]

    @property
    def mean_decision_seconds(self) -> float:
        return float(np.mean(self.decision_seconds)) if self.decision_seconds else 0.0


def run_episode(
    scenario: ScenarioConfig,
    policy: Policy | DQNPolicy,
    rng: np.random.Generator,
    record: bool = False,
    coverage: bool = True,
    env: SwarmEnv | None = None,
) -> Episode:
    """Fly ``scenario`` once with ``policy``; spawn jitter comes from ``rng``."""
    env = env if env is not None else SwarmEnv(scenario, record=record, coverage=coverage)
    # The state space is the policy's: a table with the swarm extension reads 20 rows, and a
    # table (or network) classifies with the thresholds it was trained with, as it does in
    # flight (gcs.mission.controller), not with the scenario's. The environment may be shared
    # between policies, so both are set for every run.
    env.swarm_state = policy.swarm_state if isinstance(policy, TablePolicy) else None
    if isinstance(policy, TablePolicy):
        env.state_params = policy.table.state_params
    elif isinstance(policy, DQNPolicy):
        env.state_params = policy.state_params
    else:
        env.state_params = env.scenario.state_params()
    env.reset(rng)
    times: list[float] = []
    max_decisions = int(np.ceil(scenario.duration / scenario.decision_period)) + 1
    for _ in range(max_decisions):
        t0 = time.perf_counter()
        env.classify()
        if isinstance(policy, DQNPolicy):
            action, kc, kr = policy.choose_observed(env.state, ObservingEnv(env).observe())
        else:
            action, kc, kr = policy.choose(env.row)
        times.append(time.perf_counter() - t0)
        _, _, over = env.step_gains(kc, kr, action)
        if over:
            break
    return Episode(env.metrics(), env, times)
