"""Generated layouts are valid: start free, goal reachable, openings within range, files round-trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.rl.layouts import LayoutParams, generate, reachable, scenario_yaml, write_scenario
from gcs.rl.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"
TEMPLATE = load_scenario(SCENARIOS / "task-32.yaml")
SEEDS = st.integers(0, 10**6)


@settings(max_examples=25, deadline=None)
@given(seed=SEEDS)
@example(seed=2)  # three openings, two of them a two-row slot
@example(seed=4455)  # an opening offset to the edge left a stub shorter than a column: 9.2 m
def test_layout_is_valid(seed: int) -> None:
    layout = generate(seed, TEMPLATE)
    sc = layout.scenario
    geo = sc.geometry()
    r = sc.agents.radius
    start = sc.spawn_positions(np.random.default_rng(seed))
    # Start free (with jitter too), inside the walls.
    assert (geo.obstacle_clearance(start) > r).all()
    assert (geo.wall_clearance(start) > r).all()
    wps = sc.world.path.waypoints
    assert reachable(geo, wps[0], wps[-1], clearance=r)
    lo, hi = LayoutParams().gap_m
    for o in layout.openings:
        # Measured in the geometry, not taken from the generator's own numbers.
        centre = np.array([[o.north, 0.5 * (o.east_lo + o.east_hi)]] * 2)
        rays = geo.ray_free_length(centre, np.array([[0.0, 1.0], [0.0, -1.0]]), 50.0)
        assert lo - 1e-6 <= rays.sum() <= hi + 1e-6
    # The goal is near a wall, but leaves room for a contracted formation.
    goal = np.array(wps[-1])
    wall = float(geo.wall_clearance(goal[None, :])[0])
    d0 = sc.controller_params().boids.d0
    room = 0.6 * d0 * 0.55 * np.sqrt(sc.agents.count) + r
    assert room < wall <= 2.0 * room + 1.0 + 1e-6


@settings(max_examples=10, deadline=None)
@given(seed=SEEDS)
def test_layout_is_fixed_by_its_seed_and_round_trips_as_a_file(
    seed: int, tmp_path_factory: pytest.TempPathFactory
) -> None:
    a, b = generate(seed, TEMPLATE), generate(seed, TEMPLATE)
    assert scenario_yaml(a) == scenario_yaml(b)
    path = write_scenario(a, tmp_path_factory.mktemp("layout") / "g.yaml")
    assert load_scenario(path) == a.scenario


def test_seeds_give_every_kind_of_segment() -> None:
    kinds = {k for s in range(40) for k in generate(s, TEMPLATE).kinds}
    assert kinds == {"doorway", "offset", "field", "wall_run", "column"}
    widths = [o.width for s in range(40) for o in generate(s, TEMPLATE).openings]
    assert min(widths) < 4.0 and max(widths) > 7.0  # the whole 3-8 m range is drawn


def test_unreachable_goal_is_detected() -> None:
    sc = generate(0, TEMPLATE).scenario
    geo = sc.geometry()
    # A wall right across the corridor: nothing gets through.
    from gcs.rl.geometry import Geometry

    wall = np.array([[40.0, e, 0.8] for e in np.arange(geo.lo[1], geo.hi[1] + 1.0, 1.0)])
    closed = Geometry(np.concatenate([geo.discs, wall]), geo.lo, geo.hi)
    wps = sc.world.path.waypoints
    assert reachable(geo, wps[0], wps[-1], 0.3)
    assert not reachable(closed, wps[0], wps[-1], 0.3)


@pytest.mark.parametrize("bad", [-1])
def test_negative_seed_is_refused(bad: int) -> None:
    with pytest.raises(ValueError):
        generate(bad, TEMPLATE)
