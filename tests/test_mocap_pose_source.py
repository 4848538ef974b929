"""PoseBuffer / PoseSource rules: newest wins, stale by age, frozen bodies, callbacks; mock."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.pose import PoseBuffer, PoseSample, PoseSource
from gcs.pose.mock import MockPoseSource, ScriptPose, static_script
from gcs.pose.source import VELOCITY_GAP_S, differentiated_velocity
from spacetime.clock import ManualClock, ScaledClock


def sample(
    t: float, pos: tuple[float, float, float] = (1.0, 2.0, -1.0), frame: int = 0
) -> PoseSample:
    return PoseSample(
        np.array(pos), np.array([1.0, 0, 0, 0]), t, t + 0.001, frame, velocity_ned_m_s=np.zeros(3)
    )


def test_sample_rejects_bad_shapes() -> None:
    with pytest.raises(ValueError, match="position_ned"):
        PoseSample(np.zeros(2), None, 0.0, 0.0, 0, velocity_ned_m_s=np.zeros(3))
    with pytest.raises(ValueError, match="quaternion_wxyz"):
        PoseSample(np.zeros(3), np.zeros(3), 0.0, 0.0, 0, velocity_ned_m_s=np.zeros(3))
    with pytest.raises(ValueError, match="velocity_ned_m_s"):
        PoseSample(np.zeros(3), None, 0.0, 0.0, 0, velocity_ned_m_s=np.zeros(2))


@given(st.lists(st.floats(0, 100, allow_nan=False), min_size=1, max_size=30))
def test_newest_capture_wins_whatever_the_arrival_order(times: list[float]) -> None:
    buf = PoseBuffer(["alpha"])
    for i, t in enumerate(times):
        buf.publish("alpha", sample(t, (t, 0.0, 0.0), frame=i))
    latest = buf.latest("alpha")
    assert latest is not None
    assert latest.t_capture == max(times)


def test_age_grows_until_new_sample_and_unknown_vehicle_is_named() -> None:
    buf = PoseBuffer(["alpha", "bravo"])
    assert buf.pose_age("alpha", 5.0) == math.inf
    assert buf.stale_vehicles(5.0, 0.3) == ["alpha", "bravo"]
    buf.publish("alpha", sample(1.0))
    assert buf.is_fresh("alpha", 1.2, 0.3)
    assert not buf.is_fresh("alpha", 1.5, 0.3)
    assert buf.stale_vehicles(1.2, 0.3) == ["bravo"]
    with pytest.raises(KeyError, match="charlie"):
        buf.latest("charlie")


def test_frozen_body_is_stale_even_while_samples_keep_arriving() -> None:
    buf = PoseBuffer(["alpha"], frozen_after=0.5)
    for k in range(100):
        buf.publish("alpha", sample(k * 0.01))  # identical values, new timestamps
    now = 0.99 + 0.001
    assert buf.pose_age("alpha", now) > 0.5
    assert not buf.is_fresh("alpha", now, 0.3)
    # One changed value and it is fresh again.
    buf.publish("alpha", sample(1.0, (1.0, 2.0, -1.0001)))
    assert buf.is_fresh("alpha", 1.002, 0.3)


def test_identical_values_within_threshold_are_fresh() -> None:
    buf = PoseBuffer(["alpha"], frozen_after=0.5)
    for k in range(20):
        buf.publish("alpha", sample(k * 0.01))
    assert buf.is_fresh("alpha", 0.2, 0.3)


def test_callbacks_see_accepted_samples_only_and_can_unregister() -> None:
    buf = PoseBuffer(["alpha"])
    seen: list[tuple[str, int]] = []
    unregister = buf.on_pose(lambda v, s: seen.append((v, s.frame_number)))
    buf.publish("alpha", sample(1.0, frame=1))
    buf.publish("alpha", sample(0.5, frame=2))  # older: dropped
    unregister()
    buf.publish("alpha", sample(2.0, frame=3))
    assert seen == [("alpha", 1)]
    assert buf.stats("alpha").dropped_old == 1


def test_mock_tick_with_manual_clock_and_dropout() -> None:
    clock = ManualClock()

    def script(t: float) -> dict[str, ScriptPose]:
        poses: dict[str, ScriptPose] = {"alpha": (np.array([t, 0.0, -1.0]), None)}
        if t < 1.0:
            poses["bravo"] = (np.array([0.0, t, -1.0]), None)
        return poses

    src = MockPoseSource(["alpha", "bravo"], script, clock, rate_hz=10)
    assert isinstance(src, PoseSource)
    for _ in range(20):
        src.tick()
        clock.advance(0.1)
    assert src.stale_vehicles(clock.now(), 0.3) == ["bravo"]
    latest = src.latest("alpha")
    assert latest is not None and latest.position_ned[0] == pytest.approx(1.9)


def test_mock_runs_at_its_rate_on_a_sped_up_clock() -> None:
    clock = ScaledClock(5.0)
    src = MockPoseSource(["alpha"], static_script({"alpha": [0.0, 0.0, -1.0]}), clock, rate_hz=50)

    async def run() -> None:
        async with src:
            await clock.sleep(1.0)
            # 50 clock-Hz is 250 wall-Hz here: allow a few periods of scheduling jitter.
            assert src.is_fresh("alpha", clock.now(), 0.3)

    asyncio.run(run())
    count = src.stats("alpha").samples
    assert 30 <= count <= 55  # never a burst above the rate; slips under load only


def test_static_script_rejects_bad_poses() -> None:
    with pytest.raises(ValueError, match=r"poses\.alpha"):
        static_script({"alpha": [0.0, 1.0]})


@given(
    st.floats(-100e-6, 100e-6),
    st.lists(st.floats(0.0, 0.004), min_size=50, max_size=200),
)
def test_server_clock_map_tracks_drift_and_never_reports_negative_latency(
    drift: float, delays: list[float]
) -> None:
    from gcs.mocap.source import ServerClockMap

    m = ServerClockMap()
    offset0 = 123.0
    worst = 0.0
    for k, delay in enumerate(delays * 10):
        t_true = k * 30.0  # long gaps: hours of drift in a few hundred frames
        t_server = t_true * (1.0 + drift)
        t_rx = offset0 + t_true + delay
        t_cap = m.to_local(t_server, t_rx)
        assert t_cap <= t_rx + 1e-9
        worst = max(worst, t_rx - t_cap)
    # Latency estimate stays within jitter plus one inter-frame creep, however long it runs.
    assert worst < 0.004 + 2e-4 * 30.0 + 1e-6


def test_a_failing_callback_neither_stops_the_others_nor_the_source() -> None:
    buf = PoseBuffer(["alpha"])
    seen: list[int] = []

    def broken(_v: str, _s: PoseSample) -> None:
        raise RuntimeError("consumer bug")

    buf.on_pose(broken)
    buf.on_pose(lambda _v, s: seen.append(s.frame_number))
    assert buf.publish("alpha", sample(1.0, frame=7))
    assert seen == [7]
    assert buf.callback_errors == 1


@given(
    st.lists(st.floats(0.001, 0.99 * VELOCITY_GAP_S), min_size=2, max_size=40),
    st.tuples(*[st.floats(-8.0, 8.0)] * 3),
)
def test_a_straight_track_differentiates_to_its_velocity_at_any_sample_spacing(
    gaps: list[float], velocity: tuple[float, float, float]
) -> None:
    v = np.array(velocity)
    buf = PoseBuffer(["alpha"])
    t = 0.0
    for k, dt in enumerate([0.0, *gaps]):
        t += dt
        pos = np.array([1.0, -2.0, -1.5]) + v * t
        est = differentiated_velocity(buf.latest("alpha"), pos, t)
        if k == 0:
            assert np.all(np.isnan(est)), "no velocity from a single position"
        else:
            np.testing.assert_allclose(est, v, atol=1e-6 * (1 + np.abs(v).max() * t / dt))
        buf.publish("alpha", PoseSample(pos, None, t, t, k, velocity_ned_m_s=est))


def test_a_gap_forgets_the_velocity_and_the_filter_smooths_a_step() -> None:
    def at(t: float, pos: list[float], prev: PoseSample | None) -> PoseSample:
        p = np.array(pos)
        return PoseSample(p, None, t, t, 0, velocity_ned_m_s=differentiated_velocity(prev, p, t))

    a = at(0.0, [0.0, 0.0, 0.0], None)
    b = at(0.01, [0.01, 0.0, 0.0], a)  # 1 m/s north
    np.testing.assert_allclose(b.velocity_ned_m_s, [1.0, 0.0, 0.0])
    c = at(0.02, [0.01, 0.0, 0.0], b)  # stopped: the estimate moves towards 0, not onto it
    assert 0.0 < c.velocity_ned_m_s[0] < 1.0
    same = at(0.02, [0.5, 0.0, 0.0], c)  # same capture instant: no division by zero
    np.testing.assert_array_equal(same.velocity_ned_m_s, c.velocity_ned_m_s)
    late = at(0.02 + VELOCITY_GAP_S + 0.01, [3.0, 0.0, 0.0], c)
    assert np.all(np.isnan(late.velocity_ned_m_s))


def test_mock_samples_carry_the_scripted_velocity() -> None:
    clock = ManualClock()

    def script(t: float) -> dict[str, ScriptPose]:
        return {"alpha": (np.array([2.0 * t, -0.5 * t, -1.0]), None)}

    src = MockPoseSource(["alpha"], script, clock, rate_hz=20)
    for _ in range(5):
        src.tick()
        clock.advance(0.05)
    latest = src.latest("alpha")
    assert latest is not None
    np.testing.assert_allclose(latest.velocity_ned_m_s, [2.0, -0.5, 0.0], atol=1e-9)


COMPONENT = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, math.nan])


@given(
    st.tuples(COMPONENT, COMPONENT, COMPONENT),
    st.tuples(COMPONENT, COMPONENT, COMPONENT),
    st.none() | st.tuples(COMPONENT, COMPONENT, COMPONENT, COMPONENT),
    st.none() | st.tuples(COMPONENT, COMPONENT, COMPONENT, COMPONENT),
)
def test_same_pose_is_array_equality_of_position_and_attitude(
    p: tuple[float, ...],
    r: tuple[float, ...],
    q: tuple[float, ...] | None,
    s: tuple[float, ...] | None,
) -> None:
    """``same_pose`` (run on every published pose) means ``np.array_equal`` of both parts: 0.0
    equals -0.0, a NaN equals nothing, no attitude equals only no attitude."""
    a = PoseSample(np.array(p), None if q is None else np.array(q), 0.0, 0.0, 0,
                   velocity_ned_m_s=np.zeros(3))  # fmt: skip
    b = PoseSample(np.array(r), None if s is None else np.array(s), 0.0, 0.0, 0,
                   velocity_ned_m_s=np.ones(3))  # fmt: skip
    for x, y in ((a, b), (a, a), (b, b)):
        att = (
            x.quaternion_wxyz is None and y.quaternion_wxyz is None
            if x.quaternion_wxyz is None or y.quaternion_wxyz is None
            else np.array_equal(x.quaternion_wxyz, y.quaternion_wxyz)
        )
        assert x.same_pose(y) == (np.array_equal(x.position_ned, y.position_ned) and att)


def test_a_sample_keeps_float64_arrays_and_converts_anything_else() -> None:
    pos, vel = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.0, -0.5])
    s = PoseSample(pos, None, 0.0, 0.0, 0, velocity_ned_m_s=vel)
    assert s.position_ned is pos and s.velocity_ned_m_s is vel
    t = PoseSample([1, 2, 3], None, 0.0, 0.0, 0, velocity_ned_m_s=np.array([1, 2, 3], np.int32))
    assert t.position_ned.dtype == np.float64 and t.velocity_ned_m_s.dtype == np.float64
    assert t.position_ned.tolist() == [1.0, 2.0, 3.0]
