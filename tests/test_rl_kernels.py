"""The compiled kernels agree with the numpy reference (gcs.rl.kernels against gcs.swarm, metrics)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.rl import kernels
from gcs.rl.env import SwarmEnv
from gcs.rl.geometry import Geometry
from gcs.rl.metrics import contacts
from gcs.rl.scenario import load_scenario
from gcs.swarm import LeaderState, ObstacleSet, leader_step, velocity_command
from gcs.swarm.params import BoidsParams, ControllerParams, ObstacleParams

SCENARIOS = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"
pytestmark = pytest.mark.skipif(not kernels.available(), reason="numba is not installed")


def _world(rng: np.random.Generator, m: int, k: int) -> ObstacleSet:
    return ObstacleSet(
        cylinder_centres=rng.uniform(-8, 8, (m, 2)),
        cylinder_radii=rng.uniform(0.3, 2.0, m),
        # Some tops below the flight level, so the rim (corner) case is met too.
        cylinder_tops=-rng.uniform(2.0, 8.0, m),
        sphere_centres=rng.uniform(-8, 8, (k, 3)) * [1, 1, 0.3] - [0, 0, 5],
        sphere_radii=rng.uniform(0.3, 2.0, k),
        arena_lo=np.array([-10.0, -10.0, -12.0]),
        arena_hi=np.array([10.0, 10.0, 0.0]),
    )


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(1, 60),
    m=st.integers(0, 12),
    k=st.integers(0, 4),
    neighbours=st.integers(1, 10),
    k_coh=st.floats(0.0, 3.0),
    k_rep=st.floats(0.0, 3.0),
)
@example(seed=0, n=50, m=5, k=1, neighbours=7, k_coh=0.04, k_rep=2.0)  # the list path (n > 48)
def test_velocity_agrees_with_numpy(
    seed: int, n: int, m: int, k: int, neighbours: int, k_coh: float, k_rep: float
) -> None:
    rng = np.random.default_rng(seed)
    obs = _world(rng, m, k)
    params = ControllerParams(
        boids=BoidsParams(d0=1.5, d_com=6.0, neighbours=neighbours),
        obstacles=ObstacleParams(influence=1.5, wall_influence=1.0, gain=0.3, min_distance=0.1),
    )
    p = np.column_stack([rng.uniform(-9, 9, (n, 2)), rng.uniform(-9, -1, n)])
    prev = rng.normal(0, 0.5, (n, 3))
    lp = np.array([rng.uniform(-9, 9), rng.uniform(-9, 9), -5.0])
    ref = velocity_command(p, prev, lp, obs, k_coh, k_rep, params, 0.1)
    got = kernels.Kernel(params, obs, 0.1).velocity(p, prev, lp, k_coh, k_rep)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)


def test_coincident_agents_agree_with_numpy() -> None:
    p = np.array([[0.0, 0.0, -5.0], [0.0, 0.0, -5.0], [1.0, 0.5, -5.0]])
    params = ControllerParams()
    obs = ObstacleSet.empty()
    ref = velocity_command(p, np.zeros((3, 3)), p.mean(axis=0), obs, 0.5, 1.5, params, 0.1)
    got = kernels.Kernel(params, obs, 0.1).velocity(p, np.zeros((3, 3)), p.mean(axis=0), 0.5, 1.5)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(got))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 40), m=st.integers(0, 10))
def test_contacts_agree_with_numpy(seed: int, n: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    discs = np.column_stack([rng.uniform(-8, 8, (m, 2)), rng.uniform(0.3, 2.0, m)])
    geo = Geometry(discs=discs, lo=np.array([-10.0, -10.0]), hi=np.array([10.0, 10.0]))
    p = np.column_stack([rng.uniform(-10.5, 10.5, (n, 2)), np.full(n, -5.0)])
    ref = contacts(p, geo, 0.3)
    flags, nearest, gap = kernels.contacts_arrays(p, geo.discs, geo.lo, geo.hi, 0.3)
    np.testing.assert_array_equal(flags, ref.flags)
    assert nearest == pytest.approx(ref.min_distance, rel=1e-12)
    assert gap == pytest.approx(ref.obstacle_gap, rel=1e-12, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), segment=st.integers(0, 3), lag=st.floats(0.1, 20.0))
def test_leader_agrees_with_numpy(seed: int, segment: int, lag: float) -> None:
    rng = np.random.default_rng(seed)
    wps = np.column_stack([rng.uniform(-10, 10, (4, 2)), np.full(4, -5.0)])
    lp = ControllerParams().leader
    lp = dataclasses.replace(lp, speed=float(rng.uniform(0.1, 30)), max_lag=lag)
    state = LeaderState(position=rng.uniform(-10, 10, 3) * [1, 1, 0] - [0, 0, 5], segment=segment)
    c = rng.uniform(-10, 10, 3) * [1, 1, 0] - [0, 0, 5]
    ref = leader_step(state, wps, c, 0.1, lp)
    pos, seg, done = kernels.leader_arrays(
        np.array(state.position), segment, False, wps, c, 0.1, lp.speed, lp.max_lag,
        lp.arrive_tolerance,
    )  # fmt: skip
    np.testing.assert_allclose(pos, ref.position, rtol=1e-12, atol=1e-12)
    assert (seg, done) == (ref.segment, ref.done)


@pytest.mark.parametrize("coverage", [False, True])  # the fused period, and the per-step one
def test_env_decision_periods_agree_with_numpy(coverage: bool) -> None:
    sc = load_scenario(SCENARIOS / "task-32.yaml")
    envs = [
        SwarmEnv(sc, field="last-resort", kernel=k, coverage=coverage) for k in ("numpy", "numba")
    ]
    for env in envs:
        env.reset(np.random.default_rng(3))
    for action in (0, 9, 4, 10, 7):  # contract, expand, ... for five decision periods
        out = [env.step(action) for env in envs]
        a, b = envs
        np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-8)
        np.testing.assert_allclose(b.leader.position, a.leader.position, rtol=0, atol=1e-8)
        assert out[0][1:] == out[1][1:]
        assert out[1][0] == pytest.approx(out[0][0], rel=1e-9)
        assert a.counter.counts == b.counter.counts and a.steps == b.steps
