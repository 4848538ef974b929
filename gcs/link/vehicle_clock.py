"""Each vehicle's clock as TIMESYNC showed it, and the time stamps the GCS writes for it.

A forwarded pose carries its capture time: ``VISION_POSITION_ESTIMATE.usec`` and
``ODOMETRY.time_usec`` may be UNIX time or time since the receiver's boot (MAVLink lets the
receiver tell them apart by magnitude). What the autopilots do with it:

- PX4 passes the stamp through its own TIMESYNC filter (``Timesync::sync_stamp``): once it has
  converged on the offset between our answers to its requests and its clock, it adds that
  offset; before that (about 500 exchanges, so some 50 s at its 10 Hz), or if every exchange
  takes over 10 ms (``MAX_RTT_SAMPLE``), it stamps the pose on arrival instead.
- ArduPilot keeps only the stamp's jitter (``correct_offboard_timestamp_usec_to_ms``): any
  steady clock does.

So once ``gcs.link.timesync.measure`` has measured a vehicle, the GCS writes that vehicle's
stamps **in the vehicle's own clock** (time since its boot: our clock plus the measured
offset) and answers its TIMESYNC requests **on the same clock**: PX4's filter then converges
to an offset of about zero and the time it fuses a pose at is the one the GCS wrote. Until
then, and for a vehicle that never answered, stamps and answers are UNIX time on our clock,
as any GCS sends. ``VehicleClocks`` holds one ``VehicleClock`` per (link, system id).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from spacetime.clock import Clock


@dataclass
class VehicleClock:
    """One vehicle's clock: unknown (stamps in UNIX time) or measured by TIMESYNC."""

    offset_ns: float | None = None  # vehicle clock minus ``clock.now()``, ns (TimesyncResult's)

    @property
    def known(self) -> bool:
        return self.offset_ns is not None

    def stamp_ns(self, t_local_s: float, clock: Clock) -> int:
        """A time on ``clock`` (``clock.now()`` seconds) as the stamp this vehicle gets, ns."""
        if self.offset_ns is None:
            return round((clock.wall() - (clock.now() - t_local_s)) * 1e9)
        return round(t_local_s * 1e9 + self.offset_ns)

    def stamp_usec(self, t_local_s: float, clock: Clock) -> int:
        return self.stamp_ns(t_local_s, clock) // 1000


class VehicleClocks:
    """The clock of every vehicle the GCS has measured, by (link URL, system id)."""

    def __init__(self) -> None:
        self._clocks: dict[tuple[str, int], VehicleClock] = {}

    def get(self, url: str, sysid: int) -> VehicleClock:
        """The vehicle's clock (an unknown one, kept, when it was never measured)."""
        return self._clocks.setdefault((url, sysid), VehicleClock())

    def measured(self, url: str, sysid: int, offset_ns: float | None) -> None:
        """Record a measured offset (``TimesyncResult.offset_ns``); None (no answer) keeps what
        was known before."""
        if offset_ns is not None:
            self.get(url, sysid).offset_ns = offset_ns

    def __iter__(self) -> Iterator[tuple[tuple[str, int], VehicleClock]]:
        return iter(self._clocks.items())
