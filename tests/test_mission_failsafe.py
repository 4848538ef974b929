"""Failsafe state machine: transitions happen at the thresholds, final states stay final."""

from __future__ import annotations

from hypothesis import example, given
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


def run_cut(
    period_s: float, last_pose_before_cut_s: float, last_packet_before_cut_s: float
) -> list[tuple[float, Action]]:
    """One vehicle whose link is cut at t = 0, ticked every ``period_s`` until 3x ``link_lost_s``.

    Its last pose arrived ``last_pose_before_cut_s`` before the cut, its last packet of any kind
    ``last_packet_before_cut_s`` before it (never before the pose: the pose is a packet too).
    """
    m = FailsafeMonitor(["a"], P)
    out: list[tuple[float, Action]] = []
    t = period_s
    while t < 3 * P.link_lost_s:
        o = obs(pose_age=t + last_pose_before_cut_s, heard_age=t + last_packet_before_cut_s)
        out += [(t, d.action) for d in m.update({"a": o})]
        t += period_s
    return out


@example(period_s=0.04, pose_lead=0.02, packet_lead=0.0)  # pose, then ATTITUDE, then the cut
@given(
    period_s=st.floats(0.005, 0.5),
    pose_lead=st.floats(0.0, 0.1),
    packet_lead=st.floats(0.0, 0.1),
)
def test_a_cut_link_is_a_lost_link_whatever_came_last(
    period_s: float, pose_lead: float, packet_lead: float
) -> None:
    # The pose stream stops with the link, so both thresholds (equal by default) are passed at
    # about the same tick: which message the vehicle sent last must not decide the diagnosis.
    packet_lead = min(packet_lead, pose_lead)
    actions = run_cut(period_s, pose_lead, packet_lead)
    assert [a for _, a in actions] == [Action.HOLD, Action.DROP]
    t_drop = actions[-1][0]
    assert t_drop + packet_lead > P.link_lost_s
    assert t_drop + packet_lead - period_s <= P.link_lost_s  # at the first tick past it


def test_a_pose_lost_while_the_vehicle_still_talks_lands_at_the_land_threshold() -> None:
    # Motion capture loses the body while the link runs: only a 1 Hz heartbeat is heard.
    m = FailsafeMonitor(["a"], P)
    period = 0.04
    landed_at = None
    for k in range(1, 200):
        t = k * period
        d = m.update({"a": obs(pose_age=t, heard_age=t % 1.0)})
        if any(x.action is Action.LAND for x in d):
            landed_at = t
            break
    assert landed_at is not None
    assert P.stale_pose_land_s < landed_at <= P.stale_pose_land_s + period
    assert m.status["a"] is Status.LANDING
