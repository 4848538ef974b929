"""The mission's ``link_guard:`` section: how ``udpin`` links pin each vehicle's address.

Configuration only; the pinning itself is ``gcs.link.peers``.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from spacetime.loader import FrozenModel


class LinkGuardConfig(FrozenModel):
    """``link_guard:`` section: how ``udpin`` links pin each vehicle's address."""

    repin: bool = Field(
        default=True,
        description="let a vehicle whose address changes be re-pinned on a valid HEARTBEAT of "
        "its system id (false: the first address is kept for the whole flight)",
    )
    repin_silence_s: Annotated[float, Field(gt=0)] = Field(
        default=0.5,
        description="unsigned links: a re-pin needs the pinned address silent this long, s "
        "(signed links need the mission key instead)",
    )
    probe_hz: Annotated[float, Field(gt=0)] = Field(
        default=50.0,
        description="datagrams a second from unpinned addresses that may be decoded to look "
        "for a vehicle's HEARTBEAT; the rest are dropped unread",
    )
    drop_burst: Annotated[int, Field(ge=1)] = Field(
        default=20,
        description="this many dropped packets (strangers, spoofs, bad signatures) within 1 s "
        "raise an event",
    )
