"""TIMESYNC with one vehicle: the round trip and the offset between its clock and ours.

The GCS sends TIMESYNC with ``tc1 = 0`` and ``ts1`` = its own time (ns); the autopilot answers
with ``tc1`` = its time (ns) and ``ts1`` echoed. For one exchange sent at ``t0`` and answered
at ``t1`` (our clock), the round trip is ``t1 - t0`` and the vehicle's clock read ``tc1`` at
about the midpoint, so ``offset = tc1 - (t0 + t1) / 2`` (vehicle minus GCS). Of several
exchanges the one with the shortest round trip is kept: queueing only ever adds delay, and
the fastest exchange is the most symmetric. ``estimate`` is pure; ``measure`` runs the
exchanges over a link, each wait bounded.

The other direction: PX4 asks the GCS for TIMESYNC about ten times a second (ArduPilot now and
then; both recordings in ``/work/shared/golden`` show the requests) and translates a forwarded
vision pose's ``time_usec`` into its own clock only once those exchanges converge; until then it
stamps the pose on arrival. ``answer_requests`` answers them on a link, with ``tc1`` on the same
clock the forwarder stamps that vehicle's poses with (``gcs.link.vehicle_clock``).
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pymavlink import mavutil

from gcs.link.connection import Link
from gcs.link.vehicle_state import VehicleState
from spacetime.clock import Clock

if TYPE_CHECKING:
    from gcs.link.vehicle_clock import VehicleClocks

_TIMESYNC = mavutil.mavlink.MAVLink_timesync_message
_PACKED = list(_TIMESYNC.fieldnames) == ["tc1", "ts1"]
"""A dialect whose TIMESYNC has just these fields (pymavlink's packs them in this order) gets
its answers packed by ``Link.send_packed``; another one (with the target extensions) through
pymavlink's encoder."""


@dataclass(frozen=True)
class TimesyncSample:
    """One exchange: sent and received on our clock, the vehicle's reading (all ns)."""

    sent_ns: int
    remote_ns: int
    received_ns: int

    @property
    def rtt_ns(self) -> int:
        return self.received_ns - self.sent_ns

    @property
    def offset_ns(self) -> float:
        return self.remote_ns - (self.sent_ns + self.received_ns) / 2.0


@dataclass(frozen=True)
class TimesyncResult:
    """The best exchange's round trip and offset, with the spread of all of them."""

    offset_ns: float  # vehicle clock minus GCS clock
    rtt_s: float  # shortest round trip
    rtt_median_s: float
    samples: int

    @property
    def one_way_s(self) -> float:
        """Half the shortest round trip: the link's share of a pose's age on arrival."""
        return self.rtt_s / 2.0

    def vehicle_time_ns(self, gcs_ns: float) -> int:
        """A time on our clock expressed on the vehicle's clock."""
        return round(gcs_ns + self.offset_ns)

    def describe(self) -> str:
        return (
            f"round trip {self.rtt_s * 1e3:.1f} ms (median {self.rtt_median_s * 1e3:.1f} ms of "
            f"{self.samples}), vehicle clock {self.offset_ns / 1e9:+.3f} s from ours"
        )

    def to_json(self) -> dict[str, float | int]:
        return {
            "offset_ns": self.offset_ns,
            "rtt_s": self.rtt_s,
            "rtt_median_s": self.rtt_median_s,
            "samples": self.samples,
        }


def estimate(samples: Sequence[TimesyncSample]) -> TimesyncResult | None:
    """The estimate from ``samples`` (None for none; a negative round trip is discarded)."""
    good = [s for s in samples if s.rtt_ns >= 0]
    if not good:
        return None
    best = min(good, key=lambda s: s.rtt_ns)
    return TimesyncResult(
        offset_ns=best.offset_ns,
        rtt_s=best.rtt_ns / 1e9,
        rtt_median_s=statistics.median(s.rtt_ns for s in good) / 1e9,
        samples=len(good),
    )


async def measure(
    link: Link,
    state: VehicleState,
    clock: Clock,
    *,
    count: int = 10,
    interval_s: float = 0.05,
    timeout_s: float = 1.0,
) -> TimesyncResult | None:
    """``count`` exchanges ``interval_s`` apart (clock s); None when the vehicle never answers.

    Answers arriving later than ``timeout_s`` after the last request are not waited for.
    """
    pending: dict[int, int] = {}  # ts1 we sent -> when (ns)
    got: list[TimesyncSample] = []

    def now_ns() -> int:
        return int(clock.now() * 1e9)

    def on_reply(_s: VehicleState, msg: Any) -> None:
        if msg.tc1 == 0 or msg.ts1 not in pending:
            return  # the vehicle's own request to us, or not an answer to ours
        got.append(TimesyncSample(pending.pop(msg.ts1), int(msg.tc1), now_ns()))

    stop = link.subscribe("TIMESYNC", on_reply, state.sysid)
    try:
        for _ in range(count):
            t = now_ns()
            while t in pending:
                t += 1
            pending[t] = t
            link.send(link.mav.timesync_encode(0, t), state)
            await clock.sleep(interval_s)
        deadline = clock.now() + timeout_s
        while pending and clock.now() < deadline:
            await clock.sleep(0.01)
    finally:
        stop()
    return estimate(got)


def answer_requests(
    link: Link, clock: Clock, clocks: VehicleClocks | None = None
) -> Callable[[], None]:
    """Answer every vehicle's TIMESYNC request on ``link``; returns the function that stops.

    ``tc1`` is on the clock the GCS stamps that vehicle's forwarded poses with (its own,
    once ``clocks`` has it measured; else UNIX time): see ``gcs.link.vehicle_clock``.
    """

    def on_request(state: VehicleState, msg: Any) -> None:
        if msg.tc1 != 0:
            return  # an answer (to ``measure``), not a request
        if clocks is None:
            tc1 = int(clock.wall() * 1e9)
        else:
            tc1 = clocks.get(link.url, state.sysid).stamp_ns(clock.now(), clock)
        ts1 = msg.ts1
        if not _PACKED:
            link.send(link.mav.timesync_encode(tc1, ts1), state)
            return
        # PX4 asks about ten times a second, every vehicle: packed as setpoints are
        link.send_packed(
            _TIMESYNC.id,
            _TIMESYNC.unpacker.pack(tc1, ts1),
            state,
            lambda: link.mav.timesync_encode(tc1, ts1),
        )

    return link.subscribe("TIMESYNC", on_request)
