"""Route a datagram's MAVLink 2 frames by message id before anything is decoded.

A real PX4 streams about 36 message types on its API link (ATTITUDE near 100 Hz, HIGHRES_IMU,
ODOMETRY, ALTITUDE, ...); the GCS reads a dozen. Decoding every frame into a pymavlink message
object costs several microseconds each, so a link first walks the frame headers (their length
bytes), checks each frame's CRC (in C, through ``fastcrc``, the library pymavlink uses), and
decodes only the frames whose message id someone reads. A frame nobody reads still counts for
the vehicle's link statistics and still reaches the taps (the tlog) as the bytes it came as.

Only datagrams made entirely of whole, unsigned MAVLink 2 frames take this path: anything else
(MAVLink 1, a signed frame, junk, a cut-off frame, an id this dialect does not know) goes
through pymavlink's full parser exactly as before, so its robustness and its counters stay.
"""

from __future__ import annotations

from collections.abc import Callable

from pymavlink import mavutil

_mav = mavutil.mavlink
_MAGIC_V2 = 0xFD
_HEADER = 10  # MAVLink 2: magic, len, incompat, compat, seq, sysid, compid, msgid (3 bytes)
_OVERHEAD = _HEADER + 2  # + checksum
MAX_FRAMES = 64
"""Frames walked per datagram at most (a 64 kB datagram of minimal frames would be ~5000)."""

_mcrf4xx: Callable[[bytes, int], int] | None
try:
    from fastcrc import crc16 as _crc16

    _mcrf4xx = _crc16.mcrf4xx
except ImportError:  # pragma: no cover - pymavlink depends on fastcrc; a slow CRC still works
    _mcrf4xx = None

_CRC_EXTRA: dict[int, int] = {mid: cls.crc_extra for mid, cls in _mav.mavlink_map.items()}
ID_BY_NAME: dict[str, int] = {cls.msgname: mid for mid, cls in _mav.mavlink_map.items()}
"""Message id of each message type name of the dialect."""


_BYTE = [bytes((b,)) for b in range(256)]


def frame_crc(data: bytes | memoryview, extra: int) -> int:
    """The MAVLink checksum of ``data`` (a frame after its magic byte, up to its checksum)."""
    if _mcrf4xx is not None:
        return int(_mcrf4xx(_BYTE[extra], _mcrf4xx(data, 0xFFFF)))  # type: ignore[arg-type]
    crc = _mav.x25crc(bytes(data))
    crc.accumulate(bytes((extra,)))
    return int(crc.crc)


Frame = tuple[int, int, int]
"""``(offset, length, msgid)`` of one frame in its datagram."""


def whole_v2_frames(data: bytes) -> list[Frame] | None:
    """The frames that exactly tile ``data`` when all are unsigned MAVLink 2 frames of known
    ids, else None (the caller then hands ``data`` to the full parser)."""
    out: list[Frame] = []
    i, n = 0, len(data)
    while i < n:
        if len(out) >= MAX_FRAMES or i + _OVERHEAD > n or data[i] != _MAGIC_V2:
            return None
        if data[i + 2]:  # incompat flags: signed (or a future feature): the full parser decides
            return None
        size = data[i + 1] + _OVERHEAD
        msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
        if i + size > n or msgid not in _CRC_EXTRA:
            return None
        out.append((i, size, msgid))
        i += size
    return out or None


def crc_ok(data: bytes, frame: Frame) -> bool:
    """Whether the frame's checksum is right (over header and payload, plus the id's extra)."""
    off, size, msgid = frame
    end = off + size - 2
    want = data[end] | (data[end + 1] << 8)
    # (a copy of a short slice costs less than a memoryview's)
    return frame_crc(data[off + 1 : end], _CRC_EXTRA[msgid]) == want
