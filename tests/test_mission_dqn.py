"""A mission flies a Deep Q-learning network (``dqn:``) through the same controller as a Q-table:
the key's validation, the controller's choice, and a dry run of the indoor mission that lands
everything, copies the network into the flight folder and reruns bit for bit from it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.config.mission import load_mission
from gcs.mission.controller import Controller, load_mission_dqn
from gcs.mission.runner import RunOptions
from gcs.record.controller_adapter import controller_factory
from gcs.record.controller_log import read_controller_log
from gcs.record.folder_layout import DQN_NAME, QTABLE_NAME
from gcs.record.replay import load_flight
from gcs.record.rerun import rerun
from gcs.rl.actions import gains
from gcs.rl.dqn import load_dqn, observation
from gcs.rl.env import leader_heading
from gcs.rl.states import features
from spacetime.loader import ConfigError
from tests.flight_helpers import ROOT as MISSIONS
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

QTABLES = MISSIONS.parent / "qtables"
DQN = QTABLES / "dqn-indoor-3.json"


def _fly_dqn(data: dict[str, Any], dqn: Path = DQN) -> None:
    data.pop("qtable", None)
    data["dqn"] = str(dqn)


def test_a_mission_names_a_q_table_or_a_dqn_not_both(tmp_path: Path) -> None:
    both = mission_variant(tmp_path, mutate=lambda d: d.update(dqn=str(DQN)))
    with pytest.raises(ConfigError, match=r"(?s)indoor-px4\.yaml.*dqn: .*not both"):
        load_mission(both)
    missing = mission_variant(tmp_path, mutate=lambda d: _fly_dqn(d, tmp_path / "none.json"))
    with pytest.raises(ConfigError, match=r"(?s)indoor-px4\.yaml.*dqn: .*no such DQN network file"):
        load_mission(missing)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"fileversion": 1, "name": "x"}))
    path = mission_variant(tmp_path, mutate=lambda d: _fly_dqn(d, bad))
    with pytest.raises(ConfigError, match=r"indoor-px4\.yaml: dqn: .*bad\.json: not a DQN file"):
        load_mission_dqn(load_mission(path), path)


def test_the_controller_takes_its_gains_from_the_network(tmp_path: Path) -> None:
    mission = load_mission(mission_variant(tmp_path, mutate=_fly_dqn))
    ctl = Controller(mission, None, dqn=load_mission_dqn(mission, "m.yaml"))
    assert ctl.dqn is not None and ctl.state_params == ctl.dqn.state_params
    pos = np.array([[-3.2, -0.6, -1.2], [-3.2, 0.6, -1.2], [-2.4, 0.0, -1.2]])
    rec = ctl.step(0.0, pos, np.zeros((3, 3)), np.ones(3, dtype=bool))
    assert 0 <= rec.action < 11 and 0 <= rec.state < 5
    assert (rec.k_coh, rec.k_rep) == gains(rec.state, rec.action, mission.flight.base_gain)
    # The action is the network's argmax for the observation of this decision.
    assert ctl.leader is not None
    feats = features(
        ctl.leader.position,
        leader_heading(ctl.leader, ctl.waypoints),
        ctl.geometry,
        ctl.state_params,
    )
    x = observation(
        rec.state, feats, pos, ctl.leader.position, ctl.params.boids.d0, ctl.state_params
    )
    assert rec.action == int(np.argmax(ctl.dqn.net.forward(x)[0]))
    with pytest.raises(ValueError, match="not both"):
        Controller(mission, QTABLES / "trained-indoor-3.yaml", dqn=DQN)


@pytest.mark.slow
def test_the_indoor_mission_flies_a_dqn_lands_and_reruns(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path, "indoor-px4.yaml", mutate=_fly_dqn)
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    result = dry_run(mission, speed=4.0, options=opts)
    assert result.report.outcome == "completed", result.report.error
    assert result.ok and result.collisions == []
    for name, v in result.report.vehicles.items():
        assert v["landed"] and not v["armed"], f"{name}: {v}"
    folder = result.report.folder
    assert folder is not None
    # The flight folder holds the network byte for byte, and no Q-table.
    assert (folder / DQN_NAME).read_bytes() == DQN.read_bytes()
    assert not (folder / QTABLE_NAME).exists()
    ticks = read_controller_log(folder / "controller.log")
    decided = [t for t in ticks if t.action >= 0]
    assert len(decided) > 100
    assert {t.action for t in decided} <= set(range(11))
    assert load_dqn(folder / DQN_NAME).name == "dqn-indoor-3"
    fl = load_flight(folder)
    assert fl.controller is not None and fl.mission is not None and fl.mission.dqn is not None
    same = rerun(fl.controller.ticks, controller_factory(fl), fl.controller.vehicle_names)
    assert same.identical, same.describe()
    table = QTABLES / "trained-indoor-3.yaml"  # --rerun --qtable replaces the network
    other = rerun(fl.controller.ticks, controller_factory(fl, table), fl.controller.vehicle_names)
    assert not other.identical
