"""The world a mission or scenario declares: arena walls, obstacles and the leader's path.

Frame: the local NED frame of the arena's origin (the vehicles' home/EKF origin). Horizontal
coordinates are ``[north, east]`` in metres; heights are *altitudes above the ground* in metres
(positive up), because that is how a person measures a room. Code converts to NED (``down =
-alt``) in exactly one place: the ``*_ned`` helpers here.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from spacetime.loader import FrozenModel

Metres = Annotated[float, Field(allow_inf_nan=False)]
PositiveMetres = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NE = tuple[Metres, Metres]


class Arena(FrozenModel):
    """Axis-aligned box the swarm must stay in (walls), in metres."""

    north: tuple[Metres, Metres] = Field(description="[min, max] north extent, m")
    east: tuple[Metres, Metres] = Field(description="[min, max] east extent, m")
    ceiling: PositiveMetres = Field(description="highest allowed altitude above ground, m")

    @model_validator(mode="after")
    def _ordered(self) -> Arena:
        for name, (lo, hi) in (("north", self.north), ("east", self.east)):
            if not lo < hi:
                raise ValueError(f"{name}: min {lo} must be below max {hi}")
        return self

    def lo_ned(self) -> np.ndarray:
        return np.array([self.north[0], self.east[0], -self.ceiling])

    def hi_ned(self) -> np.ndarray:
        return np.array([self.north[1], self.east[1], 0.0])

    def contains_ne(self, ne: NE, margin: float = 0.0) -> bool:
        n, e = ne
        return (
            self.north[0] + margin <= n <= self.north[1] - margin
            and self.east[0] + margin <= e <= self.east[1] - margin
        )


class Cylinder(FrozenModel):
    """A vertical cylinder standing on the ground (a pole, a column, a stack of boxes)."""

    kind: Literal["cylinder"]
    center: NE = Field(description="[north, east] of the axis, m")
    radius: PositiveMetres
    height: PositiveMetres = Field(default=1e3, description="top altitude above ground, m")


class Sphere(FrozenModel):
    """A sphere (a hanging obstacle or a keep-out bubble)."""

    kind: Literal["sphere"]
    center: tuple[Metres, Metres, Metres] = Field(description="[north, east, altitude], m")
    radius: PositiveMetres

    def center_ned(self) -> np.ndarray:
        return np.array([self.center[0], self.center[1], -self.center[2]])


Obstacle = Annotated[Cylinder | Sphere, Field(discriminator="kind")]


class Path(FrozenModel):
    """The virtual leader's route: waypoints flown in order at ``speed``."""

    waypoints: tuple[NE, ...] = Field(min_length=1, description="[north, east] points, m")
    speed: PositiveMetres = Field(default=0.5, description="leader speed along the path, m/s")


class World(FrozenModel):
    """Arena walls, obstacles and the leader's path."""

    arena: Arena
    obstacles: tuple[Obstacle, ...] = ()
    path: Path

    @model_validator(mode="after")
    def _path_inside(self) -> World:
        for i, wp in enumerate(self.path.waypoints):
            if not self.arena.contains_ne(wp):
                raise ValueError(f"path.waypoints[{i}] {list(wp)} lies outside the arena")
        return self

    def waypoints_ned(self, altitude: float) -> np.ndarray:
        """Path as an ``(W, 3)`` NED array at ``altitude`` metres above ground."""
        wps = np.array(self.path.waypoints, dtype=float).reshape(-1, 2)
        return np.column_stack([wps, np.full(len(wps), -altitude)])

    def cylinders(self) -> list[Cylinder]:
        return [o for o in self.obstacles if isinstance(o, Cylinder)]

    def spheres(self) -> list[Sphere]:
        return [o for o in self.obstacles if isinstance(o, Sphere)]
