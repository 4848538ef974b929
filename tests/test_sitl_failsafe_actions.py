"""What the simulator does once a failsafe fires or a command is taken, seen from the outside.

The refusals are in ``test_sitl_refusals.py``; here: where a braking ArduPilot comes to rest,
the CRITICAL system status a failsafe reports, a failsafe mode that needs a position the vehicle
no longer has, the takeoff mode and its reason, a takeoff measured from a home that is not
where the vehicle stands, what a cancelled takeoff leaves behind, and the origin and home an
ArduPilot announces to the first ground station it hears. All in lock-step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil

from sitl.fleet import Fleet
from sitl.geo import ned_to_geodetic
from sitl.personality_ardupilot import COPTER_MODE_GUIDED
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD as PX4_OFFBOARD
from sitl.testing import as_received, run_for
from tests.test_sitl_refusals import (  # the autouse fixture fails a test on simulator errors
    ARM,
    events_of,
    gcs_heartbeat,
    lockstep,
    no_simulator_errors,  # noqa: F401
)
from tests.test_sitl_vehicle import (
    CUSTOM,
    NAN,
    command,
    failsafe_events,
    fly_offboard,
    take_off,
    velocity,
)

M = mavutil.mavlink
ORIGIN = (47.397742, 8.545594, 488.0)  # the simulator's default geodetic origin
A_MAX = 5.0  # sitl.config.LimitsConfig.max_accel_m_s2


def heartbeats(fleet: Fleet) -> list:
    return [m for m in fleet.take_sent("v") if m.get_type() == "HEARTBEAT"]


# -- ArduPilot's GUIDED timeout: brake, then hold where the vehicle came to rest ----------------
def test_a_guided_timeout_brakes_to_rest_at_the_stopping_distance() -> None:
    f = lockstep("ardupilot")
    take_off(f)
    fly_offboard(f, 2.0, 2.0)  # 2 m/s north
    for _ in range(600):
        run_for(f, 0.01)
        if failsafe_events(f):
            break
    assert failsafe_events(f), "GUID_TIMEOUT fired"
    st = f["v"].state()
    v = st.velocity[0]
    assert v == pytest.approx(2.0, abs=0.1)
    # braking at the acceleration limit from v covers v^2 / (2 a)
    stop_n = st.position[0] + v * v / (2.0 * A_MAX)
    run_for(f, 6.0)
    st = f["v"].state()
    assert st.mode == "GUIDED" and st.armed
    assert st.position[0] == pytest.approx(stop_n, abs=0.05)
    assert st.position[2] == pytest.approx(-2.0, abs=0.1)
    assert math.hypot(*st.velocity) < 0.05


# -- a failsafe is reported as CRITICAL until the vehicle is down --------------------------------
@pytest.mark.parametrize(
    ("autopilot", "params"),
    [
        ("px4", {"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2.0}),
        ("ardupilot", {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 2.0}),
    ],
)
def test_the_heartbeat_says_critical_from_a_failsafe_to_the_disarm(
    autopilot: str, params: dict
) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    gcs_heartbeat(f)
    run_for(f, 1.5)
    assert M.MAV_STATE_CRITICAL not in {h.system_status for h in heartbeats(f)}
    run_for(f, 1.5)  # past the timeout: landing
    assert failsafe_events(f)
    assert heartbeats(f)[-1].system_status == M.MAV_STATE_CRITICAL
    for _ in range(1200):  # down and disarmed: the failsafe is over
        run_for(f, 0.05)
        if not f["v"].state().armed:
            break
    run_for(f, 1.0)
    assert not f["v"].state().armed
    assert heartbeats(f)[-1].system_status != M.MAV_STATE_CRITICAL  # the failsafe is over


# -- a failsafe mode that needs a position the vehicle no longer has: it lands --------------------
def test_a_hold_failsafe_without_a_position_lands_instead() -> None:
    f = lockstep(
        "px4", indoor=True, params={"EKF2_EV_CTRL": 15, "NAV_DLL_ACT": 1, "COM_DL_LOSS_T": 2.0}
    )

    def vision() -> None:
        pos = f["v"].state().position
        f.deliver("v", as_received(M.MAVLink_vision_position_estimate_message(0, *pos, 0, 0, 0)))

    gcs_heartbeat(f)
    vision()
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN) == 0
    for _ in range(100):
        vision()
        gcs_heartbeat(f)
        run_for(f, 0.04)
    assert f["v"].state().position[2] < -2.0
    run_for(f, 3.0)  # vision and GCS both gone: vision loss lands, GCS loss asks for Hold
    texts = [e.text for e in failsafe_events(f)]
    assert sum("external vision lost" in t for t in texts) == 1
    assert any("data link lost: hold" in t for t in texts)
    st = f["v"].state()
    assert not st.position_valid
    assert st.mode == "AUTO_LAND"  # Hold needs a position: the vehicle keeps landing


# -- the mode a takeoff runs in, and the reason it is given ---------------------------------------
def test_a_px4_takeoff_switches_to_auto_takeoff_and_says_why() -> None:
    f = lockstep("px4")
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, 490.0) == 0
    assert f["v"].state().mode == "AUTO_TAKEOFF"
    assert events_of(f, "mode")[-1].text == "mode AUTO_TAKEOFF (takeoff)"


def test_a_failsafe_mode_change_names_the_failsafe() -> None:
    f = lockstep("px4", params={"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2.0})
    take_off(f)
    gcs_heartbeat(f)
    run_for(f, 2.5)
    assert events_of(f, "mode")[-1].text == "mode AUTO_LAND (data link lost)"


# -- a takeoff measured from a home that is not where the vehicle stands --------------------------
def set_home_amsl(f: Fleet, alt_amsl: float) -> None:
    lat, lon, _ = ned_to_geodetic(0.0, 0.0, 0.0, *ORIGIN)
    assert command(f, M.MAV_CMD_DO_SET_HOME, 0, 0, 0, 0, lat, lon, alt_amsl) == 0


def test_ardupilot_takes_off_to_its_height_above_home_not_above_the_ground() -> None:
    f = lockstep("ardupilot")
    set_home_amsl(f, ORIGIN[2] + 1.0)  # home 1 m above the vehicle
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0) == 0
    run_for(f, 5.0)
    assert f["v"].state().position[2] == pytest.approx(-3.0, abs=0.15)


def test_px4_takes_off_to_its_amsl_altitude_wherever_home_is() -> None:
    f = lockstep("px4")
    set_home_amsl(f, ORIGIN[2] + 1.0)
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, ORIGIN[2] + 2.0) == 0
    run_for(f, 5.0)
    assert f["v"].state().position[2] == pytest.approx(-2.0, abs=0.15)


# -- what a takeoff cancelled on the ground leaves behind -----------------------------------------
def test_a_cancelled_ardupilot_takeoff_is_forgotten_by_the_next_arming() -> None:
    f = lockstep("ardupilot")
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0) == 0
    assert command(f, ARM, 0) == 0  # still on the ground: accepted
    st = f["v"].state()
    assert st.armed is False and st.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    assert command(f, ARM, 1) == 0
    run_for(f, 1.0)
    st = f["v"].state()
    assert st.landed_state == M.MAV_LANDED_STATE_ON_GROUND  # no takeoff under way
    assert st.position[2] == pytest.approx(0.0, abs=0.01)


# -- ArduPilot announces its origin and home to the first ground station it hears -----------------
@pytest.mark.parametrize(("autopilot", "announces"), [("ardupilot", True), ("px4", False)])
def test_origin_and_home_go_out_on_the_first_gcs_heartbeat_only(
    autopilot: str, announces: bool
) -> None:
    f = lockstep(autopilot)
    run_for(f, 0.1)
    f.take_sent("v")
    gcs_heartbeat(f)
    first = {m.get_type() for m in f.take_sent("v")}
    want = {"GPS_GLOBAL_ORIGIN", "HOME_POSITION"}
    assert (want <= first) == announces, first
    if not announces:
        assert not want & first
    gcs_heartbeat(f)
    again = {m.get_type() for m in f.take_sent("v")}
    assert not want & again, "announced once, not on every heartbeat"


# -- a return climbs, flies home, then lands there ------------------------------------------------
@pytest.mark.parametrize(
    ("autopilot", "params"),
    [("px4", {"RTL_RETURN_ALT": 4.0}), ("ardupilot", {"RTL_ALT": 400})],
)
def test_a_return_climbs_flies_home_and_lands_there(autopilot: str, params: dict) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    if autopilot == "px4":
        velocity(f, 1.0, 0.0, 0.0)
        assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard(f, 4.0, 1.0)  # about 4 m north of home
    assert f["v"].state().position[0] > 3.0
    assert command(f, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_ACCEPTED
    highest = 0.0
    for _ in range(600):
        run_for(f, 0.05)
        st = f["v"].state()
        highest = min(highest, st.position[2])
        if st.landed_state == M.MAV_LANDED_STATE_ON_GROUND:
            break
    st = f["v"].state()
    assert st.landed_state == M.MAV_LANDED_STATE_ON_GROUND
    assert highest == pytest.approx(-4.0, abs=0.2)  # climbed to the return altitude first
    assert math.hypot(st.position[0], st.position[1]) < 0.3  # and landed at home
    run_for(f, 0.3)
    # ArduPilot's RTL ends in its landing, which disarms on touchdown like LAND; PX4 waits
    # COM_DISARM_LAND (2 s) whatever the mode
    assert f["v"].state().armed == (autopilot == "px4")


# -- what the refusals and commands report --------------------------------------------------------
def test_a_mode_refused_for_want_of_a_position_is_a_warning() -> None:
    f = lockstep("px4", indoor=True)
    assert command(f, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_TEMPORARILY_REJECTED
    (e,) = events_of(f, "mode_refused")
    assert e.severity == M.MAV_SEVERITY_WARNING
    assert e.text == "AUTO_RTL refused: no position estimate"


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_an_accepted_takeoff_says_how_high(autopilot: str) -> None:
    f = lockstep(autopilot)
    take_off(f, 2.5)
    assert events_of(f, "takeoff")[0].text == "Takeoff to 2.5 m"


def test_a_mode_set_without_a_reason_is_logged_without_one() -> None:
    f = lockstep("px4")
    v = f["v"].vehicle
    assert v.set_mode(v.personality.land_mode(), f.clock.now())
    assert events_of(f, "mode")[-1].text == "mode AUTO_LAND"


def test_offboard_refused_for_want_of_a_stream_is_a_warning() -> None:
    f = lockstep("px4")
    take_off(f)
    result = command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD)
    assert result == M.MAV_RESULT_TEMPORARILY_REJECTED
    (e,) = events_of(f, "mode_refused")
    assert e.severity == M.MAV_SEVERITY_WARNING
    assert e.text == "Switching to Offboard is currently not available"


# -- the battery failsafe: an action in the air, a warning on the ground, once --------------------
# A failed pack reads empty: below PX4's emergency level, and below ArduPilot's critical voltage
# once one is set (0, the factory value, is off).
@pytest.mark.parametrize(
    ("autopilot", "params", "mode", "level"),
    [
        ("px4", {"COM_LOW_BAT_ACT": 2}, "AUTO_LAND", "emergency"),
        ("ardupilot", {"BATT_FS_CRT_ACT": 1, "BATT_CRT_VOLT": 14.0}, "LAND", "critical"),
    ],
)
def test_a_battery_failure_in_flight_runs_the_battery_failsafe_once(
    autopilot: str, params: dict, mode: str, level: str
) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    f["v"].fail_battery()
    run_for(f, 0.5)
    assert f["v"].state().mode == mode
    fs = [e.text for e in failsafe_events(f)]
    assert fs == [f"Failsafe: battery {level}: land"]
    run_for(f, 1.0)
    assert len(failsafe_events(f)) == 1


def test_a_battery_failure_on_the_ground_is_a_warning_not_a_failsafe() -> None:
    f = lockstep("px4", params={"COM_LOW_BAT_ACT": 2})
    f["v"].fail_battery()
    run_for(f, 1.0)
    assert not failsafe_events(f)
    (e,) = events_of(f, "battery")
    assert e.text == "Battery emergency" and e.severity == M.MAV_SEVERITY_WARNING
    run_for(f, 1.0)
    assert len(events_of(f, "battery")) == 1  # said once, not every tick


# -- the geofence fires again after the vehicle came back inside ---------------------------------
def test_a_fence_breach_fires_again_after_coming_back_inside() -> None:
    f = lockstep("px4", params={"GF_MAX_HOR_DIST": 3.0, "GF_ACTION": 1})  # 1 = warning only
    take_off(f)
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard(f, 4.0, 1.0)  # out past 3 m
    fly_offboard(f, 1.0, 1.0)  # still outside: no second report
    assert [e.text for e in failsafe_events(f)] == ["Failsafe: geofence breached: none"]
    fly_offboard(f, 4.0, -1.0)  # back inside
    fly_offboard(f, 4.0, 1.0)  # and out again
    assert len(failsafe_events(f)) == 2
    assert f["v"].state().mode == "OFFBOARD"  # a warning changes nothing else


# -- a vehicle that never heard a ground station has no link to lose ------------------------------
@pytest.mark.parametrize(
    ("autopilot", "params"),
    [
        ("px4", {"NAV_DLL_ACT": 3, "COM_DL_LOSS_T": 2.0}),
        ("ardupilot", {"FS_GCS_ENABLE": 5, "FS_GCS_TIMEOUT": 2.0}),
    ],
)
def test_no_gcs_loss_without_a_gcs_ever_heard(autopilot: str, params: dict) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    before = f["v"].state().mode
    run_for(f, 5.0)
    assert not failsafe_events(f) and f["v"].state().mode == before


# -- the setpoint-stream and vision failsafes: said once, with their cause ------------------------
def test_offboard_loss_is_one_failsafe_naming_the_stream() -> None:
    f = lockstep("px4", params={"COM_OBL_RC_ACT": 4, "COM_OF_LOSS_T": 0.5})  # 4 = Land
    take_off(f)
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard(f, 1.0, 1.0)
    run_for(f, 2.0)  # the stream stopped
    assert [e.text for e in failsafe_events(f)] == ["Failsafe: setpoint stream lost: land"]
    assert f["v"].state().mode == "AUTO_LAND"


@pytest.mark.parametrize(
    ("fs_ekf_action", "action", "mode"), [(1, "land", "LAND"), (2, "position", "ALT_HOLD")]
)
def test_ardupilot_vision_loss_runs_fs_ekf_action_once(
    fs_ekf_action: int, action: str, mode: str
) -> None:
    params = {"VISO_TYPE": 1, "EK3_SRC1_POSXY": 6, "FS_EKF_ACTION": fs_ekf_action}
    f = lockstep("ardupilot", indoor=True, params=params)

    def vision() -> None:
        pos = f["v"].state().position
        f.deliver("v", as_received(M.MAVLink_vision_position_estimate_message(0, *pos, 0, 0, 0)))

    vision()
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
    assert command(f, ARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0) == 0
    for _ in range(100):
        vision()
        run_for(f, 0.04)
    assert f["v"].state().position[2] < -1.5
    run_for(f, 1.5)  # vision stops
    assert [e.text for e in failsafe_events(f)] == [f"Failsafe: external vision lost: {action}"]
    assert f["v"].state().mode == mode


# -- a fence needs a home: before the first GPS fix there is nothing to measure from --------------
def test_a_fence_without_a_home_yet_is_not_checked() -> None:
    params = {"FENCE_ENABLE": 1, "FENCE_TYPE": 3, "FENCE_RADIUS": 3.0, "FENCE_ACTION": 2}
    f = lockstep("ardupilot", params=params, faults={"gps_fix_at_s": 3600.0})
    assert f["v"].vehicle.home is None
    assert f["v"].state().mode == "STABILIZE"  # needs no position: arms without a fix
    assert command(f, ARM, 1) == M.MAV_RESULT_ACCEPTED
    run_for(f, 3.0)  # (the fleet reports an update's error at most once a second)
    assert f["v"].state().armed and not failsafe_events(f)


# -- arming: what a refusal says, what a forced arm skips, where PX4 puts home --------------------
def test_arming_refusals_are_critical_and_say_why() -> None:
    f = lockstep("px4", indoor=True, params={"EKF2_EV_CTRL": 15})  # no vision yet
    assert command(f, ARM, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED
    (e,) = events_of(f, "arm_refused")
    assert e.text == "Arming denied: no position estimate (external vision)"
    assert e.severity == M.MAV_SEVERITY_CRITICAL
    g = lockstep("px4", faults={"gps_fix_at_s": 3600.0})  # outdoors, no GPS fix yet
    assert command(g, ARM, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert events_of(g, "arm_refused")[-1].text == "Arming denied: no position estimate"


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_forced_arm_skips_the_checks(autopilot: str) -> None:
    f = lockstep(autopilot)
    f["v"].fail_battery()
    run_for(f, 0.1)
    assert command(f, ARM, 1) != M.MAV_RESULT_ACCEPTED
    assert command(f, ARM, 1, 21196) == M.MAV_RESULT_ACCEPTED
    assert f["v"].state().armed
    assert events_of(f, "armed")[-1].text == "Armed"


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_disarm_refused_in_flight_is_a_warning(autopilot: str) -> None:
    f = lockstep(autopilot)
    take_off(f)
    assert command(f, ARM, 0) != M.MAV_RESULT_ACCEPTED
    (e,) = events_of(f, "disarm_refused")
    assert e.text == "Disarming denied: not landed" and e.severity == M.MAV_SEVERITY_WARNING


@pytest.mark.parametrize(("autopilot", "moves"), [("px4", True), ("ardupilot", False)])
def test_px4_sets_home_where_it_arms(autopilot: str, moves: bool) -> None:
    f = lockstep(autopilot)
    if autopilot == "ardupilot":
        assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
    v = f["v"].vehicle
    v.body.teleport([2.0, 1.0, 0.0])  # carried to another spot on the ground
    run_for(f, 0.5)
    assert command(f, ARM, 1) == 0
    home = v.home
    assert home is not None
    assert (math.hypot(home[0] - 2.0, home[1] - 1.0) < 1e-9) == moves
    assert (math.hypot(home[0], home[1]) < 1e-9) == (not moves)


# -- the disarm after touchdown: at once in a landing mode, after DISARM_DELAY elsewhere ----------
def test_ardupilot_landed_by_velocity_in_guided_disarms_after_disarm_delay() -> None:
    f = lockstep("ardupilot", params={"DISARM_DELAY": 2})
    take_off(f)
    for _ in range(200):
        velocity(f, 0.0, 0.0, 1.0)  # straight down
        run_for(f, 0.05)
        if events_of(f, "landed"):
            break
    (landed,) = events_of(f, "landed")
    assert landed.text == "Landing detected"
    for _ in range(120):
        velocity(f, 0.0, 0.0, 0.0)
        run_for(f, 0.05)
        if not f["v"].state().armed:
            break
    (disarmed,) = events_of(f, "disarmed")
    assert disarmed.text == "Disarmed (auto disarm on land)"
    assert disarmed.time - landed.time == pytest.approx(2.0, abs=0.1)


# -- the tick: the pack drains at the flying current only in the air; GPS drift only outdoors -----
def test_the_pack_drains_at_the_flying_current_only_in_the_air() -> None:
    f = lockstep("px4")
    b = f["v"].vehicle.battery

    def drawn(seconds: float) -> float:
        before = b.consumed_mah
        run_for(f, seconds)
        return (b.consumed_mah - before) * 3.6 / seconds  # mean current, A

    idle = drawn(2.0)  # disarmed
    assert idle == pytest.approx(b.cfg.idle_current_a)
    assert command(f, ARM, 1) == 0
    assert drawn(2.0) == pytest.approx(b.cfg.idle_current_a)  # armed, still on the ground
    take_off(f)
    assert drawn(2.0) == pytest.approx(b.cfg.flying_current_a)
    assert b.cfg.flying_current_a > b.cfg.idle_current_a


@pytest.mark.parametrize(("indoor", "drifts"), [(False, True), (True, False)])
def test_gps_drift_moves_the_estimate_outdoors_only(indoor: bool, drifts: bool) -> None:
    params = {"EKF2_EV_CTRL": 15} if indoor else {}
    f = lockstep("px4", indoor=indoor, params=params, noise={"gps_drift_m_s": 0.5})
    run_for(f, 5.0)
    v = f["v"].vehicle
    est, _ = v.estimate()
    error = est - v.body.pos
    moved = float(np.linalg.norm(error))
    assert (moved > 0.05) == drifts, moved
    if drifts:
        # a random walk of 0.5 m/sqrt(s) on each axis: about 1.1 m per axis after 5 s, far
        # below 5 sigma, and not the same on every axis
        assert moved < 5 * 0.5 * math.sqrt(5.0), moved
        assert float(np.ptp(error)) > 1e-6, error


# -- each fence limit on its own, however small, and only along its own axis ----------------------
def test_a_one_metre_horizontal_fence_alone_fires() -> None:
    f = lockstep("px4", params={"GF_MAX_HOR_DIST": 1.0, "GF_MAX_VER_DIST": 0.0, "GF_ACTION": 5})
    take_off(f)  # 2 m up: no vertical limit
    assert not failsafe_events(f)
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard(f, 2.0, 1.0)
    assert f["v"].state().mode == "AUTO_LAND"


def test_a_height_fence_alone_ignores_distance_and_fires_at_one_metre() -> None:
    f = lockstep("px4", params={"GF_MAX_HOR_DIST": 0.0, "GF_MAX_VER_DIST": 3.0, "GF_ACTION": 5})
    take_off(f)
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == 0
    fly_offboard(f, 4.0, 1.0)  # 4 m from home, 2 m up: inside a height-only fence
    assert not failsafe_events(f) and f["v"].state().mode == "OFFBOARD"
    g = lockstep("px4", params={"GF_MAX_HOR_DIST": 0.0, "GF_MAX_VER_DIST": 1.0, "GF_ACTION": 5})
    assert command(g, ARM, 1) == 0
    assert command(g, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, ORIGIN[2] + 2.0) == 0
    run_for(g, 4.0)  # climbing to 2 m through a 1 m ceiling
    assert any("geofence" in e.text for e in failsafe_events(g))
    assert g["v"].state().mode == "AUTO_LAND"


# -- a takeoff cancelled by a mode change on the ground is no flight ------------------------------
def test_a_takeoff_cancelled_on_the_ground_disarms_as_never_flown() -> None:
    from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER

    f = lockstep("px4", params={"COM_DISARM_PRFLT": 3.0, "COM_DISARM_LAND": 1.0})
    assert command(f, ARM, 1) == 0
    armed_at = f.clock.now()
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, ORIGIN[2] + 2.0) == 0
    run_for(f, 0.01)  # one tick in AUTO_TAKEOFF, still on the ground
    loiter = (CUSTOM, PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER)
    assert command(f, M.MAV_CMD_DO_SET_MODE, *loiter) == 0
    run_for(f, 4.0)
    (e,) = events_of(f, "disarmed")
    assert e.text == "Disarmed (auto disarm: no takeoff)"
    assert e.time - armed_at == pytest.approx(3.0, abs=0.05)
    assert not events_of(f, "landed")


# -- ArduPilot: after an RTL, a later landing outside LAND waits DISARM_DELAY again ---------------
def test_ardupilot_after_a_return_a_guided_landing_waits_disarm_delay() -> None:
    f = lockstep("ardupilot", params={"RTL_ALT": 300, "DISARM_DELAY": 2})
    take_off(f)
    assert command(f, M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == 0
    for _ in range(400):
        run_for(f, 0.05)
        if not f["v"].state().armed:
            break
    assert not f["v"].state().armed  # the RTL's landing disarmed on touchdown
    take_off(f)  # GUIDED again
    n = len(events_of(f, "landed"))
    for _ in range(200):
        velocity(f, 0.0, 0.0, 1.0)
        run_for(f, 0.05)
        if len(events_of(f, "landed")) > n:
            break
    landed = events_of(f, "landed")[-1]
    for _ in range(120):
        velocity(f, 0.0, 0.0, 0.0)
        run_for(f, 0.05)
        if not f["v"].state().armed:
            break
    disarmed = events_of(f, "disarmed")[-1]
    assert disarmed.time - landed.time == pytest.approx(2.0, abs=0.1)


def test_px4_com_disarm_land_zero_never_disarms_after_touchdown() -> None:
    f = lockstep("px4", params={"COM_DISARM_LAND": 0.0})
    take_off(f)
    assert command(f, M.MAV_CMD_NAV_LAND) == 0
    for _ in range(200):
        run_for(f, 0.05)
        if events_of(f, "landed"):
            break
    assert events_of(f, "landed")
    run_for(f, 3.0)
    assert f["v"].state().armed and not events_of(f, "disarmed")


# -- the battery's health bit in SYS_STATUS ------------------------------------------------------
@pytest.mark.parametrize(
    ("autopilot", "params"),
    [("px4", {}), ("ardupilot", {"BATT_CRT_VOLT": 14.0})],
)
def test_sys_status_reports_the_battery_unhealthy_once_a_level_is_reached(
    autopilot: str, params: dict
) -> None:
    f = lockstep(autopilot, params=params)
    battery = M.MAV_SYS_STATUS_SENSOR_BATTERY

    def health() -> int:
        run_for(f, 1.5)
        (last, *_) = reversed([m for m in f.take_sent("v") if m.get_type() == "SYS_STATUS"])
        return int(last.onboard_control_sensors_health)

    assert health() & battery, "a charged pack is healthy"
    f["v"].fail_battery()
    assert not health() & battery, "a pack at a failsafe level is not"
    assert events_of(f, "battery"), "the level was reached"
