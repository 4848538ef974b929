"""What other ground stations ask of the simulated vehicle at connect, answered as real firmware
would: an empty mission list, MAVLink FTP refused with a NAK, a geofence that is not reported
breached, SYS_STATUS / HEARTBEAT / AUTOPILOT_VERSION as the recordings have them."""

from __future__ import annotations

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from sitl import reference
from sitl.ground_services import FTP_PAYLOAD_LEN, ftp_error
from sitl.testing import as_received, run_for
from tests.test_sitl_vehicle import (
    CUSTOM,
    PX4_CUSTOM_MAIN_MODE_OFFBOARD,
    command,
    fly_offboard,
    lockstep,
    take_off,
    velocity,
)

M = mavutil.mavlink
FENCE = M.MAV_SYS_STATUS_GEOFENCE
AUTOPILOTS = ["px4", "ardupilot"]


def _sent(f, kind: str) -> list:
    return [m for m in f.take_sent("v") if m.get_type() == kind]


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
@pytest.mark.parametrize(
    "mission_type",
    [M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY],
)
def test_mission_request_list_gets_an_empty_count_of_its_type(
    autopilot: str, mission_type: int
) -> None:
    f = lockstep(autopilot)
    f.take_sent("v")
    f.deliver("v", as_received(M.MAVLink_mission_request_list_message(1, 1, mission_type)))
    (count,) = _sent(f, "MISSION_COUNT")
    assert count.count == 0 and count.mission_type == mission_type
    assert (count.target_system, count.target_component) == (
        255,
        190,
    )  # to its sender (as_received: 255/190)


def _ftp_request(seq: int, session: int, opcode: int, path: bytes = b"") -> object:
    payload = bytearray(FTP_PAYLOAD_LEN)
    payload[0:2] = seq.to_bytes(2, "little")
    payload[2], payload[3], payload[4] = session, opcode, len(path)
    payload[12 : 12 + len(path)] = path
    return as_received(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(payload)))


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_ftp_parameter_file_request_is_refused_with_a_nak(autopilot: str) -> None:
    # what MAVProxy and QGroundControl open first: the parameter file
    f = lockstep(autopilot)
    f.take_sent("v")
    f.deliver("v", _ftp_request(41, 0, M.MAV_FTP_OPCODE_OPENFILERO, b"@PARAM/param.pck"))
    (nak,) = _sent(f, "FILE_TRANSFER_PROTOCOL")
    p = bytes(nak.payload)
    assert int.from_bytes(p[0:2], "little") == 42  # the request's sequence number + 1
    assert p[3] == M.MAV_FTP_OPCODE_NAK and p[5] == M.MAV_FTP_OPCODE_OPENFILERO
    assert p[4] == 1 and p[12] == M.MAV_FTP_ERR_FILENOTFOUND
    assert (nak.target_system, nak.target_component) == (255, 190)


@given(
    seq=st.integers(0, 0xFFFF),
    session=st.integers(0, 255),
    opcode=st.integers(0, 255).filter(lambda o: o not in (128, 129)),
)
@example(seq=0xFFFF, session=0, opcode=M.MAV_FTP_OPCODE_LISTDIRECTORY)  # the sequence wraps
@example(seq=3, session=7, opcode=M.MAV_FTP_OPCODE_BURSTREADFILE)
def test_every_ftp_request_gets_exactly_one_nak(seq: int, session: int, opcode: int) -> None:
    f = lockstep("px4")
    f.take_sent("v")
    f.deliver("v", _ftp_request(seq, session, opcode))
    (nak,) = _sent(f, "FILE_TRANSFER_PROTOCOL")
    p = bytes(nak.payload)
    assert int.from_bytes(p[0:2], "little") == (seq + 1) & 0xFFFF
    assert (p[2], p[3], p[4], p[5]) == (session, M.MAV_FTP_OPCODE_NAK, 1, opcode)
    assert p[12] == ftp_error(opcode) != M.MAV_FTP_ERR_NONE


def test_ftp_responses_and_other_systems_get_no_answer() -> None:
    f = lockstep("ardupilot")
    f.take_sent("v")
    f.deliver("v", _ftp_request(1, 0, M.MAV_FTP_OPCODE_ACK))
    f.deliver("v", _ftp_request(1, 0, M.MAV_FTP_OPCODE_NAK))
    assert not _sent(f, "FILE_TRANSFER_PROTOCOL")


class _MavproxyFence:
    """MAVProxy's fence module reading SYS_STATUS: healthy until the health bit goes."""

    def __init__(self) -> None:
        self.healthy = True
        self.said: list[str] = []

    def packet(self, m: object) -> None:
        healthy = (m.onboard_control_sensors_health & FENCE) == FENCE  # type: ignore[attr-defined]
        if self.healthy and not healthy:
            self.said.append("fence breach")
        elif not self.healthy and healthy:
            self.said.append("fence OK")
        self.healthy = healthy


