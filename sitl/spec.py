"""What the fleet needs to build one vehicle (``sitl.fleet.Fleet`` takes a list of these)."""

from __future__ import annotations

from dataclasses import dataclass, field

from sitl.config import VehicleSim


@dataclass(frozen=True)
class VehicleSpec:
    """What the fleet needs to build one vehicle."""

    name: str
    autopilot: str
    sysid: int
    link: str
    start_ne: tuple[float, float] = (0.0, 0.0)
    sim: VehicleSim = field(default_factory=VehicleSim)
