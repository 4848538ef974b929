"""The failsafe monitor when a vehicle's frame moves (an EKF origin reset, a reboot in the air),
and the exact edge between a stale pose and a lost link."""

from __future__ import annotations

from gcs.config.safety import SafetyParams
from gcs.mission.failsafe import Action, FailsafeMonitor, Observation, Status

P = SafetyParams()


def moved(age: float, reason: str = "", pose_age: float = 0.0) -> Observation:
    return Observation(
        pose_age=pose_age,
        heard_age=0.0,
        battery_fraction=0.9,
        frame_moved_age=age,
        frame_moved_reason=reason,
    )


def fine() -> Observation:
    return Observation(pose_age=0.0, heard_age=0.0, battery_fraction=0.9)


def test_a_moved_frame_holds_at_once_then_lands_at_the_hold_time() -> None:
    m = FailsafeMonitor(["a", "b"], P)
    d = m.update({"a": moved(0.0, "EKF origin moved 12 m"), "b": fine()})
    assert [(x.vehicle, x.action, x.reason) for x in d] == [
        ("a", Action.HOLD, "EKF origin moved 12 m: holding, then landing")
    ]
    assert m.status["a"] is Status.HOLDING and "a" in m.flying()
    # holding already: no second HOLD while the hold time runs
    assert m.update({"a": moved(P.origin_hold_s / 2, "EKF origin moved 12 m"), "b": fine()}) == []
    # exactly at the hold time it lands (the hold is at most origin_hold_s long)
    d = m.update({"a": moved(P.origin_hold_s, "EKF origin moved 12 m"), "b": fine()})
    assert [(x.vehicle, x.action, x.reason) for x in d] == [
        ("a", Action.LAND, "EKF origin moved 12 m: landing")
    ]
    assert m.status["a"] is Status.LANDING and m.flying() == ["b"]


def test_a_moved_frame_without_a_reason_says_its_frame_moved() -> None:
    m = FailsafeMonitor(["a"], P)
    assert [x.reason for x in m.update({"a": moved(0.0)})] == [
        "its frame moved: holding, then landing"
    ]
    assert [x.reason for x in m.update({"a": moved(P.origin_hold_s + 0.1)})] == [
        "its frame moved: landing"
    ]


def test_a_vehicle_held_for_a_stale_pose_is_not_held_twice_when_its_frame_moves() -> None:
    m = FailsafeMonitor(["a"], P)
    m.update({"a": Observation(P.stale_pose_hold_s + 0.1, 0.0, 0.9)})
    assert m.status["a"] is Status.HOLDING
    assert m.update({"a": moved(0.0, pose_age=P.stale_pose_hold_s + 0.1)}) == []
    # the frame's rule, not the pose's, decides from now on: its stale pose does not resume it
    assert m.update({"a": moved(0.5)}) == []
    assert m.status["a"] is Status.HOLDING


def test_a_moved_frame_does_not_stop_the_other_vehicles_being_judged() -> None:
    m = FailsafeMonitor(["a", "b", "c"], P)
    d = m.update(
        {
            "a": moved(0.0),
            "b": Observation(P.stale_pose_hold_s + 0.1, 0.0, 0.9),
            "c": Observation(0.0, P.link_lost_s + 0.1, 0.9),
        }
    )
    assert [(x.vehicle, x.action) for x in d] == [
        ("a", Action.HOLD),
        ("b", Action.HOLD),
        ("c", Action.DROP),
    ]


def test_a_pose_stale_exactly_a_hold_period_longer_than_the_link_is_a_lost_link() -> None:
    # Binary-exact figures: heard_age + stale_pose_hold_s == pose_age, past the land threshold.
    p = SafetyParams(stale_pose_hold_s=0.25, stale_pose_land_s=2.0, link_lost_s=3.0)
    m = FailsafeMonitor(["a"], p)
    d = m.update({"a": Observation(pose_age=2.5, heard_age=2.25, battery_fraction=0.9)})
    assert [x.action for x in d] == [Action.HOLD]  # quiet with its pose: wait for link_lost_s
    # a packet heard just after that: the vehicle talks, its pose is stale: it lands
    d = m.update({"a": Observation(pose_age=2.5, heard_age=2.0, battery_fraction=0.9)})
    assert [x.action for x in d] == [Action.LAND]
