"""Rerun: the same controller reproduces a recorded flight bit for bit; another table is caught."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gcs.record.controller_log import ControllerLogWriter, read_controller_log
from gcs.record.records import TickRecord
from gcs.record.rerun import compare_ticks, rerun

NAMES = ("alpha", "bravo", "charlie")


class FakeController:
    """Deterministic and stateful like the mission controller: a leader that advances each
    step, a state from the swarm's spread, the greedy action of a Q-table, gains from it."""

    def __init__(self, qtable: np.ndarray, base_gain: float = 0.1) -> None:
        self.q = qtable
        self.base_gain = base_gain
        self.leader = np.array([-3.0, 0.0, -1.2])
        self.last_t: float | None = None

    def step(
        self, t: float, positions: np.ndarray, velocities: np.ndarray, active: np.ndarray
    ) -> TickRecord:
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        self.leader = self.leader + np.array([0.3 * dt, 0.0, 0.0])
        p = positions[active]
        spread = float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1))) if len(p) else 0.0
        state = min(int(spread / 0.2), self.q.shape[0] - 1)
        action = int(np.argmax(self.q[state]))
        ratio = 1.0 + action
        k_coh, k_rep = self.base_gain, self.base_gain * ratio
        centroid = p.mean(axis=0) if len(p) else self.leader
        commanded = k_coh * (self.leader - positions) + k_rep * 0.1 * (positions - centroid)
        commanded[~active] = 0.0
        sent = np.clip(commanded, -0.25, 0.25)
        events = ("limit",) if np.any(sent != commanded) else ()
        return TickRecord(
            t=t,
            positions=positions,
            velocities=velocities,
            active=active,
            leader=self.leader,
            state=state,
            action=action,
            k_coh=k_coh,
            k_rep=k_rep,
            commanded=commanded,
            sent=sent,
            events=events,
        )


def _recorded_flight(tmp_path: Path, q: np.ndarray, steps: int = 200) -> list[TickRecord]:
    """Fly the fake controller on noisy poses and record it through the controller log."""
    rng = np.random.default_rng(11)
    ctl = FakeController(q)
    pos = np.array([[-3.2, -0.6, -1.2], [-3.2, 0.6, -1.2], [-2.4, 0.0, -1.2]])
    path = tmp_path / "controller.log"
    with ControllerLogWriter(path, NAMES) as w:
        for k in range(steps):
            t = 0.02 * k + rng.uniform(0, 1e-3)
            active = np.array([True, True, k < 150])
            vel = rng.normal(scale=0.05, size=(3, 3))
            rec = ctl.step(t, pos, vel, active)
            w.write_tick(rec)
            pos = pos + 0.02 * rec.sent + rng.normal(scale=0.01, size=(3, 3))
    return read_controller_log(path)


def test_same_table_reproduces_every_setpoint_bit_for_bit(tmp_path: Path) -> None:
    q = np.random.default_rng(5).normal(size=(5, 11))
    ticks = _recorded_flight(tmp_path, q)
    report = rerun(ticks, lambda: FakeController(q.copy()), NAMES)
    assert report.identical and report.ticks == 200 and report.differences == ()
    assert "identical (bit for bit)" in report.describe()


def test_other_table_differences_are_listed_with_tick_time_and_vehicle(tmp_path: Path) -> None:
    q = np.random.default_rng(5).normal(size=(5, 11))
    ticks = _recorded_flight(tmp_path, q)
    other = q.copy()
    states = {r.state for r in ticks}
    s = min(states)
    other[s, (int(np.argmax(q[s])) + 3) % 11] = (
        q.max() + 1.0
    )  # a different greedy action in state s
    report = rerun(ticks, lambda: FakeController(other), NAMES)
    assert not report.identical
    expected_ticks = [k for k, r in enumerate(ticks) if r.state == s]
    action_diffs = [d for d in report.differences if d.field == "action"]
    assert [d.tick for d in action_diffs] == expected_ticks
    assert all(d.t == ticks[d.tick].t and d.rerun != d.recorded for d in action_diffs)
    per_vehicle = [d for d in report.differences if d.field == "commanded"]
    assert per_vehicle and {d.vehicle for d in per_vehicle} <= set(NAMES)
    # An inactive vehicle gets zero from both tables, so charlie only differs while active.
    assert all(d.tick < 150 for d in per_vehicle if d.vehicle == "charlie")
    # Decision changes come as runs of consecutive ticks covering exactly those ticks.
    covered = [k for d in report.decisions for k in range(d.first_tick, d.last_tick + 1)]
    assert covered == expected_ticks
    assert all(
        d.recorded[0] == d.rerun[0] == s and d.recorded[1] != d.rerun[1] for d in report.decisions
    )
    assert max(report.max_sent_delta.values()) > 0
    text = report.describe(limit=5)
    assert f"tick {expected_ticks[0]}" in text and "action" in text


def test_one_ulp_is_a_difference() -> None:
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 11))
    pos = rng.normal(size=(3, 3))
    rec = FakeController(q).step(0.0, pos, np.zeros((3, 3)), np.ones(3, bool))
    nudged = rec.sent.copy()
    nudged[1, 2] = np.nextafter(nudged[1, 2], np.inf)
    other = TickRecord(**{**rec.__dict__, "sent": nudged})
    (d,) = compare_ticks(7, rec, other, NAMES)
    assert (d.tick, d.field, d.vehicle) == (7, "sent", "bravo")
    assert compare_ticks(7, rec, rec, NAMES) == []


def test_difference_list_is_bounded(tmp_path: Path) -> None:
    q = np.random.default_rng(5).normal(size=(5, 11))
    ticks = _recorded_flight(tmp_path, q)
    report = rerun(ticks, lambda: FakeController(q, base_gain=0.2), NAMES, max_differences=10)
    assert len(report.differences) == 10 and report.truncated
    assert report.differing_ticks == len(ticks)  # k_coh differs at every tick
    assert report.counts["k_coh"] == len(ticks)
