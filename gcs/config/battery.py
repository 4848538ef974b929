"""The packs the vehicles fly on (``battery:`` in the mission YAML); defaults live here only.

``gcs check`` sizes each vehicle's battery failsafes from this pack and the mission's flight
time (``gcs.check.battery``). A mission without the section is taken to fly the simulated
pack of each vehicle (``vehicles.NAME.sim.battery``), which is what a dry run flies.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from spacetime.loader import FrozenModel


class BatteryPack(FrozenModel):
    """A LiPo pack as the autopilot's battery monitor should know it."""

    cells: Annotated[int, Field(ge=1, le=14)] = Field(description="cells in series")
    capacity_mah: Annotated[float, Field(gt=0, le=100_000)] = Field(
        description="rated capacity, mAh"
    )
    flying_current_a: Annotated[float, Field(gt=0, le=500)] = Field(
        description="current drawn in hover and slow flight, A (from a log or the motor table)"
    )
    land_reserve_s: Annotated[float, Field(ge=0, le=600)] = Field(
        default=30.0,
        description="flight time kept in reserve beyond a landing from mission altitude, s",
    )
