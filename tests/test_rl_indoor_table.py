"""The indoor mission flies the table trained on generated layouts, and lands everything."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from gcs.mission.runner import RunOptions
from gcs.record.controller_log import read_controller_log
from tests.flight_helpers import ROOT as MISSIONS
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

TABLE = MISSIONS.parent / "qtables" / "trained-layouts-indoor-3.yaml"
pytestmark = pytest.mark.slow


def test_the_shipped_indoor_mission_flies_the_layout_trained_table() -> None:
    text = (MISSIONS / "indoor-px4.yaml").read_text()
    assert "qtable: ../qtables/trained-layouts-indoor-3.yaml" in text


@pytest.mark.parametrize("base", ["indoor-px4.yaml", "indoor-ardupilot.yaml"])
def test_dry_run_with_the_layout_trained_table_lands_everything(tmp_path: Path, base: str) -> None:
    def use_table(data: dict[str, Any]) -> None:
        data["qtable"] = str(TABLE.resolve())

    mission = mission_variant(tmp_path, base, use_table)
    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    result = dry_run(mission, 6.0, opts)
    assert result.report.outcome == "completed", result.report.error
    assert result.ok and result.collisions == []
    for name, v in result.report.vehicles.items():
        assert v["landed"] and not v["armed"], f"{name}: {v}"
    folder = result.report.folder
    assert folder is not None
    assert len(read_controller_log(folder / "controller.log")) > 100
