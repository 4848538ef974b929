"""Answers to what other ground stations ask for at connect: the mission list and MAVLink FTP.

The simulated vehicle holds no mission, fence or rally points and no files. So
MISSION_REQUEST_LIST gets MISSION_COUNT 0 for the mission type asked (a client's ``wp list``
ends at once instead of timing out), and every FILE_TRANSFER_PROTOCOL request gets a NAK
(mavlink.io/en/services/ftp.html), after which QGroundControl and MAVProxy fall back to the
PARAM_* protocol. Pure builders: ``sitl.vehicle_wire`` sends what they return.
"""

from __future__ import annotations

from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

_M = mavutil.mavlink
FTP_PAYLOAD_LEN = 251
# Opcodes that name a path: a file system without that file answers FileNotFound.
_PATH_OPCODES = frozenset(
    {
        _M.MAV_FTP_OPCODE_LISTDIRECTORY,
        _M.MAV_FTP_OPCODE_OPENFILERO,
        _M.MAV_FTP_OPCODE_OPENFILEWO,
        _M.MAV_FTP_OPCODE_REMOVEFILE,
        _M.MAV_FTP_OPCODE_REMOVEDIRECTORY,
        _M.MAV_FTP_OPCODE_TRUNCATEFILE,
        _M.MAV_FTP_OPCODE_RENAME,
        _M.MAV_FTP_OPCODE_CALCFILECRC,
    }
)
# Opcodes that need an open session: there is none.
_SESSION_OPCODES = frozenset(
    {
        _M.MAV_FTP_OPCODE_READFILE,
        _M.MAV_FTP_OPCODE_BURSTREADFILE,
        _M.MAV_FTP_OPCODE_WRITEFILE,
        _M.MAV_FTP_OPCODE_TERMINATESESSION,
    }
)


def mission_count(msg: Any) -> Message:
    """MISSION_COUNT 0 for a MISSION_REQUEST_LIST, to its sender, of the type it asked for."""
    return _M.MAVLink_mission_count_message(
        msg.get_srcSystem(), msg.get_srcComponent(), 0, getattr(msg, "mission_type", 0)
    )


def ftp_error(opcode: int) -> int:
    """The MAV_FTP_ERR a vehicle without files answers ``opcode`` with."""
    if opcode in _PATH_OPCODES:
        return int(_M.MAV_FTP_ERR_FILENOTFOUND)
    if opcode in _SESSION_OPCODES:
        return int(_M.MAV_FTP_ERR_INVALIDSESSION)
    if opcode == _M.MAV_FTP_OPCODE_CREATEFILE or opcode == _M.MAV_FTP_OPCODE_CREATEDIRECTORY:
        return int(_M.MAV_FTP_ERR_FAIL)
    return int(_M.MAV_FTP_ERR_UNKNOWNCOMMAND)


def ftp_nak(msg: Any, sysid: int) -> Message | None:
    """The NAK for one FTP request addressed to ``sysid`` (None: not a request to answer).

    Payload header (mavlink.io FTP): seq_number u16, session u8, opcode u8, size u8,
    req_opcode u8, burst_complete u8, padding u8, offset u32, then data. A NAK carries the
    request's sequence number + 1, its session and opcode as req_opcode, size 1 and the
    error code in data[0].
    """
    if msg.target_system not in (0, sysid) or msg.target_component not in (0, 1):
        return None
    req = bytes(msg.payload)
    if len(req) < 12:
        return None
    opcode = req[3]
    if opcode in (_M.MAV_FTP_OPCODE_ACK, _M.MAV_FTP_OPCODE_NAK):
        return None  # a response, not a request
    seq = (int.from_bytes(req[0:2], "little") + 1) & 0xFFFF
    out = bytearray(FTP_PAYLOAD_LEN)
    out[0:2] = seq.to_bytes(2, "little")
    out[2] = req[2]  # session
    out[3] = _M.MAV_FTP_OPCODE_NAK
    out[4] = 1  # size: the error code alone
    out[5] = opcode  # req_opcode
    out[12] = ftp_error(opcode)
    return _M.MAVLink_file_transfer_protocol_message(
        0, msg.get_srcSystem(), msg.get_srcComponent(), list(out)
    )
