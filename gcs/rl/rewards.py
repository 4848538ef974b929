"""The paper's two reward components (Section 4), as pure functions of the swarm's positions.

- Obstacle avoidance (states with obstacles: S2, S3, S5): the sum of inter-agent distances once the
  swarm has passed the decision period without touching anything; -1 if it failed (any agent hit an
  obstacle, a wall or another agent).
- Diffusion (open states: S1, S4): the same sum when every agent keeps ``safe_wall_distance`` from
  the walls and the swarm meets the expansion criterion; -1 otherwise.

"Sum of inter-agent distances" is read as ``spread``: the sum over agents of the distance to the
nearest other agent. Unlike the sum over all pairs it does not grow with a swarm that merely strings
out, and it is zero for a collapsed swarm. The expansion criterion: the mean nearest-neighbour
distance is at least ``expansion_ratio * d0`` (the swarm actually holds its Boids spacing).

Two further failure conditions, off by default (0), read from the paper's wording for the
Table A1 reproduction (docs/rl-boids.md, "Appendix A reproduced"):

- ``lag_failure`` (obstacle states): "if agents fail to surmount obstacles": the swarm's centroid
  ends the period more than this many metres from the virtual leader (it is held back).
- ``split_failure`` (every state): an agent ends the period with no other agent within this many
  metres (the swarm broke apart, e.g. around a column).

The value of a failure is the paper's -1 unless ``failure_reward`` says otherwise. Against a
spread reward of about 38 for an expanded 32-agent swarm, -1 makes a collision nearly free: a
table that touches in half its decisions still averages about +19 there. The task scenarios may
set it lower (a choice of ours, docs/rl-boids.md).

One more, off by default (0), for the task where the gains must do the avoiding (issue 21,
docs/rl-boids.md, "A task where the trade-off is real"):

- ``safe_obstacle_distance`` (obstacle states): the obstacle reward "encourag[es] agents to
  maintain a safe distance from obstacles", so an agent whose body came closer than this to an
  obstacle surface at any control step of the period fails it (``min_obstacle_clearance``, the
  smallest body-to-surface gap over the period). With it, a stiff, expanded swarm pressed
  against the columns of a doorway fails where a contracted one slips through; contraction in
  open space already fails the expansion criterion, and expansion near a wall the wall distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FAILURE = -1.0
OBSTACLE_STATES = frozenset({1, 2, 4})
DIFFUSION_STATES = frozenset({0, 3})


@dataclass(frozen=True)
class RewardParams:
    """Thresholds of the rewards.

    safe_wall_distance: every agent must stay at least this far from the walls, m (>= 0).
    expansion_ratio: mean nearest-neighbour distance over ``d0`` the swarm must reach (> 0).

    lag_failure: centroid-to-leader distance above which an obstacle state fails, m (0 = off).
    split_failure: nearest-neighbour distance above which any state fails, m (0 = off).
    safe_obstacle_distance: body-to-obstacle gap below which an obstacle state fails, m (0 = off).
    failure_reward: the reward of a failed decision period (< 0; the paper's -1).
    """

    safe_wall_distance: float = 1.0
    expansion_ratio: float = 0.8
    lag_failure: float = 0.0
    split_failure: float = 0.0
    safe_obstacle_distance: float = 0.0
    failure_reward: float = FAILURE

    def __post_init__(self) -> None:
        if not (np.isfinite(self.failure_reward) and self.failure_reward < 0):
            raise ValueError(f"failure_reward: must be a number < 0, got {self.failure_reward!r}")
        for key in ("lag_failure", "split_failure", "safe_obstacle_distance"):
            v = getattr(self, key)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{key}: must be >= 0 (0 = off), got {v!r}")
        if not (np.isfinite(self.safe_wall_distance) and self.safe_wall_distance >= 0):
            raise ValueError(f"safe_wall_distance: must be >= 0, got {self.safe_wall_distance!r}")
        if not (np.isfinite(self.expansion_ratio) and self.expansion_ratio > 0):
            raise ValueError(f"expansion_ratio: must be > 0, got {self.expansion_ratio!r}")


def _positions(positions: np.ndarray) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) == 0:
        raise ValueError(f"positions: expected shape (N, 2) or (N, 3) with N >= 1, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions: contains NaN or inf")
    return p


def nearest_neighbour_distances(positions: np.ndarray) -> np.ndarray:
    """``(N,)`` distance from each agent to its nearest other agent (``inf`` for a lone agent)."""
    p = _positions(positions)
    diff = p[:, None, :] - p[None, :, :]
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    np.fill_diagonal(d, np.inf)
    return np.asarray(d.min(axis=1))


def spread(positions: np.ndarray) -> float:
    """Sum over agents of the nearest-neighbour distance, m (0 for a single agent)."""
    nn = nearest_neighbour_distances(positions)
    return float(nn[np.isfinite(nn)].sum())


def expansion_met(positions: np.ndarray, d0: float, params: RewardParams) -> bool:
    """Mean nearest-neighbour distance reaches ``expansion_ratio * d0``."""
    if not d0 > 0:
        raise ValueError(f"d0: must be > 0, got {d0!r}")
    nn = nearest_neighbour_distances(positions)
    nn = nn[np.isfinite(nn)]
    return bool(len(nn) == 0 or nn.mean() >= params.expansion_ratio * d0)


def obstacle_avoidance_reward(positions: np.ndarray, failed: bool) -> float:
    """``spread`` if the swarm got past the obstacles untouched, else -1."""
    return FAILURE if failed else spread(positions)


def diffusion_reward(
    positions: np.ndarray,
    wall_clearance: np.ndarray,
    d0: float,
    params: RewardParams,
    failed: bool,
) -> float:
    """``spread`` if walls are kept at a safe distance and the swarm is expanded, else -1."""
    p = _positions(positions)
    w = np.asarray(wall_clearance, dtype=float)
    if w.shape != (len(p),):
        raise ValueError(f"wall_clearance: expected shape ({len(p)},), got {w.shape}")
    if failed or np.any(w < params.safe_wall_distance) or not expansion_met(p, d0, params):
        return FAILURE
    return spread(p)


def reward(
    state: int,
    positions: np.ndarray,
    wall_clearance: np.ndarray,
    d0: float,
    params: RewardParams,
    failed: bool,
    lag: float = 0.0,
    min_obstacle_clearance: float = float("inf"),
) -> float:
    """The component that applies to ``state`` (the state in which the action was chosen).

    ``lag``: the swarm centroid's distance from the virtual leader at the end of the period, m.
    ``min_obstacle_clearance``: the smallest gap between an agent's body and an obstacle surface
    over the period, m (negative on contact). A failure returns ``params.failure_reward``.
    """
    r = _reward(state, positions, wall_clearance, d0, params, failed, lag, min_obstacle_clearance)
    return params.failure_reward if r == FAILURE else r


def _reward(
    state: int,
    positions: np.ndarray,
    wall_clearance: np.ndarray,
    d0: float,
    params: RewardParams,
    failed: bool,
    lag: float,
    min_obstacle_clearance: float,
) -> float:
    if params.split_failure > 0:
        nn = nearest_neighbour_distances(positions)
        failed = failed or bool(np.any(nn[np.isfinite(nn)] > params.split_failure))
    if state in OBSTACLE_STATES and params.lag_failure > 0:
        failed = failed or lag > params.lag_failure
    if state in OBSTACLE_STATES and params.safe_obstacle_distance > 0:
        failed = failed or min_obstacle_clearance < params.safe_obstacle_distance
    if state in OBSTACLE_STATES:
        return obstacle_avoidance_reward(positions, failed)
    if state in DIFFUSION_STATES:
        return diffusion_reward(positions, wall_clearance, d0, params, failed)
    raise ValueError(f"state: expected an index 0..4, got {state!r}")
