"""The safety filter's close pairs: the ``cKDTree`` path for big swarms finds exactly the pairs,
vectors and distances of the full distance matrix, in the same order, and so the same setpoints.
"""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.config.safety import SafetyParams
from gcs.mission import safety
from gcs.mission.safety import DENSE_MAX, close_pairs, safety_filter
from gcs.swarm import ObstacleSet

PARAMS = SafetyParams()


def dense(p: np.ndarray, radius: float) -> tuple[np.ndarray, ...]:
    """The full-matrix computation the filter always did."""
    diff = p[None, :, :] - p[:, None, :]
    dist = np.linalg.norm(diff, axis=2)
    iu, ju = np.triu_indices(p.shape[0], k=1)
    close = dist[iu, ju] < radius
    return iu[close], ju[close], diff[iu[close], ju[close]], dist[iu[close], ju[close]]


def swarm(seed: int, n: int, spread: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-spread, spread, size=(n, 3))
    # some exact repeats and near-misses at the separation distance
    p[n // 3] = p[0]
    p[n // 2] = p[1] + np.array([PARAMS.min_separation, 0.0, 0.0])
    p[n // 2 + 1] = p[2] + np.array([PARAMS.min_separation * (1 - 1e-12), 0.0, 0.0])
    return p


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(DENSE_MAX + 1, 300), st.floats(0.5, 6.0))
@example(0, DENSE_MAX + 1, 0.5)
def test_the_tree_finds_what_the_matrix_finds(seed: int, n: int, spread: float) -> None:
    p = swarm(seed, n, spread)
    got = close_pairs(p, PARAMS.min_separation)
    want = dense(p, PARAMS.min_separation)
    assert len(got[0]) > 0
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(DENSE_MAX + 1, 150))
def test_the_filter_is_bit_for_bit_the_same_on_either_path(seed: int, n: int) -> None:
    p = swarm(seed, n, 3.0)
    rng = np.random.default_rng(seed + 1)
    v = rng.normal(size=(n, 3))
    lo, hi = np.array([-4.0, -4.0, -3.5]), np.array([4.0, 4.0, 0.0])
    args = (p, v, np.ones(n, dtype=bool), ObstacleSet.empty(), lo, hi, PARAMS)
    tree = safety_filter(*args)
    old = safety.DENSE_MAX
    try:
        safety.DENSE_MAX = n  # the same swarm through the full matrix
        full = safety_filter(*args)
    finally:
        safety.DENSE_MAX = old
    assert tree.too_close == full.too_close and len(tree.too_close) > 0
    np.testing.assert_array_equal(tree.velocity, full.velocity)
    assert tree.fence_limited == full.fence_limited


def test_a_large_swarm_with_no_close_pair_gets_empty_index_arrays() -> None:
    n = DENSE_MAX + 5
    p = np.zeros((n, 3))
    p[:, 0] = 10.0 * np.arange(n)  # 10 m apart on a line
    iu, ju, diff, dist = close_pairs(p, 1.0)
    assert iu.shape == ju.shape == (0,) and iu.dtype == ju.dtype == np.intp
    assert diff.shape == (0, 3) and dist.shape == (0,)
