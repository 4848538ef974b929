"""``--fix`` in lock-step: what it plans, asks, writes, refuses and reports, vehicle by vehicle.

The link is replaced by a small recorded vehicle (``Autopilot`` below) that holds parameters,
answers writes and read-backs, and can turn armed, go quiet, refuse or clamp a write; the
simulator-backed end-to-end runs of the same paths are in test_check_sitl.py.
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from typing import Any

import pytest
from pymavlink import mavutil
from rich.console import Console

from gcs.check import fix as fix_mod
from gcs.check.fix import FixOutcome, FixResult, apply_fix, diff_table, planned_fixes
from gcs.check.model import MissionContext, VehicleInfo, Verdict
from gcs.check.report import CheckReport, VehicleReport
from gcs.check.run import CheckPolicy
from gcs.link import LinkError, ParamError, VehicleState
from gcs.link.vehicle_state import Heartbeat, ParamValue
from spacetime.clock import ManualClock

_mav = mavutil.mavlink
ARMED = _mav.MAV_MODE_FLAG_SAFETY_ARMED
POLICY = CheckPolicy(armed_fresh_s=3.0)


def verdict(vehicle: str, param: str, value: Any, fix: float | None, **kw: Any) -> Verdict:
    base: dict[str, Any] = {"needed": "x", "verdict": "fail", "why": "because"}
    return Verdict(vehicle, param, value, fix=fix, **(base | kw))


def report(*rows: Verdict, unreachable: tuple[str, ...] = ()) -> CheckReport:
    ctx = MissionContext("m", "mocap", "indoor", False, False, {})
    names = sorted({v.vehicle for v in rows} | set(unreachable))
    vehicles = {
        n: VehicleReport(
            n,
            VehicleInfo(name=n, link="", reachable=n not in unreachable),
            {},
            tuple(v for v in rows if v.vehicle == n),
        )
        for n in names
    }
    return CheckReport(ctx, vehicles)


@dataclass
class Autopilot:
    """One vehicle behind the session: its parameters and what it does with a write."""

    name: str
    params: dict[str, float] = field(default_factory=dict)
    armed: bool = False
    heard_at: float | None = 0.0
    arm_after_writes: int | None = None
    refuse: set[str] = field(default_factory=set)
    refuse_detail: str = "no PARAM_VALUE after 3 writes"
    clamp: dict[str, float] = field(default_factory=dict)
    writes: list[tuple[str, float]] = field(default_factory=list)
    state: VehicleState = field(init=False)

    def __post_init__(self) -> None:
        self.state = VehicleState(self.name, 1)
        self.beat()

    def beat(self) -> None:
        if self.heard_at is None:
            self.state.heartbeat = None
            return
        self.state.heartbeat = Heartbeat(
            _mav.MAV_AUTOPILOT_PX4, 2, ARMED if self.armed else 0, 0, 3, 3, self.heard_at
        )


class Session:
    """What apply_fix uses of a CheckSession: the clock, the policy and each vehicle's state."""

    def __init__(self, *vehicles: Autopilot, clock: ManualClock | None = None) -> None:
        self.clock = clock or ManualClock()
        self.policy = POLICY
        self.vehicles = {v.name: v for v in vehicles}

    def state_of(self, vehicle: str) -> tuple[Any, VehicleState] | None:
        v = self.vehicles.get(vehicle)
        return None if v is None else (v, v.state)


@pytest.fixture(autouse=True)
def recorded_link(monkeypatch: pytest.MonkeyPatch) -> None:
    async def param_set(link: Autopilot, state: VehicleState, name: str, value: float, **kw: Any):  # type: ignore[no-untyped-def]
        assert kw["policy"] is POLICY.params and state is link.state
        if name in link.refuse:
            raise ParamError(link.name, name, link.refuse_detail)
        link.writes.append((name, value))
        link.params[name] = link.clamp.get(name, value)
        if link.arm_after_writes is not None and len(link.writes) >= link.arm_after_writes:
            link.armed = True
            link.beat()

    async def param_read(link: Autopilot, state: VehicleState, name: str, **kw: Any):  # type: ignore[no-untyped-def]
        assert kw["policy"] is POLICY.params and state is link.state
        return ParamValue(name, link.params[name], _mav.MAV_PARAM_TYPE_REAL32, 0, 1, 0.0)

    monkeypatch.setattr(fix_mod, "param_set", param_set)
    monkeypatch.setattr(fix_mod, "param_read", param_read)


