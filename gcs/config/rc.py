"""A safety pilot on RC (``rc:`` in the mission YAML); defaults live here only.

With the section, every vehicle is flown with a pilot holding a transmitter bound to it (or a
kill switch): ``gcs check`` applies the rules for RC present instead of the no-RC ones, and
the runner expects the pilot to take a vehicle over at any time. What the others do then is
``on_takeover``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from spacetime.loader import FrozenModel


class RcConfig(FrozenModel):
    """What the GCS does when a pilot (or the vehicle itself) takes a vehicle out of its hands."""

    on_takeover: Literal["continue", "hold", "land"] = Field(
        default="continue",
        description="the other vehicles: `continue` the mission, `hold` where they are for "
        "`hold_s` and then land, or `land` at once",
    )
    hold_s: Annotated[float, Field(gt=0, le=600)] = Field(
        default=30.0, description="with `hold`: how long the others hover before they land, s"
    )
