"""The one place the control loop and the web server meet: a latest-value slot.

The loop never waits on a browser. ``Publisher.offer`` is called every control tick; at most
``rate_hz`` times a second (by its own injected clock) it builds a snapshot and puts it in the
``Feed``, which only swaps a reference under a lock. The server thread reads the newest snapshot
when it is ready to send; snapshots it never read are simply replaced. Events (failsafes, mode
changes, STATUSTEXT) are kept in a bounded list with increasing ids, so a client that missed
snapshots still gets every recent event once.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

DEFAULT_RATE_HZ = 10.0
EVENTS_KEEP = 500


@dataclass(frozen=True)
class Reading:
    """What a client gets from one read: the newest snapshot and events after ``since``."""

    seq: int
    snapshot: dict[str, Any] | None
    events: list[dict[str, Any]]
    last_event_id: int
    ended: dict[str, Any] | None


class Feed:
    """Thread-safe latest snapshot plus a bounded event list (writers never block on readers)."""

    def __init__(self, events_keep: int = EVENTS_KEEP) -> None:
        self._lock = threading.Lock()
        self._seq = 0
        self._snapshot: dict[str, Any] | None = None
        self._events: deque[dict[str, Any]] = deque(maxlen=events_keep)
        self._next_event_id = 1
        self._ended: dict[str, Any] | None = None

    def put(self, snapshot: dict[str, Any]) -> None:
        with self._lock:
            self._snapshot = snapshot
            self._seq += 1

    def add_event(self, event: dict[str, Any]) -> None:
        with self._lock:
            self._events.append({**event, "id": self._next_event_id})
            self._next_event_id += 1
            self._seq += 1

    def end(self, outcome: dict[str, Any]) -> None:
        """The flight is over; clients are told ``outcome``."""
        with self._lock:
            self._ended = outcome
            self._seq += 1

    @property
    def seq(self) -> int:
        return self._seq

    def read(self, since_event_id: int = 0) -> Reading:
        with self._lock:
            new = [e for e in self._events if e["id"] > since_event_id]
            last = self._next_event_id - 1
            return Reading(self._seq, self._snapshot, new, last, self._ended)


class Publisher:
    """Calls ``build`` and publishes its result at most ``rate_hz`` times per ``now`` second."""

    def __init__(
        self,
        feed: Feed,
        rate_hz: float = DEFAULT_RATE_HZ,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
        self.feed = feed
        self.period_s = 1.0 / rate_hz
        self._now = now
        self._next = -float("inf")
        self.published = 0

    def offer(self, build: Callable[[], dict[str, Any]]) -> bool:
        """Publish ``build()`` if a period has passed since the last one; True if it did."""
        t = self._now()
        if t < self._next:
            return False
        # The next slot is one period after this one, not after the schedule: a late tick
        # does not lead to a burst of catching-up publications.
        self._next = t + self.period_s
        self.feed.put(build())
        self.published += 1
        return True