def _sys_status(f) -> list:
    return [m for m in f.take_sent("v") if m.get_type() == "SYS_STATUS"]


def test_ardupilot_reports_its_fence_present_and_healthy_so_mavproxy_sees_no_breach() -> None:
    f = lockstep("ardupilot")
    run_for(f, 2.0)
    mavproxy = _MavproxyFence()
    statuses = _sys_status(f)
    assert statuses
    for m in statuses:
        mavproxy.packet(m)
        assert m.onboard_control_sensors_present & FENCE
        assert not m.onboard_control_sensors_enabled & FENCE  # FENCE_ENABLE 0, as recorded
    assert mavproxy.said == []


def test_an_enabled_ardupilot_fence_is_unhealthy_only_while_breached() -> None:
    f = lockstep("ardupilot", params={"FENCE_ENABLE": 1, "FENCE_RADIUS": 3.0, "FENCE_ACTION": 0})
    take_off(f)
    mavproxy = _MavproxyFence()
    statuses = _sys_status(f)
    assert all(m.onboard_control_sensors_enabled & FENCE for m in statuses)
    for m in statuses:
        mavproxy.packet(m)
    assert mavproxy.said == []  # inside the fence
    fly_offboard(f, 3.0, 2.0)  # GUIDED: 6 m north, out of the 3 m circle
    for m in _sys_status(f):
        mavproxy.packet(m)
    assert mavproxy.said == ["fence breach"]


def test_px4_sys_status_masks_are_the_recorded_ones() -> None:
    f = lockstep("px4")
    run_for(f, 2.0)
    m = _sys_status(f)[-1]
    rec = reference.table("px4")["sys_status"]["sensors"][0]
    assert m.onboard_control_sensors_present == rec["present"]
    assert m.onboard_control_sensors_enabled == rec["enabled"]
    assert not m.onboard_control_sensors_present & FENCE  # PX4 reports no geofence sensor


def _heartbeats(f) -> list:
    return [m for m in f.take_sent("v") if m.get_type() == "HEARTBEAT"]


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_heartbeat_fields_follow_the_recorded_flight(autopilot: str) -> None:
    """Every (base_mode, custom_mode, system_status) a simulated arm-takeoff-fly-land-disarm
    goes through until landing is one the real firmware sent in the recorded flight.

    Not yet after the disarm: real PX4 v1.16 then reports OFFBOARD again (base_mode 17,
    system_status 0), the simulated one stays in AUTO_LAND (a known difference)."""
    recorded = {
        (h["base_mode"], h["custom_mode"], h["system_status"])
        for h in reference.heartbeat_states(autopilot)
    }
    f = lockstep(autopilot)
    run_for(f, 1.5)
    seen = [(m.base_mode, m.custom_mode, m.system_status) for m in _heartbeats(f)]
    take_off(f)
    seen += [(m.base_mode, m.custom_mode, m.system_status) for m in _heartbeats(f)]
    if autopilot == "px4":
        velocity(f, 0.5, 0.0, 0.0)
        assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD) == 0
    fly_offboard(f, 2.0, 0.5)
    seen += [(m.base_mode, m.custom_mode, m.system_status) for m in _heartbeats(f)]
    assert command(f, M.MAV_CMD_NAV_LAND) == 0
    run_for(f, 2.0)
    seen += [(m.base_mode, m.custom_mode, m.system_status) for m in _heartbeats(f)]
    unrecorded = {s for s in seen if s not in recorded}
    assert not unrecorded, f"HEARTBEATs the firmware never sent: {sorted(unrecorded)}"


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_autopilot_version_claims_only_served_capabilities(autopilot: str) -> None:
    f = lockstep(autopilot)
    assert command(f, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == 0
    f.deliver(
        "v",
        as_received(
            M.MAVLink_command_long_message(
                1,
                1,
                M.MAV_CMD_REQUEST_MESSAGE,
                0,
                M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        ),
    )
    (ver,) = [m for m in f.take_sent("v") if m.get_type() == "AUTOPILOT_VERSION"]
    rec = reference.autopilot_version(autopilot)["fields"]
    assert ver.capabilities & ~rec["capabilities"] == 0  # nothing the firmware does not claim
    assert not ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP  # FTP only NAKs here
    assert ver.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert (ver.vendor_id, ver.product_id) == (rec["vendor_id"], rec["product_id"])
    sw = ver.flight_sw_version
    claimed = {"px4": (1, 14, 3), "ardupilot": (4, 5, 7)}[autopilot]
    assert (sw >> 24 & 0xFF, sw >> 16 & 0xFF, sw >> 8 & 0xFF) == claimed
    assert sw & 0xFF == M.FIRMWARE_VERSION_TYPE_OFFICIAL
