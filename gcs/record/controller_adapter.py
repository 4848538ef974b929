"""Builds the mission controller for ``--rerun`` from what a flight folder recorded.

Kept apart from ``rerun`` (which only needs the ``step`` protocol) so that comparison logic does
not depend on the control loop's package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from gcs.record.errors import RecordingError
from gcs.record.replay import Flight
from gcs.record.rerun import StepController


def controller_factory(
    fl: Flight, qtable: str | Path | None = None
) -> Callable[[], StepController]:
    """A factory of fresh controllers for the flight's mission and Q-table (or ``qtable``)."""
    if fl.mission is None:
        raise RecordingError(
            f"{fl.source}: --rerun needs the flight's mission.yaml (a flight folder)"
        )
    if fl.controller is None or not fl.controller.ticks:
        raise RecordingError(f"{fl.source}: --rerun needs a controller.log with ticks")
    try:
        # Imported here: every other replay feature works without the control loop's package.
        ctl_mod = importlib.import_module("gcs.mission.controller")
    except ImportError as exc:
        raise RecordingError(f"--rerun: the mission controller is not available ({exc})") from None
    names = tuple(fl.mission.vehicles)
    if fl.controller.vehicle_names != names:
        raise RecordingError(
            f"{fl.source}: controller.log vehicles {list(fl.controller.vehicle_names)} do not match "
            f"the mission's {list(names)}"
        )
    if qtable is not None and not Path(qtable).is_file():
        raise RecordingError(f"{qtable}: no such Q-table file")
    # Replay points the mission's qtable (or dqn) at the folder's copy (None: none was flown);
    # a --qtable given replaces whichever policy the flight flew.
    table = Path(qtable) if qtable is not None else fl.mission.qtable
    network = None if qtable is not None else fl.mission.dqn
    mission = fl.mission

    def make() -> StepController:
        controller: StepController = ctl_mod.Controller(mission, table, None, dqn=network)
        return controller

    return make
