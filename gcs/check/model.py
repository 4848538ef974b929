"""The audit's vocabulary: verdicts, what the mission plans, what a vehicle said about itself.

Plain frozen data shared by the pure evaluation (``audit``, ``identity``), the network side
(``run``) and the report. ``VehicleInfo.to_json`` names enums and versions for the JSON report.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from gcs.check.names import autopilot_name, firmware_string, type_name
from gcs.check.rules import TESTED_FIRMWARE, Applies, Autopilot

Outcome = Literal["ok", "warn", "fail"]
RANK: Mapping[Outcome, int] = {"ok": 0, "warn": 1, "fail": 2}


def worst(outcomes: Iterable[Outcome]) -> Outcome:
    """The most severe outcome (``ok`` for none)."""
    out: Outcome = "ok"
    for o in outcomes:
        if RANK[o] > RANK[out]:
            out = o
    return out


@dataclass(frozen=True)
class Verdict:
    """One row of the report: a parameter (or identity item) of one vehicle, judged."""

    vehicle: str
    parameter: str
    value: float | str | None
    needed: str
    verdict: Outcome
    why: str
    fix: float | None = None  # what --fix would write (parameters only, when not ok)
    reboot: bool = False  # the fix takes effect after a reboot

    def to_json(self) -> dict[str, object]:
        return {
            "vehicle": self.vehicle,
            "parameter": self.parameter,
            "value": self.value,
            "needed": self.needed,
            "verdict": self.verdict,
            "why": self.why,
            "fix": self.fix,
            "reboot": self.reboot,
        }


@dataclass(frozen=True)
class VehiclePlan:
    """What the mission says about one vehicle, plus the numbers rules refer to."""

    name: str
    autopilot: Autopilot
    link: str
    sysid: int
    refs: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class MissionContext:
    """The mission as the audit sees it: where it flies, how, and each vehicle's plan."""

    mission: str
    pose_source: Literal["mocap", "gps"]
    site: Literal["indoor", "outdoor"]
    rc: bool  # a safety pilot's RC transmitter is bound to every vehicle
    signing: bool  # the mission signs its MAVLink traffic
    vehicles: Mapping[str, VehiclePlan]
    tested_firmware: Mapping[Autopilot, tuple[str, ...]] = field(
        default_factory=lambda: dict(TESTED_FIRMWARE)
    )

    def applies(self, when: Applies) -> bool:
        if when == "always":
            return True
        if when in ("mocap", "gps"):
            return self.pose_source == when
        if when in ("indoor", "outdoor"):
            return self.site == when
        if when == "rc":
            return self.rc
        if when == "rc_indoor":
            return self.rc and self.site == "indoor"
        return not self.rc  # "no_rc"

    def describe(self) -> str:
        rc = "RC bound" if self.rc else "no RC"
        sign = "signed" if self.signing else "unsigned"
        return f"{self.site}, {self.pose_source}, {rc}, {sign}"


@dataclass(frozen=True)
class VehicleInfo:
    """What a vehicle said about itself on its link (``None`` = not heard)."""

    name: str
    link: str
    reachable: bool
    sysid: int | None = None  # HEARTBEAT source system
    autopilot: int | None = None  # HEARTBEAT.autopilot (MAV_AUTOPILOT)
    vehicle_type: int | None = None  # HEARTBEAT.type (MAV_TYPE)
    flight_sw_version: int | None = None  # AUTOPILOT_VERSION.flight_sw_version
    mavlink_version: int | None = None  # 2 when its packets start with the v2 magic
    signed: bool | None = None  # its packets carry a MAVLink 2 signature
    armed: bool | None = None
    error: str | None = None  # why it was not reachable / not identified

    def to_json(self) -> dict[str, object]:
        return {
            "link": self.link,
            "reachable": self.reachable,
            "sysid": self.sysid,
            "autopilot": autopilot_name(self.autopilot),
            "vehicle_type": type_name(self.vehicle_type),
            "firmware": firmware_string(self.flight_sw_version),
            "mavlink_version": self.mavlink_version,
            "signed": self.signed,
            "armed": self.armed,
            "error": self.error,
        }
