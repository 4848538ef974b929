"""``TickRecord``: what the control loop decided at one tick, the unit of the controller log.

The controller produces one per tick; the controller log stores them bit for bit; replay and
rerun read them back. Arrays are float64 (bool for ``active``), copied and made read-only so a
record cannot change after it is made. Equality is bitwise (``-0.0 != 0.0``, NaN equals the
same NaN), because rerun must tell an exact reproduction from a near one.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

ARRAY_FIELDS_N3 = ("positions", "velocities", "commanded", "sent")


@dataclass(frozen=True, eq=False)
class TickRecord:
    """One control tick for ``N`` vehicles, in the mission's local NED frame (m, m/s).

    ``t`` clock seconds; ``positions``/``velocities`` (N,3) as measured; ``active`` (N,) which
    vehicles the controller flies; ``leader`` (3,) virtual leader position; ``state``/``action``
    Q-table indices (0-based; -1 when none applies); ``k_coh``/``k_rep`` gains used;
    ``commanded`` (N,3) velocity the algorithm asked for; ``sent`` (N,3) velocity actually sent
    after speed/acceleration/geofence limits; ``events`` failsafe events raised this tick.
    """

    t: float
    positions: np.ndarray
    velocities: np.ndarray
    active: np.ndarray
    leader: np.ndarray
    state: int
    action: int
    k_coh: float
    k_rep: float
    commanded: np.ndarray
    sent: np.ndarray
    events: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        pos = _f64(self.positions, "positions")
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"positions: expected shape (N, 3), got {pos.shape}")
        n = pos.shape[0]
        _set(self, "positions", pos)
        for name in ARRAY_FIELDS_N3[1:]:
            arr = _f64(getattr(self, name), name)
            if arr.shape != (n, 3):
                raise ValueError(f"{name}: expected shape ({n}, 3), got {arr.shape}")
            _set(self, name, arr)
        active = np.array(self.active, copy=True)
        if active.shape != (n,) or active.dtype != np.bool_:
            raise ValueError(
                f"active: expected a bool array of shape ({n},), got {active.dtype} {active.shape}"
            )
        active.setflags(write=False)
        _set(self, "active", active)
        leader = _f64(self.leader, "leader")
        if leader.shape != (3,):
            raise ValueError(f"leader: expected shape (3,), got {leader.shape}")
        _set(self, "leader", leader)
        for name in ("state", "action"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise ValueError(f"{name}: expected an int, got {v!r}")
            _set(self, name, int(v))
        for name in ("t", "k_coh", "k_rep"):
            _set(self, name, float(getattr(self, name)))
        events = tuple(self.events)
        for e in events:
            if not isinstance(e, str):
                raise ValueError(f"events: expected strings, got {e!r}")
        _set(self, "events", events)

    @property
    def n(self) -> int:
        """Number of vehicles."""
        return int(self.positions.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TickRecord):
            return NotImplemented
        return all(same_bits(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]


def same_bits(a: Any, b: Any) -> bool:
    """Bitwise equality for floats and float arrays, plain equality for everything else."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
    if isinstance(a, float) and isinstance(b, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return bool(a == b)


def _f64(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a float array ({exc})") from None
    arr.setflags(write=False)
    return arr


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)
