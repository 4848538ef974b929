"""``--fix``: write the recommended values, never to an armed vehicle, each one read back.

``apply_fix`` shows the diff (``diff_table``), asks (unless ``yes``), then for each vehicle
checks right before every write that its latest HEARTBEAT is fresh and says disarmed, writes
with ``param_set`` (confirmed by the vehicle's PARAM_VALUE) and reads the value back. A vehicle
found armed or silent keeps its remaining values unwritten.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

from rich.console import Console
from rich.table import Table

from gcs.check.model import Verdict
from gcs.check.report import CheckReport
from gcs.check.run import CheckPolicy, CheckSession
from gcs.link import LinkError, ParamError, VehicleState, param_read, param_set
from spacetime.clock import Clock

FixStatus = Literal["written", "refused", "failed", "skipped"]


@dataclass(frozen=True)
class FixOutcome:
    vehicle: str
    parameter: str
    old: float | None
    new: float
    status: FixStatus
    message: str


@dataclass(frozen=True)
class FixResult:
    outcomes: tuple[FixOutcome, ...]
    reboot: tuple[str, ...] = ()  # vehicles that need a reboot for a written value to apply

    @property
    def written(self) -> list[FixOutcome]:
        return [o for o in self.outcomes if o.status == "written"]

    @property
    def ok(self) -> bool:
        return all(o.status == "written" for o in self.outcomes)


def planned_fixes(report: CheckReport) -> list[Verdict]:
    """The rows ``--fix`` would write: parameters not ok that have a fix."""
    return [
        v
        for r in report.vehicles.values()
        if r.info.reachable
        for v in r.verdicts
        if v.verdict != "ok" and v.fix is not None and isinstance(v.value, float)
    ]


def diff_table(fixes: Sequence[Verdict]) -> Table:
    t = Table(title="gcs check --fix: parameters to write")
    for col in ("vehicle", "parameter", "now", "write", "verdict", "note"):
        t.add_column(col)
    for v in fixes:
        note = "reboot to apply" if v.reboot else ""
        t.add_row(v.vehicle, v.parameter, f"{v.value:g}", f"{v.fix:g}", v.verdict, note)
    return t


def _fresh_disarmed(state: VehicleState, clock: Clock, policy: CheckPolicy) -> str | None:
    """None when the vehicle is known disarmed right now, else why not to write."""
    hb = state.heartbeat
    if hb is None or clock.now() - hb.received > policy.armed_fresh_s:
        return f"vehicle {state.name!r}: no fresh HEARTBEAT, cannot tell it is disarmed"
    if hb.armed:
        return f"vehicle {state.name!r} is armed: refusing to write parameters (disarm it first)"
    return None


async def apply_fix(
    report: CheckReport,
    session: CheckSession,
    *,
    yes: bool = False,
    confirm: Callable[[str], bool] | None = None,
    console: Console | None = None,
) -> FixResult:
    """Write every planned fix of ``report`` after showing the diff and asking (unless ``yes``).

    Never writes to an armed vehicle; each write is confirmed by the vehicle's PARAM_VALUE and
    then read back. A vehicle that turns out armed keeps its remaining values unwritten.
    """
    con = console or Console()
    fixes = planned_fixes(report)
    if not fixes:
        con.print("gcs check --fix: nothing to write")
        return FixResult(())
    con.print(diff_table(fixes))
    if not yes:
        ask = confirm or (lambda q: con.input(q + " [y/N] ").strip().lower() in ("y", "yes"))
        if not ask(f"write {len(fixes)} parameter(s)?"):
            con.print("gcs check --fix: nothing written")
            return FixResult(
                tuple(
                    FixOutcome(
                        v.vehicle,
                        v.parameter,
                        _f(v.value),
                        float(v.fix or 0),
                        "skipped",
                        "declined",
                    )
                    for v in fixes
                )
            )
    outcomes: list[FixOutcome] = []
    reboot: list[str] = []
    by_vehicle: dict[str, list[Verdict]] = {}
    for v in fixes:
        by_vehicle.setdefault(v.vehicle, []).append(v)
    for name, rows in by_vehicle.items():
        found = session.state_of(name)
        stop: str | None = None if found else f"vehicle {name!r}: not connected"
        for v in rows:
            new = float(v.fix or 0.0)
            if found is not None and stop is None:
                link, state = found
                stop = _fresh_disarmed(state, session.clock, session.policy)
            if stop is not None:
                outcomes.append(FixOutcome(name, v.parameter, _f(v.value), new, "refused", stop))
                continue
            assert found is not None
            link, state = found
            try:
                await param_set(link, state, v.parameter, new, policy=session.policy.params)
                back = await param_read(link, state, v.parameter, policy=session.policy.params)
            except (ParamError, LinkError) as e:
                outcomes.append(FixOutcome(name, v.parameter, _f(v.value), new, "failed", str(e)))
                continue
            if abs(float(back.value) - new) > 1e-5 * max(1.0, abs(new)):
                msg = f"vehicle {name!r}: {v.parameter} reads back {back.value}, wrote {new:g}"
                outcomes.append(FixOutcome(name, v.parameter, _f(v.value), new, "failed", msg))
                continue
            outcomes.append(
                FixOutcome(name, v.parameter, _f(v.value), new, "written", "written and read back")
            )
            if v.reboot and name not in reboot:
                reboot.append(name)
    result = FixResult(tuple(outcomes), tuple(reboot))
    for o in outcomes:
        if o.status != "written":
            con.print(
                f"{o.vehicle}: {o.parameter} not written: {o.message}", style="red", markup=False
            )
    con.print(f"gcs check --fix: {len(result.written)} of {len(outcomes)} written and read back")
    for name in reboot:
        con.print(f"{name}: reboot the vehicle for the new values to take effect", style="yellow")
    return result


def _f(v: float | str | None) -> float | None:
    return v if isinstance(v, float) else None
