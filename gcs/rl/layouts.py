"""A seeded generator of training and evaluation layouts: the paper's situations in any order.

One seed fixes one layout. A layout is a corridor along north, the swarm starting at its south
end, and two to four *segments* drawn at random (with replacement) from:

- ``doorway``: a wall across the corridor (overlapping columns) with one opening ``gap_m`` wide
  (3-8 m), its centre offset to a side by up to what the corridor leaves; one or two rows deep
  (a slot);
- ``offset``: two such doorways 9-12 m apart whose openings are offset from each other;
- ``field``: 3-12 columns of radius 0.6-1.5 m scattered over 14 m (density varies with the
  count), none closer than ``path_clearance_m`` to the leader's line;
- ``wall_run``: a wall parallel to the path for 12-20 m, the path 2.5-5 m from it;
- ``column``: one large column (radius 2-3.5 m) beside the path.

The goal is near a wall: the north wall, at ``goal_wall_m`` drawn so that a formation contracted
to ``0.6 d0`` spacing still fits between the goal and the wall (a correct policy can arrive), and
moved towards a side wall too on half the seeds. A wall is a row of columns overlapping by a
fifth of their diameter, so the geometry is discs in a box like every shipped scenario and the
classifier, metrics and fields need nothing new.

Everything that is not the layout (swarm size, gains, limits, thresholds, rewards) comes from a
template scenario, so training on generated layouts trains the same controller as the template.
``Layout.openings`` lists every opening's measured width, for the property tests and the docs.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gcs.rl.geometry import Geometry
from gcs.rl.scenario import ScenarioConfig

SEGMENT_KINDS = ("doorway", "offset", "field", "wall_run", "column")
WALL_RADIUS_M = 0.75
# Centre spacing of a wall's columns: overlapping, so no agent slips between two of them.
WALL_PITCH_M = 1.2


@dataclass(frozen=True)
class LayoutParams:
    """Ranges the generator draws from (metres)."""

    width_m: tuple[float, float] = (20.0, 28.0)
    segments: tuple[int, int] = (2, 4)
    gap_m: tuple[float, float] = (3.0, 8.0)
    field_columns: tuple[int, int] = (3, 12)
    path_clearance_m: float = 1.5
    start_clear_m: float = 16.0
    # Every length above and in the segments is multiplied by this: 1 for the 32-agent swarm,
    # 0.25 for the three quadcopters of indoor-3 (a 5-7 m wide room, openings of 0.75-2 m).
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"scale: must be > 0, got {self.scale!r}")


@dataclass(frozen=True)
class Opening:
    """A doorway's opening: its north position, east interval and width."""

    north: float
    east_lo: float
    east_hi: float

    @property
    def width(self) -> float:
        return self.east_hi - self.east_lo


@dataclass
class Layout:
    seed: int
    scenario: ScenarioConfig
    kinds: list[str] = field(default_factory=list)
    openings: list[Opening] = field(default_factory=list)


def _wall_across(north: float, lo: float, hi: float) -> list[tuple[float, float, float]]:
    """Columns filling east ``lo..hi`` at ``north``; the surface spans exactly ``lo..hi``."""
    r = WALL_RADIUS_M
    if hi - lo <= 1e-9:
        return []
    if hi - lo < 2 * r:
        # A stub shorter than one column (an opening offset right to the edge, or rounding):
        # one thinner column fills it, so the opening is never wider than drawn.
        return [(north, 0.5 * (lo + hi), 0.5 * (hi - lo))]
    n = max(1, math.ceil((hi - lo - 2 * r) / WALL_PITCH_M))
    es = np.linspace(lo + r, hi - r, n + 1)
    return [(north, float(e), r) for e in es]


def _wall_along(east: float, n0: float, n1: float) -> list[tuple[float, float, float]]:
    r = WALL_RADIUS_M
    n = max(1, math.ceil((n1 - n0) / WALL_PITCH_M))
    return [(float(x), east, r) for x in np.linspace(n0, n1, n + 1)]


