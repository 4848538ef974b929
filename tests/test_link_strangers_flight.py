"""Dry runs with someone else on the network: strangers, spoofs, forgeries and a vehicle that moves.

Every socket is on 127.0.0.1 and every port a free one (``mission_variant``, ``Stranger``).
"""

from __future__ import annotations

import asyncio
import io
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil
from rich.console import Console

from gcs.mission.dry_run import DryRunResult
from gcs.mission.runner import RunOptions
from gcs.mission.status_view import status_table
from gcs.mission.summary import print_summary
from gcs.record.controller_log import read_controller_log
from sitl.fleet import Fleet
from sitl.testing import Stranger, wait_until
from tests.flight_helpers import dry_run_on_a_busy_machine, mission_variant

_M = mavutil.mavlink
SPEED = 4.0
KEY = "3c" * 32
pytestmark = pytest.mark.slow


def quiet(tmp_path: Path) -> RunOptions:
    return RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )


def gcs_port(mission: Path, name: str) -> int:
    import yaml

    return int(yaml.safe_load(mission.read_text())["vehicles"][name]["link"].rsplit(":", 1)[1])


class Watch:
    """Starts ``act(fleet)`` in a thread once ``name`` is armed, and samples how many setpoints
    that vehicle, and ``ref`` (one nothing disturbs), have received against sim time until the
    flight ends."""

    def __init__(self, name: str, act: Any, finish: Any = None, ref: str = "charlie") -> None:
        self.name, self.act, self.finish, self.ref = name, act, finish, ref
        self.samples: list[tuple[float, int]] = []
        self.ref_samples: list[tuple[float, int]] = []
        self.done = threading.Event()
        self.acted = threading.Event()
        self.result: Any = None

    def hook(self, fleet: Fleet) -> None:
        threading.Thread(target=self._run, args=(fleet,), daemon=True).start()

    def _run(self, fleet: Fleet) -> None:
        veh = fleet[self.name]
        if not wait_until(lambda: veh.state().armed or self.done.is_set(), 120.0, 0.05):
            return
        if self.done.is_set():
            return
        self.result = self.act(fleet)
        self.acted.set()
        while not self.done.wait(0.05):
            with fleet._lock:
                now = fleet.clock.now()
                self.samples.append((now, veh.vehicle.setpoints_received))
                self.ref_samples.append((now, fleet[self.ref].vehicle.setpoints_received))
                armed = veh.vehicle.armed
            if not armed and self.finish is not None:
                # landed: the GCS still listens, so whatever was sent so far was heard
                self.finish(self.result)
                self.finish = None

    def rate_hz(self, t0: float, t1: float, of_ref: bool = False) -> float:
        samples = self.ref_samples if of_ref else self.samples
        t = np.array([s[0] for s in samples])
        n = np.array([s[1] for s in samples], dtype=float)
        c0, c1 = np.interp([t0, t1], t, n)
        return float((c1 - c0) / (t1 - t0))


def fly(
    mission: Path, tmp_path: Path, watch: Watch, views: list[str] | None = None
) -> DryRunResult:
    opts = quiet(tmp_path)
    if views is not None:

        async def view(runner: Any) -> None:  # the live status view, rendered to text
            console = Console(width=120, record=True, file=io.StringIO())
            while True:
                console.print(status_table(runner))
                views.append(console.export_text())
                await asyncio.sleep(0.25)

        opts.status = view
    try:
        return dry_run_on_a_busy_machine(mission, SPEED, opts, fleet_hook=watch.hook)
    finally:
        watch.done.set()


def summary_text(result: DryRunResult) -> str:
    console = Console(width=200, record=True, file=io.StringIO())
    print_summary(result.report, console)
    return console.export_text()


def formation_window(result: DryRunResult) -> tuple[float, float]:
    assert result.report.folder is not None
    ticks = read_controller_log(result.report.folder / "controller.log")
    return ticks[0].t + 1.0, ticks[-1].t - 1.0


