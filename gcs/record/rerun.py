"""What-if re-runs: feed recorded poses back through a controller and list where it decides otherwise.

The controller is anything with ``step(t, positions, velocities, active) -> TickRecord`` (the
mission's ``Controller``); a fresh one comes from ``controller_factory`` so its internal state
(leader progress, filters) starts as it did in flight. Comparison is bitwise: with the same
code and table every setpoint must come out identical, so any difference at all is reported.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from gcs.record.records import TickRecord, same_bits

SCALAR_FIELDS = ("state", "action", "k_coh", "k_rep")
VEHICLE_FIELDS = ("commanded", "sent")
DEFAULT_FIELDS = (*SCALAR_FIELDS, "leader", *VEHICLE_FIELDS)


class StepController(Protocol):
    """What rerun needs from a controller."""

    def step(
        self, t: float, positions: np.ndarray, velocities: np.ndarray, active: np.ndarray
    ) -> TickRecord: ...


@dataclass(frozen=True)
class Difference:
    """One field that came out differently at one tick (for one vehicle where that applies)."""

    tick: int
    t: float
    field: str
    vehicle: str | None
    recorded: Any
    rerun: Any

    def describe(self) -> str:
        who = f" {self.vehicle}" if self.vehicle else ""
        return f"tick {self.tick} t={self.t:.3f}{who} {self.field}: recorded {_fmt(self.recorded)}, rerun {_fmt(self.rerun)}"


@dataclass(frozen=True)
class RerunReport:
    """Outcome of a re-run: how many ticks, how many differ, and the differences themselves."""

    ticks: int
    differing_ticks: int
    counts: dict[str, int]
    differences: tuple[Difference, ...]
    truncated: bool

    @property
    def identical(self) -> bool:
        return self.differing_ticks == 0

    def describe(self, limit: int = 20) -> str:
        if self.identical:
            return f"rerun: {self.ticks} ticks, every decision and setpoint identical (bit for bit)"
        lines = [
            f"rerun: {self.differing_ticks} of {self.ticks} ticks differ "
            + "("
            + ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
            + ")"
        ]
        lines += ["  " + d.describe() for d in self.differences[:limit]]
        more = len(self.differences) - limit
        if more > 0 or self.truncated:
            lines.append(
                f"  ... {max(more, 0)} more listed{', list truncated' if self.truncated else ''}"
            )
        return "\n".join(lines)


def compare_ticks(
    index: int,
    recorded: TickRecord,
    rerun: TickRecord,
    vehicle_names: Sequence[str],
    fields: Sequence[str] = DEFAULT_FIELDS,
) -> list[Difference]:
    """Bitwise differences between two records of the same tick."""
    out: list[Difference] = []
    for name in fields:
        a, b = getattr(recorded, name), getattr(rerun, name)
        if name in VEHICLE_FIELDS:
            if a.shape != b.shape:
                out.append(Difference(index, recorded.t, name, None, a.shape, b.shape))
                continue
            for i, vname in enumerate(vehicle_names):
                if not same_bits(a[i], b[i]):
                    out.append(Difference(index, recorded.t, name, vname, a[i], b[i]))
        elif not same_bits(a, b):
            out.append(Difference(index, recorded.t, name, None, a, b))
    return out


def rerun(
    ticks: Sequence[TickRecord],
    controller_factory: Callable[[], StepController],
    vehicle_names: Sequence[str],
    fields: Sequence[str] = DEFAULT_FIELDS,
    max_differences: int = 10_000,
) -> RerunReport:
    """Step a fresh controller through the recorded inputs of ``ticks`` and compare outputs."""
    controller = controller_factory()
    counts: Counter[str] = Counter()
    diffs: list[Difference] = []
    differing = 0
    truncated = False
    for k, rec in enumerate(ticks):
        out = controller.step(rec.t, rec.positions, rec.velocities, rec.active)
        found = compare_ticks(k, rec, out, vehicle_names, fields)
        if found:
            differing += 1
            counts.update(d.field for d in found)
            room = max_differences - len(diffs)
            if len(found) > room:
                truncated = True
            diffs += found[: max(room, 0)]
    return RerunReport(
        ticks=len(ticks),
        differing_ticks=differing,
        counts=dict(counts),
        differences=tuple(diffs),
        truncated=truncated,
    )


def _fmt(v: Any) -> str:
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(repr(float(x)) for x in v.ravel()) + "]"
    return repr(v)
