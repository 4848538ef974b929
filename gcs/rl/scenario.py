"""The scenario file (``mission_configs/scenarios/*.yaml``): a swarm flown through a world in simulation.

A scenario is what training, ``gcs simulate`` and ``gcs evaluate`` run: the world (walls, obstacles,
leader path), how many agents start where, controller parameter overrides, the time step, the
decision period, the time limit and the base gain that turns an action's ratio into two gains.

Parameter overrides (``swarm``, ``states``, ``rewards``) are partial: a key left out keeps the
default of the dataclass that owns it (``gcs.swarm.params``, ``gcs.rl.states.StateParams``,
``gcs.rl.rewards.RewardParams``), so defaults live in exactly one place. The leader's speed is the
world path's ``speed`` (``world.path.speed``), not a swarm override.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from gcs.rl.geometry import Geometry
from gcs.rl.rewards import RewardParams
from gcs.rl.states import StateParams
from gcs.swarm.overrides import build, controller_params, validate_swarm_overrides
from gcs.swarm.params import ControllerParams
from spacetime.loader import FrozenModel, load_yaml_model
from spacetime.world import NE, PositiveMetres, World

Number = int | float


class Spawn(FrozenModel):
    """Where agents start: explicit ``points``, or a hexagonal lattice around ``center``."""

    points: tuple[NE, ...] | None = Field(default=None, description="[north, east] per agent, m")
    center: NE | None = Field(default=None, description="lattice centre [north, east], m")
    spacing: PositiveMetres | None = Field(default=None, description="lattice spacing, m")
    jitter: Annotated[float, Field(ge=0, allow_inf_nan=False)] = Field(
        default=0.0, description="uniform random offset per axis, drawn per run, m"
    )

    @model_validator(mode="after")
    def _one_form(self) -> Spawn:
        lattice = self.center is not None or self.spacing is not None
        if self.points is not None and lattice:
            raise ValueError("give either points or center+spacing, not both")
        if self.points is None and (self.center is None or self.spacing is None):
            raise ValueError("give points, or both center and spacing")
        return self


class Agents(FrozenModel):
    count: Annotated[int, Field(ge=1, le=4096)]
    altitude: PositiveMetres = Field(description="flight altitude above ground, m")
    radius: PositiveMetres = Field(default=0.15, description="body radius for collisions, m")
    spawn: Spawn

    @model_validator(mode="after")
    def _count_matches(self) -> Agents:
        if self.spawn.points is not None and len(self.spawn.points) != self.count:
            raise ValueError(
                f"spawn.points has {len(self.spawn.points)} points but count is {self.count}"
            )
        if self.spawn.spacing is not None and self.spawn.spacing <= 2 * self.radius:
            raise ValueError(f"spawn.spacing must exceed twice radius ({2 * self.radius:g} m)")
        return self


def hex_lattice(center: tuple[float, float], spacing: float, count: int) -> np.ndarray:
    """The ``count`` points of a hexagonal lattice nearest to ``center``, ``(count, 2)``."""
    k = math.ceil(math.sqrt(count)) + 2
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    pts = np.column_stack([(i + 0.5 * j).ravel(), (j * math.sqrt(3) / 2).ravel()]) * spacing
    order = np.lexsort((np.arctan2(pts[:, 1], pts[:, 0]), np.round(np.hypot(*pts.T), 9)))
    return np.asarray(pts[order[:count]] + np.asarray(center))


class ScenarioConfig(FrozenModel):
    """A scenario file."""

    fileversion: Literal[1]
    name: str = Field(min_length=1)
    description: str = ""
    world: World
    agents: Agents
    swarm: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of gcs.swarm.params: boids/obstacles/leader/limits sections, "
        "leader_gain, leader_max_speed",
    )
    states: dict[str, Number] = Field(default_factory=dict, description="StateParams overrides")
    rewards: dict[str, Number] = Field(default_factory=dict, description="RewardParams overrides")
    dt: Annotated[float, Field(gt=0, le=1)] = Field(default=0.1, description="control period, s")
    decision_period: Annotated[float, Field(gt=0)] = Field(
        default=1.0, description="time between state classifications and gain choices, s"
    )
    duration: Annotated[float, Field(gt=0, le=3600)] = Field(description="time limit, s")
    base_gain: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        description="the dominant Boids gain of every action, 1/s"
    )
    coverage_radius: PositiveMetres = Field(
        default=1.0, description="an agent covers the flight-plane disc of this radius, m"
    )

    @field_validator("swarm")
    @classmethod
    def _swarm(cls, v: dict[str, Any]) -> dict[str, Any]:
        return validate_swarm_overrides(v)

    @field_validator("states")
    @classmethod
    def _states(cls, v: dict[str, Number]) -> dict[str, Number]:
        build(StateParams, v, "states")
        return v

    @field_validator("rewards")
    @classmethod
    def _rewards(cls, v: dict[str, Number]) -> dict[str, Number]:
        build(RewardParams, v, "rewards")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> ScenarioConfig:
        self.controller_params()  # the combination must hold too (e.g. d_com > d0)
        ratio = self.decision_period / self.dt
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"decision_period ({self.decision_period}) must be a multiple of dt")
        if self.agents.altitude >= self.world.arena.ceiling:
            raise ValueError("agents.altitude must be below world.arena.ceiling")
        start = self.spawn_positions(np.random.default_rng(0), jitter=False)
        geo = self.geometry()
        r = self.agents.radius
        bad = np.flatnonzero(geo.wall_clearance(start) < r)
        if len(bad):
            raise ValueError(f"agents.spawn: agent {int(bad[0])} starts outside the arena")
        bad = np.flatnonzero(geo.obstacle_clearance(start) < r)
        if len(bad):
            raise ValueError(f"agents.spawn: agent {int(bad[0])} starts inside an obstacle")
        return self

    def controller_params(self) -> ControllerParams:
        return controller_params(self.swarm, self.world.path.speed)

    def state_params(self) -> StateParams:
        return build(StateParams, self.states, "states")

    def reward_params(self) -> RewardParams:
        return build(RewardParams, self.rewards, "rewards")

    def geometry(self) -> Geometry:
        return Geometry.from_world(self.world, self.agents.altitude)

    def waypoints_ned(self) -> np.ndarray:
        return self.world.waypoints_ned(self.agents.altitude)

    @property
    def steps_per_decision(self) -> int:
        return round(self.decision_period / self.dt)

    def spawn_positions(self, rng: np.random.Generator, jitter: bool = True) -> np.ndarray:
        """``(N, 3)`` NED start positions; the jitter is drawn from ``rng``."""
        s = self.agents.spawn
        if s.points is not None:
            ne = np.array(s.points, dtype=float)
        else:
            assert s.center is not None and s.spacing is not None
            ne = hex_lattice(s.center, s.spacing, self.agents.count)
        if jitter and s.jitter > 0:
            ne = ne + rng.uniform(-s.jitter, s.jitter, size=ne.shape)
        return np.column_stack([ne, np.full(len(ne), -self.agents.altitude)])


def load_scenario(path: str | Path) -> ScenarioConfig:
    """Load and validate a scenario file; raises ConfigError naming the YAML path."""
    return load_yaml_model(ScenarioConfig, path)
