"""Pack one unsigned MAVLink 2 frame from a payload, byte for byte as pymavlink packs it.

The setpoint stream is the GCS's hottest send: one SET_POSITION_TARGET_LOCAL_NED per vehicle
per tick. pymavlink's path builds a message object, a header object, three ``bytearray``
copies and two CRC objects for it, about 10 us of CPU each. ``pack_v2`` does the same in one
``struct`` call and the C checksum (``fastcrc``, the library pymavlink uses), with the
trailing-zero truncation of MAVLink 2 payloads pymavlink applies. Signed frames and MAVLink 1
are not made here: the link sends those through pymavlink (``Link.send_packed``).
"""

from __future__ import annotations

import struct

from gcs.link.frame_routing import frame_crc

_MAGIC_V2 = 0xFD
_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")


def pack_v2(seq: int, sysid: int, compid: int, msgid: int, crc_extra: int, payload: bytes) -> bytes:
    """One unsigned MAVLink 2 frame of ``payload`` (trailing zero bytes cut, at least one kept)."""
    n = len(payload)
    while n > 1 and payload[n - 1] == 0:
        n -= 1
    body = (
        _HEADER.pack(_MAGIC_V2, n, 0, 0, seq & 0xFF, sysid, compid, msgid & 0xFFFF, msgid >> 16)
        + payload[:n]
    )
    return body + _CRC.pack(frame_crc(memoryview(body)[1:], crc_extra))
