"""End-to-end flights: the runner against simulated vehicles over real MAVLink on 127.0.0.1."""

from __future__ import annotations

import asyncio
import dataclasses
import io
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rich.console import Console

from gcs.mission.runner import RunOptions
from gcs.mission.status_view import status_table
from gcs.pose.mavlink_source import MavlinkPoseSource
from gcs.record.controller_adapter import controller_factory
from gcs.record.controller_log import read_controller_log
from gcs.record.replay import analyse, load_flight, metrics_dict, resolve_params
from gcs.record.rerun import rerun
from gcs.record.tlog import read_tlog
from spacetime.loader import ConfigError
from tests.flight_helpers import ROOT as MISSIONS
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

ROOT = MISSIONS.parent

# x4, as `make dry-run` flies: at x6 the simulator, the mocap server and the GCS in one
# process fell behind on two cores under moderate load (mocap forwarded late enough for the
# simulated PX4's external-vision failsafe to land every vehicle).
SPEED = 4.0
pytestmark = pytest.mark.slow


def quiet(tmp_path: Path) -> RunOptions:
    return RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )


def assert_all_down(result: Any) -> None:
    for name, v in result.report.vehicles.items():
        assert v["landed"], f"{name} did not land: {v}"
        assert not v["armed"], f"{name} still armed: {v}"


@pytest.mark.parametrize("base", ["indoor-px4.yaml", "indoor-ardupilot.yaml"])
def test_indoor_mission_completes(tmp_path: Path, base: str) -> None:
    mission = mission_variant(tmp_path, base)
    opts = quiet(tmp_path)
    views: list[str] = []

    narrow: list[str] = []

    async def watch(runner: Any) -> None:  # the live status view, rendered to text
        console = Console(width=160, record=True, file=io.StringIO())
        small = Console(width=80, record=True, file=io.StringIO())
        while True:
            console.print(status_table(runner, 160))
            views.append(console.export_text())
            small.print(status_table(runner, 80))
            narrow.append(small.export_text())
            await asyncio.sleep(0.2)

    opts.status = watch
    result = dry_run(mission, speed=SPEED, options=opts)
    assert result.report.outcome == "completed", result.report.error
    offboard = "OFFBOARD" if "px4" in base else "GUIDED"
    assert any(offboard in v and "charlie" in v and "Hz" in v for v in views)
    assert any("flying" in v for v in views)
    assert all(len(line) <= 80 for v in narrow for line in v.splitlines())
    assert any(offboard in v and "charlie" in v for v in narrow)
    # The operator was told what the runner waited for, and which audit warnings it passed.
    events = "\n".join(result.report.events)
    assert "waiting up to" in events and "charlie: heard" in events
    announced = re.search(r"parameter audit passed(?: with (\d+) warning)?", events)
    assert announced is not None, events
    assert events.count("audit warning: ") == int(announced.group(1) or 0)
    assert result.ok
    assert result.collisions == []
    assert_all_down(result)
    # The flight left a log: every tick recorded, setpoints went out to every vehicle.
    folder = result.report.folder
    assert folder is not None
    ticks = read_controller_log(folder / "controller.log")
    assert len(ticks) > 100
    assert any(np.any(t.sent != 0.0) for t in ticks)
    sysids = {m.get_srcSystem() for _, m in read_tlog(folder / "mavlink.tlog")}
    assert {1, 2, 3, 255} <= sysids
    # The folder replays on its own: the recorded poses through the controller give the
    # recorded setpoints bit for bit; another table changes decisions.
    fl = load_flight(folder)
    assert fl.controller is not None
    same = rerun(fl.controller.ticks, controller_factory(fl), fl.controller.vehicle_names)
    assert same.identical, same.describe()
    other = ROOT / "qtables" / "paper-table-a1-indoor.yaml"
    changed = rerun(fl.controller.ticks, controller_factory(fl, other), fl.controller.vehicle_names)
    assert not changed.identical