def console() -> tuple[Console, io.StringIO]:
    out = io.StringIO()
    return Console(file=out, width=200, color_system=None), out


async def fix(rep: CheckReport, session: Session, **kw: Any) -> tuple[FixResult, str]:
    con, out = console()
    result = await apply_fix(rep, session, console=con, **kw)  # type: ignore[arg-type]
    return result, out.getvalue()


def run(coro: Any) -> Any:
    import asyncio

    return asyncio.run(coro)


# -- what is planned ----------------------------------------------------------------------------
def test_only_bad_rows_with_a_fix_on_reachable_vehicles_are_planned() -> None:
    rep = report(
        verdict("a", "P1", 0.0, 4.0),
        verdict("a", "P2", 4.0, None, verdict="ok"),
        verdict("a", "P3", 1.0, 2.0, verdict="ok"),  # ok: a fix value alone does not count
        verdict("a", "P4", None, 2.0),  # missing on the vehicle
        verdict("a", "P5", 1.0, None),  # bad but nothing to write
        verdict("a", "P6", 1.0, 3.0, verdict="warn"),
        verdict("b", "P1", 0.0, 4.0),
        unreachable=("b",),
    )
    assert [(v.vehicle, v.parameter) for v in planned_fixes(rep)] == [("a", "P1"), ("a", "P6")]


def test_the_diff_table_shows_each_write() -> None:
    rows = [verdict("a", "P1", 0.5, 4.0, reboot=True), verdict("b", "P2", 2.0, 1.0, verdict="warn")]
    con, out = console()
    con.print(diff_table(rows))
    cells = [[c.strip() for c in ln.split("│")[1:-1]] for ln in out.getvalue().splitlines()]
    assert ["a", "P1", "0.5", "4", "fail", "reboot to apply"] in cells
    assert ["b", "P2", "2", "1", "warn", ""] in cells


# -- nothing to write, declined -----------------------------------------------------------------
def test_nothing_to_fix_writes_nothing_and_asks_nothing() -> None:
    asked: list[str] = []
    res, text = run(fix(report(), Session(), confirm=lambda q: asked.append(q) or True))
    assert res.outcomes == () and res.ok and asked == []
    assert "nothing to write" in text


def test_declined_writes_nothing_and_lists_every_row_as_skipped() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 7.0})
    asked: list[str] = []
    rep = report(verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 7.0, 0.0))
    res, text = run(fix(rep, Session(a), confirm=lambda q: asked.append(q) or False))
    assert asked == ["write 2 parameter(s)?"]
    assert a.writes == []
    assert res.outcomes == (
        FixOutcome("a", "P1", 0.0, 4.0, "skipped", "declined"),
        FixOutcome("a", "P2", 7.0, 0.0, "skipped", "declined"),
    )
    assert "gcs check --fix: parameters to write" in text  # the diff was shown first
    assert not res.ok and res.written == []
    assert "nothing written" in text


def test_accepted_question_writes() -> None:
    a = Autopilot("a", {"P1": 0.0})
    res, _ = run(fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a), confirm=lambda q: True))
    assert a.writes == [("P1", 4.0)] and res.ok


# -- written, read back, reboot -----------------------------------------------------------------
def test_every_fix_is_written_read_back_and_reported() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 7.0, "P3": 1.0})
    b = Autopilot("b", {"P1": 0.0})
    rep = report(
        verdict("a", "P1", 0.0, 4.0, reboot=True),
        verdict("a", "P2", 7.0, 1.5, reboot=True),
        verdict("a", "P3", 1.0, 0.0),
        verdict("b", "P1", 0.0, 4.0),
    )
    res, text = run(fix(rep, Session(a, b), yes=True))
    assert a.writes == [("P1", 4.0), ("P2", 1.5), ("P3", 0.0)] and b.writes == [("P1", 4.0)]
    assert res.ok and len(res.written) == 4
    assert res.outcomes[0] == FixOutcome("a", "P1", 0.0, 4.0, "written", "written and read back")
    assert res.reboot == ("a",)  # once, and only the vehicle whose value needs it
    assert "4 of 4 written and read back" in text
    assert "a: reboot the vehicle for the new values to take effect" in text
    assert "not written" not in text


