"""The result of one audit: per-vehicle identity, parameters read and verdicts.

``audit_passes(report)`` is what ``gcs fly`` asks before arming: True when no row failed.
``exit_status(report)`` is the status ``gcs check`` returns (0 no fail, 1 any fail; 2 is
reserved for errors that stopped the check itself). ``to_json`` is the ``--json`` report.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from gcs.check.model import MissionContext, Outcome, VehicleInfo, Verdict, worst

EXIT_OK = 0
EXIT_FAIL = 1
EXIT_ERROR = 2


@dataclass(frozen=True)
class VehicleReport:
    """One vehicle: what it said, the parameters read, and every verdict about it."""

    name: str
    info: VehicleInfo
    params: Mapping[str, float]
    verdicts: tuple[Verdict, ...]

    @property
    def outcome(self) -> Outcome:
        return worst(v.verdict for v in self.verdicts)

    def to_json(self) -> dict[str, object]:
        return {
            "name": self.name,
            "outcome": self.outcome,
            "info": self.info.to_json(),
            "params": dict(self.params),
            "verdicts": [v.to_json() for v in self.verdicts],
        }


@dataclass(frozen=True)
class CheckReport:
    """The whole swarm's audit."""

    context: MissionContext
    vehicles: Mapping[str, VehicleReport]
    notes: tuple[str, ...] = field(default=())  # messages for the operator (e.g. reboot needed)

    @property
    def verdicts(self) -> list[Verdict]:
        return [v for r in self.vehicles.values() for v in r.verdicts]

    @property
    def outcome(self) -> Outcome:
        return worst(v.verdict for v in self.verdicts)

    def failures(self) -> list[Verdict]:
        return [v for v in self.verdicts if v.verdict == "fail"]

    def _vehicle_json(self, name: str, report: VehicleReport) -> dict[str, object]:
        plan = self.context.vehicles.get(name)
        # the numbers the rules were resolved against (fence sizes, battery fractions)
        return {**report.to_json(), "mission_numbers": dict(plan.refs) if plan else {}}

    def to_json(self) -> dict[str, object]:
        return {
            "mission": self.context.mission,
            "context": {
                "pose_source": self.context.pose_source,
                "site": self.context.site,
                "rc": self.context.rc,
                "signing": self.context.signing,
            },
            "outcome": self.outcome,
            "passes": audit_passes(self),
            "vehicles": {n: self._vehicle_json(n, r) for n, r in self.vehicles.items()},
            "notes": list(self.notes),
        }


def audit_passes(report: CheckReport) -> bool:
    """True when no verdict is ``fail`` (warnings do not stop a flight)."""
    return not report.failures()


def exit_status(report: CheckReport) -> int:
    """``gcs check``'s exit status for a completed audit: 0 no fail, 1 any fail."""
    return EXIT_OK if audit_passes(report) else EXIT_FAIL


def failure_rows(report: CheckReport) -> list[tuple[str, str, str]]:
    """``(vehicle, check, detail)`` per failed row, for a preflight that lists its refusals."""
    return [
        (v.vehicle, f"audit {v.parameter}", f"{_value(v)} (needs {v.needed}): {v.why}")
        for v in report.failures()
    ]


def verdict_lines(report: CheckReport, verdict: str = "fail") -> list[str]:
    """One line per row with ``verdict``: ``bravo: COM_RCL_EXCEPT = 0 (needs bit 2 set): why``."""
    return [
        f"{v.vehicle}: {v.parameter} = {_value(v)} (needs {v.needed}): {v.why}"
        for v in report.verdicts
        if v.verdict == verdict
    ]


def failure_summary(report: CheckReport) -> str:
    """One line per failed row (see ``verdict_lines``)."""
    return "\n".join(verdict_lines(report, "fail"))


def _value(v: Verdict) -> str:
    """A verdict's value as the operator reads it (``—`` when the vehicle reported none)."""
    if v.value is None:
        return "—"
    return f"{v.value:g}" if isinstance(v.value, float) else str(v.value)