class _Builder:
    def __init__(self, rng: np.random.Generator, half: float, p: LayoutParams):
        self.rng, self.half, self.p = rng, half, p
        self.discs: list[tuple[float, float, float]] = []
        self.waypoints: list[tuple[float, float]] = []
        self.openings: list[Opening] = []

    def doorway(self, north: float, centre: float | None = None, rows: int = 1) -> float:
        rng, h, p = self.rng, self.half, self.p
        gap = float(rng.uniform(*p.gap_m))
        room = h - gap / 2 - 2 * WALL_RADIUS_M
        c = (
            float(rng.uniform(-room, room))
            if centre is None
            else float(np.clip(centre, -room, room))
        )
        lo, hi = c - gap / 2, c + gap / 2
        for k in range(rows):
            y = north + k * 2 * WALL_RADIUS_M
            self.discs += _wall_across(y, -h, lo) + _wall_across(y, hi, h)
            self.openings.append(Opening(y, lo, hi))
        self.waypoints += [(north - 6.0, c), (north + 2 * WALL_RADIUS_M * rows + 4.0, c)]
        return north + 2 * WALL_RADIUS_M * rows + 6.0

    def offset(self, north: float) -> float:
        first = self.doorway(north)
        c = self.waypoints[-1][1]
        # The second opening on the other side of the corridor from the first.
        other = -np.sign(c or 1.0) * float(self.rng.uniform(2.0, self.half))
        return self.doorway(first + float(self.rng.uniform(3.0, 6.0)), centre=other)

    def field(self, north: float, line_east: float) -> float:
        rng, h, p = self.rng, self.half, self.p
        length = 14.0
        want = int(rng.integers(p.field_columns[0], p.field_columns[1] + 1))
        placed: list[tuple[float, float, float]] = []
        for _ in range(want * 30):
            if len(placed) == want:
                break
            r = float(rng.uniform(0.6, 1.5))
            n = float(rng.uniform(north + r, north + length - r))
            e = float(rng.uniform(-h + r + 1.0, h - r - 1.0))
            if abs(e - line_east) < r + p.path_clearance_m:
                continue
            if any(math.hypot(n - a, e - b) < r + c + 2.0 for a, b, c in placed):
                continue
            placed.append((n, e, r))
        self.discs += placed
        self.waypoints.append((north + length + 2.0, line_east))
        return north + length + 4.0

    def wall_run(self, north: float) -> float:
        rng, h = self.rng, self.half
        length = float(rng.uniform(12.0, 20.0))
        side = 1.0 if rng.random() < 0.5 else -1.0
        wall_e = side * float(rng.uniform(0.2 * h, 0.5 * h))
        d = float(rng.uniform(2.5, 5.0))
        path_e = wall_e - side * (d + WALL_RADIUS_M)
        self.discs += _wall_along(wall_e, north, north + length)
        self.waypoints += [(north, path_e), (north + length, path_e)]
        return north + length + 4.0

    def column(self, north: float, line_east: float) -> float:
        rng, h = self.rng, self.half
        r = float(rng.uniform(2.0, 3.5))
        side = 1.0 if rng.random() < 0.5 else -1.0
        e = float(np.clip(line_east + side * (r + rng.uniform(1.5, 4.0)), -h + r + 2, h - r - 2))
        self.discs.append((north + r + 2.0, e, r))
        self.waypoints.append((north + 2 * r + 6.0, line_east))
        return north + 2 * r + 8.0


