"""``FlightData``: the arrays replay plots and prints, gathered from a tlog and a controller log."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gcs.config.world import World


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
    events: list[tuple[float, str, str]] = field(default_factory=list)  # (t, who, text)
    world: World | None = None
    altitude: float | None = None
    d0: float = 1.0
    hard_min: float = 0.5
    t0: float = 0.0  # times are shown relative to this
