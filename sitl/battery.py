"""A LiPo pack drained by a constant current: charge fraction, voltage, consumed mAh, failure."""

from __future__ import annotations

from sitl.config import BatteryConfig

_CELL_FULL_V = 4.2
_CELL_EMPTY_V = 3.5
_CELL_FAILED_V = 2.5
# Level a failed pack reports (below every firmware's emergency threshold).
FAILED_FRACTION = 0.03


class BatteryCharge:
    """Charge state of one vehicle's battery."""

    def __init__(self, cfg: BatteryConfig) -> None:
        self.cfg = cfg
        self.cells = cfg.cells
        self.consumed_mah = (1.0 - cfg.start_fraction) * cfg.capacity_mah
        self.current = cfg.idle_current_a
        self.failed = False
        self.low = False

    @property
    def fraction(self) -> float:
        if self.failed:
            return min(FAILED_FRACTION, self._charge())
        return self._charge()

    def _charge(self) -> float:
        return max(0.0, 1.0 - self.consumed_mah / self.cfg.capacity_mah)

    @property
    def voltage(self) -> float:
        if self.failed:
            return self.cells * _CELL_FAILED_V
        return self.cells * (_CELL_EMPTY_V + (_CELL_FULL_V - _CELL_EMPTY_V) * self.fraction)

    def drain(self, dt: float, flying: bool) -> None:
        self.current = self.cfg.flying_current_a if flying else self.cfg.idle_current_a
        self.consumed_mah += self.current * dt / 3.6

    def fail(self) -> None:
        self.failed = True
