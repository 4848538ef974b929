"""The mission site (``site:``): where the mission frame is, and whether it is indoors.

- ``kind: indoor``: a motion-capture room. The mission frame is the room's frame, which every
  vehicle's estimator is fed (external vision), so each vehicle's local NED frame *is* the
  mission frame and poses are used as they come. A geodetic origin is optional (it only places
  the room on the map).
- ``kind: outdoor``: GPS. The mission frame is NED about the geodetic origin
  ``lat_deg, lon_deg, alt_amsl_m``, which the operator sets to a point on their field (on the
  ground: mission altitudes are heights above it). Every vehicle's own local frame starts at
  its own EKF origin and is placed in the mission frame through that origin (``gcs.geo``).

A mission without ``site:`` is an indoor one (the stricter rules, and no geodesy).
Defaults live here and nowhere else.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from gcs.geo import Geodetic
from spacetime.loader import FrozenModel

SiteKind = Literal["indoor", "outdoor"]


class SiteConfig(FrozenModel):
    """Where the mission frame's origin is, and how vehicles know their position there."""

    kind: SiteKind = Field(
        default="indoor",
        description="indoor: motion capture, the vehicles' local frame is the mission frame; "
        "outdoor: GPS, each vehicle's frame is placed through its own geodetic origin",
    )
    lat_deg: Annotated[float, Field(ge=-90, le=90, allow_inf_nan=False)] | None = Field(
        default=None, description="latitude of the mission frame's origin, deg (outdoor: required)"
    )
    lon_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] | None = Field(
        default=None, description="longitude of the mission frame's origin, deg (outdoor: required)"
    )
    alt_amsl_m: Annotated[float, Field(ge=-500, le=9000, allow_inf_nan=False)] | None = Field(
        default=None,
        description="ground altitude of the origin above mean sea level, m (outdoor: required)",
    )
    ground_tolerance_m: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        default=3.0,
        description="outdoor preflight: a vehicle standing more than this above or below the "
        "site's altitude means a wrong site altitude (mission heights would be off), m",
    )
    origin_tolerance_m: Annotated[float, Field(gt=0, allow_inf_nan=False)] = Field(
        default=0.5,
        description="outdoor: a vehicle's EKF origin (or home frame) moving more than this in "
        "flight counts as an origin change: the vehicle holds, then lands, m",
    )

    @model_validator(mode="after")
    def _origin_complete(self) -> SiteConfig:
        given = [k for k in ("lat_deg", "lon_deg", "alt_amsl_m") if getattr(self, k) is not None]
        if self.kind == "outdoor" and len(given) < 3:
            missing = [k for k in ("lat_deg", "lon_deg", "alt_amsl_m") if k not in given]
            raise ValueError(
                f"an outdoor site needs its geodetic origin: {', '.join(missing)} missing"
            )
        if 0 < len(given) < 3:
            raise ValueError("give all of lat_deg, lon_deg and alt_amsl_m, or none")
        return self

    @property
    def outdoor(self) -> bool:
        return self.kind == "outdoor"

    @property
    def origin(self) -> Geodetic | None:
        """The mission frame's geodetic origin (``None`` for a room placed nowhere)."""
        if self.lat_deg is None or self.lon_deg is None or self.alt_amsl_m is None:
            return None
        return Geodetic(self.lat_deg, self.lon_deg, self.alt_amsl_m)


class GeodeticStart(FrozenModel):
    """A start given on the map: where the vehicle stands, deg (outdoor sites only)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90, allow_inf_nan=False)] = Field(
        description="start on the map (outdoor sites): latitude where the vehicle stands, deg"
    )
    lon_deg: Annotated[float, Field(ge=-180, le=180, allow_inf_nan=False)] = Field(
        description="start on the map (outdoor sites): longitude where the vehicle stands, deg"
    )
