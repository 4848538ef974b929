"""Run metrics: coverage efficiency, collisions, minimum inter-agent distance, time to complete.

Definitions (also in docs/rl-boids.md):

- Coverage efficiency: the fraction of the arena's free flight-plane area (inside the walls,
  outside every obstacle) that came within ``coverage_radius`` of at least one agent at some
  control step of the run. The area is rasterised on a square grid of ``resolution`` metres;
  a cell counts as covered when its centre is within the radius.
- Collisions: an agent *collides* when its body (a disc of ``agents.radius``) touches an obstacle,
  a wall or another agent's body. Each collision is counted once when it starts (an agent that
  stays in contact over several steps is one collision). Counted separately for obstacles, walls
  and agent pairs.
- Minimum inter-agent distance: the smallest centre-to-centre distance over all pairs and steps.
- Time to complete: simulated time at which the leader has finished its path and the swarm's
  centroid has arrived at the last waypoint; ``None`` if the time limit came first.
- Stragglers: agents farther than ``gcs.rl.task.straggler_distance`` from the goal when the run
  ended. A run is *completed* only when the swarm arrived and no agent straggles (one agent
  stuck behind a column while the rest arrive is not a completed run).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from gcs.rl.geometry import Geometry


class CoverageGrid:
    """Marks the free cells of the arena that agents have come near."""

    def __init__(self, geometry: Geometry, radius: float, resolution: float | None = None) -> None:
        if not radius > 0:
            raise ValueError(f"radius: must be > 0, got {radius!r}")
        res = resolution if resolution is not None else radius / 2.0
        if not res > 0:
            raise ValueError(f"resolution: must be > 0, got {res!r}")
        self.resolution = float(res)
        self.lo = geometry.lo
        shape = np.maximum(np.ceil((geometry.hi - geometry.lo) / res).astype(int), 1)
        self.shape = (int(shape[0]), int(shape[1]))
        i, j = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        centres = self.lo + (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * res
        free = geometry.obstacle_clearance(centres) > 0
        self.free = free.reshape(self.shape)
        self.covered = np.zeros(self.shape, dtype=bool)
        r_cells = int(np.ceil(radius / res))
        di, dj = np.meshgrid(np.arange(-r_cells, r_cells + 1), np.arange(-r_cells, r_cells + 1))
        offsets = np.column_stack([di.ravel(), dj.ravel()])
        # A cell is covered when its centre is within the radius of the agent; the agent sits
        # anywhere inside its own cell, so the stencil is exact only to half a cell.
        self._offsets = offsets[np.hypot(*offsets.T) * res <= radius]

    def mark(self, positions: np.ndarray) -> None:
        p = np.asarray(positions, dtype=float)[:, :2]
        cells = np.floor((p - self.lo) / self.resolution).astype(int)
        idx = (cells[:, None, :] + self._offsets[None, :, :]).reshape(-1, 2)
        ok = (idx[:, 0] >= 0) & (idx[:, 0] < self.shape[0])
        ok &= (idx[:, 1] >= 0) & (idx[:, 1] < self.shape[1])
        idx = idx[ok]
        self.covered[idx[:, 0], idx[:, 1]] = True

    def efficiency(self) -> float:
        n_free = int(self.free.sum())
        return float((self.covered & self.free).sum() / n_free) if n_free else 0.0


@dataclass(frozen=True)
class Contacts:
    """Which agents touch what at one instant, and the closest pair.

    ``flags`` is ``(3, N)`` boolean: rows obstacle, wall, agent (one array, because this is built
    at every control step of every training session).
    """

    flags: np.ndarray
    min_distance: float
    # Smallest gap between an agent's body and an obstacle surface (negative on contact).
    obstacle_gap: float = float("inf")

    @property
    def obstacle(self) -> np.ndarray:
        return np.asarray(self.flags[0])

    @property
    def wall(self) -> np.ndarray:
        return np.asarray(self.flags[1])

    @property
    def agent(self) -> np.ndarray:
        return np.asarray(self.flags[2])

    @property
    def any(self) -> bool:
        return bool(self.flags.any())


def contacts(positions: np.ndarray, geometry: Geometry, radius: float) -> Contacts:
    """Contacts of agents with body ``radius`` at ``positions`` ``(N, 2|3)``."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"positions: expected shape (N, 2) or (N, 3), got {p.shape}")
    ne = p[:, :2]
    flags = np.empty((3, len(p)), dtype=bool)
    d = cdist(p, p)
    np.fill_diagonal(d, np.inf)
    nearest = d.min(axis=1)
    gap = float("inf")
    if len(geometry.discs):
        reach = geometry.discs[:, 2] + radius
        to_disc = cdist(ne, geometry.discs[:, :2]) - reach
        np.any(to_disc < 0, axis=1, out=flags[0])
        gap = float(to_disc.min())
    else:
        flags[0] = False
    flags[1] = ((ne - geometry.lo).min(axis=1) < radius) | ((geometry.hi - ne).min(axis=1) < radius)
    np.less(nearest, 2.0 * radius, out=flags[2])
    return Contacts(flags, float(nearest.min()) if len(p) > 1 else float("inf"), gap)


class CollisionCounter:
    """Counts collision onsets per kind across the steps of a run."""

    KINDS = ("obstacle", "wall", "agent")

    def __init__(self, n_agents: int) -> None:
        self._prev = np.zeros((3, n_agents), dtype=bool)
        self._counts = np.zeros(3, dtype=int)
        self.min_distance = float("inf")

    def update(self, c: Contacts) -> int:
        """Add the onsets in ``c``; return how many started at this step."""
        now = c.flags
        started = (now & ~self._prev).sum(axis=1)
        self._counts += started
        self._prev = now
        self.min_distance = min(self.min_distance, c.min_distance)
        return int(started.sum())

    @property
    def counts(self) -> dict[str, int]:
        return {k: int(v) for k, v in zip(self.KINDS, self._counts, strict=True)}

    @property
    def total(self) -> int:
        return int(self._counts.sum())


@dataclass(frozen=True)
class RunMetrics:
    """What ``gcs simulate`` prints and ``gcs evaluate`` tabulates for one run."""

    coverage: float
    collisions_obstacle: int
    collisions_wall: int
    collisions_agent: int
    min_distance: float
    time_to_complete: float | None
    sim_time: float
    total_reward: float
    decisions: int
    # Agents farther than the scenario's straggler distance from the goal when the run ended
    # (``gcs.rl.task.straggler_distance``); -1 where a caller did not count them.
    stragglers: int = -1

    @property
    def collisions(self) -> int:
        return self.collisions_obstacle + self.collisions_wall + self.collisions_agent

    @property
    def arrived(self) -> bool:
        """The swarm's centroid reached the goal in the time limit (stragglers not looked at)."""
        return self.time_to_complete is not None

    @property
    def completed(self) -> bool:
        """Arrived with every agent accounted for: no straggler (where they were counted)."""
        return self.time_to_complete is not None and self.stragglers <= 0
