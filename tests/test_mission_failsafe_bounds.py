"""The failsafe state machine at each threshold exactly, with several vehicles per tick, and the
operator abort in-process (the end-to-end Ctrl+C flight lives in test_mission_abort.py).
"""

from __future__ import annotations

import asyncio
import os
import signal

import pytest

from gcs.config.safety import SafetyParams
from gcs.mission.abort import Abort, AbortLevel
from gcs.mission.failsafe import Action, FailsafeMonitor, Observation, Status

P = SafetyParams()


def obs(pose_age: float = 0.0, heard_age: float = 0.0, battery: float | None = 0.9) -> Observation:
    return Observation(pose_age=pose_age, heard_age=heard_age, battery_fraction=battery)


def actions(decisions: list) -> list[tuple[str, Action]]:
    return [(d.vehicle, d.action) for d in decisions]


@pytest.mark.parametrize(
    ("observation", "status"),
    [
        (obs(pose_age=P.stale_pose_hold_s), Status.FLYING),
        (obs(pose_age=P.stale_pose_land_s), Status.HOLDING),
        (obs(heard_age=P.link_lost_s), Status.FLYING),
        (obs(battery=P.battery_land_fraction), Status.FLYING),
    ],
    ids=["hold", "land", "link", "battery"],
)
def test_exactly_at_a_threshold_is_not_past_it(observation: Observation, status: Status) -> None:
    m = FailsafeMonitor(["a"], P)
    m.update({"a": observation})
    assert m.status["a"] is status


def test_every_vehicle_of_a_tick_is_judged_even_after_one_is_final() -> None:
    m = FailsafeMonitor(["a", "b", "c", "d"], P)
    m.force("a", Status.DROPPED)
    ticks = {
        "a": obs(heard_age=99.0),
        "b": obs(heard_age=P.link_lost_s + 0.1),
        "c": obs(battery=P.battery_land_fraction - 0.01),
        "d": obs(pose_age=P.stale_pose_hold_s + 0.01),
    }
    assert actions(m.update(ticks)) == [("b", Action.DROP), ("c", Action.LAND), ("d", Action.HOLD)]
    assert m.flying() == ["d"]


def test_decisions_say_why_in_numbers() -> None:
    m = FailsafeMonitor(["a", "b", "c", "d"], P)
    d = m.update(
        {
            "a": obs(heard_age=2.5),
            "b": obs(battery=0.15),
            "c": obs(pose_age=0.45),
            "d": obs(pose_age=3.0),
        }
    )
    why = {x.vehicle: x.reason for x in d}
    assert why["a"] == "link lost: nothing heard for 2.5 s"
    assert why["b"] == "low battery: 15% < 20%"
    assert why["c"] == "pose stale for 0.45 s: holding"
    assert why["d"] == "pose stale for 3.0 s: landing"
    resumed = m.update({"c": obs()})
    assert [(x.vehicle, x.action, x.reason) for x in resumed] == [
        ("c", Action.RESUME, "pose fresh again: resuming")
    ]


def test_an_unknown_battery_is_no_reason_to_land() -> None:
    m = FailsafeMonitor(["a"], P)
    assert m.update({"a": obs(battery=None)}) == []
    assert m.status["a"] is Status.FLYING


def test_force_records_a_status_decided_elsewhere() -> None:
    m = FailsafeMonitor(["a", "b"], P)
    m.force("a", Status.LANDING)
    assert m.status["a"] is Status.LANDING and m.flying() == ["b"]
    assert m.update({"a": obs(), "b": obs()}) == []  # final: no RESUME, no decision at all


# -- the operator abort -------------------------------------------------------------------------
def test_the_first_request_lands_all_the_second_lands_now_and_more_stay_there() -> None:
    said: list[str] = []
    calls: list[int] = []
    a = Abort(notify=said.append)
    a.on_request = lambda: calls.append(a.level)
    assert a.level is AbortLevel.NONE and a.reason == "" and not a.changed.is_set()
    a.request("Ctrl+C")
    assert a.level is AbortLevel.LAND_ALL and a.reason == "Ctrl+C" and a.changed.is_set()
    assert said == ["Ctrl+C: landing every vehicle (press Ctrl+C again to land in place now)"]
    a.request("SIGTERM")
    assert a.level is AbortLevel.LAND_NOW and a.reason == "SIGTERM"
    assert said[-1] == "SIGTERM again: landing in place NOW"
    a.request("Ctrl+C")
    assert a.level is AbortLevel.LAND_NOW
    assert calls == [AbortLevel.LAND_ALL, AbortLevel.LAND_NOW, AbortLevel.LAND_NOW]


def test_without_a_notifier_the_abort_is_told_on_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    Abort().request("Ctrl+C")
    captured = capsys.readouterr()
    assert "Ctrl+C: landing every vehicle" in captured.err and captured.out == ""


def test_installed_signals_reach_the_abort_and_uninstall_gives_them_back() -> None:
    async def main() -> list[str]:
        said: list[str] = []
        a = Abort(notify=said.append)
        a.install()
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            await asyncio.wait_for(a.changed.wait(), 5.0)
            a.changed.clear()
            os.kill(os.getpid(), signal.SIGINT)
            await asyncio.wait_for(a.changed.wait(), 5.0)
            assert a.level is AbortLevel.LAND_NOW and a.reason == "Ctrl+C"
        finally:
            a.uninstall()
        # nothing of the abort's is left on the loop
        loop = asyncio.get_running_loop()
        assert not loop.remove_signal_handler(signal.SIGINT)
        assert not loop.remove_signal_handler(signal.SIGTERM)
        return said

    said = asyncio.run(main())
    assert said[0].startswith("SIGTERM: landing every vehicle")
    assert said[1] == "Ctrl+C again: landing in place NOW"
