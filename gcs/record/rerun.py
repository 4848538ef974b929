"""What-if re-runs: feed recorded poses back through a controller and list where it decides otherwise.

The controller is anything with ``step(t, positions, velocities, active) -> TickRecord`` (the
mission's ``Controller``); a fresh one comes from ``controller_factory`` so its internal state
(leader progress, filters) starts as it did in flight. Comparison is bitwise: with the same
code and table every setpoint must come out identical, so any difference at all is reported.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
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
        a, b = _fmt(self.field, self.recorded), _fmt(self.field, self.rerun)
        return f"tick {self.tick} t={self.t:.3f}{who} {self.field}: recorded {a}, rerun {b}"


@dataclass(frozen=True)
class DecisionChange:
    """A run of consecutive ticks where the rerun chose another (state, action)."""

    first_tick: int
    last_tick: int
    t_start: float
    t_end: float
    recorded: tuple[int, int]
    rerun: tuple[int, int]

    def describe(self) -> str:
        (rs, ra), (xs, xa) = self.recorded, self.rerun
        n = self.last_tick - self.first_tick + 1
        return (
            f"t={self.t_start:.3f}..{self.t_end:.3f} s (ticks {self.first_tick}-{self.last_tick}, {n}): "
            f"recorded {_label('S', rs)} {_label('A', ra)}, rerun {_label('S', xs)} {_label('A', xa)}"
        )


@dataclass(frozen=True)
class RerunReport:
    """Outcome of a re-run: how many ticks, how many differ, and the differences themselves."""

    ticks: int
    differing_ticks: int
    counts: dict[str, int]
    differences: tuple[Difference, ...]
    truncated: bool
    decisions: tuple[DecisionChange, ...] = ()
    max_sent_delta: dict[str, float] = field(default_factory=dict)  # m/s, per vehicle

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
        if self.max_sent_delta:
            lines.append(
                "  largest change of the sent velocity: "
                + ", ".join(f"{k} {v:.3g} m/s" for k, v in self.max_sent_delta.items())
            )
        if self.decisions:
            lines.append(f"  decisions that differ ({len(self.decisions)} runs):")
            lines += ["    " + d.describe() for d in self.decisions[:limit]]
        lines.append("  first differences:")
        lines += ["    " + d.describe() for d in self.differences[:limit]]
        more = len(self.differences) - limit
        if more > 0 or self.truncated:
            lines.append(
                f"    ... {max(more, 0)} more{' (list truncated)' if self.truncated else ''}"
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
    decisions: list[DecisionChange] = []
    max_delta = dict.fromkeys(vehicle_names, 0.0)
    differing = 0
    truncated = False
    for k, rec in enumerate(ticks):
        out = controller.step(rec.t, rec.positions, rec.velocities, rec.active)
        _note_decision(decisions, k, rec, out)
        if out.sent.shape == rec.sent.shape:
            delta = np.linalg.norm(out.sent - rec.sent, axis=1)
            for i, name in enumerate(vehicle_names):
                if np.isfinite(delta[i]):
                    max_delta[name] = max(max_delta[name], float(delta[i]))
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
        decisions=tuple(decisions),
        max_sent_delta=max_delta if differing else {},
    )


def _note_decision(out: list[DecisionChange], k: int, rec: TickRecord, new: TickRecord) -> None:
    a, b = (rec.state, rec.action), (new.state, new.action)
    if a == b:
        return
    last = out[-1] if out else None
    if last is not None and last.last_tick == k - 1 and (last.recorded, last.rerun) == (a, b):
        out[-1] = DecisionChange(last.first_tick, k, last.t_start, rec.t, a, b)
    else:
        out.append(DecisionChange(k, k, rec.t, rec.t, a, b))


def _label(prefix: str, index: int) -> str:
    return f"{prefix}{index + 1}" if index >= 0 else "none"


def _fmt(field_name: str, v: Any) -> str:
    if field_name == "state":
        return _label("S", int(v))
    if field_name == "action":
        return _label("A", int(v))
    if isinstance(v, np.ndarray):
        return "[" + ", ".join(repr(float(x)) for x in v.ravel()) + "]"
    return repr(v)