# -- refused and failed -------------------------------------------------------------------------
def test_an_armed_vehicle_is_refused_and_the_others_written() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0}, armed=True)
    b = Autopilot("b", {"P1": 0.0})
    rep = report(
        verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 0.0, 1.0), verdict("b", "P1", 0.0, 4.0)
    )
    res, text = run(fix(rep, Session(a, b), yes=True))
    assert a.writes == [] and b.writes == [("P1", 4.0)]
    refused = [o for o in res.outcomes if o.vehicle == "a"]
    why = "vehicle 'a' is armed: refusing to write parameters (disarm it first)"
    assert refused == [
        FixOutcome("a", "P1", 0.0, 4.0, "refused", why),
        FixOutcome("a", "P2", 0.0, 1.0, "refused", why),
    ]
    assert f"a: P1 not written: {why}" in text and "1 of 3 written" in text


def test_a_vehicle_that_arms_midway_keeps_its_remaining_values() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0, "P3": 0.0}, arm_after_writes=1)
    rep = report(*(verdict("a", p, 0.0, 1.0) for p in ("P1", "P2", "P3")))
    res, _ = run(fix(rep, Session(a), yes=True))
    assert a.writes == [("P1", 1.0)]
    assert [o.status for o in res.outcomes] == ["written", "refused", "refused"]


@pytest.mark.parametrize(("heard_at", "now"), [(None, 0.0), (0.0, 3.5)], ids=["never", "stale"])
def test_a_vehicle_without_a_fresh_heartbeat_is_refused(heard_at: float | None, now: float) -> None:
    clock = ManualClock(now)
    a = Autopilot("a", {"P1": 0.0}, heard_at=heard_at)
    res, _ = run(fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a, clock=clock), yes=True))
    assert a.writes == []
    (o,) = res.outcomes
    assert o.status == "refused"
    assert o.message == "vehicle 'a': no fresh HEARTBEAT, cannot tell it is disarmed"


def test_a_heartbeat_exactly_as_old_as_allowed_is_fresh() -> None:
    a = Autopilot("a", {"P1": 0.0}, heard_at=0.0)
    clock = ManualClock(POLICY.armed_fresh_s)
    res, _ = run(fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a, clock=clock), yes=True))
    assert res.ok


def test_a_vehicle_not_connected_is_refused_by_name() -> None:
    res, _ = run(fix(report(verdict("ghost", "P1", 0.0, 4.0)), Session(), yes=True))
    (o,) = res.outcomes
    assert (o.status, o.message) == ("refused", "vehicle 'ghost': not connected")


def test_a_failed_write_is_reported_and_the_next_one_still_tried() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0}, refuse={"P1"})
    rep = report(verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 0.0, 2.0))
    res, text = run(fix(rep, Session(a), yes=True))
    assert a.writes == [("P2", 2.0)]
    first, second = res.outcomes
    why = "vehicle 'a': parameter P1: no PARAM_VALUE after 3 writes"
    assert first == FixOutcome("a", "P1", 0.0, 4.0, "failed", why)
    assert second.status == "written"
    assert "1 of 2 written" in text


def test_a_value_that_reads_back_different_is_a_failure() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0}, clamp={"P1": 2.5, "P2": 1.0 + 1e-7})
    rep = report(verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 0.0, 1.0))
    res, _ = run(fix(rep, Session(a), yes=True))
    first, second = res.outcomes
    assert first == FixOutcome(
        "a", "P1", 0.0, 4.0, "failed", "vehicle 'a': P1 reads back 2.5, wrote 4"
    )
    assert second.status == "written"  # within float32 read-back precision


