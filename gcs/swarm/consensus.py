"""Distributed average consensus (paper eq 7) and the weight matrices it runs on.

Eq 7 is printed garbled; the standard form is used:

    x_i(k+1) = x_i(k) + eps * sum_{j in N_i} w_ij * (x_j(k) - x_i(k))

i.e. ``x <- x + eps * (W - diag(W 1)) x``. With symmetric non-negative weights the sum of
``x`` is preserved, and on a connected graph ``x`` converges to the average of ``x(0)``
whenever ``0 < eps < 1 / max_i sum_j w_ij`` (``max_stable_eps``). On a disconnected graph
each connected component converges to its own average instead.

Weight builders (all symmetric, zero diagonal, zero off the graph):

- ``uniform_weights``: ``w_ij = 1`` on every edge.
- ``distance_weights``: ``w_ij = scale / (scale + d_ij)``: near neighbours count more.
- ``metropolis_weights``: ``w_ij = 1 / (1 + max(deg_i, deg_j))``; stable with ``eps = 1``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from gcs.swarm._arrays import FloatArray, points, positive


def _adjacency(adjacency: ArrayLike) -> NDArray[np.bool_]:
    a = np.asarray(adjacency)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"adjacency must have shape (N, N), got {a.shape}")
    if a.dtype != np.bool_:
        raise ValueError(f"adjacency must be a bool matrix, got dtype {a.dtype}")
    if not (a == a.T).all():
        raise ValueError("adjacency must be symmetric (an undirected graph)")
    out = a.copy()
    np.fill_diagonal(out, False)
    return out


def adjacency_from_positions(positions: ArrayLike, d_com: float) -> NDArray[np.bool_]:
    """``(N, N)`` bool: agents closer than ``d_com`` (m) communicate; no self-loops."""
    p = points("positions", positions)
    radius = positive("d_com", d_com)
    n = p.shape[0]
    out = np.zeros((n, n), dtype=bool)
    if n < 2:
        return out
    pairs = cKDTree(p).query_pairs(radius, output_type="ndarray")
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        close = np.linalg.norm(p[i] - p[j], axis=1) < radius
        out[i[close], j[close]] = True
        out[j[close], i[close]] = True
    return out


def uniform_weights(adjacency: ArrayLike) -> FloatArray:
    """``w_ij = 1`` on every edge of ``adjacency`` ``(N, N)``."""
    return _adjacency(adjacency).astype(np.float64)


def distance_weights(adjacency: ArrayLike, positions: ArrayLike, scale: float) -> FloatArray:
    """``w_ij = scale / (scale + d_ij)`` on every edge; ``scale`` in m, positions ``(N, 3)``."""
    a = _adjacency(adjacency)
    p = points("positions", positions, count=a.shape[0])
    s = positive("scale", scale)
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    return np.where(a, s / (s + d), 0.0)


def metropolis_weights(adjacency: ArrayLike) -> FloatArray:
    """Metropolis-Hastings weights ``w_ij = 1 / (1 + max(deg_i, deg_j))`` on every edge."""
    a = _adjacency(adjacency)
    deg = a.sum(axis=1)
    return np.where(a, 1.0 / (1.0 + np.maximum(deg[:, None], deg[None, :])), 0.0)


def _weights(weights: ArrayLike) -> FloatArray:
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 2 or w.shape[0] != w.shape[1]:
        raise ValueError(f"weights must have shape (N, N), got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError("weights must be finite and >= 0")
    return w


def max_stable_eps(weights: ArrayLike) -> float:
    """The bound ``1 / max_i sum_j w_ij`` below which eq 7 converges (inf with no edges)."""
    w = _weights(weights)
    off = w - np.diag(np.diag(w))
    top = float(off.sum(axis=1).max()) if w.size else 0.0
    return np.inf if top == 0.0 else 1.0 / top


def _state(x: ArrayLike, n: int) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim not in (1, 2) or arr.shape[0] != n:
        raise ValueError(f"x must have shape ({n},) or ({n}, D), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError("x contains NaN or infinite values")
    return arr


def _laplacian_step(x: FloatArray, w: FloatArray, eps: float) -> FloatArray:
    # sum_j w_ij (x_j - x_i) = (W x)_i - (sum_j w_ij) x_i; the diagonal of W cancels out.
    row = w.sum(axis=1)
    drift = w @ x - (row[:, None] * x if x.ndim == 2 else row * x)
    return x + eps * drift


def consensus_step(x: ArrayLike, weights: ArrayLike, eps: float) -> FloatArray:
    """One step of eq 7 on ``x`` ``(N,)`` or ``(N, D)`` with ``weights`` ``(N, N)``."""
    w = _weights(weights)
    return _laplacian_step(_state(x, w.shape[0]), w, positive("eps", eps))


def run_consensus(x0: ArrayLike, weights: ArrayLike, eps: float, steps: int) -> FloatArray:
    """``steps`` iterations of eq 7 from ``x0``; returns the final state, same shape."""
    w = _weights(weights)
    x = _state(x0, w.shape[0])
    e = positive("eps", eps)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"steps must be an int >= 0, got {steps!r}")
    for _ in range(steps):
        x = _laplacian_step(x, w, e)
    return x
