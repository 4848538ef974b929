"""Boids term (eqs 1-3): equilibrium at d0, bounded repulsion, invariances, neighbours."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.swarm import BoidsParams, boids_velocity, neighbour_indices
from gcs.swarm import boids as boids_mod

PARAMS = BoidsParams(d0=1.0, d_com=4.0, neighbours=6)
T = 0.1


def simulate(p: np.ndarray, k_coh: float, k_rep: float, steps: int) -> np.ndarray:
    for _ in range(steps):
        p = p + T * boids_velocity(p, PARAMS, k_coh, k_rep)
    return p


unit_vectors = arrays(np.float64, 3, elements=st.floats(-1, 1)).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


@given(
    distance=st.one_of(st.just(0.0), st.floats(0.0, PARAMS.d_com - 1e-3)),
    direction=unit_vectors,
    k_coh=st.floats(0.5, 2.0),
    k_rep=st.floats(0.5, 2.0),
)
def test_two_agents_settle_at_d0(
    distance: float, direction: np.ndarray, k_coh: float, k_rep: float
) -> None:
    u = direction / np.linalg.norm(direction)
    base = np.array([1.0, -2.0, 3.0])
    p = simulate(np.array([base, base + distance * u]), k_coh, k_rep, 150)
    assert abs(np.linalg.norm(p[1] - p[0]) - PARAMS.d0) < 1e-4


def test_two_agents_beyond_d_com_do_not_interact() -> None:
    p = np.array([[0.0, 0.0, 0.0], [PARAMS.d_com + 0.01, 0.0, 0.0]])
    assert np.array_equal(boids_velocity(p, PARAMS, 1.0, 1.0), np.zeros((2, 3)))


def pair_energy(p: np.ndarray, k_rep: float) -> float:
    d = np.array([np.linalg.norm(p[i] - p[j]) for i, j in itertools.combinations(range(len(p)), 2)])
    return float(0.5 * k_rep * np.sum(np.clip(PARAMS.d0 - d, 0.0, None) ** 2))


def min_distance(p: np.ndarray) -> float:
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    return float(d[np.triu_indices(len(p), 1)].min())


def spread_swarm(seed: int, n: int, half_width: float, min_sep: float) -> np.ndarray:
    """``n`` random agents in a cube, rejecting draws with a pair closer than ``min_sep``."""
    rng = np.random.default_rng(seed)
    while True:
        p = rng.uniform(-half_width, half_width, size=(n, 3))
        if min_distance(p) > min_sep:
            return p


@given(seed=st.integers(0, 2**32 - 1), k_rep=st.floats(0.2, 2.0))
def test_repulsion_keeps_agents_apart(seed: int, k_rep: float) -> None:
    # With every agent a neighbour of every other (7 agents, 6 neighbours), repulsion alone
    # is gradient descent on sum (k_rep/2)(d0 - d)^2, so no pair can get closer than
    # d0 - sqrt(2 E(0) / k_rep).
    start = spread_swarm(seed, 7, 1.0, 0.4 * PARAMS.d0)
    bound = PARAMS.d0 - np.sqrt(2.0 * pair_energy(start, k_rep) / k_rep)
    p = start
    for _ in range(60):
        p = p + 0.05 * boids_velocity(p, PARAMS, 0.0, k_rep)
        assert min_distance(p) >= min(bound, min_distance(start)) - 1e-9


# A coincident crowd spreads along one axis; a long line spreads slowly from its middle.
@pytest.mark.parametrize(("n", "spread"), [(2, 0.99), (3, 0.95), (7, 0.9), (60, 0.15)])
def test_coincident_agents_are_finite_and_separate(n: int, spread: float) -> None:
    p = np.zeros((n, 3))
    u = boids_velocity(p, PARAMS, 1.0, 1.0)
    assert np.isfinite(u).all()
    assert np.abs(u).max() > 0
    p = simulate(p, 0.0, 1.0, 200)
    assert np.isfinite(p).all()
    assert min_distance(p) > spread * PARAMS.d0


def generic(p: np.ndarray) -> bool:
    """No ties in any agent's distance ranking and no distance at d_com or coincident."""
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    np.fill_diagonal(d, np.inf)
    s = np.sort(d, axis=1)[:, : PARAMS.neighbours + 1]
    finite = s[np.isfinite(s)]
    return bool(
        (np.diff(s, axis=1) > 1e-6).all()
        and (np.abs(finite - PARAMS.d_com) > 1e-6).all()
        and (finite > 1e-3).all()
    )


