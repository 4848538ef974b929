"""A safety pilot (or the vehicle itself) takes a vehicle out of the GCS's hands mid-flight.

The watch is pure and tested on heartbeat sequences; the flights run against the simulator's
RC model (``vehicles.NAME.sim.rc``): a mode switch, a kill switch and an RC loss with and
without the firmware's RC exception bits.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.mission.runner import RunOptions
from gcs.mission.takeover import TakeoverWatch
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

# x4, as `make dry-run` flies: at x6 the simulator, the mocap server and the GCS in one
# process fell behind on two cores under moderate load (mocap forwarded late enough for the
# simulated PX4's external-vision failsafe to land every vehicle).
SPEED = 4.0
AT_S = 14.0  # sim seconds: well into the formation flight of the indoor mission
HEARTBEAT_S = 1.0  # the simulated vehicles' HEARTBEAT period: how late a switch can be seen


def quiet(tmp_path: Path) -> RunOptions:
    return RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )


# -- the watch ---------------------------------------------------------------------------------

modes = st.sampled_from(["OFFBOARD", "POSCTL", "AUTO.LAND", "AUTO.LOITER"])


@given(st.lists(st.tuples(modes, st.booleans()), max_size=30))
def test_a_takeover_is_reported_once_and_only_after_the_vehicle_was_ours(
    beats: list[tuple[str, bool]],
) -> None:
    w = TakeoverWatch()
    found = [w.update(float(i), "a", m, "OFFBOARD", armed) for i, (m, armed) in enumerate(beats)]
    hits = [i for i, f in enumerate(found) if f is not None]
    assert len(hits) <= 1
    engaged = [i for i, (m, armed) in enumerate(beats) if m == "OFFBOARD" and armed]
    if hits:
        i = hits[0]
        assert engaged and engaged[0] < i  # seen armed in OFFBOARD before
        mode, armed = beats[i]
        assert mode != "OFFBOARD" or not armed
    elif engaged:
        # never reported: every heartbeat after the first engagement was OFFBOARD and armed
        assert all(m == "OFFBOARD" and a for m, a in beats[engaged[0] :])


def test_our_own_landing_is_not_a_takeover() -> None:
    w = TakeoverWatch()
    assert w.update(0.0, "a", "GUIDED", "GUIDED", True) is None
    w.release("a")
    assert w.update(1.0, "a", "LAND", "GUIDED", True) is None
    assert w.update(1.0, "b", "LAND", "GUIDED", True) is None  # never ours


# -- flights -----------------------------------------------------------------------------------


def _rc(
    vehicle: str, base: str = "indoor-px4.yaml", on_takeover: str = "continue", **rc: Any
) -> Any:
    def mutate(d: dict[str, Any]) -> None:
        d["rc"] = {"on_takeover": on_takeover}
        d["vehicles"][vehicle]["sim"]["rc"] = rc
        for v in d["vehicles"].values():  # set up for a pilot, as `gcs check` asks
            params = v["sim"].setdefault("params", {})
            if v["autopilot"] == "px4":
                params.update({"COM_RC_IN_MODE": 0, "NAV_RCL_ACT": 3, "COM_RC_OVERRIDE": 3})
            else:
                params.update({"FS_THR_ENABLE": 3})

    return mutate


@pytest.mark.slow
@pytest.mark.parametrize(
    ("base", "pilot_mode"), [("indoor-px4.yaml", "POSCTL"), ("indoor-ardupilot.yaml", "LOITER")]
)
def test_a_pilot_takes_one_vehicle_and_the_rest_fly_on(
    tmp_path: Path, base: str, pilot_mode: str
) -> None:
    held: list[Any] = []
    mission = mission_variant(tmp_path, base, mutate=_rc("bravo", base, mode_switch_at_s=AT_S))
    result = dry_run(mission, SPEED, quiet(tmp_path), fleet_hook=held.append)
    r = result.report
    assert r.vehicles["bravo"]["status"] == "taken over"
    (took,) = r.takeovers
    assert took["vehicle"] == "bravo" and took["mode"] == pilot_mode
    switched = next(
        e.time for e in result.sim_events if e.vehicle == "bravo" and "RC mode switch" in e.text
    )
    assert switched <= took["t"] <= switched + HEARTBEAT_S + 0.5
    # no setpoint once the GCS saw the switch (at most one heartbeat after it): the stream at
    # 25 Hz would otherwise run to the end of the mission, tens of seconds later. One sent just
    # before may still be in the loopback link and the simulator's queue on a loaded machine.
    assert held[0]["bravo"].vehicle.last_setpoint_time <= took["t"] + 0.5
    assert not any(e.startswith("[") and "bravo: landing" in e for e in r.events)
    assert r.completed, r.error
    for name in ("alpha", "charlie"):
        assert r.vehicles[name]["landed"] and not r.vehicles[name]["armed"]
    assert r.vehicles["bravo"]["mode"] == pilot_mode  # still the pilot's
    # the summary's failsafe list says who and when
    said = [f for f in r.failsafes if f.startswith("bravo: TAKEN OVER: ")]
    assert len(said) == 1, r.failsafes
    stamp = re.search(r"\(at ([0-9.]+) s\)$", said[0])
    assert stamp is not None and abs(float(stamp.group(1)) - took["t"]) <= 0.051, said


@pytest.mark.slow
def test_a_kill_switch_takes_the_vehicle_out_and_the_others_land_when_told(
    tmp_path: Path,
) -> None:
    mission = mission_variant(tmp_path, mutate=_rc("charlie", on_takeover="land", kill_at_s=AT_S))
    r = dry_run(mission, SPEED, quiet(tmp_path)).report
    assert r.vehicles["charlie"]["status"] == "taken over"
    assert "disarmed in flight" in r.takeovers[0]["why"]
    assert not r.completed  # the others were landed instead of finishing the path
    for name in ("alpha", "bravo"):
        assert r.vehicles[name]["landed"] and not r.vehicles[name]["armed"]


@pytest.mark.slow
@pytest.mark.parametrize("exempt", [False, True])
def test_rc_loss_lands_the_vehicle_unless_offboard_is_exempt(tmp_path: Path, exempt: bool) -> None:
    def mutate(d: dict[str, Any]) -> None:
        _rc("alpha", loss_at_s=AT_S)(d)
        params = d["vehicles"]["alpha"]["sim"]["params"]
        # RC in use (not 4, manual control disabled), RC loss lands (NAV_RCL_ACT 3)
        params.update({"COM_RC_IN_MODE": 0, "NAV_RCL_ACT": 3, "COM_RCL_EXCEPT": 4 if exempt else 0})

    result = dry_run(mission_variant(tmp_path, mutate=mutate), SPEED, quiet(tmp_path))
    r = result.report
    assert any(e.vehicle == "alpha" and "Manual control lost" in e.text for e in result.sim_events)
    if exempt:
        assert not r.takeovers
        assert r.completed, r.error
    else:
        (took,) = r.takeovers
        assert took["vehicle"] == "alpha" and took["mode"] == "AUTO.LAND" and took["landing"]
        assert r.vehicles["alpha"]["status"] == "landing"  # its own failsafe, seen by the GCS
        assert r.completed, r.error  # the others flew on
    for name, v in r.vehicles.items():
        assert v["landed"] and not v["armed"], name


@pytest.mark.slow
def test_on_takeover_hold_keeps_the_others_still_then_lands_them(tmp_path: Path) -> None:
    def mutate(d: dict[str, Any]) -> None:
        _rc("alpha", on_takeover="hold", mode_switch_at_s=AT_S)(d)
        d["rc"]["hold_s"] = 4.0

    result = dry_run(mission_variant(tmp_path, mutate=mutate), SPEED, quiet(tmp_path))
    r = result.report
    assert r.vehicles["alpha"]["status"] == "taken over"
    assert any("rc.on_takeover: hold" in e for e in r.events)
    assert not r.completed
    for name in ("bravo", "charlie"):
        assert r.vehicles[name]["landed"] and not r.vehicles[name]["armed"]
