"""Link and hardware faults of one vehicle: loss, latency, duplicates, link cut, scheduled events.

``LinkFaults.pass_through(now, packet)`` says when (if ever) each copy of a packet arrives;
the fleet queues delayed copies. Settings change at run time through the fleet's handles.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from sitl.config import FaultConfig


@dataclass
class SimLinkStats:
    """What the fault layer did, per direction."""

    passed: int = 0
    dropped: int = 0
    duplicated: int = 0
    delayed: int = 0


@dataclass
class LinkFaults:
    """Fault settings of one vehicle's link (both directions)."""

    loss_pct: float = 0.0
    latency_s: float = 0.0
    duplicate_pct: float = 0.0
    cut: bool = False
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    sent: SimLinkStats = field(default_factory=SimLinkStats)
    received: SimLinkStats = field(default_factory=SimLinkStats)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @classmethod
    def from_config(cls, cfg: FaultConfig, rng: np.random.Generator) -> LinkFaults:
        return cls(
            loss_pct=cfg.loss_pct,
            latency_s=cfg.latency_ms / 1000.0,
            duplicate_pct=cfg.duplicate_pct,
            rng=rng,
        )

    def pass_through(self, now: float, outgoing: bool) -> list[float]:
        """Delivery times of a packet at ``now`` (empty: dropped; two entries: duplicated)."""
        with self.lock:
            stats = self.sent if outgoing else self.received
            if self.cut or (self.loss_pct > 0 and self.rng.random() * 100.0 < self.loss_pct):
                stats.dropped += 1
                return []
            copies = 1
            if self.duplicate_pct > 0 and self.rng.random() * 100.0 < self.duplicate_pct:
                copies = 2
                stats.duplicated += 1
            stats.passed += 1
            if self.latency_s > 0:
                stats.delayed += copies
            return [now + self.latency_s] * copies

    @property
    def clean(self) -> bool:
        return (
            not self.cut and self.loss_pct <= 0 and self.latency_s <= 0 and self.duplicate_pct <= 0
        )
