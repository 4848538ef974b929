"""Figures of the control loop: tick rate and pose-to-setpoint latency (bounded memory)."""

from __future__ import annotations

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


class LoopStats:
    """Tick times (clock s) and latencies (wall s) of the last ``keep`` ticks, plus totals."""

    def __init__(self, keep: int = 20_000) -> None:
        self.tick_times: deque[float] = deque(maxlen=keep)
        self.latencies: deque[float] = deque(maxlen=keep)
        self.ticks = 0
        self.overruns = 0

    def tick(self, t: float, latency_s: float | None, overrun: bool) -> None:
        self.ticks += 1
        self.tick_times.append(t)
        if latency_s is not None:
            self.latencies.append(latency_s)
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
        return LoopFigures(
            ticks=self.ticks,
            rate_hz=self.rate(),
            latency_median_ms=float(np.median(lat)) if lat.size else float("nan"),
            latency_p99_ms=float(np.percentile(lat, 99)) if lat.size else float("nan"),
            overruns=self.overruns,
        )
