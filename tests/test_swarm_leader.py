"""Virtual leader (eqs 5-6, 8-11): centroid, migration along the path, waiting, direction."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.swarm import (
    BoidsParams,
    LeaderParams,
    LeaderState,
    centroid,
    direction_term,
    leader_start,
    leader_step,
)

PARAMS = LeaderParams(speed=0.5, max_lag=1.5, arrive_tolerance=0.3)
PATH = np.array([[-3.0, 0.0, -1.2], [0.0, 2.0, -1.2], [3.0, 0.0, -1.5]])
DT = 0.1


def path_length(start: np.ndarray, wps: np.ndarray) -> float:
    legs = np.diff(np.vstack([start, wps]), axis=0)
    return float(np.linalg.norm(legs, axis=1).sum())


@given(arrays(np.float64, (6, 3), elements=st.floats(-10, 10)))
def test_centroid_is_the_mean_and_respects_weights(p: np.ndarray) -> None:
    np.testing.assert_allclose(centroid(p), p.mean(axis=0), atol=1e-12)
    w = np.zeros(6)
    w[2] = 3.0
    np.testing.assert_allclose(centroid(p, w), p[2])


def test_leader_reaches_the_end_when_the_swarm_keeps_up() -> None:
    start = np.array([-3.5, -0.5, -1.0])
    state = leader_start(PATH, start)
    np.testing.assert_array_equal(state.position, start)
    needed = int(np.ceil(path_length(start, PATH) / (PARAMS.speed * DT)))
    travelled = 0.0
    steps = 0
    while not state.done and steps < needed + 5:
        steps += 1
        new = leader_step(state, PATH, state.position, DT, PARAMS)
        step = float(np.linalg.norm(new.position - state.position))
        assert step <= PARAMS.speed * DT + 1e-12
        travelled += step
        state = new
    assert state.done
    assert steps in (needed, needed + 1)
    np.testing.assert_allclose(state.position, PATH[-1])
    assert state.segment == len(PATH)
    assert travelled <= path_length(start, PATH) + 1e-9
    # Done is final.
    assert leader_step(state, PATH, np.zeros(3), DT, PARAMS) is state


@given(hold=arrays(np.float64, 3, elements=st.floats(-0.5, 0.5)))
def test_leader_waits_while_the_swarm_is_held_back(hold: np.ndarray) -> None:
    held = PATH[0] + hold
    state = leader_start(PATH, held)
    positions = []
    for _ in range(200):
        state = leader_step(state, PATH, held, DT, PARAMS)
        positions.append(state.position)
    lag = np.linalg.norm(np.array(positions) - held, axis=1)
    assert lag.max() <= PARAMS.max_lag + PARAMS.speed * DT + 1e-12
    assert lag.max() > PARAMS.max_lag  # it did move as far as it may, then stopped
    np.testing.assert_array_equal(positions[-1], positions[-50])
    assert not state.done
    # Released, it moves on.
    moved = leader_step(state, PATH, state.position, DT, PARAMS)
    assert np.linalg.norm(moved.position - state.position) == pytest.approx(PARAMS.speed * DT)


def test_not_done_until_the_swarm_arrives() -> None:
    state = LeaderState(position=PATH[-1], segment=len(PATH))
    far = PATH[-1] + [PARAMS.arrive_tolerance + 0.2, 0.0, 0.0]
    assert not leader_step(state, PATH, far, DT, PARAMS).done
    near = PATH[-1] + [PARAMS.arrive_tolerance - 0.1, 0.0, 0.0]
    assert leader_step(state, PATH, near, DT, PARAMS).done


def test_a_long_step_passes_through_waypoints() -> None:
    state = leader_start(PATH)
    state = leader_step(state, PATH, state.position, 100.0, LeaderParams(max_lag=1e6))
    np.testing.assert_allclose(state.position, PATH[-1])


def test_direction_points_to_the_leader_and_is_finite_when_coincident() -> None:
    boids = BoidsParams()
    lone = np.array([[10.0, 0.0, 0.0]])
    d = direction_term(lone, np.zeros(3), PARAMS, boids)
    np.testing.assert_allclose(d, [[-PARAMS.w1, 0.0, 0.0]])
    # Softened inside soft_radius: proportional to the offset, zero at the leader.
    near = np.array([[0.5 * PARAMS.soft_radius, 0.0, 0.0]])
    np.testing.assert_allclose(direction_term(near, np.zeros(3), PARAMS, boids), [[-0.5, 0, 0]])
    # Four agents stacked on the leader: no pull towards it (they are there), and the repulsion,
    # clamped at repulsion_floor, pushes them apart along north with no net motion, the lowest
    # index southwards: each neighbour adds w2 / repulsion_floor.
    stacked = np.zeros((4, 3))
    d = direction_term(stacked, np.zeros(3), PARAMS, boids)
    unit = PARAMS.w2 / PARAMS.repulsion_floor
    np.testing.assert_allclose(d[:, 0], [-3 * unit, -unit, unit, 3 * unit])
    np.testing.assert_array_equal(d[:, 1:], 0.0)
    np.testing.assert_allclose(d.sum(axis=0), 0.0, atol=1e-12)


def test_direction_repulsion_pushes_neighbours_apart() -> None:
    boids = BoidsParams()
    only_r = LeaderParams(w1=0.0, w2=1.0)
    pair = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    d = direction_term(pair, np.zeros(3), only_r, boids)
    np.testing.assert_allclose(d, [[-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]])  # 1/d along -e_ij


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: leader_start(np.zeros((0, 3))), "waypoints must hold"),
        (lambda: leader_start(np.zeros((2, 2))), "waypoints must have shape"),
        (lambda: leader_start(PATH, np.zeros(2)), "start must have shape"),
        (
            lambda: leader_step(leader_start(PATH), PATH, np.zeros(2), DT, PARAMS),
            "swarm_centroid must have shape",
        ),
        (lambda: leader_step(leader_start(PATH), PATH, np.zeros(3), -1.0, PARAMS), "dt"),
        (lambda: centroid(np.zeros((0, 3))), "positions must hold"),
        (lambda: centroid(np.zeros((2, 3)), np.ones(3)), "weights must have shape"),
        (
            lambda: direction_term(np.zeros((2, 3)), np.zeros(2), PARAMS, BoidsParams()),
            "leader_pos must have shape",
        ),
    ],
)
def test_bad_input_names_the_argument(call: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        call()  # type: ignore[operator]
