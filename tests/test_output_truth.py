"""What the live view, the summary and gcs check tell an operator is true, and fits 80 columns."""

from __future__ import annotations

import io
import itertools
from pathlib import Path

from pymavlink import mavutil
from rich.console import Console

from gcs.link.vehicle_state import Heartbeat, VehicleState
from gcs.mission.activity import activity
from gcs.mission.failsafe import Status
from gcs.mission.runner import NEVER_HEARD, FlightReport
from gcs.mission.summary import print_summary

_M = mavutil.mavlink


def state(armed: bool, landed: bool) -> VehicleState:
    st = VehicleState("alpha", 1)
    st.heartbeat = Heartbeat(
        autopilot=_M.MAV_AUTOPILOT_PX4,
        type=_M.MAV_TYPE_QUADROTOR,
        base_mode=_M.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0,
        custom_mode=0,
        system_status=_M.MAV_STATE_ACTIVE,
        mavlink_version=3,
        received=0.0,
    )
    st.landed_state = _M.MAV_LANDED_STATE_ON_GROUND if landed else _M.MAV_LANDED_STATE_IN_AIR
    return st


def test_activity_never_calls_a_vehicle_on_the_ground_flying() -> None:
    for armed, landed, fs in itertools.product((False, True), (False, True), Status):
        word = activity(state(armed, landed), fs, heard=True)
        if landed:
            assert word != "flying" and (
                "landed" in word or "ground" in word or fs is Status.DROPPED
            )
        if landed and not armed and fs is not Status.DROPPED:
            assert word == "landed"
        if armed and not landed and fs is Status.FLYING:
            assert word == "flying"
        if fs is not Status.FLYING and not landed:
            assert word == fs.value  # a failsafe that acted is never hidden while airborne
    assert activity(state(False, False), Status.FLYING, heard=False) == "never heard"


def render(report: FlightReport, width: int = 80) -> list[str]:
    console = Console(width=width, file=io.StringIO(), record=True, color_system=None)
    print_summary(report, console)
    return console.export_text().splitlines()


def report_with(vehicles: dict[str, dict[str, object]]) -> FlightReport:
    return FlightReport(mission="m", folder=Path("/tmp/f"), outcome="x", vehicles=vehicles)


def test_the_summary_fits_80_columns_one_line_per_vehicle() -> None:
    vehicles = {
        name: {
            "state": "landed",
            "status": "ok",
            "mode": "AUTO.PRECLAND",
            "battery_pct": 97.0,
            "position": [-123.456, 98.7, -0.01],
            "link_loss_pct": 12.5,
        }
        for name in ("alpha", "bravo", "charlie")
    }
    lines = render(report_with(vehicles))
    assert max(len(line) for line in lines) <= 80, "\n".join(lines)
    rows = [line for line in lines if line.startswith(("alpha", "bravo", "charlie"))]
    assert len(rows) == 3, "\n".join(lines)  # no vehicle's row wraps
    assert all("-123.46 +98.70 -0.01" in r and "12.5%" in r for r in rows)


def test_a_vehicle_never_heard_claims_nothing() -> None:
    never = dict(NEVER_HEARD)  # what the runner reports for a vehicle it never heard
    lines = render(report_with({"alpha": never}))
    row = next(line for line in lines if line.startswith("alpha"))
    assert "never heard" in row
    assert " ok " not in f" {row} " and "0.0%" not in row and "UNKNOWN" not in row