def generate(seed: int, template: ScenarioConfig, params: LayoutParams | None = None) -> Layout:
    """The layout of ``seed``, with the swarm and controller of ``template``."""
    if seed < 0:
        raise ValueError(f"seed: must be >= 0, got {seed}")
    p = params or LayoutParams()
    rng = np.random.default_rng([21, seed])
    half = float(rng.uniform(*p.width_m)) / 2
    n_seg = int(rng.integers(p.segments[0], p.segments[1] + 1))
    kinds = [str(k) for k in rng.choice(SEGMENT_KINDS, size=n_seg)]
    b = _Builder(rng, half, p)
    start = (8.0, 0.0)
    b.waypoints.append(start)
    north = p.start_clear_m
    for kind in kinds:
        line = b.waypoints[-1][1]
        if kind == "doorway":
            north = b.doorway(north, rows=int(rng.integers(1, 3)))
        elif kind == "offset":
            north = b.offset(north)
        elif kind == "field":
            north = b.field(north, line)
        elif kind == "wall_run":
            north = b.wall_run(north)
        else:
            north = b.column(north, line)
    d0 = template.controller_params().boids.d0
    n = template.agents.count
    # A formation contracted to 0.6 d0 spacing has about this radius; the goal leaves room for it.
    k = p.scale
    r_min = 0.6 * d0 * 0.55 * math.sqrt(n) + template.agents.radius
    # Drawn in metres of the real world, then expressed in the generator's unscaled lengths.
    goal_wall = float(rng.uniform(1.2 * r_min + k, 2.0 * r_min + k)) / k
    north_max = north + 6.0 + goal_wall
    goal_e = 0.0
    if rng.random() < 0.5:
        goal_e = float(np.sign(rng.uniform(-1, 1)) * (half - goal_wall))
    b.waypoints.append((north_max - goal_wall, goal_e))
    wps = [(a * k, e * k) for a, e in _dedupe(b.waypoints)]
    discs = [(a * k, e * k, r * k) for a, e, r in b.discs]
    openings = [Opening(o.north * k, o.east_lo * k, o.east_hi * k) for o in b.openings]
    half, north_max, start = half * k, north_max * k, (start[0] * k, start[1] * k)
    length = sum(math.dist(a, c) for a, c in itertools.pairwise(wps))
    speed = template.world.path.speed
    base = template.model_dump(mode="json", exclude_defaults=False)
    base["name"] = f"generated-{seed}"
    base["description"] = f"generated layout, seed {seed}: {', '.join(kinds)}"
    base["world"] = {
        "arena": {
            "north": [0.0, round(north_max, 3)],  # scaled above
            "east": [round(-half, 3), round(half, 3)],
            "ceiling": template.world.arena.ceiling,
        },
        "obstacles": [
            {"kind": "cylinder", "center": [round(a, 3), round(e, 3)], "radius": round(r, 3)}
            for a, e, r in discs
        ],
        "path": {"waypoints": [[round(a, 3), round(e, 3)] for a, e in wps], "speed": speed},
    }
    spawn = dict(base["agents"]["spawn"])
    if spawn.get("center") is not None:
        spawn["center"] = list(start)
    else:  # explicit points: the same formation, moved so its centroid is at the start
        pts = np.array(spawn["points"], dtype=float)
        pts += np.array(start) - pts.mean(axis=0)
        spawn["points"] = [[round(float(a), 3), round(float(e), 3)] for a, e in pts]
    base["agents"]["spawn"] = spawn
    base["duration"] = round(min(3600.0, 2.5 * length / speed + 40.0), 1)
    scenario = ScenarioConfig.model_validate(base)
    return Layout(seed, scenario, kinds, openings)


def _dedupe(wps: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for w in wps:
        if not out or math.dist(out[-1], w) > 1e-6:
            out.append(w)
    return out


def reachable(geometry: Geometry, start: tuple[float, float], goal: tuple[float, float],
              clearance: float, resolution: float = 0.25) -> bool:  # fmt: skip
    """A body of radius ``clearance`` can move from ``start`` to ``goal`` (4-connected grid)."""
    lo, hi = geometry.lo, geometry.hi
    shape = np.maximum(np.ceil((hi - lo) / resolution).astype(int), 1)
    i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centres = lo + (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * resolution
    free = (geometry.obstacle_clearance(centres) > clearance) & (
        geometry.wall_clearance(centres) > clearance
    )
    free = free.reshape(int(shape[0]), int(shape[1]))

    def cell(pt: tuple[float, float]) -> tuple[int, int]:
        c = np.floor((np.asarray(pt) - lo) / resolution).astype(int)
        return int(np.clip(c[0], 0, shape[0] - 1)), int(np.clip(c[1], 0, shape[1] - 1))

    s, g = cell(start), cell(goal)
    if not (free[s] and free[g]):
        return False
    seen = np.zeros_like(free)
    seen[s] = True
    queue = deque([s])
    while queue:
        a, c = queue.popleft()
        if (a, c) == g:
            return True
        for na, nc in ((a + 1, c), (a - 1, c), (a, c + 1), (a, c - 1)):
            if 0 <= na < shape[0] and 0 <= nc < shape[1] and free[na, nc] and not seen[na, nc]:
                seen[na, nc] = True
                queue.append((na, nc))
    return False


def scenario_yaml(layout: Layout) -> str:
    """The layout as a scenario file that ``load_scenario`` reads back to the same scenario."""
    data: dict[str, Any] = layout.scenario.model_dump(mode="json")
    head = (
        f"# Generated by `gcs layout --seed {layout.seed}` (gcs.rl.layouts): "
        f"{', '.join(layout.kinds)}.\n"
        "# The layout is drawn from the seed; swarm, gains, thresholds and rewards come from the\n"
        "# template scenario (ours, not the paper's; see the template's header).\n"
    )
    body = {"fileversion": data.pop("fileversion"), **data}
    return head + yaml.safe_dump(body, sort_keys=False, default_flow_style=None, width=100)


def write_scenario(layout: Layout, path: str | Path) -> Path:
    out = Path(path)
    out.write_text(scenario_yaml(layout), encoding="utf-8")
    return out