def loop_rate_hz(result: DryRunResult, t0: float, t1: float) -> float:
    """The control loop's own tick rate over [t0, t1] (one setpoint per vehicle per tick)."""
    assert result.report.folder is not None
    ticks = read_controller_log(result.report.folder / "controller.log")
    return sum(1 for t in ticks if t0 <= t.t < t1) / (t1 - t0)


def test_a_stranger_on_another_port_cannot_steer_or_starve_a_vehicle(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path)
    port = gcs_port(mission, "alpha")
    watch = Watch(
        "alpha",
        lambda fleet: Stranger(("127.0.0.1", port), spoof_sysid=1).start(),
        finish=lambda stranger: stranger.stop(),
    )
    views: list[str] = []
    try:
        result = fly(mission, tmp_path, watch, views)
    finally:
        if watch.result is not None:
            watch.result.stop()
    stranger: Stranger = watch.result
    assert stranger is not None and all(n > 50 for n in stranger.sent.values()), stranger.sent
    r = result.report
    assert r.outcome == "completed", r.error
    assert result.ok
    # it got nothing: not one setpoint, not one heartbeat of ours
    assert stranger.received == []
    # no failsafe: the autopilot never lost its setpoint stream, the GCS never dropped or landed
    # anyone, and alpha was held for a stale pose no more often than the vehicles nobody
    # disturbed (on a loaded machine a late pose can hold any of them)
    assert not [e for e in result.sim_events if e.kind == "failsafe"]
    assert not [f for f in r.failsafes if "LAND" in f or "DROP" in f], r.failsafes
    holds = {n: sum(f.startswith(f"{n}: HOLD") for f in r.failsafes) for n in r.vehicles}
    assert holds["alpha"] <= max(holds["bravo"], holds["charlie"]) + 1, r.failsafes
    # alpha kept receiving its setpoints as often as a vehicle nobody disturbed (the loop sends
    # each vehicle between its rate and 1.5 times it, not once a tick to all), and never fewer
    # than the loop's own rate allows
    t0, t1 = formation_window(result)
    alpha_hz = watch.rate_hz(t0, t1)
    assert alpha_hz == pytest.approx(watch.rate_hz(t0, t1, of_ref=True), rel=0.1)
    assert alpha_hz <= loop_rate_hz(result, t0, t1) * 1.05
    # the summary and the events name the source and count what it sent
    src = f"{stranger.address[0]}:{stranger.address[1]}"
    rows = [row for row in r.link_drops if row["source"] == src]
    assert len(rows) == 1
    row = rows[0]
    # every datagram it sent was dropped and counted, each spoofed HEARTBEAT as a spoof too
    assert row["datagrams"] >= 0.95 * sum(stranger.sent.values())
    assert row["spoofs"] >= 0.95 * stranger.sent["spoof"] and row["claimed"] == ["alpha"]
    text = summary_text(result)
    assert src in text and "claiming alpha" in text
    # and the live view named it while it happened
    assert any(src in v and "dropped" in v for v in views)
    assert any(src in e and "not a pinned vehicle address" in e for e in r.events)
    assert any(src in e and "claims alpha's system id 1" in e for e in r.events)
    folder = r.folder
    assert folder is not None
    assert src in (folder / "events.log").read_text()


def _forger(port_gcs: int) -> Any:
    def act(fleet: Fleet) -> tuple[Stranger, Stranger]:
        # unsigned telemetry and a HEARTBEAT claiming alpha at the GCS; unsigned commands at alpha
        at_gcs = Stranger(("127.0.0.1", port_gcs), spoof_sysid=1, kinds=("spoof", "valid"))
        at_vehicle = Stranger(fleet.local_address("alpha"), spoof_sysid=255, kinds=())
        enc = _M.MAVLink(None, srcSystem=255, srcComponent=190)

        def command(kind: str) -> bytes:
            # disarm, forcefully: what a forger would send
            return bytes(
                enc.command_long_encode(
                    1, 1, _M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0
                ).pack(enc)
            )

        at_vehicle.packet = command  # type: ignore[method-assign]
        at_vehicle.kinds = ("command",)
        at_vehicle.sent = {"command": 0}
        return at_gcs.start(), at_vehicle.start()

    return act