def test_link_loss_drops_one_vehicle_and_the_rest_fly_on(tmp_path: Path) -> None:
    def cut_bravo(d: dict[str, Any]) -> None:
        d["vehicles"]["bravo"]["sim"]["faults"] = {"link_cut_at_s": 14.0}

    result = dry_run(mission_variant(tmp_path, mutate=cut_bravo), SPEED, quiet(tmp_path))
    r = result.report
    assert r.vehicles["bravo"]["status"] == "dropped", (r.failsafes, r.events)
    assert any("bravo: DROP" in f and "link lost" in f for f in r.failsafes)
    assert r.completed, r.error
    for name in ("alpha", "charlie"):
        assert r.vehicles[name]["landed"] and not r.vehicles[name]["armed"]
    # The dropped vehicle's own offboard-loss failsafe took over in the simulator.
    assert any(e.vehicle == "bravo" and e.kind in ("failsafe", "mode") for e in result.sim_events)


def test_low_battery_lands_that_vehicle(tmp_path: Path) -> None:
    def drain(d: dict[str, Any]) -> None:
        d["vehicles"]["charlie"]["sim"]["faults"] = {"battery_fail_at_s": 14.0}

    result = dry_run(mission_variant(tmp_path, mutate=drain), SPEED, quiet(tmp_path))
    r = result.report
    assert any("charlie: LAND" in f and "battery" in f for f in r.failsafes)
    assert r.vehicles["charlie"]["status"] == "landing"
    assert r.completed, r.error
    assert_all_down(result)
    # Replay shows each note at the flight time the runner stamped it, the failsafe in red's
    # kind and "formed up" as a phase change.
    assert r.folder is not None
    rp = analyse(load_flight(r.folder), resolve_params(load_flight(r.folder)))
    m = metrics_dict(rp)
    assert m["time_base"]["aligned"] and "clock offset" in m["time_base"]["description"]
    shown = [e for e in m["events"] if e["who"] == "gcs"]
    assert [e["event"] for e in shown] == [stamped[10:] for stamped in r.events]
    for e, stamped in zip(shown, r.events, strict=True):
        assert e["t_s"] == pytest.approx(float(stamped[1:8]), abs=0.011), stamped
    kinds = {e["event"].split(" (")[0]: e["kind"] for e in shown}
    assert kinds["formed up"] == "phase"
    assert any(e["kind"] == "failsafe" for e in shown if e["event"].startswith("charlie: LAND:"))
    lo, hi = m["time_base"]["range_s"]
    # The range spans every note (stamps are rounded to 0.01 s).
    assert 0 <= lo <= float(r.events[0][1:8]) + 0.011
    assert hi >= float(r.events[-1][1:8]) - 0.011


def test_packet_loss_everywhere_completes_or_ends_safely(tmp_path: Path) -> None:
    def lossy(d: dict[str, Any]) -> None:
        d["flight"]["mission_timeout_s"] = 120.0
        for v in d["vehicles"].values():
            v["sim"]["faults"] = {"loss_pct": 20.0}

    result = dry_run(mission_variant(tmp_path, mutate=lossy), SPEED, quiet(tmp_path))
    r = result.report
    assert result.collisions == []
    # completed, or ended by a failsafe or a failed request, with everything landed
    assert r.completed or r.failsafes or r.error, r.outcome
    assert_all_down(result)
    assert all(v["link_loss_pct"] > 5.0 for v in r.vehicles.values())


