"""What the controller log says about a flight: separation, collisions, coverage, decisions.

Definitions (also in docs/recording.md):

- Separation: centre-to-centre distance between two *active* vehicles at a tick.
- Collisions with the world: a vehicle (a sphere of ``body_radius``) overlapping an obstacle
  or crossing a wall/the ceiling; too close: two vehicles nearer than ``hard_min``. Each is
  counted once when it starts, per vehicle (per pair for ``too_close``).
- Coverage: ``gcs.rl.metrics`` coverage efficiency: the fraction of the arena's free area at the
  mission altitude that came within ``coverage_radius`` of an active vehicle at some tick, on a
  ``coverage_cell`` square grid.
- Decisions: the (state, action) segments of the Q-table policy over time.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from gcs.record.records import TickRecord
from gcs.rl.geometry import Geometry
from gcs.rl.metrics import CoverageGrid
from spacetime.world import World


@dataclass(frozen=True)
class ReplayParams:
    """Thresholds replay measures against; defaults apply when the mission does not say."""

    d0: float = 1.0
    hard_min: float = 0.5
    body_radius: float = 0.1
    coverage_radius: float = 0.5
    coverage_cell: float = 0.1

    def __post_init__(self) -> None:
        for name in ("d0", "hard_min", "body_radius", "coverage_radius", "coverage_cell"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and np.isfinite(v)):
                raise ValueError(f"{name}: must be a positive number, got {v!r}")


@dataclass(frozen=True)
class Segment:
    """A stretch of ticks with one (state, action)."""

    t_start: float
    t_end: float
    state: int
    action: int


@dataclass(frozen=True)
class ControllerMetrics:
    """Headline numbers of a controller log."""

    ticks: int
    duration: float
    rate_hz: float
    min_separation: float
    min_separation_t: float
    min_separation_pair: tuple[str, str] | None
    collisions: dict[str, int]
    coverage: float | None
    segments: tuple[Segment, ...]
    limited_fraction: dict[str, float]
    events: tuple[tuple[float, str], ...]


def pair_series(ticks: list[TickRecord]) -> tuple[np.ndarray, list[tuple[int, int]], np.ndarray]:
    """Times (T,), index pairs, and distances (T, P); NaN where a vehicle of the pair is inactive."""
    n = ticks[0].n if ticks else 0
    pairs = list(combinations(range(n), 2))
    t = np.array([r.t for r in ticks], dtype=float)
    if not pairs:
        return t, pairs, np.zeros((len(ticks), 0))
    pos = np.array([r.positions for r in ticks])  # (T, N, 3)
    act = np.array([r.active for r in ticks])  # (T, N)
    a = np.array([p[0] for p in pairs])
    b = np.array([p[1] for p in pairs])
    d = np.linalg.norm(pos[:, a] - pos[:, b], axis=-1)
    d[~(act[:, a] & act[:, b])] = np.nan
    return t, pairs, d


def world_contacts(pos: np.ndarray, world: World, body_radius: float) -> dict[str, np.ndarray]:
    """Boolean ``pos.shape[:-1]`` per kind: overlaps an obstacle, crosses a wall or the ceiling.

    ``pos`` is ``(..., 3)`` NED: one tick's ``(N, 3)`` or a whole log's ``(T, N, 3)``.
    """
    north, east, alt = pos[..., 0], pos[..., 1], -pos[..., 2]
    obstacle = np.zeros(pos.shape[:-1], dtype=bool)
    for c in world.cylinders():
        horiz = np.hypot(north - c.center[0], east - c.center[1])
        obstacle |= (horiz < c.radius + body_radius) & (alt < c.height + body_radius)
    for s in world.spheres():
        obstacle |= np.linalg.norm(pos - s.center_ned(), axis=-1) < s.radius + body_radius
    ar = world.arena
    wall = (
        (north < ar.north[0] + body_radius)
        | (north > ar.north[1] - body_radius)
        | (east < ar.east[0] + body_radius)
        | (east > ar.east[1] - body_radius)
        | (alt > ar.ceiling - body_radius)
    )
    return {"obstacle": obstacle, "wall": wall}


def _onsets(flags: np.ndarray) -> int:
    """Rising edges of a (T, K) boolean array, summed (a contact held over ticks counts once)."""
    if flags.size == 0:
        return 0
    prev = np.vstack([np.zeros((1, flags.shape[1]), dtype=bool), flags[:-1]])
    return int((flags & ~prev).sum())


def coverage(
    ticks: list[TickRecord], world: World, radius: float, cell: float, altitude: float
) -> float:
    """Fraction of the free arena (sliced at ``altitude``) within ``radius`` of an active vehicle.

    The same measure as ``gcs.rl.metrics`` (simulation and training), so numbers compare.
    """
    grid = CoverageGrid(Geometry.from_world(world, altitude), radius, cell)
    for rec in ticks:
        if rec.active.any():
            grid.mark(rec.positions[rec.active])
    return grid.efficiency()


def segments(ticks: list[TickRecord]) -> tuple[Segment, ...]:
    out: list[Segment] = []
    for r in ticks:
        if out and out[-1].state == r.state and out[-1].action == r.action:
            out[-1] = Segment(out[-1].t_start, r.t, r.state, r.action)
        else:
            out.append(Segment(r.t, r.t, r.state, r.action))
    return tuple(out)


def controller_metrics(
    ticks: list[TickRecord],
    names: tuple[str, ...],
    world: World | None,
    params: ReplayParams,
    altitude: float | None = None,
) -> ControllerMetrics:
    """Headline numbers of ``ticks`` (vehicles ``names``) against ``world`` if known."""
    if not ticks:
        raise ValueError("ticks: the controller log has no ticks")
    t, pairs, d = pair_series(ticks)
    if d.size and not np.all(np.isnan(d)):
        k, p = np.unravel_index(int(np.nanargmin(d)), d.shape)
        min_sep, min_t = float(d[k, p]), float(t[k])
        min_pair: tuple[str, str] | None = (names[pairs[p][0]], names[pairs[p][1]])
    else:
        min_sep, min_t, min_pair = float("inf"), float("nan"), None
    collisions = {"too_close": _onsets(np.nan_to_num(d, nan=np.inf) < params.hard_min)}
    pos = np.array([r.positions for r in ticks])  # (T, N, 3)
    act = np.array([r.active for r in ticks])  # (T, N)
    cov = None
    if world is not None:
        for kind, flags in world_contacts(pos, world, params.body_radius).items():
            collisions[kind] = _onsets(flags & act)
        alt = altitude
        if alt is None:  # no mission: slice the world where the vehicles flew
            alt = float(np.median(-pos[..., 2][act])) if act.any() else 1.0
        cov = coverage(ticks, world, params.coverage_radius, params.coverage_cell, alt)
    changed = np.any(
        np.array([r.commanded for r in ticks]) != np.array([r.sent for r in ticks]), axis=-1
    )
    limited = {}
    for i, name in enumerate(names):
        n_active = int(act[:, i].sum())
        limited[name] = float(changed[act[:, i], i].sum() / n_active) if n_active else 0.0
    duration = float(t[-1] - t[0])
    return ControllerMetrics(
        ticks=len(ticks),
        duration=duration,
        rate_hz=(len(ticks) - 1) / duration if duration > 0 else 0.0,
        min_separation=min_sep,
        min_separation_t=min_t,
        min_separation_pair=min_pair,
        collisions=collisions,
        coverage=cov,
        segments=segments(ticks),
        limited_fraction=limited,
        events=tuple((r.t, e) for r in ticks for e in r.events),
    )
