"""Rerun with the mission's real controller: a recorded flight is reproduced bit for bit, and a
different Q-table shows up as listed differences (``gcs replay --rerun [--qtable]``)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.config.mission import load_mission
from gcs.mission.controller import Controller
from gcs.record.flight_folder import FlightFolder
from tests.test_record_helpers import encoder, heartbeat, replay_cli

ROOT = Path(__file__).parent.parent / "mission_configs"
TABLE = ROOT / "qtables" / "paper-table-a1.yaml"


def _record(tmp_path: Path, ticks: int = 250) -> Path:
    """Fly the controller on a kinematic model of the vehicles and record it in a flight folder."""
    text = (ROOT / "missions" / "indoor-px4.yaml").read_text() + f"qtable: {TABLE}\n"
    mission_path = tmp_path / "indoor.yaml"
    mission_path.write_text(text)
    mission = load_mission(mission_path)
    names = list(mission.vehicles)
    ctl = Controller(mission, mission.qtable)
    folder = FlightFolder.start(
        mission_path, mission.name, names, root=tmp_path / "flights", qtable_path=mission.qtable
    )
    assert folder.controller_log is not None
    alt = mission.flight.altitude
    pos = np.array([[*v.start, -alt] for v in mission.vehicles.values()], dtype=float)
    vel = np.zeros_like(pos)
    rng = np.random.default_rng(2)
    dt = 1.0 / mission.flight.rate_hz
    for k in range(ticks):
        active = np.array([True, True, not (100 <= k < 140)])  # charlie drops out for a while
        rec = ctl.step(k * dt, pos, vel, active)
        folder.controller_log.write_tick(rec)
        vel = rec.sent + rng.normal(scale=0.01, size=pos.shape)
        pos = pos + dt * vel
    folder.finish({"outcome": "test"})
    return folder.path


def test_rerun_reproduces_the_recorded_flight(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _record(tmp_path)
    assert replay_cli(["replay", str(folder), "--rerun", "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "rerun: 250 ticks, every decision and setpoint identical (bit for bit)" in out


def test_rerun_with_another_table_lists_the_differences(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _record(tmp_path)
    data = yaml.safe_load(TABLE.read_text())
    data["name"] = "reversed"
    data["values"] = {s: list(reversed(row)) for s, row in data["values"].items()}
    other = tmp_path / "reversed.yaml"
    other.write_text(yaml.safe_dump(data))
    assert replay_cli(["replay", str(folder), "--rerun", "--qtable", str(other), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "ticks differ" in out
    assert "action: recorded A" in out and "tick 0 t=0.000" in out
    assert "decisions that differ" in out and "largest change of the sent velocity" in out


def test_rerun_of_a_bare_tlog_says_what_it_needs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tlog = tmp_path / "x.tlog"  # a vehicle's heartbeats: telemetry, but nothing to rerun
    tlog.write_bytes(
        b"".join(
            struct.pack(">Q", int((1.7e9 + k) * 1e6)) + heartbeat(encoder(1)) for k in range(3)
        )
    )
    assert replay_cli(["replay", str(tlog), "--rerun", "--no-plots"]) == 2
    assert "needs the flight's mission.yaml" in capsys.readouterr().err


def test_rerun_with_a_bad_table_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = _record(tmp_path, ticks=5)
    bad = tmp_path / "bad.yaml"
    bad.write_text("fileversion: 1\nname: x\n")
    assert replay_cli(["replay", str(folder), "--rerun", "--qtable", str(bad), "--no-plots"]) == 2
    assert str(bad) in capsys.readouterr().err
    assert (
        replay_cli(
            [
                "replay",
                str(folder),
                "--rerun",
                "--qtable",
                str(tmp_path / "none.yaml"),
                "--no-plots",
            ]
        )
        == 2
    )
    assert "no such Q-table file" in capsys.readouterr().err
