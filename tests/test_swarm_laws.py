"""Eqs 1-3 and the virtual leader at their exact values and edges: one pair at a known distance,
a lone agent, coincident agents among others on both neighbour paths, the leader's bounds.
"""

from __future__ import annotations

import numpy as np
import pytest

from gcs.swarm import (
    BoidsParams,
    LeaderParams,
    LeaderState,
    boids_velocity,
    centroid,
    direction_term,
    leader_start,
    leader_step,
    neighbour_indices,
)
from gcs.swarm import boids as boids_mod
from gcs.swarm.boids import neighbourhood

B = BoidsParams(d0=1.0, d_com=4.0, neighbours=6)


@pytest.fixture(params=["dense", "tree"])
def path(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    if request.param == "tree":
        monkeypatch.setattr(boids_mod, "DENSE_MAX", 0)
    return str(request.param)


@pytest.mark.parametrize(
    ("d", "expected"),
    [
        (3.0, 0.5 * (3.0 - 1.0)),  # eq 1: cohesion k_coh * (d - d0) towards the other
        (1.0, 0.0),  # balanced at d0
        (0.25, -2.0 * (1.0 - 0.25)),  # eq 2: repulsion k_rep * (d0 - d) away from the other
        (4.0, 0.0),  # no interaction at d_com
    ],
)
def test_a_pair_at_a_known_distance(path: str, d: float, expected: float) -> None:
    p = np.array([[1.0, -2.0, 0.5], [1.0 + d, -2.0, 0.5]])
    u = boids_velocity(p, B, k_coh=0.5, k_rep=2.0)
    np.testing.assert_allclose(u[0], [expected, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(u[1], -u[0], atol=1e-12)


def test_a_lone_agent_has_no_neighbours_and_no_velocity(path: str) -> None:
    nb = neighbourhood(np.zeros((1, 3)), B)
    assert nb.index.shape == (1, 0) and nb.index.dtype == np.intp
    assert nb.valid.shape == (1, 0) and nb.valid.dtype == bool
    assert nb.distance.shape == (1, 0) and nb.unit.shape == (1, 0, 3)
    assert neighbour_indices(np.zeros((1, 3)), B) == [[]]
    np.testing.assert_array_equal(boids_velocity(np.ones((1, 3)), B, 1.0, 1.0), np.zeros((1, 3)))
    np.testing.assert_array_equal(
        direction_term(np.ones((1, 3)), np.ones(3), LeaderParams(), B), np.zeros((1, 3))
    )


def test_a_small_swarm_has_as_many_neighbours_as_there_are_others() -> None:
    nb = neighbourhood(np.array([[0.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]]), B)
    assert nb.index.shape == (3, 2) and nb.valid.all()


def test_coincident_agents_among_others_agree_on_both_paths(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # two agents on one spot and two more nearby: the coincident push adds to the others
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.7, 0.0]])
    dense = boids_velocity(p, B, 0.5, 2.0)
    d_dense = direction_term(p, np.array([3.0, 0.0, 0.0]), LeaderParams(), B)
    monkeypatch.setattr(boids_mod, "DENSE_MAX", 0)
    tree = boids_velocity(p, B, 0.5, 2.0)
    d_tree = direction_term(p, np.array([3.0, 0.0, 0.0]), LeaderParams(), B)
    np.testing.assert_allclose(dense, tree, atol=1e-12)
    np.testing.assert_allclose(d_dense, d_tree, atol=1e-12)
    # agent 0: pushed south by its coincident partner (k_rep * d0) and by agent 2, 0.5 m north
    # (k_rep * 0.5), and west by agent 3, 0.7 m east (k_rep * 0.3)
    np.testing.assert_allclose(dense[0], [-2.0 * 1.0 - 2.0 * 0.5, -2.0 * 0.3, 0.0], atol=1e-12)


# -- centroid and leader -------------------------------------------------------------------------
def test_centroid_weights_must_be_non_negative_with_a_positive_sum() -> None:
    p = np.array([[0.0, 0, 0], [2.0, 0, 0]])
    np.testing.assert_allclose(centroid(p, [0.1, 0.3]), [1.5, 0, 0])  # sum below 1 is fine
    for bad in ([0.0, 0.0], [-1.0, 2.0]):
        with pytest.raises(ValueError, match="weights must be >= 0 with a positive sum"):
            centroid(p, bad)
    with pytest.raises(ValueError, match="positions must have shape"):
        centroid(np.zeros((2, 2)))


def test_the_leader_starts_at_the_first_waypoint_or_where_it_is_told() -> None:
    wps = np.array([[1.0, 2.0, -1.0], [5.0, 2.0, -1.0]])
    s = leader_start(wps)
    np.testing.assert_array_equal(s.position, wps[0])
    assert s.segment == 0 and s.done is False
    t = leader_start(wps, start=[0.0, 0.0, -1.0])
    np.testing.assert_array_equal(t.position, [0.0, 0.0, -1.0])
    assert t.segment == 0 and t.done is False


def test_a_leader_state_is_read_only_and_checked() -> None:
    s = LeaderState(position=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        s.position[0] = 9.0
    with pytest.raises(ValueError, match="segment must be >= 0, got -1"):
        LeaderState(position=[0.0, 0.0, 0.0], segment=-1)
    with pytest.raises(ValueError, match="position must have shape"):
        LeaderState(position=[0.0, 0.0])


def test_the_leader_walks_a_path_of_any_length_and_refuses_a_segment_beyond_it() -> None:
    wps = np.array([[float(i), 0.0, -1.0] for i in range(1, 6)])  # five waypoints, 1 m apart
    params = LeaderParams(speed=1.0, max_lag=100.0, arrive_tolerance=0.5)
    s = leader_start(wps, start=[0.0, 0.0, -1.0])
    for _ in range(5):
        s = leader_step(s, wps, s.position, 1.0, params)  # exactly one leg per step
    assert s.segment == 5 and not s.done  # the swarm (here: one step behind) has not arrived
    s = leader_step(s, wps, wps[-1], 0.1, params)
    assert s.done
    np.testing.assert_array_equal(s.position, wps[-1])
    with pytest.raises(ValueError, match=r"state\.segment 6 is beyond the 5 waypoints"):
        leader_step(LeaderState(position=wps[0], segment=6), wps, wps[0], 1.0, params)


def test_a_step_that_ends_exactly_on_a_waypoint_moves_on_to_the_next() -> None:
    wps = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    params = LeaderParams(speed=0.5, max_lag=100.0, arrive_tolerance=0.1)
    s = leader_step(leader_start(wps, start=[0.0, 0.0, 0.0]), wps, [0.0, 0.0, 0.0], 2.0, params)
    assert s.segment == 1
    np.testing.assert_array_equal(s.position, wps[0])


def test_the_leader_waits_only_beyond_max_lag_and_arrives_within_the_tolerance() -> None:
    wps = np.array([[4.0, 0.0, 0.0]])
    params = LeaderParams(speed=1.0, max_lag=1.5, arrive_tolerance=0.5)
    start = leader_start(wps, start=[0.0, 0.0, 0.0])
    moved = leader_step(start, wps, [-1.5, 0.0, 0.0], 1.0, params)  # exactly max_lag behind
    np.testing.assert_array_equal(moved.position, [1.0, 0.0, 0.0])
    held = leader_step(start, wps, [-1.5000001, 0.0, 0.0], 1.0, params)
    np.testing.assert_array_equal(held.position, [0.0, 0.0, 0.0])
    at_end = LeaderState(position=wps[0], segment=1)
    assert leader_step(at_end, wps, [3.5, 0.0, 0.0], 0.1, params).done  # exactly 0.5 away
    assert not leader_step(at_end, wps, [3.4999, 0.0, 0.0], 0.1, params).done
