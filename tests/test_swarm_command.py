"""The velocity command: limits, and agents that never enter obstacles or leave the arena."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.config.mission import load_mission
from gcs.swarm import (
    ControllerParams,
    LimitParams,
    ObstacleSet,
    centroid,
    clearance,
    leader_start,
    leader_step,
    limit_velocity,
    velocity_command,
)

PARAMS = ControllerParams()
LIMITS = LimitParams(max_speed=1.0, max_vertical_speed=0.5, max_accel=2.0)
NONE2, NONE3, NONE = np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0)
DT = 0.05

velocities = arrays(np.float64, (6, 3), elements=st.floats(-20.0, 20.0))


def within_speed(v: np.ndarray, limits: LimitParams) -> bool:
    return bool(
        (np.linalg.norm(v[:, :2], axis=1) <= limits.max_speed + 1e-12).all()
        and (np.abs(v[:, 2]) <= limits.max_vertical_speed + 1e-12).all()
    )


@given(v=velocities, prev=velocities, dt=st.floats(1e-3, 1.0))
def test_speed_and_acceleration_limits_hold(v: np.ndarray, prev: np.ndarray, dt: float) -> None:
    prev = limit_velocity(prev, None, LIMITS)  # a previous command the vehicle could fly
    out = limit_velocity(v, prev, LIMITS, dt)
    assert within_speed(out, LIMITS)
    assert (np.linalg.norm(out - prev, axis=1) <= LIMITS.max_accel * dt + 1e-9).all()


@given(v=velocities, prev=velocities, dt=st.floats(1e-3, 1.0))
def test_speed_limit_holds_even_from_an_out_of_range_previous_command(
    v: np.ndarray, prev: np.ndarray, dt: float
) -> None:
    assert within_speed(limit_velocity(v, prev, LIMITS, dt), LIMITS)


@given(v=velocities)
def test_limits_keep_direction_and_leave_feasible_commands_alone(v: np.ndarray) -> None:
    out = limit_velocity(v, None, LIMITS)
    # Horizontal direction kept (scaled by a non-negative factor).
    cross = out[:, 0] * v[:, 1] - out[:, 1] * v[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)
    assert (out[:, :2] * v[:, :2] >= -1e-12).all()
    np.testing.assert_allclose(limit_velocity(out, None, LIMITS), out, rtol=1e-12)


def simulate(
    obstacles: ObstacleSet,
    start: np.ndarray,
    leader: np.ndarray,
    k_coh: float,
    k_rep: float,
    steps: int,
    params: ControllerParams = PARAMS,
) -> tuple[float, np.ndarray]:
    """Fly ideal velocity tracking (p += dt * u); return the worst clearance and end state."""
    p, v = start.copy(), np.zeros_like(start)
    worst = float(clearance(p, obstacles).min())
    for _ in range(steps):
        v = velocity_command(p, v, leader, obstacles, k_coh, k_rep, params, DT)
        p = p + DT * v
        worst = min(worst, float(clearance(p, obstacles).min()))
    return worst, p


CYLINDER = ObstacleSet(np.array([[0.0, 0.0]]), np.array([0.4]), np.array([-10.0]), NONE3, NONE)
SPHERE = ObstacleSet(NONE2, NONE, NONE, np.array([[0.0, 0.0, -1.5]]), np.array([0.5]))
ARENA = ObstacleSet(
    NONE2, NONE, NONE, NONE3, NONE, np.array([-3.0, -3.0, -3.0]), np.array([3.0, 3.0, 0.0])
)
# The leader sits beyond the obstacle (or outside the wall) so the swarm is driven into it.
CASES = {
    "cylinder": (CYLINDER, np.array([3.0, 0.0, -1.5])),
    "sphere": (SPHERE, np.array([3.0, 0.0, -1.5])),
    "wall": (ARENA, np.array([6.0, 0.0, -1.5])),
    "ceiling": (ARENA, np.array([-2.0, 0.0, -6.0])),
}


@pytest.mark.parametrize("case", CASES)
@settings(max_examples=12)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.sampled_from([3, 8]),
    k_coh=st.floats(0.0, 2.0),
    k_rep=st.floats(0.0, 2.0),
)
def test_agents_driven_at_an_obstacle_never_enter_it(
    case: str, seed: int, n: int, k_coh: float, k_rep: float
) -> None:
    obstacles, leader = CASES[case]
    rng = np.random.default_rng(seed)
    start = np.array([-2.5, 0.0, -1.5]) + rng.uniform(-0.4, 0.4, size=(n, 3)) * [1, 1, 0.5]
    worst, _ = simulate(obstacles, start, leader, k_coh, k_rep, 300)
    assert worst > 0.0
    # ...though they were driven well inside its field.
    assert worst < min(PARAMS.obstacles.influence, PARAMS.obstacles.wall_influence)


def test_agents_get_past_a_cylinder_in_their_way() -> None:
    start = np.array([[-2.5, -0.3, -1.5], [-2.5, 0.3, -1.5], [-3.2, 0.05, -1.5]])
    worst, end = simulate(CYLINDER, start, CASES["cylinder"][1], 0.5, 1.0, 400)
    assert worst > 0.0
    assert (end[:, 0] > CYLINDER.cylinder_radii[0]).all()


def test_swarm_flies_the_indoor_mission_to_the_end() -> None:
    mission = load_mission(Path(__file__).parents[1] / "mission_configs/missions/indoor-px4.yaml")
    world = mission.world
    obstacles = ObstacleSet.from_world(world)
    alt = mission.flight.altitude
    p = np.array([[*v.start, -alt] for v in mission.vehicles.values()], dtype=float)
    v = np.zeros_like(p)
    waypoints = world.waypoints_ned(alt)
    state = leader_start(waypoints, centroid(p))
    worst = np.inf
    period = 1.0 / mission.flight.rate_hz
    steps = 0
    while not state.done and steps < 120 * mission.flight.rate_hz:
        steps += 1
        state = leader_step(state, waypoints, centroid(p), period, PARAMS.leader)
        v = velocity_command(p, v, state.position, obstacles, 0.5, 1.0, PARAMS, period)
        p = p + period * v
        worst = min(worst, float(clearance(p, obstacles).min()))
    assert state.done
    assert worst > 0.0
    assert np.linalg.norm(centroid(p) - waypoints[-1]) <= PARAMS.leader.arrive_tolerance


def test_coincident_swarm_gives_a_finite_command() -> None:
    p = np.tile([0.0, 0.0, -1.0], (5, 1))
    v = velocity_command(p, np.zeros((5, 3)), p[0], ObstacleSet.empty(), 1.0, 1.0, PARAMS, DT)
    assert np.isfinite(v).all()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ({"positions": np.zeros((3, 2))}, "positions must have shape"),
        ({"previous_velocity": np.zeros((2, 3))}, r"previous_velocity must have shape \(3, 3\)"),
        ({"leader_pos": np.zeros(2)}, "leader_pos must have shape"),
        ({"k_coh": -1.0}, "k_coh"),
        ({"k_rep": np.nan}, "k_rep"),
        ({"dt": 0.0}, "dt"),
    ],
)
def test_bad_input_names_the_argument(args: dict[str, object], match: str) -> None:
    call: dict[str, object] = {
        "positions": np.zeros((3, 3)),
        "previous_velocity": np.zeros((3, 3)),
        "leader_pos": np.zeros(3),
        "obstacles": ObstacleSet.empty(),
        "k_coh": 1.0,
        "k_rep": 1.0,
        "params": PARAMS,
        "dt": DT,
    } | args
    with pytest.raises(ValueError, match=match):
        velocity_command(**call)  # type: ignore[arg-type]


def test_limit_velocity_bad_input() -> None:
    with pytest.raises(ValueError, match="velocity must have shape"):
        limit_velocity(np.zeros(3), None, LIMITS)
    with pytest.raises(ValueError, match="previous_velocity must have shape"):
        limit_velocity(np.zeros((2, 3)), np.zeros((3, 3)), LIMITS, DT)
    with pytest.raises(ValueError, match="dt is required"):
        limit_velocity(np.zeros((2, 3)), np.zeros((2, 3)), LIMITS)


@pytest.mark.parametrize("coincident", [False, True])
def test_dense_and_tree_neighbour_paths_give_the_same_command(
    coincident: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    from gcs.swarm import boids as boids_mod

    rng = np.random.default_rng(11)
    p = rng.uniform([-3.0, -3.0, -7.0], [3.0, 3.0, -1.0], size=(30, 3))
    if coincident:
        p[5] = p[4]
        p[6] = p[4]
    prev = rng.normal(0.0, 0.3, size=p.shape)
    args = (p, prev, np.array([1.0, 0.0, -4.0]), CYLINDER, 0.7, 1.2, PARAMS, DT)
    dense = velocity_command(*args)
    monkeypatch.setattr(boids_mod, "DENSE_MAX", 0)
    tree = velocity_command(*args)
    np.testing.assert_allclose(dense, tree, atol=1e-12)


@pytest.mark.parametrize("n", [3, 20, 70])
def test_command_is_boids_plus_leader_term_plus_obstacles_then_limits(n: int) -> None:
    # With the pull saturation out of reach, the fused computation equals the documented sum
    # of the public terms: eq 3 + leader_gain * eq 11 + obstacle field, then the limits.
    import dataclasses

    from gcs.swarm import boids_velocity, direction_term, obstacle_velocity

    params = dataclasses.replace(PARAMS, leader_max_speed=1e6)
    rng = np.random.default_rng(n)
    p = rng.uniform([-2.5, -2.5, -2.5], [2.5, 2.5, -0.5], size=(n, 3))
    prev = limit_velocity(rng.normal(0.0, 0.5, size=(n, 3)), None, params.limits)
    leader = np.array([1.0, 0.5, -1.5])
    expected = limit_velocity(
        boids_velocity(p, params.boids, 0.6, 1.4)
        + params.leader_gain * direction_term(p, leader, params.leader, params.boids)
        + obstacle_velocity(p, ARENA, params.obstacles),
        prev,
        params.limits,
        DT,
    )
    got = velocity_command(p, prev, leader, ARENA, 0.6, 1.4, params, DT)
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_leader_pull_is_saturated() -> None:
    import dataclasses

    params = dataclasses.replace(
        PARAMS, leader_gain=5.0, leader_max_speed=0.3, limits=LimitParams(max_speed=10.0)
    )
    p = np.array([[0.0, 0.0, -1.0]])
    v = velocity_command(
        p,
        np.zeros((1, 3)),
        np.array([50.0, 0.0, -1.0]),
        ObstacleSet.empty(),
        1.0,
        1.0,
        params,
        10.0,
    )
    np.testing.assert_allclose(v, [[0.3, 0.0, 0.0]])
