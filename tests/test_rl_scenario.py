"""Scenario files: the shipped ones load and agree with their missions; bad ones name the key."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gcs.config.mission import load_mission
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import hex_lattice, load_scenario
from spacetime.loader import ConfigError

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


def test_indoor_scenario_matches_the_indoor_mission() -> None:
    sc = load_scenario(ROOT / "scenarios" / "indoor-3.yaml")
    m = load_mission(ROOT / "missions" / "indoor-px4.yaml")
    assert sc.world == m.world
    assert sc.agents.count == len(m.vehicles) == 3
    assert sc.agents.altitude == m.flight.altitude
    starts = sorted(tuple(v.start) for v in m.vehicles.values())
    assert sorted(sc.agents.spawn.points or ()) == starts
    assert len(sc.world.obstacles) == 5


def test_paper_scenario_is_32_agents_with_overrides_applied() -> None:
    sc = load_scenario(ROOT / "scenarios" / "paper-32.yaml")
    p = sc.controller_params()
    assert sc.agents.count == 32
    assert p.boids.d0 == 2.0 and p.leader.speed == sc.world.path.speed
    start = sc.spawn_positions(np.random.default_rng(0))
    assert start.shape == (32, 3)
    assert np.allclose(start[:, 2], -sc.agents.altitude)


@pytest.mark.parametrize("count", [1, 3, 7, 32, 100])
def test_hex_lattice_points_are_spaced(count: int) -> None:
    pts = hex_lattice((5.0, -2.0), 2.0, count)
    assert pts.shape == (count, 2)
    if count > 1:
        d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(count) * 1e9
        assert d.min() == pytest.approx(2.0)


def _with(tmp_path: Path, mutate: Any) -> Path:
    data = yaml.safe_load((ROOT / "scenarios" / "paper-32.yaml").read_text())
    mutate(data)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["swarm"]["boids"].update(d00=1), "swarm.boids.d00: unknown key"),
        (lambda d: d["swarm"]["boids"].update(d0=9.0), "d_com (8.0) must be greater than d0"),
        (lambda d: d["swarm"].update(gains=1), "swarm.gains: unknown key"),
        (lambda d: d["swarm"]["leader"].update(speed=3), "set world.path.speed instead"),
        (lambda d: d["states"].update(lookahead=-1), "states: lookahead"),
        (lambda d: d["rewards"].update(bonus=1), "rewards.bonus: unknown key"),
        (lambda d: d.update(decision_period=0.25), "multiple of dt"),
        (lambda d: d["agents"]["spawn"].update(center=[41.0, 0.0]), "inside an obstacle"),
        (lambda d: d["agents"]["spawn"].update(center=[1.0, 0.0]), "outside the arena"),
        (lambda d: d["agents"].update(count=0), "agents.count"),
        (lambda d: d.pop("base_gain"), "base_gain: required key is missing"),
        (lambda d: d.pop("fileversion"), "fileversion"),
    ],
)
def test_bad_scenario_names_the_problem(tmp_path: Path, mutate: Any, expected: str) -> None:
    path = _with(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert expected in str(info.value)


def test_indoor_tables_classify_with_the_indoor_thresholds() -> None:
    sc = load_scenario(ROOT / "scenarios" / "indoor-3.yaml")
    for name in ("paper-table-a1-indoor.yaml", "trained-indoor-3.yaml"):
        assert load_qtable(ROOT / "qtables" / name).state_params == sc.state_params()
