"""Average consensus (eq 7) with uniform, distance and Metropolis weights."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.swarm import (
    adjacency_from_positions,
    consensus_step,
    distance_weights,
    max_stable_eps,
    metropolis_weights,
    run_consensus,
    uniform_weights,
)

N = 8
RNG_POS = np.random.default_rng(3).uniform(-2.0, 2.0, size=(N, 3))


def ring(n: int) -> np.ndarray:
    a = np.zeros((n, n), dtype=bool)
    i = np.arange(n)
    a[i, (i + 1) % n] = a[(i + 1) % n, i] = True
    return a


def ring_with_chords(n: int, seed: int) -> np.ndarray:
    extra = np.random.default_rng(seed).random((n, n)) > 0.7
    a = ring(n) | extra | extra.T
    np.fill_diagonal(a, False)
    return a


def two_rings(n: int) -> np.ndarray:
    a = np.zeros((n, n), dtype=bool)
    h = n // 2
    a[:h, :h] = ring(h)
    a[h:, h:] = ring(n - h)
    return a


BUILDERS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "uniform": uniform_weights,
    "distance": lambda a: distance_weights(a, RNG_POS, scale=1.0),
    "metropolis": metropolis_weights,
}

values = arrays(np.float64, (N, 2), elements=st.floats(-100.0, 100.0))


@pytest.mark.parametrize("kind", BUILDERS)
@given(x0=values, seed=st.integers(0, 2**32 - 1))
def test_converges_to_the_mean_on_a_connected_graph(kind: str, x0: np.ndarray, seed: int) -> None:
    w = BUILDERS[kind](ring_with_chords(N, seed))
    eps = 1.0 if kind == "metropolis" else 0.9 * max_stable_eps(w)
    x = run_consensus(x0, w, eps, 400)
    np.testing.assert_allclose(x, np.broadcast_to(x0.mean(axis=0), x.shape), atol=1e-6)


@pytest.mark.parametrize("kind", BUILDERS)
@given(x0=values)
def test_components_keep_their_own_means_when_disconnected(kind: str, x0: np.ndarray) -> None:
    # Make the two halves' means differ so the global mean is unreachable.
    x0 = x0.copy()
    x0[: N // 2] += 1000.0
    w = BUILDERS[kind](two_rings(N))
    eps = 1.0 if kind == "metropolis" else 0.9 * max_stable_eps(w)
    x = run_consensus(x0, w, eps, 400)
    for part in (slice(0, N // 2), slice(N // 2, N)):
        np.testing.assert_allclose(
            x[part], np.broadcast_to(x0[part].mean(axis=0), x[part].shape), atol=1e-6
        )
    assert np.abs(x - x0.mean(axis=0)).max() > 100.0


@pytest.mark.parametrize("kind", BUILDERS)
@given(x0=arrays(np.float64, N, elements=st.floats(-100.0, 100.0)))
def test_one_step_preserves_the_sum(kind: str, x0: np.ndarray) -> None:
    w = BUILDERS[kind](ring(N))
    x1 = consensus_step(x0, w, 0.5 * max_stable_eps(w))
    assert x1.sum() == pytest.approx(x0.sum(), abs=1e-9)


def test_too_large_eps_diverges() -> None:
    w = uniform_weights(ring(N))
    x0 = np.arange(N, dtype=float)
    x = run_consensus(x0, w, 3.0 * max_stable_eps(w), 100)
    assert np.abs(x).max() > 1e6


def test_metropolis_rows_sum_below_one() -> None:
    w = metropolis_weights(ring(N) | two_rings(N))
    assert (w.sum(axis=1) < 1.0).all()
    np.testing.assert_array_equal(w, w.T)


@given(seed=st.integers(0, 2**32 - 1), d_com=st.floats(0.5, 3.0))
def test_adjacency_from_positions_matches_pairwise_distances(seed: int, d_com: float) -> None:
    p = np.random.default_rng(seed).uniform(-3.0, 3.0, size=(12, 3))
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    expected = d < d_com
    np.fill_diagonal(expected, False)
    np.testing.assert_array_equal(adjacency_from_positions(p, d_com), expected)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: uniform_weights(np.zeros((2, 3), dtype=bool)), "adjacency must have shape"),
        (lambda: uniform_weights(np.zeros((2, 2))), "adjacency must be a bool"),
        (lambda: uniform_weights(np.triu(np.ones((3, 3), dtype=bool))), "symmetric"),
        (lambda: distance_weights(ring(4), np.zeros((3, 3)), 1.0), "positions must have shape"),
        (lambda: run_consensus(np.zeros(3), uniform_weights(ring(4)), 0.1, 5), "x must have"),
        (lambda: run_consensus(np.zeros(4), uniform_weights(ring(4)), 0.0, 5), "eps"),
        (lambda: run_consensus(np.zeros(4), uniform_weights(ring(4)), 0.1, -1), "steps"),
        (lambda: consensus_step(np.zeros(4), -np.ones((4, 4)), 0.1), "weights must be"),
    ],
)
def test_bad_input_names_the_argument(call: Callable[[], object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()
