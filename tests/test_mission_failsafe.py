"""Failsafe state machine: transitions happen at the thresholds, final states stay final."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from gcs.config.safety import SafetyParams
from gcs.mission.failsafe import Action, FailsafeMonitor, Observation, Status

P = SafetyParams()


def obs(pose_age: float = 0.0, heard_age: float = 0.0, battery: float | None = 0.9) -> Observation:
    return Observation(pose_age=pose_age, heard_age=heard_age, battery_fraction=battery)


def test_stale_pose_holds_then_lands() -> None:
    m = FailsafeMonitor(["a", "b"], P)
    assert m.update({"a": obs(), "b": obs()}) == []
    d = m.update({"a": obs(pose_age=P.stale_pose_hold_s + 0.01), "b": obs()})
    assert [(x.vehicle, x.action) for x in d] == [("a", Action.HOLD)]
    assert m.status["a"] is Status.HOLDING and "a" in m.flying()
    # still stale but below the land threshold: no repeated decision
    assert m.update({"a": obs(pose_age=P.stale_pose_land_s - 0.01), "b": obs()}) == []
    d = m.update({"a": obs(pose_age=P.stale_pose_land_s + 0.01), "b": obs()})
    assert [(x.vehicle, x.action) for x in d] == [("a", Action.LAND)]
    assert m.flying() == ["b"]


def test_fresh_pose_resumes_from_hold() -> None:
    m = FailsafeMonitor(["a"], P)
    m.update({"a": obs(pose_age=P.stale_pose_hold_s * 2)})
    d = m.update({"a": obs(pose_age=0.0)})
    assert [x.action for x in d] == [Action.RESUME]
    assert m.status["a"] is Status.FLYING


def test_link_loss_drops_and_low_battery_lands() -> None:
    m = FailsafeMonitor(["a", "b", "c"], P)
    d = m.update(
        {
            "a": obs(heard_age=P.link_lost_s + 0.1),
            "b": obs(battery=P.battery_land_fraction - 0.01),
            "c": obs(),
        }
    )
    assert {(x.vehicle, x.action) for x in d} == {("a", Action.DROP), ("b", Action.LAND)}
    assert "link lost" in next(x.reason for x in d if x.vehicle == "a")
    assert "battery" in next(x.reason for x in d if x.vehicle == "b")
    assert m.flying() == ["c"]


@given(
    st.lists(
        st.tuples(st.floats(0, 10), st.floats(0, 10), st.one_of(st.none(), st.floats(0, 1))),
        min_size=1,
        max_size=40,
    )
)
def test_final_states_are_final(seq: list[tuple[float, float, float | None]]) -> None:
    m = FailsafeMonitor(["a"], P)
    seen_final = None
    for pose_age, heard_age, battery in seq:
        decisions = m.update({"a": obs(pose_age, heard_age, battery)})
        if seen_final is not None:
            assert decisions == []
            assert m.status["a"] is seen_final
        elif m.status["a"].final:
            seen_final = m.status["a"]
        assert len(decisions) <= 1
