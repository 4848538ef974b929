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
same neighbours up to ties between equal distances (which of two equally distant agents
is kept when only one fits is unspecified).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

from gcs.swarm._arrays import FloatArray, non_negative, points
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


def _select(d2: FloatArray, k: int, d_com: float) -> NDArray[np.bool_]:
    """``(N, N)`` mask of each row's ``k`` smallest entries below ``d_com**2`` (diagonal inf)."""
    n = d2.shape[0]
    close = d2 < d_com * d_com
    if k >= n - 1:
        return close
    mask = np.zeros((n, n), dtype=bool)
    mask[np.arange(n)[:, None], np.argpartition(d2, k - 1, axis=1)[:, :k]] = True
    mask &= close
    return mask


def _squared_distances(p: FloatArray) -> FloatArray:
    d2 = cdist(p, p, "sqeuclidean")
    d2.flat[:: p.shape[0] + 1] = np.inf
    return d2


def _tree(p: FloatArray, k: int, d_com: float) -> tuple[NDArray[np.intp], FloatArray]:
    n = p.shape[0]
    dist, idx = cKDTree(p).query(p, k=k + 1, distance_upper_bound=d_com)
    dist = np.asarray(dist, dtype=np.float64).reshape(n, k + 1)
    idx = np.asarray(idx, dtype=np.intp).reshape(n, k + 1)
    own = np.arange(n)
    if (idx[:, 0] == own).all():
        idx, dist = idx[:, 1:], dist[:, 1:]
    else:
        # With coincident agents the agent itself can be in any column (or absent): a stable
        # sort moves its column last, then the last column is dropped.
        order = np.argsort(idx == own[:, None], axis=1, kind="stable")[:, :k]
        idx = np.take_along_axis(idx, order, axis=1)
        dist = np.take_along_axis(dist, order, axis=1)
    far = ~(dist < d_com)
    idx[far] = n
    dist[far] = np.inf
    return idx, dist


def _dense_lists(p: FloatArray, k: int, d_com: float) -> tuple[NDArray[np.intp], FloatArray]:
    n = p.shape[0]
    d2 = _squared_distances(p)
    idx = np.argsort(d2, axis=1, kind="stable")[:, :k]
    dist = np.sqrt(np.take_along_axis(d2, idx, axis=1))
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
    find = _dense_lists if n <= DENSE_MAX else _tree
    idx, dist = find(p, k, params.d_com)
    valid = idx < n
    own = np.arange(n)[:, None]
    safe_idx = np.where(valid, idx, own)
    diff = p[safe_idx] - p[:, None, :]
    # Missing neighbours have distance inf, so their unit vector comes out zero.
    unit = diff / np.where(dist > COINCIDENT, dist, np.inf)[:, :, None]
    coincident = dist <= COINCIDENT
    if coincident.any():
        sign = np.sign(safe_idx - own).astype(np.float64)
        unit[coincident] = sign[coincident][:, None] * _SEPARATION_AXIS
    return Neighbourhood(index=idx, valid=valid, distance=dist, unit=unit)


def neighbour_indices(positions: ArrayLike, params: BoidsParams) -> list[list[int]]:
    """For each agent, the indices of its topological neighbours, nearest first."""
    nb = neighbourhood(positions, params)
    return [row[ok].tolist() for row, ok in zip(nb.index, nb.valid, strict=True)]


@dataclass(frozen=True, eq=False)
class Pairs:
    """Neighbour pairs laid out for summing ``sum_j f(d_ij) e_ij`` over each neighbourhood.

    Small swarms use dense ``(N, N)`` matrices (the sum becomes two matrix products), larger
    ones the ``(N, k)`` lists of a ``Neighbourhood``. ``dist`` is finite everywhere: entries
    that are not neighbours hold ``fill``, and contribute nothing whatever ``f`` is there.
    """

    dist: FloatArray
    positions: FloatArray  # any translate of the agents' positions
    inv: FloatArray | None = None  # dense: 1/d_ij on neighbour pairs, else 0
    north: FloatArray | None = None  # dense: sign(j - i) on coincident pairs, else 0
    unit: FloatArray | None = None  # lists: unit vectors (N, k, 3)

    def sum(self, f: FloatArray) -> FloatArray:
        """``(N, 3)``: ``sum_j f_ij e_ij`` with ``f`` shaped like ``dist``."""
        if self.unit is not None:
            return np.einsum("nk,nkc->nc", f, self.unit)
        assert self.inv is not None
        q = f * self.inv
        # sum_j q_ij (p_j - p_i) = (Q p)_i - p_i sum_j q_ij
        out = q @ self.positions - self.positions * q.sum(axis=1)[:, None]
        if self.north is not None:
            out[:, 0] += (f * self.north).sum(axis=1)
        return out


def pairs(p: FloatArray, params: BoidsParams, fill: float) -> Pairs:
    """The neighbour pairs of ``p`` (validated ``(N, 3)``), non-neighbours at distance ``fill``."""
    n = p.shape[0]
    k = min(params.neighbours, n - 1)
    if n > DENSE_MAX:
        nb = _neighbourhood(p, params)
        return Pairs(dist=np.where(nb.valid, nb.distance, fill), positions=p, unit=nb.unit)
    if k <= 0:
        return Pairs(dist=np.zeros((n, 0)), positions=p, unit=np.zeros((n, 0, 3)))
    d2 = _squared_distances(p)
    mask = _select(d2, k, params.d_com)
    d = np.sqrt(d2)
    north = None
    apart = mask
    if (d2 <= COINCIDENT * COINCIDENT).any():
        apart = mask & (d > COINCIDENT)
        own = np.arange(n)
        north = np.where(mask & ~apart, np.sign(own[None, :] - own[:, None]), 0.0)
    inv = np.divide(1.0, d, out=np.zeros_like(d), where=apart)
    # The sums only use differences p_j - p_i; centring keeps the matrix products free of
    # cancellation far from the origin.
    centred = p - p.mean(axis=0)
    return Pairs(dist=np.where(mask, d, fill), positions=centred, inv=inv, north=north)


def _boids_from(pr: Pairs, d0: float, k_coh: float, k_rep: float) -> FloatArray:
    d = pr.dist
    return pr.sum(np.where(d > d0, k_coh * (d - d0), -k_rep * (d0 - d)))


def _gains(k_coh: float, k_rep: float) -> tuple[float, float]:
    return non_negative("k_coh", k_coh), non_negative("k_rep", k_rep)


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
    return _boids_from(pairs(p, params, params.d0), params.d0, kc, kr)
