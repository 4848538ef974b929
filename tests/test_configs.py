"""Every file shipped under mission_configs/ loads, and bad files fail naming the YAML path."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.config.mission import load_mission
from spacetime.loader import ConfigError

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


def _kind(path: Path) -> str:
    return path.relative_to(ROOT).parts[0]


ALL_FILES = sorted(ROOT.rglob("*.yaml"))


def test_there_are_configs() -> None:
    assert any(_kind(p) == "missions" for p in ALL_FILES)


@pytest.mark.parametrize("path", ALL_FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_config_loads(path: Path) -> None:
    from tests.config_loaders import LOADERS

    kind = _kind(path)
    loaded = LOADERS[kind](path)
    raw = yaml.safe_load(path.read_text())
    # what was loaded is what the file says, not just something that did not raise
    # (a Q-table with the swarm-state rows is fileversion 2, everything else 1)
    assert raw["fileversion"] == (2 if kind == "qtables" and "swarm_state" in raw else 1)
    assert loaded.name == raw["name"]
    if kind == "missions":
        assert list(loaded.vehicles) == list(raw["vehicles"])
        for name, v in raw["vehicles"].items():
            got = loaded.vehicles[name]
            assert (got.autopilot, got.sysid, got.link) == (v["autopilot"], v["sysid"], v["link"])
            if isinstance(v["start"], dict):  # a start on the map (outdoor sites)
                assert got.start.model_dump() == v["start"]
            else:
                assert tuple(got.start) == tuple(v["start"])
    if kind in ("missions", "scenarios"):
        arena = raw["world"]["arena"]
        assert loaded.world.arena.ceiling == arena["ceiling"]
        assert loaded.world.arena.lo_ned()[:2].tolist() == [arena["north"][0], arena["east"][0]]
        assert len(loaded.world.cylinders()) + len(loaded.world.spheres()) == len(
            raw["world"].get("obstacles", [])
        )
    if kind == "qtables":
        assert loaded.values.shape == (loaded.n_rows, 11) and np.isfinite(loaded.values).all()
        assert loaded.n_rows == (20 if raw["fileversion"] == 2 else 5)
        rows = [raw["values"][loaded.row_label(i)] for i in range(loaded.n_rows)]  # as printed
        np.testing.assert_allclose(loaded.values, np.array(rows, dtype=float))


def _mission_with(tmp_path: Path, mutate) -> Path:  # type: ignore[no-untyped-def]
    data = yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text())
    data["qtable"] = str((ROOT / "missions" / data["qtable"]).resolve())
    mutate(data)
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["vehicles"]["alpha"].update(lnk="x"), "vehicles.alpha.lnk: unknown key"),
        (lambda d: d["vehicles"]["bravo"].update(sysid="two"), "vehicles.bravo.sysid"),
        (lambda d: d["vehicles"]["bravo"].update(sysid=1), "already used by vehicle 'alpha'"),
        (lambda d: d["vehicles"]["charlie"].update(link="udp:nowhere"), "vehicles.charlie.link"),
        (
            lambda d: d["vehicles"]["charlie"].pop("autopilot"),
            "vehicles.charlie.autopilot: required",
        ),
        (lambda d: d["world"]["arena"].update(north=[3, -3]), "world.arena"),
        (lambda d: d["flight"].update(rate_hz=0), "flight.rate_hz"),
        (lambda d: d.update(vehicles={}), "vehicles"),
        (lambda d: d["vehicles"]["alpha"].update(start=[40, 0]), "vehicles.alpha.start"),
        (lambda d: d.pop("fileversion"), "fileversion"),
        (lambda d: d.update(fileversion=7), "fileversion"),
    ],
)
def test_bad_mission_names_the_problem(tmp_path: Path, mutate, expected: str) -> None:  # type: ignore[no-untyped-def]
    path = _mission_with(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_mission(path)
    assert expected in str(info.value)
    assert str(path) in str(info.value)


def test_unreadable_and_non_yaml_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_mission(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("fileversion: 1\nvehicles: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_mission(bad)
