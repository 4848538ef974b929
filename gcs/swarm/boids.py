"""The Boids cohesion/repulsion term over topological neighbours (paper Section 2.1, eqs 1-3).

Reading of the paper (the printed eqs 1-2 lost a sign and parentheses, see the notes):

- eq 1, cohesion for ``d0 < d_ij < d_com``: ``v_ij = k_coh * (d_ij - d0) / d_ij * (p_j - p_i)``
- eq 2, repulsion for ``d_ij < d0``: ``v_ij = k_rep * (d0 - d_ij) / d_ij * (p_i - p_j)``
- no interaction for ``d_ij >= d_com``
- eq 3: ``u_i = sum_{j in N_i} v_ij`` where ``N_i`` is topological: the ``neighbours``
  nearest agents, keeping only those closer than ``d_com``. The relation is not symmetric.

Both cases are written as ``g(d_ij) * e_ij`` with ``e_ij`` the unit vector from ``i`` to ``j``,
which is bounded for every distance. For coincident agents (``d_ij <= COINCIDENT``) ``e_ij``
is ``sign(j - i)`` times north: a deterministic, antisymmetric choice, so a coincident pair is
pushed apart along the north axis, the lower index southwards.

Neighbours come from one ``scipy.spatial.cKDTree`` query for the whole swarm
(``k + 1`` nearest with ``distance_upper_bound = d_com``), O(N log N). Small swarms use a
dense distance matrix instead, which is faster below a few dozen agents and picks the
same neighbours up to ties between equal distances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from gcs.swarm._arrays import FloatArray, points
from gcs.swarm.params import BoidsParams

COINCIDENT = 1e-9
"""Distance (m) at or below which two agents count as coincident."""

DENSE_MAX = 48
"""Largest swarm for which the dense distance matrix is used instead of the k-d tree."""

_SEPARATION_AXIS = np.array([1.0, 0.0, 0.0])


@dataclass(frozen=True, eq=False)
class Neighbourhood:
    """The topological neighbours of every agent, padded to a fixed count ``k``.

    Attributes:
        index: ``(N, k)`` neighbour indices; ``N`` where there is no neighbour.
        valid: ``(N, k)`` True where ``index`` is a real neighbour closer than ``d_com``.
        distance: ``(N, k)`` distances in m, ``inf`` where not valid.
        unit: ``(N, k, 3)`` unit vectors from the agent towards each neighbour, zero where
            not valid, the deterministic separation axis for coincident agents.
    """

    index: NDArray[np.intp]
    valid: NDArray[np.bool_]
    distance: FloatArray
    unit: FloatArray


def _dense(p: FloatArray, k: int, d_com: float) -> tuple[NDArray[np.intp], FloatArray]:
    n = p.shape[0]
    diff = p[None, :, :] - p[:, None, :]
    d2 = np.einsum("ijc,ijc->ij", diff, diff)
    d2[np.diag_indices(n)] = np.inf
    idx = np.argsort(d2, axis=1, kind="stable")[:, :k]
    dist = np.sqrt(np.take_along_axis(d2, idx, axis=1))
    far = dist >= d_com
    idx[far] = n
    dist[far] = np.inf
    return idx, dist


def _tree(p: FloatArray, k: int, d_com: float) -> tuple[NDArray[np.intp], FloatArray]:
    n = p.shape[0]
    dist, idx = cKDTree(p).query(p, k=k + 1, distance_upper_bound=d_com)
    dist = np.asarray(dist, dtype=np.float64).reshape(n, k + 1)
    idx = np.asarray(idx, dtype=np.intp).reshape(n, k + 1)
    # The agent itself is usually column 0, but with coincident agents it can be anywhere
    # (or absent): a stable sort moves its column last, then the last column is dropped.
    is_self = idx == np.arange(n)[:, None]
    order = np.argsort(is_self, axis=1, kind="stable")[:, :k]
    idx = np.take_along_axis(idx, order, axis=1)
    dist = np.take_along_axis(dist, order, axis=1)
    far = ~(dist < d_com)
    idx[far] = n
    dist[far] = np.inf
    return idx, dist


def neighbourhood(positions: ArrayLike, params: BoidsParams) -> Neighbourhood:
    """Topological neighbours (eq 3's ``N_i``) of every agent in ``positions`` ``(N, 3)``, m."""
    p = points("positions", positions)
    return _neighbourhood(p, params)


def _neighbourhood(p: FloatArray, params: BoidsParams) -> Neighbourhood:
    n = p.shape[0]
    k = min(params.neighbours, n - 1)
    if k <= 0:
        return Neighbourhood(
            index=np.zeros((n, 0), dtype=np.intp),
            valid=np.zeros((n, 0), dtype=bool),
            distance=np.zeros((n, 0)),
            unit=np.zeros((n, 0, 3)),
        )
    idx, dist = _dense(p, k, params.d_com) if n <= DENSE_MAX else _tree(p, k, params.d_com)
    valid = idx < n
    own = np.arange(n)[:, None]
    safe_idx = np.where(valid, idx, own)
    diff = p[safe_idx] - p[:, None, :]
    coincident = valid & (dist <= COINCIDENT)
    scale = np.where(valid & ~coincident, dist, np.inf)
    unit = diff / scale[:, :, None]
    if coincident.any():
        sign = np.sign(safe_idx - own).astype(np.float64)
        unit[coincident] = sign[coincident][:, None] * _SEPARATION_AXIS
        dist = np.where(coincident, 0.0, dist)
    return Neighbourhood(index=idx, valid=valid, distance=dist, unit=unit)


def neighbour_indices(positions: ArrayLike, params: BoidsParams) -> list[list[int]]:
    """For each agent, the indices of its topological neighbours, nearest first."""
    nb = neighbourhood(positions, params)
    return [row[ok].tolist() for row, ok in zip(nb.index, nb.valid, strict=True)]


def _boids_from(nb: Neighbourhood, d0: float, k_coh: float, k_rep: float) -> FloatArray:
    d = np.where(nb.valid, nb.distance, d0)
    gain = np.where(d > d0, k_coh * (d - d0), -k_rep * (d0 - d))
    return np.einsum("nk,nkc->nc", gain, nb.unit)


def _gains(k_coh: float, k_rep: float) -> tuple[float, float]:
    kc, kr = float(k_coh), float(k_rep)
    for name, v in (("k_coh", kc), ("k_rep", kr)):
        if not (np.isfinite(v) and v >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    return kc, kr


def boids_velocity(
    positions: ArrayLike, params: BoidsParams, k_coh: float, k_rep: float
) -> FloatArray:
    """Eq 3: the Boids velocity ``u_i`` of every agent, m/s.

    Args:
        positions: ``(N, 3)`` agent positions, m (any Cartesian frame, e.g. NED).
        params: ``d0``, ``d_com`` and the neighbourhood size.
        k_coh: cohesion gain of eq 1, 1/s.
        k_rep: repulsion gain of eq 2, 1/s.

    Returns:
        ``(N, 3)`` velocities, finite for every finite input including coincident agents.
    """
    p = points("positions", positions)
    kc, kr = _gains(k_coh, k_rep)
    return _boids_from(_neighbourhood(p, params), params.d0, kc, kr)