def test_signed_mission_drops_forgeries_and_takes_a_signed_repin(tmp_path: Path) -> None:
    def sign(d: dict[str, Any]) -> None:
        d["signing"] = {"key": KEY}
        for v in d["vehicles"].values():
            v["sim"]["signing_key"] = f"hex:{KEY}"

    mission = mission_variant(tmp_path, mutate=sign)
    port = gcs_port(mission, "alpha")

    def act(fleet: Fleet) -> Any:
        forgers = _forger(port)(fleet)
        fleet.move_port("charlie")  # charlie's address changes; its next signed HEARTBEAT re-pins
        return forgers

    watch = Watch("alpha", act)
    try:
        result = fly(mission, tmp_path, watch)
    finally:
        if watch.result is not None:
            for s in watch.result:
                s.stop()
    at_gcs, at_vehicle = watch.result
    r = result.report
    assert r.outcome == "completed", r.error
    assert result.ok
    # forged commands never disarmed anyone in flight: the simulated autopilot dropped them all
    assert at_vehicle.sent["command"] > 50
    assert r.vehicles["alpha"]["status"] in ("ok", "holding")  # flew to the end, not landed early
    # forged telemetry and heartbeats: dropped at the GCS before they touched alpha's state
    src = f"{at_gcs.address[0]}:{at_gcs.address[1]}"
    (row,) = [row for row in r.link_drops if row["source"] == src]
    assert row["datagrams"] >= 0.9 * at_gcs.sent["valid"]
    # the spoofed HEARTBEATs are decoded (they may be a vehicle's) and fail the signature check
    unsigned = sum(n["unsigned"] for n in r.signing_drops.values())
    assert unsigned > 0
    assert any("unsigned HEARTBEAT claiming alpha" in e and src in e for e in r.events)
    assert at_gcs.received == [] and at_vehicle.received == []
    # charlie moved and was re-pinned on its signed HEARTBEAT
    assert any("charlie re-pinned" in e and "signed HEARTBEAT" in e for e in r.events), r.events
    assert r.vehicles["charlie"]["landed"] and not r.vehicles["charlie"]["armed"]


def test_a_vehicle_that_moves_to_another_port_is_repinned_and_flies_on(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path)
    moved: list[tuple[str, int]] = []

    def act(fleet: Fleet) -> None:
        # mid-formation, half-way between two of bravo's 1 Hz HEARTBEATs: its next one comes
        # 0.5 s later, within PX4's COM_OF_LOSS_T (1 s). Just after one it would come 1 s later,
        # too late for that failsafe: docs/link.md says so.
        def half_way() -> bool:
            with fleet._lock:
                now = fleet.clock.now()
                next_hb = fleet["bravo"].vehicle.streams.next_due[_M.MAVLINK_MSG_ID_HEARTBEAT]
            return now - fleet._t0 > 14.0 and next_hb - now <= 0.5

        wait_until(half_way, 60.0, 0.005)
        moved.append(fleet.move_port("bravo"))

    watch = Watch("bravo", act, ref="alpha")
    result = fly(mission, tmp_path, watch)
    r = result.report
    assert moved, "the move never happened"
    new = f"{moved[0][0]}:{moved[0][1]}"
    assert any("bravo re-pinned" in e and new in e for e in r.events), r.events
    assert r.completed, r.error
    assert r.vehicles["bravo"]["status"] != "dropped"
    assert r.vehicles["bravo"]["landed"] and not r.vehicles["bravo"]["armed"]
    # after the re-pin bravo was streamed to again as often as a vehicle that never moved
    _, t1 = formation_window(result)
    rate = watch.rate_hz(t1 - 4.0, t1)
    assert rate == pytest.approx(watch.rate_hz(t1 - 4.0, t1, of_ref=True), rel=0.1)
