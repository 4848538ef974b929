"""Vehicle logic in lock-step (ManualClock, no sockets): modes, ACK rules, failsafes, parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil

from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.params import decode_bytewise
from sitl.personality_ardupilot import COPTER_MODE_GUIDED
from sitl.personality_px4 import (
    PX4_CUSTOM_MAIN_MODE_AUTO,
    PX4_CUSTOM_MAIN_MODE_OFFBOARD,
    PX4_CUSTOM_SUB_MODE_AUTO_LOITER,
    px4_custom_mode,
)
from sitl.testing import as_received, run_for
from spacetime.clock import ManualClock

M = mavutil.mavlink
CUSTOM = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
NAN = math.nan


def lockstep(autopilot: str, **sim: object) -> Fleet:
    spec = VehicleSpec("v", autopilot, 1, "udpin:127.0.0.1:1", sim=VehicleSim.model_validate(sim))
    return Fleet([spec], clock=ManualClock(), network=False)


def command(fleet: Fleet, cmd: int, *params: float) -> int:
    p = list(params) + [0.0] * (7 - len(params))
    fleet.deliver("v", as_received(M.MAVLink_command_long_message(1, 1, cmd, 0, *p)))
    acks = [m for m in fleet.take_sent("v") if m.get_type() == "COMMAND_ACK" and m.command == cmd]
    assert len(acks) == 1, f"one COMMAND_ACK for command {cmd}"
    return int(acks[0].result)


def velocity(fleet: Fleet, vn: float, ve: float, vd: float, frame: int = M.MAV_FRAME_LOCAL_NED):
    msg = M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, 0x0DC7, 0, 0, 0, vn, ve, vd, 0, 0, 0, 0, 0
    )
    fleet.deliver("v", as_received(msg))


def take_off(fleet: Fleet, alt: float = 2.0) -> None:
    st = fleet["v"].state()
    if st.autopilot == "ardupilot":
        assert command(fleet, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
        assert command(fleet, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        assert command(fleet, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt) == 0
    else:
        assert command(fleet, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
        amsl = 488.0 + alt
        assert command(fleet, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, amsl) == 0
    run_for(fleet, 4.0)
    assert fleet["v"].state().position[2] == pytest.approx(-alt, abs=0.15)


def fly_offboard(fleet: Fleet, seconds: float, vn: float = 1.0) -> None:
    for _ in range(round(seconds / 0.05)):
        velocity(fleet, vn, 0.0, 0.0)
        run_for(fleet, 0.05)


def failsafe_events(fleet: Fleet) -> list:
    return [e for e in fleet.events if e.kind == "failsafe"]


def test_px4_takeoff_altitude_is_amsl_and_nan_means_mis_takeoff_alt() -> None:
    f = lockstep("px4")
    take_off(f, 3.0)
    assert f["v"].state().mode == "AUTO_LOITER"
    g = lockstep("px4", params={"MIS_TAKEOFF_ALT": 1.7})
    assert command(g, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(g, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN) == 0
    run_for(g, 4.0)
    assert g["v"].state().position[2] == pytest.approx(-1.7, abs=0.15)


def test_px4_offboard_needs_a_live_stream_and_loss_runs_com_obl_rc_act() -> None:
    f = lockstep("px4", params={"COM_OBL_RC_ACT": 4})  # 4 = Land
    take_off(f)
    offboard = (CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD, 0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, *offboard) == M.MAV_RESULT_TEMPORARILY_REJECTED
    velocity(f, 1.0, 0.0, 0.0)
    run_for(f, 0.6)  # older than one period of a 2 Hz stream: stale
    assert command(f, M.MAV_CMD_DO_SET_MODE, *offboard) == M.MAV_RESULT_TEMPORARILY_REJECTED
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, *offboard) == M.MAV_RESULT_ACCEPTED
    fly_offboard(f, 1.0)
    last = f["v"].vehicle.last_setpoint_time
    run_for(f, 0.95)
    assert f["v"].state().mode == "OFFBOARD"
    run_for(f, 0.1)
    assert f["v"].state().mode == "AUTO_LAND"
    assert failsafe_events(f)[-1].time - last == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize(
    ("action", "mode"), [(0, "POSCTL"), (3, "AUTO_RTL"), (5, "AUTO_LOITER"), (4, "AUTO_LAND")]
)
def test_px4_offboard_loss_action_follows_param(action: int, mode: str) -> None:
    f = lockstep("px4", params={"COM_OBL_RC_ACT": action, "COM_OF_LOSS_T": 0.5})
    take_off(f)
    velocity(f, 0.5, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    fly_offboard(f, 0.5, 0.5)
    run_for(f, 0.6)
    assert f["v"].state().mode == mode


def test_ardupilot_guided_timeout_stops_velocity_but_stays_guided() -> None:
    f = lockstep("ardupilot")
    take_off(f)
    fly_offboard(f, 1.0, 2.0)
    assert f["v"].state().velocity[0] == pytest.approx(2.0, abs=0.1)
    last = f["v"].vehicle.last_setpoint_time
    run_for(f, 2.9)
    assert f["v"].state().velocity[0] == pytest.approx(2.0, abs=0.1), "still flying at 2.9 s"
    run_for(f, 2.0)
    st = f["v"].state()
    assert st.mode == "GUIDED"
    assert abs(st.velocity[0]) < 0.1, "stopped after GUID_TIMEOUT"
    assert failsafe_events(f)[-1].time - last == pytest.approx(3.0, abs=0.02)


def test_ardupilot_takeoff_rules_and_auto_disarm_without_takeoff() -> None:
    f = lockstep("ardupilot")
    # Disarmed or not in GUIDED: MAV_RESULT_FAILED.
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_FAILED
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_FAILED
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, COPTER_MODE_GUIDED) == 0
    # Velocity setpoints do not lift an ArduPilot off the ground; it needs NAV_TAKEOFF.
    fly_offboard(f, 1.0, 0.0)
    velocity(f, 0.0, 0.0, -1.0)
    run_for(f, 1.0)
    assert f["v"].state().position[2] == 0.0
    run_for(f, 8.5)  # DISARM_DELAY = 10 s after arming
    assert not f["v"].state().armed


def test_indoor_vehicle_needs_fresh_vision_to_arm_and_lands_when_it_goes_stale() -> None:
    f = lockstep("px4", indoor=True)
    # Real default EKF2_EV_CTRL=0: vision is ignored, no position, arming refused.
    f.deliver("v", as_received(M.MAVLink_vision_position_estimate_message(0, 0, 0, 0, 0, 0, 0)))
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED
    f["v"].set_param("EKF2_EV_CTRL", 15)

    def vision() -> None:
        pos = f["v"].state().position
        f.deliver("v", as_received(M.MAVLink_vision_position_estimate_message(0, *pos, 0, 0, 0)))

    vision()
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert command(f, M.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN) == 0
    for _ in range(100):
        vision()
        run_for(f, 0.04)
    assert f["v"].state().position[2] < -2.0
    run_for(f, 0.6)  # ev_timeout_s = 0.5
    assert f["v"].state().mode == "AUTO_LAND"
    assert not f["v"].state().position_valid


def test_arming_refused_when_battery_low_ardupilot_failed_ack() -> None:
    f = lockstep("ardupilot", battery={"start_fraction": 0.02})
    f["v"].fail_battery()
    run_for(f, 0.1)
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_FAILED
    texts = [m.text for m in f.take_sent("v") if m.get_type() == "STATUSTEXT"]
    assert any("battery" in t.lower() for t in texts) or any(
        "battery" in e.text.lower() for e in f.events
    )


def test_unknown_command_unsupported_and_set_mode_message() -> None:
    f = lockstep("px4")
    assert command(f, M.MAV_CMD_DO_GRIPPER) == M.MAV_RESULT_UNSUPPORTED
    loiter = px4_custom_mode(PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER)
    f.deliver("v", as_received(M.MAVLink_set_mode_message(1, CUSTOM, px4_custom_mode(3))))
    assert f["v"].state().mode == "POSCTL"
    f.deliver("v", as_received(M.MAVLink_set_mode_message(1, CUSTOM, loiter)))
    assert f["v"].state().mode == "AUTO_LOITER"


def test_body_ned_velocity_is_rotated_by_heading() -> None:
    f = lockstep("px4")
    take_off(f)
    # Yaw to east (90 deg) with a position-hold setpoint carrying a yaw target.
    hold = f["v"].state().position
    msg = M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0x09F8, *hold, 0, 0, 0, 0, 0, 0, math.pi / 2, 0
    )
    f.deliver("v", as_received(msg))
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    for _ in range(40):
        f.deliver("v", as_received(msg))
        run_for(f, 0.05)
    assert f["v"].state().yaw == pytest.approx(math.pi / 2, abs=0.05)
    for _ in range(30):
        velocity(f, 1.0, 0.0, 0.0, M.MAV_FRAME_BODY_NED)  # body forward = east
        run_for(f, 0.05)
    vel = f["v"].state().velocity
    assert vel[1] == pytest.approx(1.0, abs=0.1)
    assert abs(vel[0]) < 0.1


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_params_list_read_set_with_real_types_and_encoding(autopilot: str) -> None:
    f = lockstep(autopilot)
    f.deliver("v", as_received(M.MAVLink_param_request_list_message(1, 1)))
    run_for(f, 3.0)  # paced as the firmware sends it: 1349 at ~2200/s, 904 at ~1000/s
    values = [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]
    assert values, "PARAM_VALUE stream"
    count = values[0].param_count
    # as recorded, plus what sitl.reference.overrides adds (ArduPilot's VISO_DELAY_MS)
    assert len(values) == count == {"px4": 904, "ardupilot": 1350}[autopilot]
    assert sorted(m.param_index for m in values) == list(range(count))
    by_name = {m.param_id: m for m in values}
    if autopilot == "px4":
        loss = by_name["COM_OF_LOSS_T"]
        assert loss.param_type == M.MAV_PARAM_TYPE_REAL32 and loss.param_value == 1.0
        act = by_name["COM_OBL_RC_ACT"]
        assert act.param_type == M.MAV_PARAM_TYPE_INT32
        sysid = by_name["MAV_SYS_ID"]
        # PX4 sends integers byte-wise.
        assert decode_bytewise(sysid.param_value, M.MAV_PARAM_TYPE_INT32) == 1
        assert decode_bytewise(by_name["EKF2_GPS_CTRL"].param_value, M.MAV_PARAM_TYPE_INT32) == 7
        assert by_name["MIS_TAKEOFF_ALT"].param_value == pytest.approx(2.5)
        name, wire = "COM_OBL_RC_ACT", _bytewise(4)
        ptype = M.MAV_PARAM_TYPE_INT32
    else:
        assert by_name["GUID_TIMEOUT"].param_value == 3.0
        # ArduCopter 4.7 (the recording) calls SYSID_THISMAV MAV_SYSID, an INT16
        assert by_name["MAV_SYSID"].param_value == 1.0
        assert by_name["MAV_SYSID"].param_type == M.MAV_PARAM_TYPE_INT16
        assert by_name["VISO_TYPE"].param_value == 0.0
        name, wire, ptype = "FS_GCS_ENABLE", 1.0, M.MAV_PARAM_TYPE_INT8
    f.deliver("v", as_received(M.MAVLink_param_set_message(1, 1, name.encode(), wire, ptype)))
    echo = [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]
    assert len(echo) == 1 and echo[0].param_id == name
    assert f["v"].param(name) == (4 if autopilot == "px4" else 1)
    idx = by_name[name].param_index
    f.deliver("v", as_received(M.MAVLink_param_request_read_message(1, 1, b"", idx)))
    (read,) = [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]
    assert read.param_id == name and read.param_value == echo[0].param_value


def _bytewise(v: int) -> float:
    import struct

    result: float = struct.unpack("<f", struct.pack("<i", v))[0]
    return result


def test_request_message_autopilot_version_and_home() -> None:
    f = lockstep("ardupilot")
    assert command(f, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    # command() drained the outbox; request again and look at what comes with the ACK.
    p = [M.MAVLINK_MSG_ID_AUTOPILOT_VERSION] + [0.0] * 6
    f.deliver(
        "v", as_received(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, *p))
    )
    (ver,) = [m for m in f.take_sent("v") if m.get_type() == "AUTOPILOT_VERSION"]
    assert ver.flight_sw_version >> 24 == 4
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def test_set_message_interval_changes_stream_rate() -> None:
    f = lockstep("px4")
    lpn = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    assert command(f, M.MAV_CMD_SET_MESSAGE_INTERVAL, lpn, 20_000) == 0  # 50 Hz
    f.take_sent("v")
    run_for(f, 2.0, dt=0.005)
    n = sum(m.get_type() == "LOCAL_POSITION_NED" for m in f.take_sent("v"))
    assert 95 <= n <= 105
    assert command(f, M.MAV_CMD_SET_MESSAGE_INTERVAL, lpn, -1) == 0
    run_for(f, 1.0)
    assert not any(m.get_type() == "LOCAL_POSITION_NED" for m in f.take_sent("v"))


def test_collision_with_obstacle_is_reported_once() -> None:
    from spacetime.world import World

    world = World.model_validate(
        {
            "arena": {"north": [-10, 10], "east": [-10, 10], "ceiling": 5},
            "obstacles": [{"kind": "cylinder", "center": [3, 0], "radius": 0.5}],
            "path": {"waypoints": [[0, 0]]},
        }
    )
    spec = VehicleSpec("v", "px4", 1, "udpin:127.0.0.1:1")
    f = Fleet([spec], world=world, clock=ManualClock(), network=False)
    take_off(f)
    velocity(f, 1.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    fly_offboard(f, 4.0)
    hits = [e for e in f.events if e.kind == "collision"]
    assert len(hits) == 1 and "cylinder" in hits[0].text


def sent(fleet: Fleet, msg_type: str) -> list:
    return [m for m in fleet.take_sent("v") if m.get_type() == msg_type]


def test_command_int_and_global_position_target() -> None:
    from sitl.geo import ned_to_geodetic

    f = lockstep("px4")
    take_off(f)
    # DO_SET_HOME through COMMAND_INT (x, y are degE7 in a global frame).
    lat, lon, _ = ned_to_geodetic(5.0, -3.0, 0.0, 47.397742, 8.545594, 488.0)
    msg = M.MAVLink_command_int_message(
        1,
        1,
        M.MAV_FRAME_GLOBAL_INT,
        M.MAV_CMD_DO_SET_HOME,
        0,
        0,
        0,
        0,
        0,
        0,
        round(lat * 1e7),
        round(lon * 1e7),
        488.0,
    )
    f.deliver("v", as_received(msg))
    (ack,) = sent(f, "COMMAND_ACK") or [None]
    assert ack is not None and ack.result == 0
    home = f["v"].vehicle.home
    assert home is not None
    np.testing.assert_allclose(home, np.array([5.0, -3.0, 0.0]), atol=0.05)
    # A global position target 4 m north of home at 3 m above home.
    lat, lon, _ = ned_to_geodetic(9.0, -3.0, 0.0, 47.397742, 8.545594, 488.0)
    target = M.MAVLink_set_position_target_global_int_message(
        0,
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        0x0DF8,
        round(lat * 1e7),
        round(lon * 1e7),
        3.0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
        0,
    )
    f.deliver("v", as_received(target))
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    for _ in range(100):
        f.deliver("v", as_received(target))
        run_for(f, 0.1)
    np.testing.assert_allclose(f["v"].state().position, [9.0, -3.0, -3.0], atol=0.1)


def test_timesync_reply_and_battery_drains_in_flight() -> None:
    f = lockstep("ardupilot")
    f.deliver("v", as_received(M.MAVLink_timesync_message(0, 123456)))
    (ts,) = sent(f, "TIMESYNC")
    assert ts.ts1 == 123456 and ts.tc1 > 0
    start = f["v"].state().battery_fraction
    run_for(f, 10.0)
    idle = start - f["v"].state().battery_fraction
    take_off(f)
    before = f["v"].state().battery_fraction
    run_for(f, 10.0)
    flying = before - f["v"].state().battery_fraction
    assert 0 < idle < flying, "flying drains faster than idling"
    (bs,) = sent(f, "BATTERY_STATUS")[-1:]
    assert bs.battery_remaining == round(f["v"].state().battery_fraction * 100)


def test_reboot_goes_silent_then_boots_fresh() -> None:
    f = lockstep("px4")
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert (
        command(f, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1)
        == f["v"].vehicle.personality.refuse_result
    )
    assert command(f, M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0
    f["v"].set_param("COM_OF_LOSS_T", 2.5)
    assert command(f, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == 0
    run_for(f, 1.0)
    assert not sent(f, "HEARTBEAT"), "silent while booting"
    run_for(f, 2.0)
    assert sent(f, "HEARTBEAT")
    st = f["v"].state()
    assert not st.armed and st.mode == "AUTO_LOITER"
    assert f["v"].param("COM_OF_LOSS_T") == 2.5, "parameters survive a reboot"


def test_scheduled_faults_from_config() -> None:
    faults = {
        "battery_fail_at_s": 1.0,
        "mocap_dropout": {"at_s": 2.0, "duration_s": 1.0},
        "link_cut_at_s": 4.0,
    }
    f = lockstep("px4", faults=faults)
    run_for(f, 1.5)
    assert f["v"].state().battery_fraction < 0.05
    run_for(f, 1.0)
    assert not f.mocap_visible("v")
    run_for(f, 1.0)
    assert f.mocap_visible("v")
    run_for(f, 1.0)
    assert f["v"].link_stats.cut
    kinds = [e.text for e in f.events if e.kind == "fault"]
    assert kinds[:4] == ["Battery failure", "mocap dropout", "mocap back", "link cut"]


def test_odometry_counts_as_external_vision() -> None:
    f = lockstep("ardupilot", indoor=True, params={"VISO_TYPE": 1, "EK3_SRC1_POSXY": 6})
    assert not f["v"].state().position_valid
    odo = M.MAVLink_odometry_message(
        0,
        M.MAV_FRAME_LOCAL_FRD,
        M.MAV_FRAME_BODY_FRD,
        0,
        0,
        0,
        [1, 0, 0, 0],
        0,
        0,
        0,
        0,
        0,
        0,
        [float("nan")] * 21,
        [float("nan")] * 21,
    )
    f.deliver("v", as_received(odo))
    assert f["v"].state().position_valid
    run_for(f, 0.6)
    assert not f["v"].state().position_valid


@pytest.mark.parametrize(
    ("autopilot", "params", "mode"),
    [
        ("px4", {"GF_MAX_HOR_DIST": 3.0, "GF_ACTION": 5}, "AUTO_LAND"),
        ("ardupilot", {"FENCE_ENABLE": 1, "FENCE_RADIUS": 3.0, "FENCE_ACTION": 2}, "LAND"),
    ],
)
def test_geofence_breach_runs_the_fence_action(autopilot: str, params: dict, mode: str) -> None:
    f = lockstep(autopilot, params=params)
    take_off(f)
    if autopilot == "px4":
        velocity(f, 1.0, 0.0, 0.0)
        assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    fly_offboard(f, 1.0, 2.0)
    assert f["v"].state().position[0] < 3.0
    assert not failsafe_events(f), "inside the fence"
    fly_offboard(f, 2.0, 2.0)
    assert f["v"].state().mode == mode
    assert any("geofence" in e.text for e in failsafe_events(f))


def test_default_fence_parameters_leave_the_fence_off() -> None:
    for autopilot in ("px4", "ardupilot"):
        f = lockstep(autopilot)
        take_off(f)
        if autopilot == "px4":
            velocity(f, 1.0, 0.0, 0.0)
            assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
        fly_offboard(f, 3.0, 4.0)
        assert not failsafe_events(f)
