"""The last filter before a setpoint leaves the GCS: geofence, hard separation, obstacle clearance.

Pure numpy. It never adds motion; it only removes the parts of a commanded velocity that would
take a vehicle closer to something it must not touch:

- Geofence (the arena box, shrunk by ``geofence_margin``): inside the margin band, the velocity
  component towards the nearest wall is removed. A vehicle *outside* the shrunk box is a breach:
  it is stopped (zero velocity) and reported.
- Separation: for every pair closer than ``min_separation``, the closing component of each
  vehicle's velocity along the pair's line is removed (separating motion is kept, so the pair can
  recover); both are reported.
- Obstacles: within ``obstacle_clearance`` of an obstacle surface (the signed clearance from
  ``gcs.swarm.clearance``), the component along the clearance gradient pointing into the obstacle
  is removed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from gcs.config.safety import SafetyParams
from gcs.swarm import ObstacleSet, clearance

DENSE_MAX = 48
"""Up to this many vehicles the close pairs come from the full distance matrix; above it from
one ``cKDTree`` pair query (O(N log N) instead of N^2 distances every tick)."""


def close_pairs(
    p: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Index pairs ``i < j`` (in row order) of the points ``p`` (N, 3) closer than ``radius``,
    ``p_j - p_i`` and its length for each. Both paths compute the same values the same way."""
    n = p.shape[0]
    if n <= DENSE_MAX:
        iu, ju = np.triu_indices(n, k=1)
    else:
        # distance <= radius, as a (pairs, 2) array: (0, 2) when there are none
        found = cKDTree(p).query_pairs(radius, output_type="ndarray")
        found = found[np.lexsort((found[:, 1], found[:, 0]))]
        iu = found[:, 0].astype(np.intp)
        ju = found[:, 1].astype(np.intp)
    diff = p[ju] - p[iu]
    dist = np.linalg.norm(diff, axis=1)
    close = dist < radius
    return iu[close], ju[close], diff[close], dist[close]


@dataclass(frozen=True)
class SafetyResult:
    """Filtered velocities and who was touched, by vehicle index."""

    velocity: np.ndarray
    geofence_breach: tuple[int, ...] = ()
    too_close: tuple[tuple[int, int], ...] = ()
    near_obstacle: tuple[int, ...] = ()
    fence_limited: tuple[int, ...] = ()


def _as_n3(name: str, a: np.ndarray, n: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or (n is not None and arr.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    return arr


def safety_filter(
    positions: np.ndarray,
    velocity: np.ndarray,
    active: np.ndarray,
    obstacles: ObstacleSet,
    arena_lo: np.ndarray,
    arena_hi: np.ndarray,
    params: SafetyParams,
) -> SafetyResult:
    """Remove the unsafe components of ``velocity`` (N, 3) for vehicles at ``positions`` (N, 3).

    Only ``active`` vehicles (N,) bool are filtered, but every vehicle with a known position
    counts as something the others must keep away from. Each rule is a half-space ``v . n <= 0``
    on one vehicle's velocity (``n`` outward through a fence band, towards a too-close partner, or
    into an obstacle); a vehicle's velocity is projected onto all of its half-spaces at once
    (cyclic projection, which never lengthens it), and stopped outright if that has not
    converged, which satisfies every rule.
    """
    p = _as_n3("positions", positions)
    n = p.shape[0]
    v = _as_n3("velocity", velocity, n).copy()
    act = np.asarray(active, dtype=bool)
    if act.shape != (n,):
        raise ValueError(f"active must have shape ({n},), got {act.shape}")
    normals: list[list[np.ndarray]] = [[] for _ in range(n)]

    lo = np.asarray(arena_lo, dtype=float) + params.geofence_margin
    hi = np.asarray(arena_hi, dtype=float) - params.geofence_margin
    hi = hi.copy()
    hi[2] = np.inf  # NED: the ground is where vehicles take off and land, not a fence
    breach = act & np.any((p < lo - 1e-9) | (p > hi + 1e-9), axis=1)
    band = params.geofence_margin
    eye = np.eye(3)
    fence_rows = []
    for k in np.flatnonzero(act & ~breach):
        for axis in range(3):
            if p[k, axis] < lo[axis] + band:
                normals[k].append(-eye[axis])
                fence_rows.append(int(k))
            if p[k, axis] > hi[axis] - band:
                normals[k].append(eye[axis])
                fence_rows.append(int(k))

    pairs: list[tuple[int, int]] = []
    if n > 1:
        iu, ju, diffs, dists = close_pairs(p, params.min_separation)
        for i, j, dij, d in zip(iu, ju, diffs, dists, strict=True):
            pairs.append((int(i), int(j)))
            # Coincident vehicles have no direction between them: pick one, deterministically.
            u = dij / d if d > 1e-9 else np.array([1.0, 0.0, 0.0])
            normals[i].append(u)
            normals[j].append(-u)

    near: list[int] = []
    if params.obstacle_clearance > 0:
        c = clearance(p, obstacles)
        idx = np.flatnonzero(act & ~breach & (c < params.obstacle_clearance))
        if idx.size:
            grad = _clearance_gradient(p[idx], obstacles)
            for row, k in enumerate(idx):
                gn = float(np.linalg.norm(grad[row]))
                if gn > 1e-9:
                    normals[k].append(-grad[row] / gn)
                    near.append(int(k))

    limited = set()
    for k in np.flatnonzero(act):
        if breach[k]:
            v[k] = 0.0
        elif normals[k] and _project(v, int(k), normals[k]):
            limited.add(int(k))

    return SafetyResult(
        velocity=v,
        geofence_breach=tuple(int(i) for i in np.flatnonzero(breach)),
        too_close=tuple(pairs),
        near_obstacle=tuple(near),
        fence_limited=tuple(sorted(set(fence_rows) & limited)),
    )


def _project(v: np.ndarray, k: int, normals: list[np.ndarray], sweeps: int = 16) -> bool:
    """Project ``v[k]`` onto ``{x : x . n <= 0 for every n}``; True if it changed."""
    changed = False
    for _ in range(sweeps):
        moved = False
        for nrm in normals:
            out = float(v[k] @ nrm)
            if out > 1e-12:
                v[k] -= out * nrm
                moved = changed = True
        if not moved:
            return changed
    if any(float(v[k] @ nrm) > 1e-9 for nrm in normals):
        v[k] = 0.0
    return True


def _clearance_gradient(p: np.ndarray, obstacles: ObstacleSet, h: float = 1e-3) -> np.ndarray:
    """Central-difference gradient of the clearance field at points ``p`` (M, 3)."""
    m = p.shape[0]
    offsets = np.vstack([np.eye(3) * h, -np.eye(3) * h])  # (6, 3)
    probes = (p[:, None, :] + offsets[None, :, :]).reshape(-1, 3)
    c = clearance(probes, obstacles).reshape(m, 6)
    return (c[:, :3] - c[:, 3:]) / (2 * h)
