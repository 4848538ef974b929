"""Obstacle geometry: signed clearance, the repulsive field, and loading from a World."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.config.mission import load_mission
from gcs.swarm import ObstacleParams, ObstacleSet, clearance, obstacle_velocity

NONE2 = np.zeros((0, 2))
NONE3 = np.zeros((0, 3))
NONE = np.zeros(0)
PARAMS = ObstacleParams()

CYLINDER = ObstacleSet(np.array([[1.0, 2.0]]), np.array([0.5]), np.array([-2.0]), NONE3, NONE)
SPHERE = ObstacleSet(NONE2, NONE, NONE, np.array([[0.0, 0.0, -1.5]]), np.array([0.4]))
ARENA = ObstacleSet(
    NONE2, NONE, NONE, NONE3, NONE, np.array([-4.0, -3.0, -3.0]), np.array([4.0, 3.0, 0.0])
)
MIXED = ObstacleSet(
    np.array([[1.0, 2.0], [-2.0, -1.0]]),
    np.array([0.5, 0.3]),
    np.array([-2.0, -1.0]),
    np.array([[0.0, 0.0, -1.5]]),
    np.array([0.4]),
    ARENA.arena_lo,
    ARENA.arena_hi,
)

points = arrays(np.float64, (5, 3), elements=st.floats(-5.0, 5.0))


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.0, 3.0, -1.0), 0.5),  # beside the cylinder, below its top
        ((1.0, 2.0, -3.0), 1.0),  # above the centre of the top
        ((1.0, 2.0, -1.0), -0.5),  # inside, nearest the side
        ((1.0, 2.1, -1.9), -0.1),  # inside, nearest the top
        ((1.0, 3.5, -5.0), np.hypot(1.0, 3.0)),  # beyond the rim
    ],
)
def test_cylinder_clearance(point: tuple[float, float, float], expected: float) -> None:
    assert clearance(np.array([point]), CYLINDER)[0] == pytest.approx(expected)


@given(p=points)
def test_sphere_clearance_is_distance_to_surface(p: np.ndarray) -> None:
    expected = np.linalg.norm(p - SPHERE.sphere_centres[0], axis=1) - 0.4
    np.testing.assert_allclose(clearance(p, SPHERE), expected, atol=1e-12)


def test_arena_clearance() -> None:
    p = np.array([[0.0, 0.0, -1.5], [3.5, 0.0, -1.5], [0.0, 0.0, -2.9], [5.0, 0.0, -1.5]])
    np.testing.assert_allclose(clearance(p, ARENA), [1.5, 0.5, 0.1, -1.0])


def test_no_obstacles_is_infinitely_clear() -> None:
    assert np.isinf(clearance(np.zeros((2, 3)), ObstacleSet.empty())).all()


@given(p=points, q=points)
def test_clearance_is_one_lipschitz(p: np.ndarray, q: np.ndarray) -> None:
    gap = np.abs(clearance(p, MIXED) - clearance(q, MIXED))
    assert (gap <= np.linalg.norm(p - q, axis=1) + 1e-9).all()


@given(p=points)
def test_field_is_finite_and_zero_outside_influence(p: np.ndarray) -> None:
    v = obstacle_velocity(p, MIXED, PARAMS)
    assert np.isfinite(v).all()
    far = clearance(p, MIXED) >= max(PARAMS.influence, PARAMS.wall_influence)
    assert (v[far] == 0).all()


@pytest.mark.parametrize("obstacles", [CYLINDER, SPHERE, ARENA])
@given(p=points)
def test_field_points_away_from_the_surface(obstacles: ObstacleSet, p: np.ndarray) -> None:
    # A small step along the field never reduces the clearance to a lone obstacle (or to
    # the arena's faces), inside or outside it.
    v = obstacle_velocity(p, obstacles, PARAMS)
    c = clearance(p, obstacles)
    speed = np.linalg.norm(v, axis=1)
    acting = speed > 0
    ahead = clearance(p + 1e-4 * v / np.maximum(speed, 1e-300)[:, None], obstacles)
    assert (ahead[acting] >= c[acting] - 1e-9).all()
    assert (c[acting] < max(PARAMS.influence, PARAMS.wall_influence)).all()


@pytest.mark.parametrize("obstacles", [CYLINDER, SPHERE, ARENA])
def test_field_grows_without_bound_towards_surface(obstacles: ObstacleSet) -> None:
    # Walk from 0.9 m away towards the nearest surface point of each obstacle.
    surface, outward = {
        id(CYLINDER): (np.array([1.0, 2.5, -1.0]), np.array([0.0, 1.0, 0.0])),
        id(SPHERE): (np.array([0.0, 0.0, -1.9]), np.array([0.0, 0.0, -1.0])),
        id(ARENA): (np.array([4.0, 0.0, -1.5]), np.array([-1.0, 0.0, 0.0])),
    }[id(obstacles)]
    rho = np.array([0.7, 0.5, 0.3, 0.2, 0.1, 0.06])
    v = obstacle_velocity(surface + rho[:, None] * outward, obstacles, PARAMS)
    speed = v @ outward
    assert (np.diff(speed) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), speed)
    assert speed[-1] > 10.0


def test_field_is_finite_on_axis_centre_and_surface() -> None:
    p = np.array([[1.0, 2.0, -1.0], [0.0, 0.0, -1.5], [0.0, 0.0, -1.9], [4.0, 3.0, 0.0]])
    v = obstacle_velocity(p, MIXED, PARAMS)
    assert np.isfinite(v).all()
    assert (np.linalg.norm(v, axis=1) > 0).all()


def test_from_world_matches_the_mission_file() -> None:
    mission = load_mission(Path(__file__).parents[1] / "mission_configs/missions/indoor-px4.yaml")
    world = mission.world
    obs = ObstacleSet.from_world(world)
    cyl = world.cylinders()
    assert obs.cylinder_centres.shape == (len(cyl), 2)
    np.testing.assert_allclose(obs.cylinder_centres[0], cyl[0].center)
    np.testing.assert_allclose(obs.cylinder_tops, [-c.height for c in cyl])
    assert obs.arena_lo is not None and obs.arena_hi is not None
    np.testing.assert_allclose(obs.arena_lo, world.arena.lo_ned())
    np.testing.assert_allclose(obs.arena_hi, world.arena.hi_ned())
    # A point on the path at flight altitude is outside every obstacle and inside the arena.
    wp = world.waypoints_ned(mission.flight.altitude)
    assert (clearance(wp, obs) > 0).all()
    with pytest.raises(ValueError):
        obs.cylinder_radii[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cylinder_radii": np.array([0.5, 0.5])}, "cylinder_radii must have shape"),
        ({"cylinder_tops": np.zeros((1, 1))}, "cylinder_tops must have shape"),
        ({"cylinder_radii": np.array([-0.5])}, "cylinder_radii must all be > 0"),
        ({"sphere_centres": np.zeros((1, 3))}, "sphere_radii must have shape"),
        ({"arena_lo": np.zeros(3)}, "arena_lo and arena_hi"),
        ({"arena_lo": np.zeros(3), "arena_hi": np.zeros(3)}, "must be below arena_hi"),
        ({"arena_lo": np.zeros(2), "arena_hi": np.ones(2)}, "arena_lo must have shape"),
    ],
)
def test_bad_obstacle_set_names_the_field(kwargs: dict[str, np.ndarray], match: str) -> None:
    fields = {
        "cylinder_centres": np.array([[0.0, 0.0]]),
        "cylinder_radii": np.array([0.5]),
        "cylinder_tops": np.array([-1.0]),
        "sphere_centres": NONE3,
        "sphere_radii": NONE,
    }
    with pytest.raises(ValueError, match=match):
        ObstacleSet(**(fields | kwargs))


def test_bad_positions_name_the_argument() -> None:
    with pytest.raises(ValueError, match="positions must have shape"):
        clearance(np.zeros((2, 2)), MIXED)
    with pytest.raises(ValueError, match="positions contains NaN"):
        obstacle_velocity(np.full((1, 3), np.nan), MIXED, PARAMS)


@given(p=arrays(np.float64, (40, 3), elements=st.floats(-5.0, 5.0)))
def test_field_is_the_sum_of_khatib_terms_along_surface_normals(p: np.ndarray) -> None:
    # Reference: the field written directly from each surface's distance and outward normal.
    from gcs.swarm.obstacles import _cylinders, _spheres

    def khatib(rho: np.ndarray, rho0: float) -> np.ndarray:
        r = np.maximum(rho, PARAMS.min_distance)
        return np.where(rho < rho0, PARAMS.gain * (1 / r - 1 / rho0) / r**2, 0.0)

    expected = np.zeros_like(p)
    for geometry in (_cylinders, _spheres):
        sdf, normal = geometry(p, MIXED)
        expected += (khatib(sdf, PARAMS.influence)[:, :, None] * normal).sum(axis=1)
    assert MIXED.arena_lo is not None and MIXED.arena_hi is not None
    for axis in range(3):
        expected[:, axis] += khatib(p[:, axis] - MIXED.arena_lo[axis], PARAMS.wall_influence)
        expected[:, axis] -= khatib(MIXED.arena_hi[axis] - p[:, axis], PARAMS.wall_influence)
    np.testing.assert_allclose(obstacle_velocity(p, MIXED, PARAMS), expected, rtol=1e-9, atol=1e-9)
