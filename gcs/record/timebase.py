"""The one time base replay prints and draws, and how a flight folder's three clocks meet on it.

A flight has one clock (``spacetime.clock``): the controller log's ticks carry its seconds
(``clock.now()``, 0 when the flight started), the tlog and ``events.log`` its UNIX time
(``clock.wall()``, the same clock plus a constant; under ``dry-run --speed`` both run fast).
Replay shows every time as seconds on that flight clock. The constant is taken from

1. the controller log's header (``clock_offset_s``, recorded since it was added), else
2. events seen on both sides: the controller's tick events and the runner's notes in
   ``summary.json`` (flight clock) are also lines of ``events.log`` (UNIX time).

A log with neither (a bare or foreign tlog) is shown in seconds since its first record.
"""

from __future__ import annotations

import re
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

FLIGHT_LABEL = "flight time (s)"
FIRST_RECORD_LABEL = "time since the log's first record (s)"
_SUMMARY_STAMP = re.compile(r"^\[\s*(?P<t>-?\d+(?:\.\d+)?)\]\s(?P<text>.*)$")


@dataclass(frozen=True)
class EventLine:
    """One ``events.log`` line: UNIX time, who (``gcs`` or a vehicle), text."""

    t_unix: float
    who: str
    text: str


def parse_events_log(lines: Iterable[str]) -> list[EventLine]:
    """The well-formed lines of ``events.log`` (``<UNIX time> <source> <text>``), in order."""
    out = []
    for line in lines:
        parts = line.split(" ", 2)
        if len(parts) < 2:
            continue
        try:
            t = float(parts[0])
        except ValueError:
            continue
        out.append(EventLine(t, parts[1], parts[2] if len(parts) > 2 else ""))
    return out


def summary_events(summary: object) -> list[tuple[float, str]]:
    """(flight time, text) of the runner's notes kept in ``summary.json`` (``[  6.06] text``)."""
    events = summary.get("events") if isinstance(summary, dict) else None
    out = []
    for item in events if isinstance(events, list) else []:
        m = _SUMMARY_STAMP.match(item) if isinstance(item, str) else None
        if m:
            out.append((float(m.group("t")), m.group("text")))
    return out


def match_offset(
    flight: Sequence[tuple[float, str]], unix: Sequence[tuple[float, str]]
) -> tuple[float, int] | None:
    """UNIX minus flight time from events on both sides, and how many events matched.

    The k-th occurrence of a text on one side is the k-th on the other; the median of the
    differences is robust to a line written a moment later than its event.
    """
    seen: Counter[str] = Counter()
    index: dict[tuple[str, int], float] = {}
    for t, text in unix:
        index.setdefault((text, seen[text]), t)
        seen[text] += 1
    seen.clear()
    diffs = []
    for t, text in flight:
        u = index.get((text, seen[text]))
        seen[text] += 1
        if u is not None:
            diffs.append(u - t)
    if not diffs:
        return None
    return statistics.median(diffs), len(diffs)


@dataclass(frozen=True)
class TimeBase:
    """Maps each log's own times to the seconds replay shows.

    ``shown = unix_t - unix_offset`` for tlog and events.log stamps, ``flight_t - flight_offset``
    for controller ticks. ``aligned`` says both maps land on one clock.
    """

    unix_offset: float
    flight_offset: float
    label: str
    description: str
    aligned: bool = True

    def from_unix(self, t: float) -> float:
        return t - self.unix_offset

    def from_flight(self, t: float) -> float:
        return t - self.flight_offset


def flight_clock(offset: float, how: str | None) -> TimeBase:
    """The flight clock; ``how`` the tlog and events.log were aligned (None: there are none)."""
    aligned = f"; tlog and events.log aligned to it {how}" if how else ""
    return TimeBase(
        unix_offset=offset,
        flight_offset=0.0,
        label=FLIGHT_LABEL,
        description="times: seconds on the flight clock (0 = start of the flight, as in the "
        f"live view){aligned}",
    )


def first_record(t0: float, what: str = "the tlog") -> TimeBase:
    return TimeBase(
        unix_offset=t0,
        flight_offset=0.0,
        label=FIRST_RECORD_LABEL,
        description=f"times: seconds since the first record of {what}",
    )


def unaligned(t0: float) -> TimeBase:
    """A controller log and a tlog with nothing to align them by (an old folder, no events)."""
    return TimeBase(
        unix_offset=t0,
        flight_offset=0.0,
        label="time (s): telemetry since its first record, controller on the flight clock",
        description="times: NOT ALIGNED: the tlog's seconds since its first record, the "
        "controller log's seconds on the flight clock (no clock offset recorded, no event in "
        "both logs)",
        aligned=False,
    )
