"""Tabular Q-learning as the paper's Algorithm 1, with the epsilon schedule of eq 24.

Algorithm 1, line by line:

1. ``Q(x, a) = 0``; ``pi(x)`` uniform over the actions (kept here as "no greedy action yet").
2. ``x = x0`` (the environment's reset, once per training session).
3. For each decision: 4. ``a = pi^eps(x)`` then act, observe ``r, x'``;
   6. ``Q(x, a) += alpha * (r + gamma * max_a' Q(x', a') - Q(x, a))``;
   7. ``pi(x) = argmax_a Q(x, a)``; 8. ``x = x'``.

``pi^eps`` picks a uniformly random action with probability ``eps`` and ``pi(x)`` otherwise; while
``pi(x)`` is still uniform it picks at random. Ties in the argmax are broken at random, so an
untried action is not favoured by its column number. As Algorithm 1 is written, every update
bootstraps from ``x'``, including the last one of a session.

Optionally (``failure_ends``), a failure (reward exactly ``failure_reward``, the paper's -1) ends
the session there, as a terminal transition: its update uses ``r`` alone, no bootstrap. That is
one reading under which Table A1's exact -1 cells can arise (docs/rl-boids.md, "Appendix A
reproduced"); the default keeps Algorithm 1 as written.

Eq 24: ``eps = 1 - 0.1 * floor(num / 10)`` with ``num`` the 0-based session index, clipped to
``[0, 1]``: sessions 0-9 explore fully, sessions 90-99 use ``eps = 0.1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class Environment(Protocol):
    """What training needs from a simulator: a session start and one decision step."""

    @property
    def n_states(self) -> int: ...

    @property
    def n_actions(self) -> int: ...

    def reset(self, rng: np.random.Generator) -> int:
        """Start a session; return the initial state ``x0``."""
        ...

    def step(self, action: int) -> tuple[float, int, bool]:
        """Apply ``action`` for one decision period; return ``(r, x', session_over)``."""
        ...


@dataclass(frozen=True)
class QLearningParams:
    """alpha: learning rate in (0, 1]. gamma: discount in [0, 1). sessions: training sessions (>= 1).
    max_decisions: cap on decisions per session (>= 1), a bound on every session's loop.
    failure_ends: a step rewarded exactly ``failure_reward`` ends the session, terminally.
    """

    alpha: float = 0.1
    # The next state follows mostly from the leader's path, not from the action, so a long
    # horizon mostly adds noise; 0.5 still credits an action for the situation it leads into
    # (contracting before a doorway). Preliminary runs on paper-32: 0.9 < 0.5 <~ 0.0 in return.
    gamma: float = 0.5
    sessions: int = 100
    max_decisions: int = 10_000
    failure_ends: bool = False
    failure_reward: float = -1.0

    def __post_init__(self) -> None:
        if not (0 < self.alpha <= 1):
            raise ValueError(f"alpha: must be in (0, 1], got {self.alpha!r}")
        if not (0 <= self.gamma < 1):
            raise ValueError(f"gamma: must be in [0, 1), got {self.gamma!r}")
        if self.sessions < 1:
            raise ValueError(f"sessions: must be >= 1, got {self.sessions!r}")
        if self.max_decisions < 1:
            raise ValueError(f"max_decisions: must be >= 1, got {self.max_decisions!r}")


def epsilon(num: int) -> float:
    """Eq 24 for the 0-based session index ``num``."""
    if num < 0:
        raise ValueError(f"num: session index must be >= 0, got {num!r}")
    return max(0.0, 1.0 - 0.1 * math.floor(num / 10))  # <= 1 for num >= 0 (checked above)


def td_update(
    q: np.ndarray, x: int, a: int, r: float, x_next: int, alpha: float, gamma: float
) -> np.ndarray:
    """A copy of ``q`` with Algorithm 1 line 6 applied to ``(x, a)``."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2:
        raise ValueError(f"q: expected a (states, actions) table, got shape {q.shape}")
    out = q.copy()
    out[x, a] = q[x, a] + alpha * (r + gamma * q[x_next].max() - q[x, a])
    return out


def terminal_update(q: np.ndarray, x: int, a: int, r: float, alpha: float) -> np.ndarray:
    """A copy of ``q`` with a terminal transition's update: ``Q(x, a) += alpha (r - Q(x, a))``."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2:
        raise ValueError(f"q: expected a (states, actions) table, got shape {q.shape}")
    out = q.copy()
    out[x, a] = q[x, a] + alpha * (r - q[x, a])
    return out


def argmax_random(row: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value, ties broken uniformly at random."""
    row = np.asarray(row, dtype=float)
    best = np.flatnonzero(row == row.max())
    return int(best[0] if len(best) == 1 else rng.choice(best))


def epsilon_greedy(greedy: int, n_actions: int, eps: float, rng: np.random.Generator) -> int:
    """``pi^eps``: random with probability ``eps`` or while ``greedy`` is unset (< 0)."""
    if greedy < 0 or rng.random() < eps:
        return int(rng.integers(n_actions))
    return greedy


@dataclass
class TrainingResult:
    """The learned table, the greedy policy and per-session returns (for plots and tests)."""

    q: np.ndarray
    policy: np.ndarray
    returns: list[float] = field(default_factory=list)
    decisions: int = 0
    visits: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))


def train(
    env: Environment,
    params: QLearningParams,
    rng: np.random.Generator,
    on_session: Callable[[int, float], None] | None = None,
) -> TrainingResult:
    """Run ``params.sessions`` sessions of Algorithm 1 on ``env``; deterministic for ``rng``'s seed."""
    q = np.zeros((env.n_states, env.n_actions))
    policy = np.full(env.n_states, -1, dtype=int)
    visits = np.zeros_like(q, dtype=int)
    result = TrainingResult(q=q, policy=policy, visits=visits)
    for num in range(params.sessions):
        eps = epsilon(num)
        x = env.reset(rng)
        total = 0.0
        for _ in range(params.max_decisions):
            a = epsilon_greedy(int(policy[x]), env.n_actions, eps, rng)
            r, x_next, over = env.step(a)
            failed = params.failure_ends and r == params.failure_reward
            if failed:
                q = terminal_update(q, x, a, r, params.alpha)
                over = True
            else:
                q = td_update(q, x, a, r, x_next, params.alpha, params.gamma)
            policy[x] = argmax_random(q[x], rng)
            visits[x, a] += 1
            total += r
            result.decisions += 1
            x = x_next
            if over:
                break
        result.returns.append(total)
        if on_session is not None:
            on_session(num, total)
    result.q = q
    return result
