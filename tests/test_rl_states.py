"""The state classifier: each rule on purpose-built geometry, invariances, and the shipped scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.rl.env import SwarmEnv
from gcs.rl.geometry import Geometry
from gcs.rl.policies import FixedGains, run_episode
from gcs.rl.scenario import load_scenario
from gcs.rl.states import StateParams, classify_state, features

SCENARIOS = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"
P = StateParams(lookahead=8.0, samples=4, narrow_width=8.0, field_radius=4.0, wall_distance=4.0)
NORTH = np.array([1.0, 0.0])


def box(discs: list[tuple[float, float, float]], east: float = 12.0) -> Geometry:
    return Geometry(np.array(discs).reshape(-1, 3), np.array([0.0, -east]), np.array([100.0, east]))


def test_open_space_is_s1() -> None:
    assert classify_state([50.0, 0.0], NORTH, box([]), P) == 0


def test_corridor_narrower_than_threshold_is_s2() -> None:
    assert classify_state([50.0, 0.0], NORTH, box([], east=3.5), P) == 1


def test_doorway_between_obstacles_ahead_is_s2() -> None:
    g = box([(56.0, 4.5, 1.5), (56.0, -4.5, 1.5)])
    assert classify_state([50.0, 0.0], NORTH, g, P) == 1


def test_two_obstacles_beside_the_path_are_s3() -> None:
    g = box([(52.0, 4.5, 1.0), (56.0, -4.5, 1.0)])
    assert classify_state([50.0, 0.0], NORTH, g, P) == 2


def test_near_a_wall_is_s4() -> None:
    assert classify_state([50.0, 9.0], NORTH, box([]), P) == 3


def test_single_obstacle_is_s5() -> None:
    assert classify_state([50.0, 0.0], NORTH, box([(54.0, 4.0, 1.0)]), P) == 4


def test_obstacles_behind_or_far_do_not_count() -> None:
    g = box([(40.0, 0.0, 1.0), (54.0, 11.5 - 0.1, 0.05)])
    f = features([50.0, -6.0], NORTH, g, P)
    assert f.obstacles == 0


@given(
    north=st.floats(-1e3, 1e3),
    east=st.floats(-1e3, 1e3),
    angle=st.floats(0, 2 * np.pi),
    scale=st.floats(0.01, 100.0),
    layout=st.integers(0, 4),
)
def test_state_is_invariant_to_translation_and_heading_length(
    north: float, east: float, angle: float, scale: float, layout: int
) -> None:
    layouts = [
        ([], 12.0, 0.0),
        ([], 3.5, 0.0),
        ([(52.0, 4.5, 1.0), (56.0, -4.5, 1.0)], 12.0, 0.0),
        ([], 12.0, 9.0),
        ([(54.0, 4.0, 1.0)], 12.0, 0.0),
    ]
    discs, half, leader_east = layouts[layout]
    shift = np.array([north, east])
    base = box(discs, half)
    moved = Geometry(
        base.discs + np.r_[shift, 0.0][None, :] if len(discs) else base.discs,
        base.lo + shift,
        base.hi + shift,
    )
    leader = np.array([50.0, leader_east])
    expected = classify_state(leader, NORTH, base, P)
    assert expected == layout
    assert classify_state(leader + shift, NORTH * scale, moved, P) == expected
    # Any heading is accepted; a state is always one of five.
    h = np.array([np.cos(angle), np.sin(angle)])
    assert 0 <= classify_state(leader, h, base, P) <= 4


def test_zero_heading_and_bad_input() -> None:
    assert classify_state([50.0, 0.0, -5.0], [0.0, 0.0, 0.0], box([]), P) == 0
    with pytest.raises(ValueError, match="leader_pos"):
        classify_state([np.nan, 0.0], NORTH, box([]), P)
    with pytest.raises(ValueError, match="narrow_width"):
        StateParams(narrow_width=0.0)


@given(n=st.floats(0.5, 99.5), e=st.floats(-11.5, 11.5), angle=st.floats(0, 2 * np.pi))
def test_free_ray_in_an_empty_box_reaches_the_wall(n: float, e: float, angle: float) -> None:
    g = box([])
    d = np.array([[np.cos(angle), np.sin(angle)]])
    t = g.ray_free_length(np.array([[n, e]]), d, 1e6)[0]
    end = np.array([n, e]) + t * d[0]
    assert abs(g.wall_clearance(end[None, :])[0]) < 1e-6


def test_paper_scenario_visits_all_five_states() -> None:
    sc = load_scenario(SCENARIOS / "paper-32.yaml")
    ep = run_episode(sc, FixedGains(0.5, 2.0), np.random.default_rng(0), coverage=False)
    assert {d.state for d in ep.env.timeline} == {0, 1, 2, 3, 4}
    assert isinstance(ep.env, SwarmEnv)
