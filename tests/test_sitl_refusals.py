"""The simulator refuses what a real autopilot refuses, in the state where the refusal matters.

Each refusal is checked where a kinder simulator would get it wrong: ArduPilot in GUIDED but
disarmed, a vehicle asked to arm while still in the air, a disarm in flight. The GCS-loss
failsafe (PX4 NAV_DLL_ACT after COM_DL_LOSS_T, ArduPilot FS_GCS_ENABLE after FS_GCS_TIMEOUT)
is checked with the GCS heartbeat really stopping. All in lock-step: no sockets, no wall clock.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from pymavlink import mavutil

from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.personality_ardupilot import COPTER_MODE_GUIDED
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_AUTO as PX4_AUTO
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD as PX4_OFFBOARD
from sitl.personality_px4 import PX4_CUSTOM_SUB_MODE_AUTO_LAND as PX4_SUB_LAND
from sitl.testing import as_received, run_for
from spacetime.clock import ManualClock
from tests.test_sitl_vehicle import (
    CUSTOM,
    NAN,
    command,
    failsafe_events,
    take_off,
    velocity,
)
from tests.test_sitl_vehicle import lockstep as _lockstep

M = mavutil.mavlink
ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
FORCE = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: skip the checks (both firmwares)
REFUSED = {"px4": M.MAV_RESULT_TEMPORARILY_REJECTED, "ardupilot": M.MAV_RESULT_FAILED}
BOTH = ["px4", "ardupilot"]


_FLEETS: list[Fleet] = []


def lockstep(autopilot: str, **sim: object) -> Fleet:
    """A lock-step fleet of one vehicle whose simulator errors fail the test (see below)."""
    f = _lockstep(autopilot, **sim)
    _FLEETS.append(f)
    return f


@pytest.fixture(autouse=True)
def no_simulator_errors() -> Iterator[None]:
    # The fleet keeps running when a vehicle's update raises (a real autopilot does not stop
    # for its GCS) and only records an "error" event: here that is a bug in the simulator.
    _FLEETS.clear()
    yield
    for f in _FLEETS:
        errors = [e.text for e in f.events if e.kind == "error"]
        assert not errors, errors


def gcs_heartbeat(fleet: Fleet) -> None:
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)
    fleet.deliver("v", as_received(hb))


def other_heartbeat(fleet: Fleet) -> None:
    # another vehicle's heartbeat on the same link is not a ground station
    hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, 0, 3)
    fleet.deliver("v", as_received(hb))


def with_heartbeat(fleet: Fleet, seconds: float, beat=gcs_heartbeat) -> None:  # type: ignore[no-untyped-def]
    for _ in range(round(seconds)):
        beat(fleet)
        run_for(fleet, 1.0)


def events_of(fleet: Fleet, kind: str) -> list:
    return [e for e in fleet.events if e.kind == kind]


# -- takeoff ------------------------------------------------------------------------------------
def test_ardupilot_takeoff_in_guided_but_disarmed_is_refused() -> None:
    f = lockstep("ardupilot")
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == M.MAV_RESULT_ACCEPTED
    assert f["v"].state().mode == "GUIDED" and not f["v"].state().armed
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_FAILED
    run_for(f, 2.0)
    assert f["v"].state().position[2] == 0.0
    assert not events_of(f, "takeoff")
    # the same request once armed is accepted: the refusal was about arming
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_ACCEPTED
    run_for(f, 4.0)
    assert f["v"].state().position[2] == pytest.approx(-2.0, abs=0.15)


# -- arming and disarming in the air ------------------------------------------------------------
@pytest.mark.parametrize("autopilot", BOTH)
def test_disarm_in_flight_is_refused_and_the_vehicle_flies_on(autopilot: str) -> None:
    f = lockstep(autopilot)
    take_off(f)
    assert command(f, ARM, 0) == REFUSED[autopilot]
    run_for(f, 1.0)
    st = f["v"].state()
    assert st.armed and st.position[2] == pytest.approx(-2.0, abs=0.15)
    assert events_of(f, "disarm_refused")


@pytest.mark.parametrize("autopilot", BOTH)
def test_a_forced_disarm_in_flight_is_obeyed(autopilot: str) -> None:
    f = lockstep(autopilot)
    take_off(f)
    assert command(f, ARM, 0, FORCE) == M.MAV_RESULT_ACCEPTED
    assert not f["v"].state().armed


@pytest.mark.parametrize("autopilot", BOTH)
def test_arming_while_not_landed_is_refused(autopilot: str) -> None:
    f = lockstep(autopilot)
    take_off(f)
    assert command(f, ARM, 0, FORCE) == M.MAV_RESULT_ACCEPTED
    run_for(f, 0.05)  # falling, still well above the ground
    assert f["v"].state().position[2] < -1.0
    assert command(f, ARM, 1) == REFUSED[autopilot]
    assert not f["v"].state().armed
    assert any("not landed" in e.text for e in events_of(f, "arm_refused"))
    run_for(f, 5.0)  # on the ground and at rest: the same request is accepted
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("autopilot", BOTH)
def test_arm_then_disarm_on_the_ground_is_accepted(autopilot: str) -> None:
    f = lockstep(autopilot)
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED
    assert f["v"].state().armed
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED  # already armed: no change, no refusal
    assert command(f, ARM, 0) == M.MAV_RESULT_ACCEPTED
    assert not f["v"].state().armed


# -- GCS loss -----------------------------------------------------------------------------------
GCS_LOSS = [
    ("px4", {"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 3.0}, 3.0, "AUTO_LAND"),
    ("px4", {"NAV_DLL_ACT": 2, "COM_DL_LOSS_T": 3.0}, 3.0, "AUTO_RTL"),
    ("ardupilot", {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 3.0}, 3.0, "LAND"),
    ("ardupilot", {"FS_GCS_ENABLE": 1, "FS_GCS_TIMEOUT": 3.0}, 3.0, "RTL"),
]


@pytest.mark.parametrize(("autopilot", "params", "timeout_s", "mode"), GCS_LOSS)
def test_gcs_loss_failsafe_fires_once_the_heartbeat_stops(
    autopilot: str, params: dict, timeout_s: float, mode: str
) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    before = f["v"].state().mode
    with_heartbeat(f, 6.0)  # twice the timeout with the GCS alive: nothing happens
    assert f["v"].state().mode == before and not failsafe_events(f)
    gcs_heartbeat(f)
    last = f.clock.now()
    run_for(f, timeout_s - 0.1)
    assert f["v"].state().mode == before, "still within the timeout"
    run_for(f, 0.3)
    assert f["v"].state().mode == mode
    fs = failsafe_events(f)
    assert len(fs) == 1 and "data link lost" in fs[0].text
    assert fs[0].time - last == pytest.approx(timeout_s, abs=0.05)
    gcs_heartbeat(f)
    assert any("regained" in e.text for e in events_of(f, "link"))


@pytest.mark.parametrize("autopilot", BOTH)
def test_heartbeats_from_another_vehicle_do_not_keep_the_gcs_alive(autopilot: str) -> None:
    params = {"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2.0}
    if autopilot == "ardupilot":
        params = {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 2.0}
    f = lockstep(autopilot, params=params)
    take_off(f)
    gcs_heartbeat(f)
    with_heartbeat(f, 3.0, beat=other_heartbeat)
    assert any("data link lost" in e.text for e in failsafe_events(f))


@pytest.mark.parametrize(
    ("autopilot", "params"),
    [("px4", {"NAV_DLL_ACT": 0, "COM_DL_LOSS_T": 2.0}), ("ardupilot", {"FS_GCS_TIMEOUT": 2.0})],
)
def test_gcs_loss_with_the_failsafe_disabled_changes_nothing(autopilot: str, params: dict) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    before = f["v"].state().mode
    gcs_heartbeat(f)
    run_for(f, 5.0)
    assert f["v"].state().mode == before and not failsafe_events(f)


def test_gcs_loss_is_not_a_failsafe_on_the_ground_disarmed() -> None:
    f = lockstep("px4", params={"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2.0})
    gcs_heartbeat(f)
    run_for(f, 4.0)
    assert not failsafe_events(f)


# -- land, return, mode changes and what they report ----------------------------------------------
LAND_RTL = [
    ("px4", M.MAV_CMD_NAV_LAND, "AUTO_LAND"),
    ("px4", M.MAV_CMD_NAV_RETURN_TO_LAUNCH, "AUTO_RTL"),
    ("ardupilot", M.MAV_CMD_NAV_LAND, "LAND"),
    ("ardupilot", M.MAV_CMD_NAV_RETURN_TO_LAUNCH, "RTL"),
]


@pytest.mark.parametrize(("autopilot", "cmd", "mode"), LAND_RTL)
def test_land_and_return_commands_switch_mode_and_say_so(
    autopilot: str, cmd: int, mode: str
) -> None:
    f = lockstep(autopilot)
    take_off(f)
    assert command(f, cmd) == M.MAV_RESULT_ACCEPTED
    assert f["v"].state().mode == mode
    assert events_of(f, "mode")[-1].text == f"mode {mode} (command)"


@pytest.mark.parametrize(("autopilot", "cmd", "mode"), LAND_RTL)
def test_land_and_return_without_a_position_are_refused(
    autopilot: str, cmd: int, mode: str
) -> None:
    f = lockstep(autopilot, indoor=True)  # no external vision: no position estimate
    assert not f["v"].state().position_valid
    result = command(f, cmd)
    if cmd == M.MAV_CMD_NAV_LAND:
        # landing needs no position: it is the way down whatever the estimate says
        assert result == M.MAV_RESULT_ACCEPTED and f["v"].state().mode == mode
    else:
        assert result == REFUSED[autopilot]
        assert f["v"].state().mode != mode
        assert any("no position estimate" in e.text for e in events_of(f, "mode_refused"))


def test_px4_set_mode_takes_the_sub_mode_from_param3() -> None:
    f = lockstep("px4")
    take_off(f)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_AUTO, PX4_SUB_LAND) == 0
    assert f["v"].state().mode == "AUTO_LAND"
    assert events_of(f, "mode")[-1].text == "mode AUTO_LAND (command)"


def test_a_refused_takeoff_is_logged_as_a_warning() -> None:
    f = lockstep("ardupilot")
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_FAILED
    (e,) = events_of(f, "takeoff_refused")
    assert e.severity == M.MAV_SEVERITY_WARNING and "not armed in guided mode" in e.text


def test_a_disarm_is_logged_with_its_reason() -> None:
    f = lockstep("px4")
    assert command(f, ARM, 1) == 0
    assert command(f, ARM, 0) == 0
    assert events_of(f, "disarmed")[-1].text == "Disarmed (command)"
    assert not f["v"].state().armed


def test_a_regained_gcs_can_be_lost_again() -> None:
    f = lockstep("px4", params={"NAV_DLL_ACT": 1, "COM_DL_LOSS_T": 2.0})  # 1 = Hold
    take_off(f)
    gcs_heartbeat(f)
    run_for(f, 2.5)
    with_heartbeat(f, 3.0)  # back: "Data link regained"
    run_for(f, 2.5)
    fs = [e for e in failsafe_events(f) if "data link lost" in e.text]
    assert len(fs) == 2
    assert fs[0].text == "Failsafe: data link lost: hold"
    assert fs[0].severity == M.MAV_SEVERITY_CRITICAL


def test_a_terminate_failsafe_disarms_and_says_why() -> None:
    f = lockstep("px4", params={"NAV_DLL_ACT": 5, "COM_DL_LOSS_T": 2.0})  # 5 = Terminate
    take_off(f)
    gcs_heartbeat(f)
    run_for(f, 2.5)
    assert not f["v"].state().armed
    assert events_of(f, "disarmed")[-1].text == "Disarmed (failsafe terminate)"


def position_target(fleet: Fleet, n: float, e: float, d: float) -> None:
    msg = M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0x0DF8, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0
    )  # position only: velocity, acceleration and yaw ignored
    fleet.deliver("v", as_received(msg))


def test_px4_loses_offboard_on_a_position_stream_and_ardupilot_keeps_a_position_target() -> None:
    # PX4's COM_OF_LOSS_T watches every setpoint; ArduPilot's GUID_TIMEOUT only velocity and
    # acceleration targets: a position target is held for good
    px4 = lockstep("px4", params={"COM_OBL_RC_ACT": 4, "COM_OF_LOSS_T": 0.5})
    take_off(px4)
    position_target(px4, 0.0, 0.0, -2.0)
    assert command(px4, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    run_for(px4, 1.0)  # the stream stops
    assert px4["v"].state().mode == "AUTO_LAND"
    apm = lockstep("ardupilot")
    take_off(apm)
    position_target(apm, 1.0, 0.0, -2.0)
    run_for(apm, 5.0)  # past GUID_TIMEOUT
    assert not failsafe_events(apm)
    assert apm["v"].state().position[0] == pytest.approx(1.0, abs=0.15)


def test_rearming_after_a_disarm_in_auto_takeoff_keeps_the_simulator_running() -> None:
    # a takeoff cancelled on the ground leaves PX4 in AUTO_TAKEOFF; arming again must not crash
    f = lockstep("px4")
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, 490.0) == 0
    assert command(f, ARM, 0) == 0  # still on the ground: accepted
    assert command(f, ARM, 1) == 0
    run_for(f, 2.0)
    assert f["v"].state().armed


# -- landing and the disarm that follows ----------------------------------------------------------
def land_and_time_the_disarm(f: Fleet) -> tuple[float, float]:
    """Land from 2 m; return (time landing was detected, time the vehicle disarmed)."""
    take_off(f)
    assert command(f, M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    for _ in range(1500):
        run_for(f, 0.01)
        if not f["v"].state().armed:
            break
    landed = events_of(f, "landed")
    disarmed = events_of(f, "disarmed")
    assert landed and landed[-1].text == "Landing detected"
    assert disarmed and disarmed[-1].text == "Disarmed (auto disarm on land)"
    return landed[-1].time, disarmed[-1].time


def test_px4_disarms_com_disarm_land_after_touchdown() -> None:
    landed, disarmed = land_and_time_the_disarm(lockstep("px4", params={"COM_DISARM_LAND": 1.5}))
    assert disarmed - landed == pytest.approx(1.5, abs=0.05)


def test_ardupilot_land_mode_disarms_on_touchdown() -> None:
    landed, disarmed = land_and_time_the_disarm(lockstep("ardupilot"))
    assert disarmed - landed == pytest.approx(0.0, abs=0.05)


def test_an_armed_vehicle_that_never_takes_off_disarms_after_the_idle_delay() -> None:
    f = lockstep("px4", params={"COM_DISARM_PRFLT": 3.0})
    assert command(f, ARM, 1) == 0
    armed_at = f.clock.now()
    run_for(f, 2.9)
    assert f["v"].state().armed
    run_for(f, 0.2)
    assert not f["v"].state().armed
    (e,) = events_of(f, "disarmed")
    assert e.text == "Disarmed (auto disarm: no takeoff)"
    assert e.time - armed_at == pytest.approx(3.0, abs=0.05)
    assert not events_of(f, "landed")  # it never flew: no landing to detect


# -- the geofence measured from home, wherever home is ---------------------------------------------
def lockstep_at(start_ne: tuple[float, float], **sim: object) -> Fleet:
    spec = VehicleSpec(
        "v", "px4", 1, "udpin:127.0.0.1:1", start_ne=start_ne, sim=VehicleSim.model_validate(sim)
    )
    f = Fleet([spec], clock=ManualClock(), network=False)
    _FLEETS.append(f)
    return f


def fly_offboard_at(f: Fleet, seconds: float, vn: float, ve: float, vd: float) -> None:
    for _ in range(round(seconds / 0.05)):
        velocity(f, vn, ve, vd)
        run_for(f, 0.05)


def test_the_horizontal_fence_is_measured_from_a_home_away_from_the_origin() -> None:
    f = lockstep_at((5.0, -3.0), params={"GF_MAX_HOR_DIST": 3.0, "GF_ACTION": 5})
    take_off(f)
    velocity(f, 0.0, 1.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard_at(f, 2.0, 0.0, 1.0, 0.0)  # 2 m east of home: inside
    assert not failsafe_events(f) and f["v"].state().mode == "OFFBOARD"
    fly_offboard_at(f, 2.0, 0.0, 1.0, 0.0)  # 4 m: outside
    assert f["v"].state().mode == "AUTO_LAND"
    assert any("geofence" in e.text for e in failsafe_events(f))


def test_the_vertical_fence_is_measured_up_from_home() -> None:
    f = lockstep_at((5.0, -3.0), params={"GF_MAX_VER_DIST": 3.0, "GF_ACTION": 5})
    take_off(f)  # 2 m up: inside
    velocity(f, 0.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard_at(f, 0.5, 0.0, 0.0, 0.0)
    assert not failsafe_events(f)
    fly_offboard_at(f, 2.0, 0.0, 0.0, -1.0)  # climbing past 3 m
    assert f["v"].state().mode == "AUTO_LAND"
