"""Obstacles and arena walls as arrays: signed clearance and a repulsive velocity field.

Frame: local NED, metres. Obstacles are

- vertical cylinders standing on the ground: axis at ``[north, east]``, a radius, and the
  NED ``down`` coordinate of the top (``-height``); the solid extends down to the ground;
- spheres: NED centre and radius;
- the arena: an axis-aligned box ``lo``..``hi`` the swarm must stay inside. All six faces are
  walls, including the ceiling and the floor (``down = 0``), so this field must only be
  applied to airborne vehicles.

The paper (Section 2, Figure 4) calls for obstacle avoidance but gives no formula. The model
here is Khatib's repulsive potential (Khatib 1986): for each obstacle surface or wall face at
distance ``rho`` below the influence distance ``rho0``, a velocity

    v = gain * (1/rho - 1/rho0) / rho**2 * n

along the outward surface normal ``n`` (for walls, into the arena). It is zero at ``rho0``,
continuous, and grows without bound as ``rho -> 0``; ``rho`` is clamped at
``min_distance`` so the output stays finite on and inside a surface, where it pushes out
along the normal of the nearest surface. Contributions of all obstacles and faces add up.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.distance import cdist

from gcs.swarm._arrays import FloatArray, points, vector
from gcs.swarm.params import ObstacleParams

if TYPE_CHECKING:
    from spacetime.world import World

_TINY = 1e-12


def _frozen(arr: FloatArray) -> FloatArray:
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class ObstacleSet:
    """Obstacle geometry in local NED, metres (arrays are read-only copies).

    Attributes:
        cylinder_centres: ``(M, 2)`` axis positions ``[north, east]``, m.
        cylinder_radii: ``(M,)`` radii, m, > 0.
        cylinder_tops: ``(M,)`` NED ``down`` of each top (negative above ground), m.
        sphere_centres: ``(K, 3)`` NED centres, m.
        sphere_radii: ``(K,)`` radii, m, > 0.
        arena_lo: ``(3,)`` NED lower corner of the arena box (north, east, down = -ceiling),
            or None for no walls.
        arena_hi: ``(3,)`` NED upper corner, or None.
    """

    cylinder_centres: FloatArray
    cylinder_radii: FloatArray
    cylinder_tops: FloatArray
    sphere_centres: FloatArray
    sphere_radii: FloatArray
    arena_lo: FloatArray | None = None
    arena_hi: FloatArray | None = None

    def __post_init__(self) -> None:
        cc = points("cylinder_centres", np.asarray(self.cylinder_centres).reshape(-1, 2), dim=2)
        m = cc.shape[0]
        cr = vector("cylinder_radii", self.cylinder_radii, m)
        ct = vector("cylinder_tops", self.cylinder_tops, m)
        sc = points("sphere_centres", np.asarray(self.sphere_centres).reshape(-1, 3))
        sr = vector("sphere_radii", self.sphere_radii, sc.shape[0])
        for name, radii in (("cylinder_radii", cr), ("sphere_radii", sr)):
            if (radii <= 0).any():
                raise ValueError(f"{name} must all be > 0, got {radii.tolist()}")
        if (self.arena_lo is None) != (self.arena_hi is None):
            raise ValueError("arena_lo and arena_hi must both be given or both be None")
        set_ = object.__setattr__
        if self.arena_lo is not None and self.arena_hi is not None:
            lo = vector("arena_lo", self.arena_lo, 3)
            hi = vector("arena_hi", self.arena_hi, 3)
            if not (lo < hi).all():
                raise ValueError(
                    f"arena_lo {lo.tolist()} must be below arena_hi {hi.tolist()} on every axis"
                )
            set_(self, "arena_lo", _frozen(lo))
            set_(self, "arena_hi", _frozen(hi))
        set_(self, "cylinder_centres", _frozen(cc))
        set_(self, "cylinder_radii", _frozen(cr))
        set_(self, "cylinder_tops", _frozen(ct))
        set_(self, "sphere_centres", _frozen(sc))
        set_(self, "sphere_radii", _frozen(sr))

    @classmethod
    def empty(cls) -> ObstacleSet:
        """No obstacles and no walls."""
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros(0))

    @classmethod
    def from_world(cls, world: World) -> ObstacleSet:
        """The cylinders, spheres and arena walls of a validated ``World`` config."""
        cyl = world.cylinders()
        sph = world.spheres()
        return cls(
            cylinder_centres=np.array([c.center for c in cyl], dtype=float).reshape(-1, 2),
            cylinder_radii=np.array([c.radius for c in cyl], dtype=float),
            cylinder_tops=np.array([-c.height for c in cyl], dtype=float),
            sphere_centres=np.array([s.center_ned() for s in sph], dtype=float).reshape(-1, 3),
            sphere_radii=np.array([s.radius for s in sph], dtype=float),
            arena_lo=world.arena.lo_ned(),
            arena_hi=world.arena.hi_ned(),
        )

    @property
    def has_walls(self) -> bool:
        return self.arena_lo is not None


def _cylinders(p: FloatArray, obs: ObstacleSet) -> tuple[FloatArray, FloatArray]:
    """Signed distances ``(N, M)`` and outward unit normals ``(N, M, 3)`` to the cylinders."""
    ne = p[:, None, :2] - obs.cylinder_centres[None, :, :]
    r = np.sqrt(np.einsum("nmc,nmc->nm", ne, ne))
    on_axis = r <= _TINY
    radial = ne / np.where(on_axis, np.inf, r)[:, :, None]
    radial[on_axis] = (1.0, 0.0)
    dx = r - obs.cylinder_radii
    dz = obs.cylinder_tops - p[:, None, 2]  # > 0 above the top (NED down is smaller there)
    corner = (dx > 0) & (dz > 0)
    h = np.hypot(dx, dz)
    sdf = np.where(corner, h, np.maximum(dx, dz))
    safe_h = np.where(corner, h, 1.0)
    a = np.where(corner, dx / safe_h, (dx >= dz).astype(np.float64))
    b = np.where(corner, dz / safe_h, (dx < dz).astype(np.float64))
    normal = np.empty((*sdf.shape, 3))
    normal[:, :, :2] = a[:, :, None] * radial
    normal[:, :, 2] = -b
    return sdf, normal


def _spheres(p: FloatArray, obs: ObstacleSet) -> tuple[FloatArray, FloatArray]:
    """Signed distances ``(N, K)`` and outward unit normals ``(N, K, 3)`` to the spheres."""
    diff = p[:, None, :] - obs.sphere_centres[None, :, :]
    r = np.sqrt(np.einsum("nkc,nkc->nk", diff, diff))
    at_centre = r <= _TINY
    normal = diff / np.where(at_centre, np.inf, r)[:, :, None]
    normal[at_centre] = (0.0, 0.0, -1.0)  # straight up out of a sphere's centre
    return r - obs.sphere_radii, normal


def _walls(p: FloatArray, obs: ObstacleSet) -> FloatArray:
    """Distances ``(N, 6)`` to the faces lo_n, lo_e, lo_d, hi_n, hi_e, hi_d (> 0 inside)."""
    assert obs.arena_lo is not None and obs.arena_hi is not None
    return np.concatenate([p - obs.arena_lo, obs.arena_hi - p], axis=1)


_WALL_NORMALS = np.concatenate([np.eye(3), -np.eye(3)])


def _khatib(rho: FloatArray, rho0: float, params: ObstacleParams) -> FloatArray:
    # Clamping rho to [min_distance, rho0] makes the term exactly zero from rho0 on.
    inv = np.minimum(np.maximum(rho, params.min_distance), rho0)
    np.reciprocal(inv, out=inv)
    mag = inv - 1.0 / rho0
    inv *= inv
    mag *= inv
    mag *= params.gain
    return mag


def clearance(positions: ArrayLike, obstacles: ObstacleSet) -> FloatArray:
    """Signed distance ``(N,)`` in m from each position to the nearest obstacle surface or wall.

    Negative inside an obstacle or outside the arena (outside the arena the value is minus
    the largest excess over one face). ``inf`` when there are neither obstacles nor walls.
    """
    p = points("positions", positions)
    out = np.full(p.shape[0], np.inf)
    if obstacles.cylinder_radii.size:
        out = np.minimum(out, _cylinders(p, obstacles)[0].min(axis=1))
    if obstacles.sphere_radii.size:
        out = np.minimum(out, _spheres(p, obstacles)[0].min(axis=1))
    if obstacles.has_walls:
        out = np.minimum(out, _walls(p, obstacles).min(axis=1))
    return out


def obstacle_velocity(
    positions: ArrayLike, obstacles: ObstacleSet, params: ObstacleParams
) -> FloatArray:
    """Repulsive velocity ``(N, 3)`` in m/s from obstacles and walls (Khatib, see module)."""
    p = points("positions", positions)
    return _obstacle_velocity(p, obstacles, params)


# The field below is the Khatib term of ``_cylinders``/``_spheres`` written without (N, M, 3)
# temporaries: sum_m c_m (p - q_m) = p * sum_m c_m - c @ q for centres q_m. It runs every
# control period, so it skips an obstacle kind entirely when no agent is within reach.


def _cylinder_field(
    p: FloatArray, obs: ObstacleSet, params: ObstacleParams, out: FloatArray
) -> None:
    rho0 = params.influence
    centres = obs.cylinder_centres
    dn = p[:, :1] - centres[:, 0]
    de = p[:, 1:2] - centres[:, 1]
    r = np.hypot(dn, de)
    dx = r - obs.cylinder_radii
    dz = obs.cylinder_tops - p[:, 2:3]  # > 0 above the top (NED down is smaller there)
    sdf = np.maximum(dx, dz)  # exact except beyond the rim, where it is a lower bound
    if not (sdf < rho0).any():
        return
    corner = (dx > 0) & (dz > 0)
    if corner.any():
        h = np.hypot(dx, dz)
        sdf = np.where(corner, h, sdf)
        safe_h = np.where(corner, h, 1.0)
        radial = np.where(corner, dx / safe_h, dx >= dz)  # horizontal share of the normal
        up = np.where(corner, dz / safe_h, dx < dz)  # vertical share
    else:
        radial = (dx >= dz).astype(np.float64)
        up = 1.0 - radial
    mag = _khatib(sdf, rho0, params)
    push = mag * radial
    on_axis = r <= _TINY
    c = push / np.where(on_axis, np.inf, r)
    out[:, 0] += np.einsum("nm,nm->n", c, dn)
    out[:, 1] += np.einsum("nm,nm->n", c, de)
    out[:, 2] -= np.einsum("nm,nm->n", mag, up)
    if on_axis.any():
        out[:, 0] += np.where(on_axis, push, 0.0).sum(axis=1)  # push north off the axis


def _sphere_field(p: FloatArray, obs: ObstacleSet, params: ObstacleParams, out: FloatArray) -> None:
    rho0 = params.influence
    r = cdist(p, obs.sphere_centres)
    sdf = r - obs.sphere_radii
    if not (sdf < rho0).any():
        return
    mag = _khatib(sdf, rho0, params)
    at_centre = r <= _TINY
    c = mag / np.where(at_centre, np.inf, r)
    out += p * c.sum(axis=1)[:, None] - c @ obs.sphere_centres
    if at_centre.any():
        out[:, 2] -= np.where(at_centre, mag, 0.0).sum(axis=1)  # straight up out of the centre


def _obstacle_velocity(p: FloatArray, obs: ObstacleSet, params: ObstacleParams) -> FloatArray:
    out = np.zeros_like(p)
    if obs.cylinder_radii.size:
        _cylinder_field(p, obs, params, out)
    if obs.sphere_radii.size:
        _sphere_field(p, obs, params, out)
    if obs.has_walls:
        walls = _walls(p, obs)
        if walls.min() < params.wall_influence:
            out += _khatib(walls, params.wall_influence, params) @ _WALL_NORMALS
    return out
