"""A dry run: the mission's vehicles simulated in this process, flown by the real runner.

The simulator (``sitl.Fleet``) is built from the same mission file: the same autopilot
personalities, ports, start points and world. The GCS side is exactly ``gcs fly``'s code path;
only the far ends of its sockets are simulated. Both share one sped-up clock.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from pathlib import Path

from gcs.clock import ScaledClock
from gcs.config.mission import MissionConfig, load_mission
from gcs.mission.runner import FlightReport, MissionRunner, RunOptions
from sitl.fleet import Event, Fleet


@dataclass
class DryRunResult:
    report: FlightReport
    sim_events: list[Event] = field(default_factory=list)

    @property
    def collisions(self) -> list[Event]:
        return [e for e in self.sim_events if e.kind == "collision"]

    @property
    def ok(self) -> bool:
        return self.report.ok and not self.collisions


def dry_run(
    mission_path: str | Path,
    speed: float = 1.0,
    options: RunOptions | None = None,
    mission: MissionConfig | None = None,
    fleet_hook: object = None,
) -> DryRunResult:
    """Fly ``mission_path`` against simulated vehicles at ``speed`` x real time."""
    mission = mission or load_mission(mission_path)
    clock = ScaledClock(speed)
    fleet = Fleet.from_mission(mission, clock=clock)
    with fleet:
        if callable(fleet_hook):
            fleet_hook(fleet)
        runner = MissionRunner(mission, mission_path, clock, options)
        report = asyncio.run(runner.run())
        events = fleet.events
    return DryRunResult(report=report, sim_events=list(events))
