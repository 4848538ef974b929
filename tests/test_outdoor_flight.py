"""Outdoor (GPS) missions end to end: every simulated vehicle's local frame starts at its own
boot position, and the runner flies them all in the mission frame through their origins.

Also the refusals an operator meets on a field (no fix/origin, a vehicle at the wrong place,
two vehicles swapped on their links: refused before anything arms) and an origin that moves in
flight (that vehicle holds, then lands; the rest fly on).
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.mission.dry_run import DryRunResult
from gcs.mission.runner import RunOptions
from sitl.fleet import Fleet
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

SPEED = 5.0
pytestmark = pytest.mark.slow
FIELDS = ["field-px4.yaml", "field-ardupilot.yaml"]


def quiet(tmp_path: Path, notes: list[str] | None = None) -> RunOptions:
    return RunOptions(
        flight_root=tmp_path / "flights",
        notify=(notes.append if notes is not None else lambda s: None),
        install_signals=False,
    )


def no_qtable(d: dict[str, Any]) -> None:
    d.pop("qtable", None)  # the field missions fly fixed gains


def armed_events(result: DryRunResult) -> list[str]:
    return [
        f"{e.vehicle}: {e.text}"
        for e in result.sim_events
        if e.kind == "armed" or e.text.startswith("Armed")
    ]


@pytest.mark.parametrize("base", FIELDS)
def test_field_mission_flies_with_every_vehicle_in_its_own_frame(tmp_path: Path, base: str) -> None:
    origins: dict[str, np.ndarray] = {}

    def record_origins(fleet: Fleet) -> None:
        for name in fleet:
            origins[name] = fleet[name].vehicle.ekf_origin.copy()

    notes: list[str] = []
    path = mission_variant(tmp_path, base, mutate=no_qtable)
    result = dry_run(path, SPEED, quiet(tmp_path, notes), fleet_hook=record_origins)
    assert result.collisions == []
    rep = result.report
    assert result.ok, (rep.outcome, rep.error, rep.vehicles, rep.failsafes[-5:])
    # the local frames really differ: each starts where its vehicle booted, metres apart
    for a, b in itertools.combinations(origins, 2):
        assert np.linalg.norm(origins[a][:2] - origins[b][:2]) > 3.0, (a, b, origins)
    # preflight placed each vehicle at its start in the mission frame, and said so
    for name in origins:
        assert any(f"{name}: EKF origin" in n and "(GPS_GLOBAL_ORIGIN)" in n for n in notes)
        assert any(f"{name}: at [" in n and "in the mission frame" in n for n in notes)
    assert all(v["status"] == "ok" for v in result.report.vehicles.values())


def _refused(result: DryRunResult) -> str:
    assert result.report.outcome == "preflight refused", result.report.outcome
    assert armed_events(result) == [], armed_events(result)
    return result.report.error


def test_a_vehicle_without_a_gps_fix_is_refused_by_name(tmp_path: Path) -> None:
    def late_fix(d: dict[str, Any]) -> None:
        no_qtable(d)
        d["vehicles"]["bravo"]["sim"]["faults"] = {"gps_fix_at_s": 3600.0}

    path = mission_variant(tmp_path, "field-px4.yaml", mutate=late_fix)
    error = _refused(dry_run(path, SPEED, quiet(tmp_path)))
    assert "bravo: EKF origin: unknown" in error
    assert "bravo: GPS: no 3D fix" in error
    assert "alpha:" not in error and "charlie:" not in error


def _move(fleet: Fleet, name: str, ne: tuple[float, float]) -> None:
    """Carry a vehicle to ``ne`` (world frame) and let it boot there (origin and home too)."""
    v = fleet[name].vehicle
    i = v.body.index
    with fleet._lock:
        fleet.bodies.state.pos[i, :2] = ne
        v.ekf_origin = np.array([ne[0], ne[1], 0.0])
        v.home = v.body.pos


def test_a_vehicle_at_the_wrong_place_is_refused_by_name(tmp_path: Path) -> None:
    path = mission_variant(tmp_path, "field-ardupilot.yaml", mutate=no_qtable)
    result = dry_run(path, SPEED, quiet(tmp_path), fleet_hook=lambda f: _move(f, "charlie", (6, 9)))
    error = _refused(result)
    assert "charlie: start position: at [6.00, 9.0" in error
    assert "alpha:" not in error and "bravo:" not in error


def test_two_vehicles_swapped_on_their_links_are_both_refused(tmp_path: Path) -> None:
    def swap(fleet: Fleet) -> None:
        a, b = fleet["alpha"].vehicle.body.pos.copy(), fleet["bravo"].vehicle.body.pos.copy()
        _move(fleet, "alpha", (float(b[0]), float(b[1])))
        _move(fleet, "bravo", (float(a[0]), float(a[1])))

    path = mission_variant(tmp_path, "field-px4.yaml", mutate=no_qtable)
    error = _refused(dry_run(path, SPEED, quiet(tmp_path), fleet_hook=swap))
    assert "alpha: start position" in error and "bravo: start position" in error
    assert "wrong vehicle on this link?" in error
    assert "charlie:" not in error


def test_an_origin_change_in_flight_holds_then_lands_that_vehicle(tmp_path: Path) -> None:
    def reset_bravo(d: dict[str, Any]) -> None:
        no_qtable(d)
        d["vehicles"]["bravo"]["sim"]["faults"] = {"origin_reset_at_s": 30.0}

    path = mission_variant(tmp_path, "field-px4.yaml", mutate=reset_bravo)
    result = dry_run(path, SPEED, quiet(tmp_path))
    rep = result.report
    assert result.collisions == []
    assert rep.vehicles["bravo"]["status"] == "landing", rep.vehicles["bravo"]
    assert "origin moved" in rep.vehicles["bravo"]["frame"]
    fs = [f for f in rep.failsafes if f.startswith("bravo")]
    assert any("HOLD" in f and "origin moved" in f for f in fs), fs
    assert any("LAND" in f and "origin moved" in f for f in fs), fs
    hold = next(i for i, f in enumerate(rep.failsafes) if f.startswith("bravo: HOLD"))
    land = next(i for i, f in enumerate(rep.failsafes) if f.startswith("bravo: LAND"))
    assert hold < land
    # the others flew on to the end of the path
    assert rep.completed, (rep.outcome, rep.error)
    for name in ("alpha", "charlie"):
        assert rep.vehicles[name]["status"] == "ok", rep.vehicles[name]
    for name, v in rep.vehicles.items():
        assert v["landed"] and not v["armed"], (name, v)
