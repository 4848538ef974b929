"""The world as a flat slice at the flight altitude: discs (obstacles) inside a box (walls).

The state classifier and the metrics look at the swarm from above, as the paper's figures do. A
cylinder taller than the flight altitude is a disc of its radius; a sphere cut by the flight plane is
a disc of the cut's radius; anything the plane misses is left out. Coordinates are ``[north, east]``
metres, the horizontal part of the local NED frame of ``spacetime.world``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacetime.world import World


def _points(arr: np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] < 2:
        raise ValueError(f"{name}: expected shape (P, 2) or (P, 3), got {a.shape}")
    return a[:, :2]


@dataclass(frozen=True, eq=False)
class Geometry:
    """Obstacle discs ``(M, 3)`` as ``[north, east, radius]`` and the arena box ``lo``/``hi``."""

    discs: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        d = np.asarray(self.discs, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "discs", d)
        object.__setattr__(self, "lo", np.asarray(self.lo, dtype=float).reshape(2))
        object.__setattr__(self, "hi", np.asarray(self.hi, dtype=float).reshape(2))
        if np.any(d[:, 2] <= 0):
            raise ValueError("discs: every radius must be > 0")
        if not np.all(self.lo < self.hi):
            raise ValueError(f"lo {self.lo} must be below hi {self.hi}")

    @classmethod
    def from_world(cls, world: World, altitude: float) -> Geometry:
        """Slice ``world`` at ``altitude`` metres above ground."""
        discs: list[tuple[float, float, float]] = []
        for c in world.cylinders():
            if c.height >= altitude:
                discs.append((c.center[0], c.center[1], c.radius))
        for s in world.spheres():
            dz = altitude - s.center[2]
            if abs(dz) < s.radius:
                discs.append((s.center[0], s.center[1], float(np.sqrt(s.radius**2 - dz**2))))
        a = world.arena
        return cls(
            discs=np.array(discs, dtype=float).reshape(-1, 3),
            lo=np.array([a.north[0], a.east[0]]),
            hi=np.array([a.north[1], a.east[1]]),
        )

    @property
    def area(self) -> float:
        return float(np.prod(self.hi - self.lo))

    def obstacle_distances(self, points: np.ndarray) -> np.ndarray:
        """``(P, M)`` signed distance from each point to each disc's edge (negative inside)."""
        p = _points(points, "points")
        diff = p[:, None, :] - self.discs[None, :, :2]
        return np.sqrt(np.sum(diff * diff, axis=-1)) - self.discs[None, :, 2]

    def obstacle_clearance(self, points: np.ndarray) -> np.ndarray:
        """``(P,)`` signed distance to the nearest disc edge; ``inf`` when there are no discs."""
        p = _points(points, "points")
        if len(self.discs) == 0:
            return np.full(len(p), np.inf)
        return np.asarray(self.obstacle_distances(p).min(axis=1))

    def wall_clearance(self, points: np.ndarray) -> np.ndarray:
        """``(P,)`` distance to the nearest wall, positive inside the arena, negative outside."""
        p = _points(points, "points")
        return np.asarray(np.minimum(p - self.lo, self.hi - p).min(axis=1))

    def ray_free_length(
        self, origins: np.ndarray, directions: np.ndarray, max_length: float
    ) -> np.ndarray:
        """``(P,)`` distance along each unit ``direction`` to the first disc or wall, capped.

        A ray that starts inside a disc or outside the arena has free length 0.
        """
        o = _points(origins, "origins")
        d = _points(directions, "directions")
        if d.shape != o.shape:
            raise ValueError(f"directions: shape {d.shape} does not match origins {o.shape}")
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t_hi = np.where(d > 0, (self.hi - o) / d, np.inf)
            t_lo = np.where(d < 0, (self.lo - o) / d, np.inf)
        t = np.minimum(np.minimum(t_hi, t_lo).min(axis=1), max_length)
        t = np.where(self.wall_clearance(o) < 0, 0.0, t)
        if len(self.discs):
            oc = o[:, None, :] - self.discs[None, :, :2]
            b = np.sum(oc * d[:, None, :], axis=-1)
            c = np.sum(oc * oc, axis=-1) - self.discs[None, :, 2] ** 2
            disc = b * b - c
            root = np.sqrt(np.maximum(disc, 0.0))
            hit = -b - root
            t_disc = np.where((disc >= 0) & (hit >= 0), hit, np.inf)
            t_disc = np.where(c <= 0, 0.0, t_disc)
            t = np.minimum(t, t_disc.min(axis=1))
        return np.maximum(t, 0.0)
