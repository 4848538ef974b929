"""Build the audit's ``MissionContext`` from a mission file.

Which rules apply depends on how the mission flies. The mission file states some of it
directly and the rest is inferred, in this order (an explicit argument always wins):

- pose source: ``mocap`` when the mission has a ``mocap`` section, else ``gps``;
- site: the mission's ``site.kind`` (``indoor`` when the file has no ``site:``, the stricter
  rules);
- RC: a safety pilot's transmitter when the mission has an ``rc`` section (or ``--rc``);
- signing: on when the mission has a ``signing`` section.

The fence numbers rules refer to are derived from the arena: the horizontal fence must reach
the arena corner farthest from the vehicle's start (plus a margin), the vertical fence the
ceiling (plus a margin). The battery numbers come from ``gcs.check.battery``. Defaults live
here and nowhere else.
"""

from __future__ import annotations

import math
from typing import Literal

from gcs.check.battery import battery_refs
from gcs.check.model import MissionContext, VehiclePlan
from gcs.config.mission import MissionConfig

FENCE_MARGIN_M = 1.0  # beyond the farthest arena corner
ALT_MARGIN_M = 0.5  # above the arena ceiling
LOOSE_FACTOR = 2.0  # a fence more than this times the needed size is "far beyond"


def _round_up(x: float, step: float = 0.5) -> float:
    return math.ceil(x / step) * step


def fence_refs(mission: MissionConfig, start: tuple[float, float]) -> dict[str, float]:
    """Fence sizes for a vehicle whose home is ``start`` (``[north, east]``, m)."""
    a = mission.world.arena
    corners = [(n, e) for n in a.north for e in a.east]
    reach = max(math.hypot(n - start[0], e - start[1]) for n, e in corners)
    radius = _round_up(reach + FENCE_MARGIN_M)
    alt = _round_up(a.ceiling + ALT_MARGIN_M)
    return {
        "fence_radius_m": radius,
        "fence_radius_max_m": LOOSE_FACTOR * radius,
        "fence_alt_m": alt,
        "fence_alt_max_m": LOOSE_FACTOR * alt,
        "ceiling_m": a.ceiling,
    }


def _has_section(mission: MissionConfig, name: str) -> bool:
    return getattr(mission, name, None) is not None


def mission_context(
    mission: MissionConfig,
    *,
    pose_source: Literal["mocap", "gps"] | None = None,
    site: Literal["indoor", "outdoor"] | None = None,
    rc: bool | None = None,
    signing: bool | None = None,
) -> MissionContext:
    """The audit's view of ``mission``; keyword arguments override what is inferred."""
    src: Literal["mocap", "gps"] = pose_source or (
        "mocap" if _has_section(mission, "mocap") else "gps"
    )
    where: Literal["indoor", "outdoor"] = site or mission.site.kind
    vehicles = {
        name: VehiclePlan(
            name=name,
            autopilot=v.autopilot,
            link=v.link,
            sysid=v.sysid,
            refs={**fence_refs(mission, mission.start_ne(name)), **battery_refs(mission, v)},
        )
        for name, v in mission.vehicles.items()
    }
    return MissionContext(
        mission=mission.name,
        pose_source=src,
        site=where,
        rc=_has_section(mission, "rc") if rc is None else rc,
        signing=_has_section(mission, "signing") if signing is None else signing,
        vehicles=vehicles,
    )
