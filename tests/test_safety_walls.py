"""The safety filter at every wall, the ceiling and the ground, at every band edge, and its rules.

The arena is a box in local NED; the filter keeps ``geofence_margin`` from every wall and the
ceiling (a vehicle closer is a breach: stopped and reported) and, in a second band of the same
width inside that, removes the velocity component towards the wall. The ground is not a fence.
Every test places vehicles by their distance to one face, so each face has its own verdict.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.config.safety import SafetyParams
from gcs.mission.safety import safety_filter
from gcs.swarm import ObstacleSet, clearance

LO = np.array([-3.0, -2.0, -2.5])  # south, west, ceiling (NED down is negative up there)
HI = np.array([3.0, 2.0, 0.0])  # north, east, ground
CENTRE = np.array([0.0, 0.0, -1.2])
PARAMS = SafetyParams()
MARGIN = PARAMS.geofence_margin
NO_OBSTACLES = ObstacleSet.empty()

# (name, axis, sign): sign +1 is the face at HI[axis], -1 the face at LO[axis]
FACES = [
    ("north", 0, +1),
    ("south", 0, -1),
    ("east", 1, +1),
    ("west", 1, -1),
    ("ceiling", 2, -1),
]


def at_distance(axis: int, sign: int, distance_m: float) -> np.ndarray:
    """A point ``distance_m`` inside the face (axis, sign), centred on the other axes."""
    p = CENTRE.copy()
    p[axis] = HI[axis] - distance_m if sign > 0 else LO[axis] + distance_m
    return p


def towards(axis: int, sign: int, speed: float = 1.0) -> np.ndarray:
    v = np.zeros(3)
    v[axis] = sign * speed
    return v


def tangent(axis: int) -> np.ndarray:
    t = np.zeros(3)
    t[(axis + 1) % 3] = 0.4
    return t


def filter_one(p: np.ndarray, v: np.ndarray, params: SafetyParams = PARAMS):  # type: ignore[no-untyped-def]
    return safety_filter(p[None, :], v[None, :], np.ones(1, bool), NO_OBSTACLES, LO, HI, params)


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_in_the_band_motion_towards_the_face_is_removed_and_the_rest_kept(
    face: str, axis: int, sign: int
) -> None:
    # 0.35 m from the face: past the margin, inside the band that limits motion
    p = at_distance(axis, sign, MARGIN + 0.05)
    v = towards(axis, sign) + tangent(axis)
    res = filter_one(p, v)
    assert res.velocity[0, axis] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(res.velocity[0], tangent(axis), atol=1e-12)
    assert res.geofence_breach == () and res.fence_limited == (0,)


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_in_the_band_motion_away_from_the_face_is_untouched(
    face: str, axis: int, sign: int
) -> None:
    p = at_distance(axis, sign, 2 * MARGIN - 0.05)
    v = towards(axis, -sign) + tangent(axis)
    res = filter_one(p, v)
    np.testing.assert_array_equal(res.velocity[0], v)
    assert res.fence_limited == () and res.geofence_breach == ()


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_beyond_the_band_motion_towards_the_face_is_untouched(
    face: str, axis: int, sign: int
) -> None:
    p = at_distance(axis, sign, 2 * MARGIN + 0.05)
    v = towards(axis, sign)
    res = filter_one(p, v)
    np.testing.assert_array_equal(res.velocity[0], v)
    assert res.fence_limited == () and res.geofence_breach == ()


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
@pytest.mark.parametrize("distance_m", [0.05, MARGIN - 0.01])
def test_inside_the_margin_is_a_breach_that_stops_the_vehicle(
    face: str, axis: int, sign: int, distance_m: float
) -> None:
    p = at_distance(axis, sign, distance_m)
    res = filter_one(p, towards(axis, -sign) + tangent(axis))  # even flying away
    assert res.geofence_breach == (0,)
    np.testing.assert_array_equal(res.velocity[0], np.zeros(3))


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_outside_the_arena_is_a_breach(face: str, axis: int, sign: int) -> None:
    p = at_distance(axis, sign, -0.5)
    res = filter_one(p, towards(axis, -sign))
    assert res.geofence_breach == (0,)
    np.testing.assert_array_equal(res.velocity[0], np.zeros(3))


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_exactly_on_the_margin_line_is_not_a_breach_and_just_past_it_is(
    face: str, axis: int, sign: int
) -> None:
    edge = np.array(HI - MARGIN) if sign > 0 else np.array(LO + MARGIN)
    p = CENTRE.copy()
    p[axis] = edge[axis]
    assert filter_one(p, np.zeros(3)).geofence_breach == ()
    p[axis] += sign * 1e-6
    assert filter_one(p, np.zeros(3)).geofence_breach == (0,)


def test_the_ground_is_not_a_fence() -> None:
    # a vehicle on the ground, landing or taking off, is neither a breach nor limited
    for down_m in (0.0, -0.05, -0.2):
        p = np.array([0.0, 0.0, down_m])
        for vz in (1.0, -1.0):
            res = filter_one(p, np.array([0.0, 0.0, vz]))
            assert res.geofence_breach == () and res.fence_limited == ()
            assert res.velocity[0, 2] == vz


def test_a_corner_removes_motion_into_both_faces() -> None:
    p = np.array([HI[0] - MARGIN - 0.05, LO[1] + MARGIN + 0.05, LO[2] + MARGIN + 0.05])
    v = np.array([1.0, -1.0, -1.0])  # north, west and up: into all three
    res = filter_one(p, v)
    np.testing.assert_allclose(res.velocity[0], np.zeros(3), atol=1e-12)
    assert res.fence_limited == (0,)


def test_only_the_breaching_vehicle_is_stopped_and_reported() -> None:
    p = np.array([at_distance(0, -1, 0.05), CENTRE, at_distance(1, +1, 1.0)])
    v = np.array([[0.5, 0.0, 0.0], [0.5, 0.5, 0.0], [0.0, 0.5, 0.0]])
    res = safety_filter(p, v, np.ones(3, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.geofence_breach == (0,)
    np.testing.assert_array_equal(res.velocity[1:], v[1:])


def test_an_inactive_vehicle_is_neither_filtered_nor_reported() -> None:
    p = np.array([at_distance(0, -1, 0.05), at_distance(0, +1, MARGIN + 0.05)])
    v = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.zeros(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    np.testing.assert_array_equal(res.velocity, v)
    assert res.geofence_breach == () and res.fence_limited == ()


def test_a_zero_margin_fences_the_walls_themselves() -> None:
    params = SafetyParams(geofence_margin=0.0)
    p = at_distance(0, -1, 0.01)
    res = filter_one(p, towards(0, -1), params)
    np.testing.assert_array_equal(res.velocity[0], towards(0, -1))
    assert res.geofence_breach == ()
    assert filter_one(at_distance(0, -1, -0.01), np.zeros(3), params).geofence_breach == (0,)


def test_integer_inputs_behave_like_floats() -> None:
    # positions, velocities and walls straight from YAML may be ints: no integer truncation
    params = SafetyParams(geofence_margin=0.6)  # the north wall's band reaches x = 1.8
    p, v = [[2, 0, -1], [0, 0, -1]], [[1, 1, 0], [0, 1, 0]]
    lo, hi = [-3, -2, -3], [3, 2, 0]
    as_int = safety_filter(p, v, [True, True], NO_OBSTACLES, lo, hi, params)
    as_float = safety_filter(
        np.array(p, float),
        np.array(v, float),
        np.ones(2, bool),
        NO_OBSTACLES,
        np.array(lo, float),
        np.array(hi, float),
        params,
    )
    np.testing.assert_allclose(as_int.velocity, [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(as_int.velocity, as_float.velocity)
    assert as_int.fence_limited == as_float.fence_limited == (0,)


# -- separation -----------------------------------------------------------------------------
SEP = PARAMS.min_separation


def pair(offset: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    b = np.array([0.7, 0.4, -1.3]) if base is None else base
    return np.array([b, b + offset])


def test_a_too_close_pair_loses_only_its_closing_motion() -> None:
    p = pair(np.array([0.8 * SEP, 0.0, 0.0]))
    v = np.array([[1.0, 0.3, 0.0], [-0.5, 0.0, 0.2]])  # 0 flies at 1, 1 flies at 0
    res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.too_close == ((0, 1),)
    np.testing.assert_allclose(res.velocity, [[0.0, 0.3, 0.0], [0.0, 0.0, 0.2]], atol=1e-12)
    assert res.fence_limited == ()  # limited by a partner, not by the fence


def test_a_too_close_pair_keeps_separating_motion() -> None:
    p = pair(np.array([0.0, 0.8 * SEP, 0.0]))
    v = np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.too_close == ((0, 1),)
    np.testing.assert_array_equal(res.velocity, v)


def test_exactly_the_minimum_separation_is_not_too_close() -> None:
    p = np.array([[0.0, 0.0, -1.0], [SEP, 0.0, -1.0]])
    v = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.too_close == ()
    np.testing.assert_array_equal(res.velocity, v)


def test_every_close_pair_is_found_and_only_those() -> None:
    # on a line 0.6 * SEP apart: neighbours are too close, the outer two are not
    p = np.array([[x * 0.6 * SEP - 1.0, 0.5, -1.0] for x in range(4)])
    res = safety_filter(p, np.zeros((4, 3)), np.ones(4, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.too_close == ((0, 1), (1, 2), (2, 3))


def test_vehicles_on_the_same_spot_get_finite_velocities_no_faster_than_asked() -> None:
    p = np.array([[0.5, 0.5, -1.0], [0.5, 0.5, -1.0]])
    v = np.array([[0.3, 0.4, 0.0], [-0.2, 0.1, 0.5]])
    with np.errstate(all="raise"):
        res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.too_close == ((0, 1),)
    assert np.isfinite(res.velocity).all()
    assert np.all(np.linalg.norm(res.velocity, axis=1) <= np.linalg.norm(v, axis=1) + 1e-12)


def test_a_wall_and_a_partner_together_are_both_respected() -> None:
    # the partner's rule undoes part of the wall's: the projection must go round until both hold
    p = np.array([at_distance(0, +1, MARGIN + 0.1), at_distance(0, +1, MARGIN + 0.1)])
    p[1] += np.array([-1.0, 1.0, 0.0]) / np.sqrt(2) * 0.6 * SEP
    v = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
    u = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    assert res.velocity[0, 0] <= 1e-9  # not towards the north wall
    assert res.velocity[0] @ u <= 1e-9  # not towards the partner
    assert res.fence_limited == (0,)


def test_a_vehicle_squeezed_between_partners_obeys_every_rule() -> None:
    # two partners almost opposite each other: alternating projections creep; the filter must
    # still return a velocity that closes on neither (stopping is allowed)
    centre = np.array([0.0, 0.0, -1.2])
    a = np.array([1.0, 0.0, 0.0])
    b = np.array([-np.cos(0.02), np.sin(0.02), 0.0])
    p = np.array([centre, centre + 0.3 * a, centre + 0.3 * b])
    v = np.array([[0.2, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(3, bool), NO_OBSTACLES, LO, HI, PARAMS)
    assert res.velocity[0] @ a <= 1e-9
    assert res.velocity[0] @ b <= 1e-9
    assert np.linalg.norm(res.velocity[0]) <= np.linalg.norm(v[0])


# -- obstacles ------------------------------------------------------------------------------
COLUMN = ObstacleSet(
    cylinder_centres=np.array([[1.0, 0.0]]),
    cylinder_radii=np.array([0.25]),
    cylinder_tops=np.array([-3.0]),
    sphere_centres=np.zeros((0, 3)),
    sphere_radii=np.zeros(0),
)


def test_motion_into_a_close_obstacle_is_removed_and_along_it_kept() -> None:
    p = np.array([[1.0 - 0.25 - 0.05, 0.0, -1.0]])
    v = np.array([[1.0, 0.5, 0.0]])
    res = safety_filter(p, v, np.ones(1, bool), COLUMN, LO, HI, PARAMS)
    assert res.near_obstacle == (0,)
    np.testing.assert_allclose(res.velocity[0], [0.0, 0.5, 0.0], atol=1e-6)
    assert res.fence_limited == ()


def test_an_obstacle_beyond_the_clearance_is_ignored() -> None:
    p = np.array([[1.0 - 0.25 - PARAMS.obstacle_clearance - 0.05, 0.0, -1.0]])
    v = np.array([[1.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(1, bool), COLUMN, LO, HI, PARAMS)
    assert res.near_obstacle == ()
    np.testing.assert_array_equal(res.velocity, v)


# -- the rules as one property --------------------------------------------------------------
coords = st.floats(-3.5, 3.5, allow_nan=False)
speeds = st.floats(-2.0, 2.0, allow_nan=False)


@given(
    arrays(np.float64, (3, 3), elements=coords),
    arrays(np.float64, (3, 3), elements=speeds),
)
@example(
    np.array([[2.35, 0.0, -1.2], [2.35 - 0.19, 0.19, -1.2], [0.0, 0.0, -1.0]]),
    np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]),
)
def test_every_rule_holds_after_the_filter(p: np.ndarray, v: np.ndarray) -> None:
    p[:, 2] = -np.abs(p[:, 2]) * 0.8
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    assume(d[np.triu_indices(3, 1)].min() > 1e-3)  # coincident pairs have no direction
    res = safety_filter(p, v, np.ones(3, bool), COLUMN, LO, HI, PARAMS)
    out = res.velocity
    assert np.all(np.linalg.norm(out, axis=1) <= np.linalg.norm(v, axis=1) + 1e-9)
    lo, hi = LO + MARGIN, HI - MARGIN
    for k in range(3):
        if k in res.geofence_breach:
            assert np.all(out[k] == 0.0)
            continue
        for axis in range(3):
            if p[k, axis] < lo[axis] + MARGIN:
                assert out[k, axis] >= -1e-9
            if axis < 2 and p[k, axis] > hi[axis] - MARGIN:
                assert out[k, axis] <= 1e-9
    for i, j in res.too_close:
        u = (p[j] - p[i]) / np.linalg.norm(p[j] - p[i])
        if i not in res.geofence_breach:
            assert out[i] @ u <= 1e-9
        if j not in res.geofence_breach:
            assert out[j] @ u >= -1e-9
    c = clearance(p, COLUMN)
    for k in res.near_obstacle:
        assert c[k] < PARAMS.obstacle_clearance


@pytest.mark.parametrize(
    ("positions", "velocity", "active", "message"),
    [
        (
            np.zeros((2, 2)),
            np.zeros((2, 3)),
            np.ones(2, bool),
            r"positions must have shape \(N, 3\), got \(2, 2\)",
        ),
        (
            np.zeros(3),
            np.zeros((1, 3)),
            np.ones(1, bool),
            r"positions must have shape \(N, 3\), got \(3,\)",
        ),
        (
            np.zeros((2, 3)),
            np.zeros((3, 3)),
            np.ones(2, bool),
            r"velocity must have shape \(2, 3\), got \(3, 3\)",
        ),
        (
            np.zeros((2, 3)),
            np.zeros((2, 2)),
            np.ones(2, bool),
            r"velocity must have shape \(2, 3\), got \(2, 2\)",
        ),
        (
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            np.ones(3, bool),
            r"active must have shape \(2,\), got \(3,\)",
        ),
    ],
)
def test_misshapen_input_is_named(
    positions: np.ndarray, velocity: np.ndarray, active: np.ndarray, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        safety_filter(positions, velocity, active, NO_OBSTACLES, LO, HI, PARAMS)


@pytest.mark.parametrize(("face", "axis", "sign"), FACES)
def test_exactly_on_the_band_edge_is_outside_the_band(face: str, axis: int, sign: int) -> None:
    edge = (HI - MARGIN) - MARGIN if sign > 0 else (LO + MARGIN) + MARGIN
    p = CENTRE.copy()
    p[axis] = edge[axis]
    v = towards(axis, sign)
    res = filter_one(p, v)
    np.testing.assert_array_equal(res.velocity[0], v)
    assert res.fence_limited == ()
    p[axis] += sign * 1e-6  # a micrometre into the band
    assert filter_one(p, v).fence_limited == (0,)


def test_vehicles_on_the_same_spot_lose_a_component_and_gain_none() -> None:
    # whatever direction the filter picks for a coincident pair, it may only take away: the
    # result is the projection of the command (v' . v = |v'|^2), never a turn into a new direction
    p = np.array([[0.5, 0.5, -1.0], [0.5, 0.5, -1.0]])
    for v in (
        np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]),
        np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]),
        np.array([[0.7, 0.2, -0.3], [-0.1, 0.4, 0.6]]),
    ):
        res = safety_filter(p, v, np.ones(2, bool), NO_OBSTACLES, LO, HI, PARAMS)
        for k in range(2):
            out = res.velocity[k]
            assert out @ v[k] == pytest.approx(out @ out, abs=1e-12)
            assert out @ out <= v[k] @ v[k] + 1e-12


def test_a_zero_obstacle_clearance_switches_the_obstacle_rule_off() -> None:
    params = SafetyParams(obstacle_clearance=0.0)
    for x in (1.0 - 0.25 - 0.01, 1.0 - 0.2):  # just outside the column, and inside it
        p = np.array([[x, 0.0, -1.0]])
        v = np.array([[1.0, 0.0, 0.0]])
        res = safety_filter(p, v, np.ones(1, bool), COLUMN, LO, HI, params)
        assert res.near_obstacle == ()
        np.testing.assert_array_equal(res.velocity, v)


def test_exactly_at_the_obstacle_clearance_is_not_near() -> None:
    params = SafetyParams(obstacle_clearance=0.25)
    p = np.array([[0.5, 0.0, -1.0]])  # 0.5 m from the axis: exactly 0.25 m from the surface
    assert clearance(p, COLUMN)[0] == 0.25
    v = np.array([[1.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(1, bool), COLUMN, LO, HI, params)
    assert res.near_obstacle == ()
    np.testing.assert_array_equal(res.velocity, v)
    p[0, 0] += 1e-6
    assert safety_filter(p, v, np.ones(1, bool), COLUMN, LO, HI, params).near_obstacle == (0,)
