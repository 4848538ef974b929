"""Which loader reads which folder of mission_configs/ (one entry per kind of file)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.config.mission import load_mission
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario

LOADERS: dict[str, Callable[[Path], Any]] = {
    "missions": load_mission,
    "scenarios": load_scenario,
    "qtables": load_qtable,
}
