"""The five RL-Boids states S1..S5: obstacle situations recognised from known geometry.

The paper calls S1..S5 "different obstacle scenarios" and does not define them. Here a state is a
pure function of what a live controller knows: the virtual leader's position, its heading along the
mission path and the mission's declared geometry. The same function runs in training and in flight.

Features, all measured in the flight plane over the *look-ahead window* (the leader position and
``samples`` points spaced evenly up to ``lookahead`` metres along the heading):

- ``width``: the narrowest free width across the heading (rays to the left and right until a wall
  or an obstacle), over window points that are in free space.
- ``obstacles``: how many obstacles have their edge within ``field_radius`` of a window point.
- ``wall``: the smallest distance from a window point to a wall.

Rules, first match wins (docs/rl-boids.md has the same table):

====  =================  ==============================================
S2    narrow passage     ``width < narrow_width``
S3    obstacle field     ``obstacles >= 2``
S4    near a wall        ``wall < wall_distance``
S5    single obstacle    ``obstacles == 1``
S1    open space         otherwise
====  =================  ==============================================
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from gcs.rl.geometry import Geometry

N_STATES = 5
STATE_LABELS = ("S1", "S2", "S3", "S4", "S5")
STATE_NAMES = ("open space", "narrow passage", "obstacle field", "near a wall", "single obstacle")
STATE_DEFINITIONS = (
    "open space: no obstacle within field_radius of the look-ahead window, walls farther than "
    "wall_distance, free width at least narrow_width",
    "narrow passage: free width across the heading somewhere in the look-ahead window is below "
    "narrow_width (between obstacles, an obstacle and a wall, or two walls)",
    "obstacle field: two or more obstacles within field_radius of the look-ahead window, and no "
    "narrow passage",
    "near a wall: a wall closer than wall_distance to the look-ahead window, fewer than two "
    "obstacles near it and no narrow passage",
    "single obstacle: exactly one obstacle within field_radius of the look-ahead window, walls "
    "farther than wall_distance and no narrow passage",
)


@dataclass(frozen=True)
class StateParams:
    """Thresholds of the classifier, in metres (defaults for the paper's 32-agent arena).

    lookahead: how far ahead of the leader along its heading the window reaches, m (> 0).
    samples: window points after the leader position (>= 1).
    narrow_width: free width below which the window holds a narrow passage, m (> 0).
    field_radius: an obstacle whose edge is this close to the window counts as near, m (> 0).
    wall_distance: a wall this close to the window makes the leader "near a wall", m (> 0).
    """

    lookahead: float = 8.0
    samples: int = 4
    narrow_width: float = 7.0
    field_radius: float = 4.0
    wall_distance: float = 3.0

    def __post_init__(self) -> None:
        for name in ("lookahead", "narrow_width", "field_radius", "wall_distance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")
        if self.samples < 1:
            raise ValueError(f"samples: must be >= 1, got {self.samples!r}")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class StateFeatures:
    """What the rules look at; returned for the timeline and for tests."""

    width: float
    obstacles: int
    wall: float


def _unit_heading(heading: ArrayLike) -> np.ndarray:
    h = np.asarray(heading, dtype=float).reshape(-1)
    if h.shape[0] < 2:
        raise ValueError(f"heading: expected a 2- or 3-vector, got shape {h.shape}")
    h2 = h[:2]
    norm = float(np.hypot(h2[0], h2[1]))
    if not np.isfinite(norm):
        raise ValueError(f"heading: not finite ({h.tolist()})")
    # A leader that stands still has no heading; looking north is as good as any direction.
    return h2 / norm if norm > 1e-9 else np.array([1.0, 0.0])


def window(leader_pos: ArrayLike, heading: ArrayLike, params: StateParams) -> np.ndarray:
    """``(samples + 1, 2)`` look-ahead points, the leader position first."""
    p = np.asarray(leader_pos, dtype=float).reshape(-1)
    if p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"leader_pos: expected a finite 2- or 3-vector, got {p.tolist()}")
    h = _unit_heading(heading)
    s = np.linspace(0.0, params.lookahead, params.samples + 1)
    return np.asarray(p[:2][None, :] + s[:, None] * h[None, :])


def features(
    leader_pos: ArrayLike, heading: ArrayLike, geometry: Geometry, params: StateParams
) -> StateFeatures:
    pts = window(leader_pos, heading, params)
    h = _unit_heading(heading)
    walls = geometry.wall_clearance(pts)
    if len(geometry.discs):
        dist = geometry.obstacle_distances(pts)
        free = (dist.min(axis=1) > 0) & (walls > 0)
        n_obstacles = int((dist < params.field_radius).any(axis=0).sum())
    else:
        free = walls > 0
        n_obstacles = 0
    k = int(free.sum())
    if k:
        # Both rays of every free window point in one call: left half, then right half.
        p_free = pts[free]
        left = np.array([-h[1], h[0]])
        origins = np.concatenate([p_free, p_free])
        dirs = np.concatenate([np.tile(left, (k, 1)), np.tile(-left, (k, 1))])
        t = geometry.ray_free_length(origins, dirs, 2.0 * params.narrow_width)
        width = float((t[:k] + t[k:]).min())
    else:
        width = 0.0
    return StateFeatures(width=width, obstacles=n_obstacles, wall=float(walls.min()))


def state_from_features(f: StateFeatures, params: StateParams) -> int:
    if f.width < params.narrow_width:
        return 1
    if f.obstacles >= 2:
        return 2
    if f.wall < params.wall_distance:
        return 3
    if f.obstacles == 1:
        return 4
    return 0


def classify_state(
    leader_pos: ArrayLike, heading: ArrayLike, geometry: Geometry, params: StateParams
) -> int:
    """State index ``0..4`` (S1..S5) of the leader at ``leader_pos`` moving along ``heading``.

    ``leader_pos`` is ``[north, east]`` or NED ``[north, east, down]`` (only the horizontal part is
    used); ``heading`` likewise, any length (zero means "not moving": north is used).
    """
    return state_from_features(features(leader_pos, heading, geometry, params), params)
