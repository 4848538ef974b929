"""Battery-failsafe numbers of one vehicle, derived from its pack and the mission's flight.

Pure arithmetic over the mission model. The flight is estimated as the slowest honest plan:
climb to the mission altitude, fly from the vehicle's start to the path's first waypoint and
along the whole path at the leader's speed, then land, all at the charge rate of
``flying_current_a``. Two fractions of the pack follow:

- ``bat_reserve_frac``: what a landing from mission altitude (plus ``land_reserve_s``) needs.
  An autopilot's critical threshold below it leaves too little charge to come down.
- ``bat_end_frac``: what a full pack still holds when the mission is done. A threshold above
  it fires during the mission on a full pack. A pack too small for the mission has no room
  left: the end is the reserve (and the reserve at most the whole pack).

The GCS lands a vehicle itself at ``safety.battery_land_fraction``; the autopilot's own
failsafe is the backstop for when the GCS is gone, so its critical level belongs between the
reserve and the GCS's level. Voltages per cell are those of a LiPo under load: low at 3.6 V,
critical at 3.5 V; below 3.4 V a loaded cell is nearly empty, above 4.0 V a threshold fires on
a fresh pack. ArduPilot's mAh thresholds are the same fractions times the capacity.
"""

from __future__ import annotations

import itertools
import math

from gcs.config.battery import BatteryPack
from gcs.config.mission import MissionConfig, VehicleConfig

CLIMB_SPEED_M_S = 1.0  # slower than PX4's MPC_TKO_SPEED (1.5) and ArduPilot's PILOT_SPEED_UP
LAND_SPEED_M_S = 0.5  # ArduPilot's LAND_SPEED default (50 cm/s); PX4 lands at 0.7
CELL_LOW_V = 3.6
CELL_CRIT_V = 3.5
CELL_MIN_V = 3.4  # a threshold lower than this (per cell) fires on an empty pack
CELL_MAX_V = 4.0  # a threshold higher than this fires on a full pack


def _up(x: float, step: float) -> float:
    return math.ceil(round(x / step, 9)) * step


def _down(x: float, step: float) -> float:
    return math.floor(round(x / step, 9)) * step


def pack_of(mission: MissionConfig, vehicle: VehicleConfig) -> BatteryPack:
    """The mission's pack, or the vehicle's simulated one when the mission names none."""
    if mission.battery is not None:
        return mission.battery
    sim = vehicle.sim.battery
    return BatteryPack(
        cells=sim.cells, capacity_mah=sim.capacity_mah, flying_current_a=sim.flying_current_a
    )


def flight_time_s(mission: MissionConfig, vehicle: VehicleConfig) -> float:
    """Planned time in the air: climb, reach the path, fly it, land (s)."""
    alt = mission.flight.altitude
    wps = [tuple(map(float, w)) for w in mission.world.path.waypoints]
    # The vehicle's name in this mission (equal, not only the same object: callers compare a
    # vehicle's plan across variants of one mission).
    name = next((n for n, v in mission.vehicles.items() if v is vehicle), None)
    if name is None:
        name = next((n for n, v in mission.vehicles.items() if v == vehicle), None)
    if name is None:
        raise ValueError(f"vehicle {vehicle.sysid} is not in mission {mission.name!r}")
    start = mission.start_ne(name)  # in the mission frame (a start may be on the map)
    legs = [start, *wps]
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(legs))
    return alt / CLIMB_SPEED_M_S + length / mission.world.path.speed + alt / LAND_SPEED_M_S


def battery_refs(mission: MissionConfig, vehicle: VehicleConfig) -> dict[str, float]:
    """The numbers the battery rules refer to (``Ref`` names), for one vehicle."""
    pack = pack_of(mission, vehicle)
    mah_per_s = pack.flying_current_a / 3.6
    mission_mah = flight_time_s(mission, vehicle) * mah_per_s
    land_s = mission.flight.altitude / LAND_SPEED_M_S + pack.land_reserve_s
    reserve = min(1.0, _up(land_s * mah_per_s / pack.capacity_mah, 0.01))
    end = _down(1.0 - mission_mah / pack.capacity_mah, 0.01)
    gcs_land = mission.safety.battery_land_fraction
    end = max(end, reserve)  # a pack too small for the mission: the range shrinks to the reserve
    cells = float(pack.cells)
    return {
        "pack_cells": cells,
        "pack_capacity_mah": float(pack.capacity_mah),
        "flight_time_s": round(flight_time_s(mission, vehicle), 1),
        "bat_reserve_frac": reserve,
        "bat_end_frac": end,
        "bat_gcs_land_frac": max(reserve, min(gcs_land, end)),
        "bat_reserve_mah": _up(reserve * pack.capacity_mah, 10.0),
        "bat_end_mah": _down(end * pack.capacity_mah, 10.0),
        "batt_low_volt": round(cells * CELL_LOW_V, 2),
        "batt_crt_volt": round(cells * CELL_CRIT_V, 2),
        "batt_volt_min": round(cells * CELL_MIN_V, 2),
        "batt_volt_max": round(cells * CELL_MAX_V, 2),
    }
