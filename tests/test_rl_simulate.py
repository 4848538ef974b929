"""Simulation: metrics, the figure and animation files, and the three commands end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.cli import main
from gcs.rl.env import SwarmEnv
from gcs.rl.geometry import Geometry
from gcs.rl.metrics import CollisionCounter, CoverageGrid, contacts
from gcs.rl.plotting import animate
from gcs.rl.policies import FixedGains, TablePolicy, run_episode
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import ScenarioConfig, load_scenario
from gcs.rl.simulation import DEFAULT_TABLE, simulate

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
INDOOR = ROOT / "scenarios" / "indoor-3.yaml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_simulate_writes_a_png_and_completes_indoors(tmp_path: Path) -> None:
    sc = load_scenario(INDOOR)
    policy = TablePolicy(load_qtable(DEFAULT_TABLE), sc.base_gain)
    result = simulate(sc, policy, seed=0, out_dir=tmp_path)
    assert result.png is not None and result.png.read_bytes()[:8] == PNG_MAGIC
    assert result.png.stat().st_size > 20_000
    m = result.metrics
    assert m.completed and m.time_to_complete is not None
    assert m.time_to_complete <= sc.duration
    assert 0.0 < m.coverage <= 1.0
    assert m.decisions == len(result.env.timeline) > 0
    # The recorded run is the one the metrics describe.
    pos = np.stack(result.env.trace.positions)
    assert pos.shape[1:] == (3, 3) and np.all(np.isfinite(pos))


def test_same_seed_same_run_and_animation(tmp_path: Path) -> None:
    sc = load_scenario(INDOOR)
    a = run_episode(sc, FixedGains(0.2, 1.0), np.random.default_rng(4), record=True)
    b = run_episode(sc, FixedGains(0.2, 1.0), np.random.default_rng(4), record=True)
    assert a.metrics == b.metrics
    assert np.array_equal(np.stack(a.env.trace.positions), np.stack(b.env.trace.positions))
    gif = animate(a.env, tmp_path / "run.gif", "indoor", max_frames=4)
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_coverage_counts_each_cell_once() -> None:
    g = Geometry(np.zeros((0, 3)), np.array([0.0, 0.0]), np.array([10.0, 10.0]))
    grid = CoverageGrid(g, radius=1.0, resolution=0.1)
    grid.mark(np.array([[5.0, 5.0, -1.0]]))
    once = grid.efficiency()
    assert once == pytest.approx(np.pi / 100.0, rel=0.1)
    grid.mark(np.array([[5.0, 5.0, -1.0]]))
    assert grid.efficiency() == once
    grid.mark(np.array([[2.0, 2.0, -1.0]]))
    assert grid.efficiency() == pytest.approx(2 * once, rel=0.05)


def test_collisions_are_counted_once_per_contact() -> None:
    g = Geometry(np.array([[5.0, 5.0, 1.0]]), np.array([0.0, 0.0]), np.array([10.0, 10.0]))
    far = np.array([[2.0, 2.0, 0.0], [8.0, 8.0, 0.0]])
    touching = np.array([[3.9, 5.0, 0.0], [0.1, 8.0, 0.0]])
    counter = CollisionCounter(2)
    for p in (far, touching, touching, far, touching):
        counter.update(contacts(p, g, radius=0.2))
    assert counter.counts == {"obstacle": 2, "wall": 2, "agent": 0}
    pair = np.array([[2.0, 2.0, 0.0], [2.3, 2.0, 0.0]])
    c = contacts(pair, g, radius=0.2)
    assert c.agent.all() and c.min_distance == pytest.approx(0.3)


def test_session_rules(tmp_path: Path) -> None:
    env = SwarmEnv(load_scenario(INDOOR))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    data = yaml.safe_load((ROOT / "scenarios" / "paper-32.yaml").read_text())
    data["duration"] = 6.0
    ScenarioConfig.model_validate(data)
    p = tmp_path_factory.mktemp("sc") / "short.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_commands_train_then_simulate(
    short_scenario: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "t.yaml"
    assert main(["train", str(short_scenario), "--out", str(table), "--sessions", "3"]) == 0
    out = capsys.readouterr().out
    assert "greedy action per state" in out and "S5" in out
    assert load_qtable(table).file.provenance.sessions == 3
    rc = main(["simulate", str(short_scenario), "--qtable", str(table), "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "coverage efficiency" in out and "state/action timeline" in out
    assert (tmp_path / "paper-32.png").read_bytes()[:8] == PNG_MAGIC


def test_commands_report_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("fileversion: 1\nname: x\n")
    assert main(["simulate", str(bad), "--out", str(tmp_path)]) == 2
    assert "world: required key is missing" in capsys.readouterr().err