def test_a_crash_in_the_control_loop_still_lands_every_vehicle(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An error nobody expected in the control loop (a bug) is an abort: every vehicle is sent
    LAND, lands and disarms, and the report names the error. (Raised into the flight's task
    group, it cancelled the flight and shut the group, so no LAND could be sent.)"""
    from gcs.mission.control_loop import ControlLoop

    tick = ControlLoop.tick
    driven = [0]

    def failing(self: ControlLoop, now: float) -> bool:
        if self._driving:
            driven[0] += 1
            if driven[0] > 20:
                raise ZeroDivisionError("float division by zero")
        return tick(self, now)

    monkeypatch.setattr(ControlLoop, "tick", failing)
    result = dry_run(mission_variant(tmp_path), SPEED, quiet(tmp_path))
    r = result.report
    assert driven[0] > 20, "the formation flight never started"
    assert r.outcome == "failed (landed)", r.outcome
    assert "internal error in the control loop: ZeroDivisionError" in r.error
    assert any("internal error in the control loop" in e for e in r.events)
    assert_all_down(result)
    assert any("landing" in e for e in r.events)


def test_a_missing_vehicle_fails_before_anything_is_armed(tmp_path: Path) -> None:
    def ghost(d: dict[str, Any]) -> None:
        d["flight"]["connect_timeout_s"] = 2.0

    path = mission_variant(tmp_path, mutate=ghost)
    from gcs.config.mission import load_mission

    mission = load_mission(path)
    # the simulator knows only two of the three vehicles: charlie never answers
    sim_mission = mission.model_copy(
        update={"vehicles": {k: v for k, v in mission.vehicles.items() if k != "charlie"}}
    )
    armed: list[str] = []

    def watch(fleet: Any) -> None:
        armed.extend(n for n in fleet if fleet[n].state().armed)

    from gcs.mission.dry_run_fleet import mission_fleet
    from gcs.mission.runner import MissionRunner
    from spacetime.clock import ScaledClock

    clock = ScaledClock(SPEED)
    with mission_fleet(sim_mission, clock=clock) as fleet:
        import asyncio

        report = asyncio.run(MissionRunner(mission, path, clock, quiet(tmp_path)).run())
        watch(fleet)
        events = fleet.events
    assert "charlie" in report.error and "no heartbeat" in report.error
    assert report.outcome == "failed"
    assert armed == []
    assert not any("armed" in e.text.lower() and "disarm" not in e.text.lower() for e in events)


def test_a_bad_mission_never_reaches_the_vehicles(tmp_path: Path) -> None:
    def typo(d: dict[str, Any]) -> None:
        d["flight"]["altitud"] = 1.0

    with pytest.raises(ConfigError, match=r"flight\.altitud: unknown key"):
        dry_run(mission_variant(tmp_path, mutate=typo), SPEED, quiet(tmp_path))


def test_mocap_mission_completes_with_mocap_as_the_pose_source(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path, "indoor-mocap.yaml")
    result = dry_run(mission, speed=SPEED, options=quiet(tmp_path))
    assert result.report.outcome == "completed", result.report.error
    assert result.ok and result.collisions == []
    # the vehicles flew on the forwarded poses: the simulator saw external vision from the GCS
    folder = result.report.folder
    assert folder is not None
    sent = {m.get_type() for _, m in read_tlog(folder / "mavlink.tlog") if m.get_srcSystem() == 255}
    assert "ODOMETRY" in sent


def test_stale_mocap_pose_holds_then_lands_that_vehicle(tmp_path: Path) -> None:
    def dropout(d: dict[str, Any]) -> None:
        d["vehicles"]["bravo"]["sim"]["faults"] = {
            "mocap_dropout": {"at_s": 14.0, "duration_s": 20.0}
        }

    mission = mission_variant(tmp_path, "indoor-mocap.yaml", mutate=dropout)
    result = dry_run(mission, speed=SPEED, options=quiet(tmp_path))
    fs = result.report.failsafes
    hold = [i for i, f in enumerate(fs) if f.startswith("bravo: HOLD") and "stale" in f]
    # Landed by the GCS (pose stale for stale_pose_land_s), or, first, by its own
    # external-vision failsafe (the simulated PX4's at 0.5 s), which the GCS then notices
    land = [
        i
        for i, f in enumerate(fs)
        if f.startswith("bravo: LAND") and ("stale" in f or "external vision lost" in f)
    ]
    assert hold and land and hold[0] < land[0], fs
    assert result.report.vehicles["bravo"]["status"] == "landing"
    assert result.report.completed, result.report.error
    assert_all_down(result)
    assert result.collisions == []


def test_signed_mission_flies_and_the_key_never_reaches_a_log(tmp_path: Path) -> None:
    key = "5a" * 32

    def sign(d: dict[str, Any]) -> None:
        d["signing"] = {"key": key}
        for v in d["vehicles"].values():
            v["sim"]["signing_key"] = f"hex:{key}"

    result = dry_run(mission_variant(tmp_path, mutate=sign), SPEED, quiet(tmp_path))
    assert result.report.outcome == "completed", result.report.error
    assert_all_down(result)
    folder = result.report.folder
    assert folder is not None
    for f in folder.iterdir():
        blob = f.read_bytes()
        assert key.encode() not in blob and bytes.fromhex(key) not in blob, f.name


class _MisplacedPoses(MavlinkPoseSource):
    """Telemetry poses, but from ``after`` on charlie is reported where ``move`` says (a bad
    mocap calibration, a swapped rigid body): the safety filter must act on what it is told."""

    def __init__(self, manager: Any, clock: Any, move: Any, after: float = 12.0) -> None:
        super().__init__(manager, clock)
        self.move, self.after = move, after
        self._publish = self.buffer.publish
        self.buffer.publish = self._shifted  # type: ignore[method-assign,assignment]

    def _shifted(self, name: str, sample: Any) -> bool:
        if name == "charlie" and self.clock.now() >= self.after:
            pos = self.move(self, sample.position_ned)
            sample = dataclasses.replace(sample, position_ned=np.asarray(pos, dtype=float))
        return bool(self._publish(name, sample))


def _outside(src: _MisplacedPoses, p: np.ndarray) -> np.ndarray:
    return p + np.array([9.0, 0.0, 0.0])


def _onto_alpha(src: _MisplacedPoses, p: np.ndarray) -> np.ndarray:
    alpha = src.latest("alpha")
    return p if alpha is None else alpha.position_ned + np.array([0.2, 0.0, 0.0])


@pytest.mark.parametrize(
    ("move", "expected"),
    [(_outside, "geofence breach: charlie stopped"), (_onto_alpha, "separation below")],
)
def test_geofence_breach_and_separation_stop_the_offenders(
    tmp_path: Path, move: Any, expected: str
) -> None:
    def short(d: dict[str, Any]) -> None:
        d["flight"]["mission_timeout_s"] = 25.0

    opts = quiet(tmp_path)
    opts.pose_source = lambda manager, clock: _MisplacedPoses(manager, clock, move)
    result = dry_run(mission_variant(tmp_path, mutate=short), SPEED, opts)
    assert any(expected in f for f in result.report.failsafes), result.report.failsafes
    ticks = read_controller_log(result.report.folder / "controller.log")  # type: ignore[operator]
    moved = [t for t in ticks if t.t >= 12.5 and t.active[2]]
    assert moved, "charlie was never flown after the fault"
    if move is _outside:
        assert all(np.all(t.sent[2] == 0.0) for t in moved)
    else:
        for t in moved:  # no closing motion between alpha and charlie
            u = t.positions[2] - t.positions[0]
            u /= np.linalg.norm(u)
            assert float((t.sent[2] - t.sent[0]) @ u) >= -1e-9
        # charlie's real position is not what it reports, so where it really goes is beyond
        # the filter's knowledge: that is what the autopilot's own geofence is for
    if move is _outside:
        assert result.collisions == []
    assert_all_down(result)


def test_three_vehicles_behind_one_port_are_routed_by_system_id(tmp_path: Path) -> None:
    def share(d: dict[str, Any]) -> None:
        url = d["vehicles"]["alpha"]["link"]
        for v in d["vehicles"].values():
            v["link"] = url
            v["sim"].pop("local_port", None)
        d["vehicles"]["alpha"]["sim"]["local_port"] = int(url.rsplit(":", 1)[1]) + 30

    result = dry_run(mission_variant(tmp_path, mutate=share), SPEED, quiet(tmp_path))
    assert result.report.outcome == "completed", result.report.error
    assert result.ok
    ends = {n: v["position"] for n, v in result.report.vehicles.items()}
    assert len({tuple(p) for p in ends.values()}) == 3  # three vehicles, not one seen thrice
