"""Injected clocks: the one notion of time every loop, timeout and log uses (GCS and simulator).

``RealClock`` is wall time. ``ScaledClock`` runs ``speed`` times faster than wall time (dry runs
with ``--speed``). ``ElasticClock`` is a ``ScaledClock`` that stands still while the whole process
is not running (a busy machine), for tests about logic rather than timing. ``ManualClock`` only moves when told (unit tests, replay). All expose
``now()`` in seconds (monotonic, arbitrary origin), ``wall()`` in UNIX seconds for log
timestamps, and ``sleep(dt)`` as a coroutine in *clock* seconds.
"""

from __future__ import annotations

import asyncio
import threading
import time
from typing import Protocol


class Clock(Protocol):
    """What a loop needs from time."""

    @property
    def speed(self) -> float:
        """How many clock seconds pass per wall second (inf for a manual clock)."""
        ...

    def now(self) -> float:
        """Monotonic clock time in seconds."""
        ...

    def wall(self) -> float:
        """UNIX time in seconds for log timestamps: ``now()`` plus a constant (replay relies on it)."""
        ...

    async def sleep(self, dt: float) -> None:
        """Wait ``dt`` clock seconds."""
        ...


class ScaledClock:
    """Wall time sped up by a constant factor; ``speed=1`` is real time."""

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self._speed = float(speed)
        self._t0_mono = time.monotonic()
        self._t0_wall = time.time()

    @property
    def speed(self) -> float:
        return self._speed

    def now(self) -> float:
        return (time.monotonic() - self._t0_mono) * self._speed

    def wall(self) -> float:
        return self._t0_wall + self.now()

    async def sleep(self, dt: float) -> None:
        await asyncio.sleep(max(0.0, dt) / self._speed)

    def sleep_sync(self, dt: float) -> None:
        time.sleep(max(0.0, dt) / self._speed)


class ElasticClock(ScaledClock):
    """A ``ScaledClock`` whose time does not run on while the process is not scheduled.

    Between two readings, clock time advances by ``speed`` times the wall time elapsed, but by
    at most ``speed * max_gap_s``: a process starved of CPU for half a second on a loaded
    machine (or stopped in a debugger) resumes where it was, instead of finding every timeout
    expired at once. A simulation and a ground station sharing one such clock keep running
    against each other at ``speed`` whenever they run at all. Thread-safe. Meant for tests of
    logic on shared machines: a real flight's hiccup is real, so ``gcs dry-run`` keeps the
    plain ``ScaledClock``.
    """

    def __init__(self, speed: float = 1.0, max_gap_s: float = 0.05) -> None:
        super().__init__(speed)
        if not max_gap_s > 0:
            raise ValueError(f"max_gap_s must be > 0, got {max_gap_s!r}")
        self._max_gap_s = float(max_gap_s)
        self._lock = threading.Lock()
        self._last_mono = time.monotonic()
        self._t = 0.0

    def now(self) -> float:
        with self._lock:
            mono = time.monotonic()
            self._t += min(mono - self._last_mono, self._max_gap_s) * self._speed
            self._last_mono = mono
            return self._t


class RealClock(ScaledClock):
    """Wall time."""

    def __init__(self) -> None:
        super().__init__(1.0)


class ManualClock:
    """A clock that moves only through ``advance``; ``sleep`` advances it (single-task use)."""

    def __init__(self, start: float = 0.0, wall_origin: float = 1_700_000_000.0) -> None:
        self._t = float(start)
        self._wall_origin = wall_origin

    @property
    def speed(self) -> float:
        return float("inf")

    def now(self) -> float:
        return self._t

    def wall(self) -> float:
        return self._wall_origin + self._t

    def advance(self, dt: float) -> None:
        if dt < 0:
            raise ValueError(f"dt must be >= 0, got {dt!r}")
        self._t += dt

    def set(self, t: float) -> None:
        if t < self._t:
            raise ValueError(f"time cannot go backwards ({t} < {self._t})")
        self._t = t

    async def sleep(self, dt: float) -> None:
        self.advance(max(0.0, dt))
        await asyncio.sleep(0)

    def sleep_sync(self, dt: float) -> None:
        self.advance(max(0.0, dt))
