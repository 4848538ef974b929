"""``FlightData``: the arrays replay plots and prints, gathered from a tlog and a controller log.

Every time in it is already on replay's one time base (``gcs.record.timebase``), named by
``time_label``; ``t_range`` spans all of them, so every figure's time axis is the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spacetime.world import World


@dataclass
class Series:
    """A time series: times (K,) and values (K,) or (K, D)."""

    t: np.ndarray
    v: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class FlightData:
    """Per-vehicle series keyed by vehicle name, plus what the flight is measured against."""

    title: str
    trajectories: dict[str, Series] = field(default_factory=dict)  # NED positions (K, 3)
    speeds: dict[str, Series] = field(default_factory=dict)  # m/s
    battery_v: dict[str, Series] = field(default_factory=dict)  # volts
    battery_pct: dict[str, Series] = field(default_factory=dict)  # percent remaining
    distances: dict[str, Series] = field(default_factory=dict)  # "a-b" -> centre distance, m
    leader: Series | None = None  # (K, 3) NED
    state: Series | None = None
    action: Series | None = None
    gains: Series | None = None  # (K, 2): k_coh, k_rep
    events: list[tuple[float, str, str, str]] = field(default_factory=list)  # t, who, text, kind
    world: World | None = None
    altitude: float | None = None
    d0: float = 1.0
    hard_min: float = 0.5
    time_label: str = "time (s)"
    t_range: tuple[float, float] | None = None  # the span of every series and event

    def span(self) -> tuple[float, float] | None:
        """The smallest and largest time of any series or event (None without any)."""
        lo, hi = float("inf"), float("-inf")
        groups = (self.trajectories, self.speeds, self.battery_v, self.battery_pct, self.distances)
        series = [s for g in groups for s in g.values()]
        series += [s for s in (self.leader, self.state, self.action, self.gains) if s is not None]
        for s in series:
            if len(s):
                lo, hi = min(lo, float(np.min(s.t))), max(hi, float(np.max(s.t)))
        for t, *_ in self.events:
            lo, hi = min(lo, t), max(hi, t)
        return (lo, hi) if lo <= hi else None
