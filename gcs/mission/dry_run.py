"""A dry run: the mission's vehicles simulated in this process, flown by the real runner.

The simulator (``sitl.Fleet``) is built from the same mission file (``dry_run_fleet``): the
same autopilot personalities, ports, start points and world. The GCS side is exactly ``gcs fly``'s code path;
only the far ends of its sockets are simulated. Both share one sped-up clock.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from gcs.config.mission import MissionConfig, load_mission
from gcs.errors import UserError
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.mission.dry_run_mocap import serve_mission_mocap
from gcs.mission.runner import FlightReport, MissionRunner, RunOptions
from gcs.mocap.mission_source import mocap_pose_source
from sitl.fleet import Event, Fleet
from spacetime import event_loop
from spacetime.clock import ScaledClock


class SimulatorSetupError(UserError):
    """The simulated vehicles cannot start (a port the mission's links need is in use, ...)."""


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
    clock: ScaledClock | None = None,
) -> DryRunResult:
    """Fly ``mission_path`` against simulated vehicles at ``speed`` x real time (or on
    ``clock``, which the simulator and the ground station then share)."""
    mission = mission or load_mission(mission_path)
    options = options or RunOptions()
    clock = clock or ScaledClock(speed)
    try:
        fleet = mission_fleet(mission, clock=clock)
    except ValueError as exc:  # the simulator's one error type for a spec it cannot serve
        hint = ""
        if "in use" in str(exc):
            hint = "; is PX4/ArduPilot SITL or 'gcs sitl' already serving these ports?"
        raise SimulatorSetupError(f"simulator: {exc}{hint}") from None
    with fleet:
        if callable(fleet_hook):
            fleet_hook(fleet)
        report = event_loop.run(_fly(mission, Path(mission_path), clock, options, fleet))
        events = fleet.events
    return DryRunResult(report=report, sim_events=list(events))


async def _fly(
    mission: MissionConfig, path: Path, clock: ScaledClock, options: RunOptions, fleet: Fleet
) -> FlightReport:
    if mission.mocap is None or options.pose_source is not None:
        return await MissionRunner(mission, path, clock, options).run()
    # A mocap mission: the simulator serves its vehicles' true poses as a Qualisys QTM system
    # on loopback, and the GCS reads them with the real client library and forwards them.
    server, cfg = await serve_mission_mocap(
        mission.mocap, fleet.true_poses, clock, visible=fleet.mocap_visible
    )
    try:
        opts = dataclasses.replace(options, pose_source=mocap_pose_source(cfg, mission))
        return await MissionRunner(mission, path, clock, opts).run()
    finally:
        await server.stop()