# Random draws from a seeded generator: hypothesis's own floats tie distances too often for
# the neighbour ranking to be well defined, which invariance needs.
swarms = st.builds(
    lambda seed, n: np.random.default_rng(seed).uniform(-3.0, 3.0, size=(n, 3)),
    st.integers(0, 2**32 - 1),
    st.integers(2, 12),
)


@given(p=swarms, shift=arrays(np.float64, 3, elements=st.floats(-100.0, 100.0)))
def test_translation_invariant(p: np.ndarray, shift: np.ndarray) -> None:
    assume(generic(p) and generic(p + shift))
    a = boids_velocity(p, PARAMS, 0.7, 1.3)
    b = boids_velocity(p + shift, PARAMS, 0.7, 1.3)
    np.testing.assert_allclose(a, b, atol=1e-8)


@given(p=swarms, data=st.data())
def test_permutation_equivariant(p: np.ndarray, data: st.DataObject) -> None:
    assume(generic(p))
    perm = np.array(data.draw(st.permutations(range(len(p)))))
    a = boids_velocity(p, PARAMS, 0.7, 1.3)
    b = boids_velocity(p[perm], PARAMS, 0.7, 1.3)
    np.testing.assert_allclose(a[perm], b, atol=1e-9)


@given(p=swarms)
def test_neighbours_are_the_nearest_within_d_com(p: np.ndarray) -> None:
    assume(generic(p))
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    np.fill_diagonal(d, np.inf)
    for i, got in enumerate(neighbour_indices(p, PARAMS)):
        order = [j for j in np.argsort(d[i]) if d[i, j] < PARAMS.d_com][: PARAMS.neighbours]
        assert got == order


def test_tree_and_dense_paths_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(7)
    p = rng.uniform(-6.0, 6.0, size=(40, 3))
    dense = boids_velocity(p, PARAMS, 0.8, 1.1)
    monkeypatch.setattr(boids_mod, "DENSE_MAX", 0)
    tree = boids_velocity(p, PARAMS, 0.8, 1.1)
    np.testing.assert_allclose(dense, tree, atol=1e-12)


