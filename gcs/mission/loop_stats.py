"""Figures of the control loop: tick rate and pose-to-setpoint latency (bounded memory)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LoopFigures:
    ticks: int
    rate_hz: float
    latency_median_ms: float
    latency_p99_ms: float
    overruns: int
    wait_median_ms: float = float("nan")
    """How long the oldest pose a tick answered had waited (median over answering ticks)."""
    wait_p99_ms: float = float("nan")


class LoopStats:
    """Tick times (clock s) and latencies (wall s) of the last ``keep`` ticks, plus totals."""

    def __init__(self, keep: int = 20_000) -> None:
        self.tick_times: deque[float] = deque(maxlen=keep)
        self.latencies: deque[float] = deque(maxlen=keep)
        self.waits: deque[float] = deque(maxlen=keep)
        self.ticks = 0
        self.overruns = 0

    def tick(
        self, t: float, latency_s: float | None, overrun: bool, wait_s: float | None = None
    ) -> None:
        """One tick at clock time ``t``. ``latency_s``: wall time from the newest pose in hand
        to the end of the tick's sends; ``wait_s``: from the arrival of the oldest pose the tick
        answered (vehicles out of phase: the pose that waited longest for its answer)."""
        self.ticks += 1
        self.tick_times.append(t)
        if latency_s is not None:
            self.latencies.append(latency_s)
        if wait_s is not None and math.isfinite(wait_s):
            self.waits.append(wait_s)
        self.overruns += int(overrun)

    def rate(self, window: float | None = None) -> float:
        times = list(self.tick_times)
        if window is not None and times:
            times = [t for t in times if times[-1] - t <= window]
        if len(times) < 2 or times[-1] <= times[0]:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    def figures(self) -> LoopFigures:
        lat = np.array(self.latencies, dtype=float) * 1e3
        wait = np.array(self.waits, dtype=float) * 1e3
        return LoopFigures(
            ticks=self.ticks,
            rate_hz=self.rate(),
            latency_median_ms=float(np.median(lat)) if lat.size else float("nan"),
            latency_p99_ms=float(np.percentile(lat, 99)) if lat.size else float("nan"),
            overruns=self.overruns,
            wait_median_ms=float(np.median(wait)) if wait.size else float("nan"),
            wait_p99_ms=float(np.percentile(wait, 99)) if wait.size else float("nan"),
        )
