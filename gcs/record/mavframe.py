"""MAVLink 1/2 frame headers: how long a frame is and who sent which message, without decoding.

The tlog writer uses this to refuse SETUP_SIGNING and malformed buffers; the tolerant tlog reader
uses it to step from record to record and to stop at a frame cut short by a crash.
"""

from __future__ import annotations

import mmap
from dataclasses import dataclass

from pymavlink import mavutil

_ML = mavutil.mavlink
MARKER_V1: int = _ML.PROTOCOL_MARKER_V1
MARKER_V2: int = _ML.PROTOCOL_MARKER_V2
_CRC_LEN = 2

Bytes = bytes | bytearray | memoryview | mmap.mmap


def severity_name(severity: int) -> str:
    """``MAV_SEVERITY_WARNING`` -> ``WARNING`` (the number itself if unknown)."""
    return _SEVERITY.get(int(severity), str(severity))


_SEVERITY = {
    getattr(_ML, n): n.removeprefix("MAV_SEVERITY_")
    for n in dir(_ML)
    if n.startswith("MAV_SEVERITY_")
}


@dataclass(frozen=True)
class FrameHeader:
    """What the first bytes of a MAVLink frame say about it."""

    version: int
    length: int  # whole frame: header + payload + checksum (+ signature)
    seq: int
    sysid: int
    compid: int
    msgid: int


def parse_header(buf: Bytes, offset: int = 0) -> FrameHeader | None:
    """Header of the frame starting at ``buf[offset]``, or None if the bytes there are not one.

    None also when too few bytes remain to read the header; callers compare ``length`` with what
    is left to detect a frame cut short.
    """
    n = len(buf) - offset
    if n < 1:
        return None
    marker = buf[offset]
    if marker == MARKER_V1:
        if n < _ML.HEADER_LEN_V1:
            return None
        plen = buf[offset + 1]
        return FrameHeader(
            version=1,
            length=_ML.HEADER_LEN_V1 + plen + _CRC_LEN,
            seq=buf[offset + 2],
            sysid=buf[offset + 3],
            compid=buf[offset + 4],
            msgid=buf[offset + 5],
        )
    if marker == MARKER_V2:
        if n < _ML.HEADER_LEN_V2:
            return None
        plen = buf[offset + 1]
        signed = bool(buf[offset + 2] & _ML.MAVLINK_IFLAG_SIGNED)
        length = _ML.HEADER_LEN_V2 + plen + _CRC_LEN
        if signed:
            length += _ML.MAVLINK_SIGNATURE_BLOCK_LEN
        return FrameHeader(
            version=2,
            length=length,
            seq=buf[offset + 4],
            sysid=buf[offset + 5],
            compid=buf[offset + 6],
            msgid=buf[offset + 7] | (buf[offset + 8] << 8) | (buf[offset + 9] << 16),
        )
    return None


def single_frame_msgid(buf: Bytes) -> int | None:
    """The message id when ``buf`` is exactly one whole MAVLink 1 or 2 frame, else None.

    The common case of a link's tap (one packet) without building a ``FrameHeader``.
    """
    n = len(buf)
    if n >= _ML.HEADER_LEN_V2 + _CRC_LEN and buf[0] == MARKER_V2:
        size = _ML.HEADER_LEN_V2 + buf[1] + _CRC_LEN
        if buf[2] & _ML.MAVLINK_IFLAG_SIGNED:
            size += _ML.MAVLINK_SIGNATURE_BLOCK_LEN
        return buf[7] | (buf[8] << 8) | (buf[9] << 16) if size == n else None
    if n >= _ML.HEADER_LEN_V1 + _CRC_LEN and buf[0] == MARKER_V1:
        return buf[5] if _ML.HEADER_LEN_V1 + buf[1] + _CRC_LEN == n else None
    return None


def split_frames(buf: Bytes) -> list[FrameHeader] | None:
    """Headers of the frames that exactly tile ``buf``, or None if it is not whole frames."""
    out: list[FrameHeader] = []
    off = 0
    while off < len(buf):
        h = parse_header(buf, off)
        if h is None or off + h.length > len(buf):
            return None
        out.append(h)
        off += h.length
    return out if out else None
