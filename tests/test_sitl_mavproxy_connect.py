"""What MAVProxy does when it connects, done with pymavlink against the simulated vehicles.

MAVProxy (pymavlink's own ground station) names the mode from the HEARTBEAT with pymavlink's
tables, downloads every parameter, asks for the mission, and tries MAVLink FTP first for the
parameters. The mode names are held against what pymavlink calls the real firmware's modes in
the recordings; the parameter download must be whole, consistent and as long as the real
firmware's; the mission list is an empty mission and FTP is refused with a NAK, so a client
falls back to the parameter protocol at once.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.config.mission import MissionConfig
from gcs.link.param_codec import Encoding, decode_param
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.record.tlog import read_tlog_raw
from sitl.reference.overrides import OVERRIDES
from sitl.testing import Gcs, free_tcp_port, free_udp_ports, wait_until
from spacetime.clock import ScaledClock
from tests.golden_data import GOLDEN, recording

M = mavutil.mavlink
pytestmark = pytest.mark.slow
FIRMWARES = ["px4", "ardupilot"]
ENCODING: dict[str, Encoding] = {
    "px4": "bytewise",
    "ardupilot": "c_cast",
}  # AUTOPILOT_VERSION's PARAM_ENCODE bits
FTP_NAK = 129  # MAVLink FTP opcode kRspNak
FTP_OPEN_FILE_RO = 4
SPEED = 5.0


@contextmanager
def connected(firmware: str) -> Iterator[tuple[Any, Gcs]]:
    """One simulated vehicle (sysid 1) of ``firmware`` and a pymavlink GCS on its link."""
    if firmware == "px4":
        gcs_port, src = free_udp_ports(2)
        url, sim = f"udpin:127.0.0.1:{gcs_port}", {"local_port": src}
    else:
        url, sim = f"tcp:127.0.0.1:{free_tcp_port()}", {}
    m = MissionConfig.model_validate(
        {
            "fileversion": 1,
            "name": "mavproxy-connect",
            "world": {
                "arena": {"north": [-20, 20], "east": [-20, 20], "ceiling": 30},
                "path": {"waypoints": [[0, 0]]},
            },
            "vehicles": {
                "alpha": {
                    "autopilot": firmware,
                    "link": url,
                    "sysid": 1,
                    "start": [0, 0],
                    "sim": sim,
                }
            },
        }
    )
    with mission_fleet(m, clock=ScaledClock(SPEED)) as fleet, Gcs(url) as gcs:
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert gcs.heartbeat_from(1) is not None
        yield fleet, gcs


def _first_recorded_heartbeat(firmware: str) -> Any:
    for rec in read_tlog_raw(recording(firmware, "connect-vehicle-1.tlog")):
        if rec.msg is not None and rec.msg.get_type() == "HEARTBEAT" and rec.raw[5] == 1:
            return rec.msg
    raise AssertionError("no HEARTBEAT of the vehicle in the recording")


@pytest.mark.skipif(not GOLDEN.is_dir(), reason=f"the recordings are not here ({GOLDEN})")
@pytest.mark.parametrize("firmware", FIRMWARES)
def test_mode_names_as_pymavlink_names_the_real_firmware(firmware: str) -> None:
    real = mavutil.mode_string_v10(_first_recorded_heartbeat(firmware))
    with connected(firmware) as (_, gcs):
        hb = gcs.heartbeat_from(1)
        assert mavutil.mode_string_v10(hb) == real  # MAVProxy's prompt shows the same mode
        # MAVProxy's `mode` command: pymavlink's own table of the firmware's modes
        target = "GUIDED" if firmware == "ardupilot" else "POSCTL"
        gcs.conn.target_system, gcs.conn.target_component = 1, 1
        gcs.conn.set_mode(target)
        seen = gcs.recv(
            "HEARTBEAT",
            5.0,
            lambda m: m.get_srcSystem() == 1 and mavutil.mode_string_v10(m) == target,
        )
        assert seen is not None, f"pymavlink never saw {target}"


def download(gcs: Gcs, timeout_s: float = 60.0) -> dict[int, Any]:
    """PARAM_REQUEST_LIST, then every PARAM_VALUE by index (MAVProxy re-asks the missing
    ones by index, as here) until the count is reached or ``timeout_s`` passes."""
    gcs.mav.param_request_list_send(1, 1)
    got: dict[int, Any] = {}
    count: int | None = None

    def more() -> bool:
        nonlocal count
        m = gcs.recv("PARAM_VALUE", 1.0, lambda m: m.get_srcSystem() == 1)
        if m is None:
            if count is not None:  # what a client does after a silence: ask for the gaps
                for i in sorted(set(range(count)) - set(got))[:20]:
                    gcs.mav.param_request_read_send(1, 1, b"", i)
            return False
        count = m.param_count
        if m.param_index < m.param_count:
            got[m.param_index] = m
        return len(got) == count

    assert wait_until(more, timeout_s, period=0.0), f"{len(got)} of {count} parameters"
    return got


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_parameter_download_is_whole_and_consistent(firmware: str) -> None:
    with connected(firmware) as (_, gcs):
        got = download(gcs)
    counts = {m.param_count for m in got.values()}
    assert len(counts) == 1
    names = [m.param_id for m in got.values()]
    assert len(set(names)) == len(names), "one name under two indices"
    values = {
        m.param_id: decode_param(m.param_value, m.param_type, ENCODING[firmware])
        for m in got.values()
    }
    assert all(math.isfinite(v) for v in values.values())
    sysid = values.get("MAV_SYS_ID", values.get("SYSID_THISMAV", values.get("MAV_SYSID")))
    assert sysid == 1


def _recorded_count(firmware: str) -> int:
    for rec in read_tlog_raw(recording(firmware, "connect-vehicle-1.tlog")):
        if rec.msg is not None and rec.msg.get_type() == "PARAM_VALUE":
            return int(rec.msg.param_count)
    raise AssertionError("no PARAM_VALUE in the recording")


@pytest.mark.skipif(not GOLDEN.is_dir(), reason=f"the recordings are not here ({GOLDEN})")
@pytest.mark.parametrize("firmware", FIRMWARES)
def test_parameter_count_is_the_real_firmwares(firmware: str) -> None:
    with connected(firmware) as (_, gcs):
        gcs.mav.param_request_read_send(1, 1, b"", 0)
        m = gcs.recv("PARAM_VALUE", 3.0, lambda m: m.get_srcSystem() == 1)
    assert m is not None
    # the recorded list, plus the parameters an override adds (each says why it must)
    added = [o for o in OVERRIDES[firmware] if o.type is not None]
    assert m.param_count == _recorded_count(firmware) + len(added)


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_mission_list_is_an_empty_mission(firmware: str) -> None:
    """MAVProxy's `wp list`: MISSION_REQUEST_LIST gets MISSION_COUNT 0 (no mission loaded)."""
    with connected(firmware) as (_, gcs):
        gcs.mav.mission_request_list_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
        m = gcs.recv("MISSION_COUNT", 3.0, lambda m: m.get_srcSystem() == 1)
    assert m is not None, "no MISSION_COUNT"
    assert m.count == 0 and m.target_system == 255


@pytest.mark.parametrize("firmware", FIRMWARES)
def test_ftp_is_refused_so_clients_fall_back(firmware: str) -> None:
    """MAVProxy asks for @PARAM/param.pck over MAVLink FTP first; a NAK sends it back to the
    parameter protocol (silence costs it a timeout per try)."""
    path = b"@PARAM/param.pck"
    # FTP header: seq u16, session u8, opcode u8, size u8, req_opcode u8, burst u8, pad u8, offset u32
    payload = struct.pack("<HBBBBBBI", 1, 0, FTP_OPEN_FILE_RO, len(path), 0, 0, 0, 0) + path
    with connected(firmware) as (_, gcs):
        gcs.mav.file_transfer_protocol_send(0, 1, 1, payload.ljust(251, b"\0"))
        m = gcs.recv("FILE_TRANSFER_PROTOCOL", 3.0, lambda m: m.get_srcSystem() == 1)
    assert m is not None, "no FTP answer"
    assert bytes(m.payload)[3] == FTP_NAK