def test_a_link_error_is_a_failure_too(monkeypatch: pytest.MonkeyPatch) -> None:
    async def broken(*a: Any, **k: Any) -> None:
        raise LinkError("vehicle 'a': link closed")

    monkeypatch.setattr(fix_mod, "param_set", broken)
    a = Autopilot("a", {"P1": 0.0})
    res, _ = run(fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a), yes=True))
    assert [(o.status, o.message) for o in res.outcomes] == [("failed", "vehicle 'a': link closed")]


def test_the_read_back_tolerance_scales_with_the_value() -> None:
    # float32 read-back: 1e-5 relative above 1, 1e-5 absolute below
    a = Autopilot(
        "a",
        {"BIG": 0.0, "BIG_OFF": 0.0, "ONE": 0.0, "ONE_OFF": 0.0},
        clamp={"BIG": 1000.005, "BIG_OFF": 1000.02, "ONE": 1.000005, "ONE_OFF": 1.000015},
    )
    rep = report(
        verdict("a", "BIG", 0.0, 1000.0),
        verdict("a", "BIG_OFF", 0.0, 1000.0),
        verdict("a", "ONE", 0.0, 1.0),
        verdict("a", "ONE_OFF", 0.0, 1.0),
    )
    res, _ = run(fix(rep, Session(a), yes=True))
    assert [o.status for o in res.outcomes] == ["written", "failed", "written", "failed"]


def test_a_recent_heartbeat_late_in_the_session_is_fresh() -> None:
    a = Autopilot("a", {"P1": 0.0}, heard_at=100.0)
    res, _ = run(
        fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a, clock=ManualClock(101.0)), yes=True)
    )
    assert res.ok


class _ArmedOnce:
    """A heartbeat that reads armed the first time it is asked, disarmed after."""

    def __init__(self) -> None:
        self.received = 0.0
        self.asked = 0

    @property
    def armed(self) -> bool:
        self.asked += 1
        return self.asked == 1


def test_once_refused_a_vehicle_stays_refused_for_the_rest_of_its_values() -> None:
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0})
    a.state.heartbeat = _ArmedOnce()  # type: ignore[assignment]
    rep = report(verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 0.0, 1.0))
    res, _ = run(fix(rep, Session(a), yes=True))
    assert a.writes == [] and [o.status for o in res.outcomes] == ["refused", "refused"]


@pytest.mark.parametrize(
    ("answer", "written"), [(" Yes ", True), ("y", True), ("n", False), ("", False)]
)
def test_without_a_confirm_function_the_operator_is_asked_on_the_console(
    monkeypatch: pytest.MonkeyPatch, answer: str, written: bool
) -> None:
    prompts: list[str] = []
    con, _ = console()
    monkeypatch.setattr(con, "input", lambda q: prompts.append(q) or answer)
    a = Autopilot("a", {"P1": 0.0})
    res = run(apply_fix(report(verdict("a", "P1", 0.0, 4.0)), Session(a), console=con))  # type: ignore[arg-type]
    assert prompts == ["write 1 parameter(s)? [y/N] "]
    assert (a.writes == [("P1", 4.0)]) is written and res.ok is written


def test_problems_are_red_reboots_yellow_and_messages_not_markup() -> None:
    out = io.StringIO()
    con = Console(file=out, width=200, force_terminal=True, color_system="standard")
    a = Autopilot("a", {"P1": 0.0, "P2": 0.0}, refuse={"P1"}, refuse_detail="[bold]x[/bold]")
    rep = report(verdict("a", "P1", 0.0, 4.0), verdict("a", "P2", 0.0, 1.0, reboot=True))
    run(apply_fix(rep, Session(a), yes=True, console=con))  # type: ignore[arg-type]
    text = out.getvalue()
    not_written = next(ln for ln in text.splitlines() if "not written" in ln)
    assert "\x1b[31m" in not_written  # red
    plain = re.sub("\x1b\\[[0-9;]*m", "", not_written)
    assert "[bold]x[/bold]" in plain  # printed as given, not read as markup
    reboot = next(ln for ln in text.splitlines() if "reboot the vehicle" in ln)
    assert "\x1b[33m" in reboot  # yellow
