"""Collision checks of simulated vehicles against the mission world: walls, obstacles, ground, each other.

Pure functions over an ``(N, 3)`` NED position array. A collision is reported as a
``Contact(vehicle_index, kind, detail)``; the caller turns the *new* ones into events, so a
vehicle leaning on a wall is one event, not one per tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacetime.world import World


@dataclass(frozen=True)
class Contact:
    """Vehicle ``index`` touches something: ``kind`` is wall, ceiling, obstacle, ground or vehicle."""

    index: int
    kind: str
    detail: str

    @property
    def key(self) -> tuple[int, str, str]:
        return (self.index, self.kind, self.detail)


def contacts(
    pos: np.ndarray,
    impact: np.ndarray,
    world: World | None,
    radius: np.ndarray,
    hard_landing_m_s: float = 2.0,
) -> list[Contact]:
    """Every contact at this instant.

    ``impact`` ``(N,)`` is each vehicle's downward speed at its latest touchdown (0 if none);
    the ground counts only when hit faster than ``hard_landing_m_s``.
    """
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"pos: expected shape (N, 3), got {pos.shape}")
    n = pos.shape[0]
    if impact.shape != (n,):
        raise ValueError(f"impact: expected shape ({n},), got {impact.shape}")
    if radius.shape != (n,):
        raise ValueError(f"radius: expected shape ({n},), got {radius.shape}")
    out: list[Contact] = []
    alt = -pos[:, 2]
    airborne_hit = (alt <= 1e-6) & (impact > hard_landing_m_s)
    for hit_i in np.flatnonzero(airborne_hit):
        out.append(Contact(int(hit_i), "ground", f"hit the ground at {impact[hit_i]:.1f} m/s"))
    if world is not None:
        a = world.arena
        for i in range(n):
            r = radius[i]
            north, east = pos[i, 0], pos[i, 1]
            for axis, val, (lo, hi) in (("north", north, a.north), ("east", east, a.east)):
                if val - r < lo:
                    out.append(Contact(i, "wall", f"{axis} wall at {lo:g} m"))
                elif val + r > hi:
                    out.append(Contact(i, "wall", f"{axis} wall at {hi:g} m"))
            if alt[i] + r > a.ceiling:
                out.append(Contact(i, "ceiling", f"ceiling at {a.ceiling:g} m"))
        for k, cyl in enumerate(world.cylinders()):
            d = np.hypot(pos[:, 0] - cyl.center[0], pos[:, 1] - cyl.center[1])
            hit = (d < cyl.radius + radius) & (alt < cyl.height + radius)
            for hit_i in np.flatnonzero(hit):
                out.append(Contact(int(hit_i), "obstacle", f"cylinder {k} at {list(cyl.center)}"))
        for k, sph in enumerate(world.spheres()):
            d = np.linalg.norm(pos - sph.center_ned()[None, :], axis=1)
            for hit_i in np.flatnonzero(d < sph.radius + radius):
                out.append(Contact(int(hit_i), "obstacle", f"sphere {k} at {list(sph.center)}"))
    if n > 1:
        diff = pos[:, None, :] - pos[None, :, :]
        dist = np.linalg.norm(diff, axis=2)
        reach = radius[:, None] + radius[None, :]
        close = np.triu(dist < reach, k=1)
        for i, j in zip(*np.nonzero(close), strict=True):
            out.append(Contact(int(i), "vehicle", f"vehicle {int(j)}"))
            out.append(Contact(int(j), "vehicle", f"vehicle {int(i)}"))
    return out
