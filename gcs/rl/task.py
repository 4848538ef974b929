"""The task under which adaptive gains matter: the potential-field modes and the straggler rule.

Issue 21 found that in the shipped scenarios one strong expansion is best everywhere, because the
Khatib field (``gcs.swarm.obstacles``) does the avoiding whatever the gains. Two settings make the
gains do it instead; both are opt-in, and the default (``full``) flies every scenario exactly as
before:

- ``full``: the scenario's own ``swarm.obstacles`` field (as flown in missions).
- ``last-resort``: the same field, but reaching only as far as an agent flying at the leader's
  pull speed needs to stop before its body touches: ``influence = wall_influence = radius +
  leader_max_speed**2 / (2 max_accel)`` (never more than the scenario's own). Inside that reach
  it is as strong as before: a safety layer, not a steering one.

Stragglers: an agent is a straggler when the run ends with it farther from the goal (the last
waypoint, horizontally) than ``straggler_distance``: ``d0 (1 + sqrt(N))``, about twice the radius
of a hexagonal formation of ``N`` agents at spacing ``d0`` plus one spacing. The arrival rule of
the leader looks at the centroid only, so this is what catches one agent stuck behind a column.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from gcs.swarm.params import ControllerParams

FieldMode = Literal["full", "last-resort"]
FIELD_MODES: tuple[FieldMode, ...] = ("full", "last-resort")


def last_resort_reach(params: ControllerParams, radius: float) -> float:
    """Distance from a surface within which the last-resort field acts, m."""
    stop = params.leader_max_speed**2 / (2.0 * params.limits.max_accel)
    return float(radius + stop)


def field_params(params: ControllerParams, mode: FieldMode, radius: float) -> ControllerParams:
    """``params`` with the obstacle field of ``mode`` (``full`` returns ``params`` itself)."""
    if mode == "full":
        return params
    if mode != "last-resort":
        raise ValueError(f"field mode: expected one of {', '.join(FIELD_MODES)}, got {mode!r}")
    o = params.obstacles
    reach = last_resort_reach(params, radius)
    # The reach must stay above the clamp distance for ObstacleParams to be valid.
    floor = o.min_distance * 1.5
    obstacles = dataclasses.replace(
        o,
        influence=max(floor, min(o.influence, reach)),
        wall_influence=max(floor, min(o.wall_influence, reach)),
    )
    return dataclasses.replace(params, obstacles=obstacles)


def straggler_distance(d0: float, n_agents: int) -> float:
    """Farthest an agent may end from the goal and still count as arrived, m."""
    return float(d0 * (1.0 + math.sqrt(max(n_agents, 1))))


def count_stragglers(positions: np.ndarray, goal: np.ndarray, distance: float) -> int:
    """Agents whose horizontal distance from ``goal`` exceeds ``distance``."""
    p = np.asarray(positions, dtype=float)[:, :2]
    g = np.asarray(goal, dtype=float).reshape(-1)[:2]
    return int((np.hypot(*(p - g).T) > distance).sum())