def test_tree_path_handles_many_coincident_agents(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(boids_mod, "DENSE_MAX", 0)
    p = np.zeros((20, 3))
    nbs = neighbour_indices(p, PARAMS)
    assert all(i not in row and len(row) == PARAMS.neighbours for i, row in enumerate(nbs))
    # Stacked agents are pushed apart along the north axis, each by at most one full repulsion
    # (k_rep * d0) per neighbour: the lowest index has only higher neighbours and goes south at
    # full strength, the highest goes north.
    u = boids_velocity(p, PARAMS, 1.0, 1.0)
    k = PARAMS.neighbours
    np.testing.assert_array_equal(u[:, 1:], 0.0)
    assert np.all(np.abs(u[:, 0]) <= k * 1.0 * PARAMS.d0 + 1e-12)
    assert u[0, 0] == pytest.approx(-k * PARAMS.d0) and u[-1, 0] == pytest.approx(k * PARAMS.d0)


def test_a_small_stacked_swarm_is_pushed_apart_without_net_motion() -> None:
    # all-to-all neighbours (dense path): the pushes cancel, and they are ordered by index
    p = np.full((4, 3), 2.5)
    u = boids_velocity(p, PARAMS, 0.7, 2.0)
    np.testing.assert_allclose(u.sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_array_equal(u[:, 1:], 0.0)
    np.testing.assert_allclose(u[:, 0], [-3.0 * 2.0, -1.0 * 2.0, 1.0 * 2.0, 3.0 * 2.0])


def test_single_and_empty_swarm() -> None:
    assert np.array_equal(boids_velocity(np.ones((1, 3)), PARAMS, 1, 1), np.zeros((1, 3)))
    assert boids_velocity(np.zeros((0, 3)), PARAMS, 1, 1).shape == (0, 3)


@pytest.mark.parametrize(
    ("positions", "k_coh", "k_rep", "match"),
    [
        (np.zeros((3, 2)), 1.0, 1.0, "positions must have shape"),
        (np.zeros(3), 1.0, 1.0, "positions must have shape"),
        (np.full((2, 3), np.nan), 1.0, 1.0, "positions contains NaN"),
        (np.zeros((2, 3)), -1.0, 1.0, "k_coh"),
        (np.zeros((2, 3)), 1.0, np.inf, "k_rep"),
    ],
)
def test_bad_input_names_the_argument(
    positions: np.ndarray, k_coh: float, k_rep: float, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        boids_velocity(positions, PARAMS, k_coh, k_rep)


def eq3(p: np.ndarray, params: BoidsParams, k_coh: float, k_rep: float) -> np.ndarray:
    """Eq 3 agent by agent: the ``neighbours`` nearest within ``d_com``, each pulled toward d0."""
    u = np.zeros_like(p)
    for i in range(len(p)):
        d = np.linalg.norm(p - p[i], axis=1)
        d[i] = np.inf
        near = [j for j in np.argsort(d) if d[j] < params.d_com][: params.neighbours]
        for j in near:
            f = k_coh * (d[j] - params.d0) if d[j] > params.d0 else -k_rep * (params.d0 - d[j])
            u[i] += f * (p[j] - p[i]) / d[j]
    return u


# Crowded swarms: most agents have more others within d_com than ``neighbours``, so the choice of
# the nearest ones decides the result (a loose swarm hides it behind the "all are neighbours"
# case). ``k`` runs from 1 to n - 1, which covers the case of all others but one.
crowded = st.builds(
    lambda seed, n: np.random.default_rng(seed).uniform(-1.5, 1.5, size=(n, 3)),
    st.integers(0, 2**32 - 1),
    st.integers(3, 14),
)


@given(p=crowded, data=st.data())
def test_the_dense_path_is_eq3_over_the_k_nearest_within_d_com(
    p: np.ndarray, data: st.DataObject
) -> None:
    k = data.draw(st.integers(1, len(p) - 1), label="neighbours")
    params = BoidsParams(d0=1.0, d_com=4.0, neighbours=k)
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    np.fill_diagonal(d, np.inf)
    s = np.sort(d, axis=1)
    assume((np.diff(s[:, : k + 1], axis=1) > 1e-6).all() and (s[np.isfinite(s)] > 1e-3).all())
    assume((np.abs(d[np.isfinite(d)] - params.d_com) > 1e-6).all())
    assert len(p) <= boids_mod.DENSE_MAX
    np.testing.assert_allclose(
        boids_velocity(p, params, 0.7, 1.3), eq3(p, params, 0.7, 1.3), atol=1e-9
    )


def test_all_others_but_one_are_the_nearest_ones() -> None:
    # four agents on a line, all within d_com of each other, each with two neighbours: the end
    # agent's farthest other is not among them
    p = np.array([[0.0, 0, 0], [0.5, 0, 0], [1.2, 0, 0], [2.0, 0, 0]])
    params = BoidsParams(d0=1.0, d_com=4.0, neighbours=2)
    u = boids_velocity(p, params, 1.0, 1.0)
    np.testing.assert_allclose(u, eq3(p, params, 1.0, 1.0), atol=1e-12)
    # agent 0 is repelled by agent 1 (0.5 m) and pulled by agent 2 (1.2 m) only:
    # -(1 - 0.5) + (1.2 - 1) = -0.3 north; with agent 3 too it would be +0.7
    assert u[0, 0] == pytest.approx(-0.3)
