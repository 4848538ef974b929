"""Hard safety limits of a mission (``safety:`` in the mission YAML); defaults live here only."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SafetyParams:
    """Hard limits the safety filter and the failsafes enforce.

    Attributes:
        geofence_margin: width of the band inside the arena walls where motion towards the wall is
            cancelled, m (>= 0).
        min_separation: hard minimum distance between two vehicles, m (> 0).
        obstacle_clearance: distance from an obstacle surface below which motion towards it is
            cancelled, m (>= 0).
        battery_land_fraction: remaining battery fraction below which a vehicle is landed (0-1).
        battery_min_arm_fraction: battery fraction a vehicle needs to pass preflight (0-1).
        stale_pose_hold_s: a pose older than this holds the vehicle (zero velocity), s (> 0).
        stale_pose_land_s: a pose older than this lands the vehicle, s (> stale_pose_hold_s).
        link_lost_s: no packet for this long drops the vehicle from the formation, s (> 0).
        origin_hold_s: after a vehicle's EKF origin moved in flight (outdoors), it holds this
            long before it lands, s (> 0).
    """

    geofence_margin: float = 0.3
    min_separation: float = 0.45
    obstacle_clearance: float = 0.15
    battery_land_fraction: float = 0.2
    battery_min_arm_fraction: float = 0.5
    stale_pose_hold_s: float = 0.3
    stale_pose_land_s: float = 2.0
    link_lost_s: float = 2.0
    origin_hold_s: float = 1.0

    def __post_init__(self) -> None:
        _check(self.geofence_margin >= 0, "geofence_margin", self.geofence_margin, ">= 0")
        _check(self.min_separation > 0, "min_separation", self.min_separation, "> 0")
        _check(self.obstacle_clearance >= 0, "obstacle_clearance", self.obstacle_clearance, ">= 0")
        for name in ("battery_land_fraction", "battery_min_arm_fraction"):
            v = getattr(self, name)
            _check(0.0 <= v <= 1.0, name, v, "in [0, 1]")
        _check(self.stale_pose_hold_s > 0, "stale_pose_hold_s", self.stale_pose_hold_s, "> 0")
        _check(
            self.stale_pose_land_s > self.stale_pose_hold_s,
            "stale_pose_land_s",
            self.stale_pose_land_s,
            "> stale_pose_hold_s",
        )
        _check(self.link_lost_s > 0, "link_lost_s", self.link_lost_s, "> 0")
        _check(self.origin_hold_s > 0, "origin_hold_s", self.origin_hold_s, "> 0")


def _check(ok: bool, name: str, value: float, rule: str) -> None:
    if not ok:
        raise ValueError(f"{name} must be {rule}, got {value!r}")
