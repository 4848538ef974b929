"""The flight controller and its safety filter, flown against ideal velocity-following vehicles."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gcs.config.mission import load_mission
from gcs.config.safety import SafetyParams
from gcs.mission.controller import Controller, fixed_gains
from gcs.mission.safety import safety_filter
from gcs.swarm import ObstacleSet, clearance

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
MISSION = load_mission(ROOT / "missions" / "indoor-px4.yaml")
PAPER = ROOT / "qtables" / "paper-table-a1-indoor.yaml"


def start_positions() -> np.ndarray:
    alt = MISSION.flight.altitude
    return np.array([[*v.start, -alt] for v in MISSION.vehicles.values()])


def fly(controller: Controller, seconds: float, active: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    dt = controller.nominal_dt
    p = start_positions()
    v = np.zeros_like(p)
    act = np.ones(len(p), bool) if active is None else active
    ticks = []
    for k in range(int(seconds / dt)):
        rec = controller.step(k * dt, p, v, act)
        ticks.append(rec)
        v = rec.sent
        p = p + dt * v
        if controller.done:
            break
    return ticks


def test_indoor_mission_completes_safely_with_the_paper_table() -> None:
    c = Controller(MISSION, PAPER)
    ticks = fly(c, 90.0)
    assert c.done, "the leader did not finish the path"
    obstacles = ObstacleSet.from_world(MISSION.world)
    pos = np.stack([t.positions for t in ticks])  # (T, N, 3)
    assert clearance(pos.reshape(-1, 3), obstacles).min() > 0.0
    d = np.linalg.norm(pos[:, :, None, :] - pos[:, None, :, :], axis=-1)
    iu = np.triu_indices(pos.shape[1], 1)
    assert d[:, iu[0], iu[1]].min() > MISSION.safety.min_separation * 0.9
    speeds = np.linalg.norm(np.stack([t.sent for t in ticks])[..., :2], axis=-1)
    assert speeds.max() <= c.params.limits.max_speed + 1e-9
    assert {t.state for t in ticks} - {-1}, "no state was ever classified"
    assert all(t.action >= 0 for t in ticks if t.state >= 0)


def test_same_inputs_same_setpoints_bit_for_bit() -> None:
    a = fly(Controller(MISSION, PAPER), 5.0)
    b = Controller(MISSION, PAPER)
    for rec in a:
        assert b.step(rec.t, rec.positions, rec.velocities, rec.active) == rec


def test_inactive_vehicles_get_zero_and_leave_the_formation() -> None:
    act = np.array([True, False, True])
    ticks = fly(Controller(MISSION, None), 5.0, act)
    assert all(np.all(t.sent[1] == 0.0) for t in ticks)
    assert any(np.any(t.sent[0] != 0.0) for t in ticks)
    # an unknown (NaN) position is never flown, even when marked active
    c = Controller(MISSION, None)
    p = start_positions()
    p[2] = np.nan
    rec = c.step(0.0, p, np.zeros_like(p), np.ones(3, bool))
    assert not rec.active[2] and np.all(rec.sent[2] == 0.0)


@given(st.floats(0.01, 100), st.floats(0.01, 10))
def test_fixed_gains_keep_the_ratio(ratio: float, base: float) -> None:
    kc, kr = fixed_gains(ratio, base)
    assert np.isclose(kc / kr, ratio)
    assert np.isclose(max(kc, kr), base)


ARENA_LO = MISSION.world.arena.lo_ned()
ARENA_HI = MISSION.world.arena.hi_ned()
OBST = ObstacleSet.from_world(MISSION.world)
coords = st.floats(-4.5, 4.5, allow_nan=False)
vel = st.floats(-2, 2, allow_nan=False)


# Found by hypothesis: two vehicles one float step (2.2e-16 m) apart, one flying along the line
# between them. The old property divided that 2.2e-16 m offset by 1e-9 instead of normalising
# it, so its "direction" was a 2.2e-7-long vector of rounding noise, and it called 2.2e-7 m/s a
# closing speed. The filter was right: vehicles on the same spot have no direction between
# them, and no motion brings them closer.
_CEX_P = np.array(
    [[0.0, 1.0, -1.0], [0.0, 1.0 + 2.220446049250313e-16, -1.0], [3.0, 0, -1.0], [-3.0, 0, -1.0]]
)
_CEX_V = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


@given(
    arrays(np.float64, (4, 3), elements=coords),
    arrays(np.float64, (4, 3), elements=vel),
)
@example(_CEX_P, _CEX_V)
def test_safety_filter_only_removes_motion(p: np.ndarray, v: np.ndarray) -> None:
    p[:, 2] = -np.abs(p[:, 2]) * 0.5
    params = SafetyParams()
    res = safety_filter(p, v, np.ones(4, bool), OBST, ARENA_LO, ARENA_HI, params)
    assert np.all(np.linalg.norm(res.velocity, axis=1) <= np.linalg.norm(v, axis=1) + 1e-9)
    for i in res.geofence_breach:
        assert np.all(res.velocity[i] == 0.0)
    for i, j in res.too_close:
        offset = p[j] - p[i]
        d = float(np.linalg.norm(offset))
        assert d < params.min_separation
        if d <= 1e-9:
            continue  # the same spot: no direction, and the distance cannot shrink below 0
        u = offset / d
        closing = float(res.velocity[i] @ u - res.velocity[j] @ u)
        assert closing <= 1e-9


def test_safety_filter_stops_motion_into_the_fence_and_obstacles() -> None:
    params = SafetyParams()
    # one vehicle at the north wall flying north, one next to a column flying into it
    col = MISSION.world.cylinders()[0]
    p = np.array(
        [
            [ARENA_HI[0] - params.geofence_margin - 0.05, 0.0, -1.0],
            [col.center[0] - col.radius - 0.05, col.center[1], -1.0],
        ]
    )
    v = np.array([[1.0, 0.3, 0.0], [1.0, 0.0, 0.0]])
    res = safety_filter(p, v, np.ones(2, bool), OBST, ARENA_LO, ARENA_HI, params)
    assert res.velocity[0, 0] == 0.0 and res.velocity[0, 1] == 0.3
    assert res.velocity[1, 0] <= 1e-9 and 1 in res.near_obstacle


# Ticks closer together than a quarter period, as the loop's per-pose answers come when vehicles
# report out of phase. The old controller took every such gap as a quarter period: three ticks in
# 12 ms at 50 Hz moved the leader 15 ms' worth.
@given(st.lists(st.floats(0.02, 3.9), min_size=1, max_size=40))
@example([0.1, 0.1, 0.1])
def test_the_leader_and_the_limits_follow_the_clock_not_the_tick_count(
    gaps: list[float],
) -> None:
    """However the ticks fall (within four periods of each other), the leader has moved
    ``speed`` times the time since migration began, as with ticks a period apart; and no
    command changes faster than ``max_accel`` allows over the time since the last one."""
    nominal = Controller(MISSION, None).nominal_dt
    offsets = np.array([[0.5, 0.0, 0.0], [-0.5, 0.4, 0.0], [0.0, -0.4, 0.0]])

    def tick(c: Controller, t: float):  # type: ignore[no-untyped-def]
        # the vehicles hold their places around the leader: it never waits for them
        centre = c.leader.position if c.leader is not None else np.array([-3.0, 0.0, -1.2])
        p = centre + offsets
        return c.step(t, p, np.zeros_like(p), np.ones(3, bool))

    irregular = Controller(MISSION, None)
    t = 1.0
    rec = tick(irregular, t)  # forms up at once (every vehicle within formup_radius)
    assert irregular.migrating
    max_dv = irregular.params.limits.max_accel
    for gap in gaps:
        prev_sent, t = rec.sent, t + gap * nominal
        rec = tick(irregular, t)
        change = np.linalg.norm(rec.commanded - prev_sent, axis=1)
        assert np.all(change <= max_dv * gap * nominal + 1e-9)
    regular = Controller(MISSION, None)
    tick(regular, 1.0)
    span = t - 1.0
    m = max(1, int(np.ceil(span / (2 * nominal))))  # every gap within (0.5, 2] periods
    for k in range(1, m + 1):
        tick(regular, 1.0 + span * k / m)
    assert irregular.leader is not None and regular.leader is not None
    travelled = np.linalg.norm(irregular.leader.position - np.array([-3.0, 0.0, -1.2]))
    assert np.isclose(travelled, irregular.params.leader.speed * span, atol=1e-9)
    assert np.allclose(irregular.leader.position, regular.leader.position, atol=1e-9)
