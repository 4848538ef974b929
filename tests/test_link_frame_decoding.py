"""``frame_decoding.decode_plain`` gives the message pymavlink's ``decode`` gives, attribute for
attribute, for every message type of scalar fields in the dialect, any payload, any header, and
refuses every frame whose checksum is wrong (as pymavlink raises on it)."""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link.frame_decoding import PLAIN, decode_plain
from gcs.link.frame_routing import frame_crc

M = mavutil.mavlink
IDS = sorted(PLAIN)


def frame(msgid: int, payload: bytes, seq: int, sysid: int, compid: int, compat: int) -> bytes:
    head = bytes([0xFD, len(payload), 0, compat, seq, sysid, compid]) + msgid.to_bytes(3, "little")
    body = head + payload
    return body + struct.pack("<H", frame_crc(body[1:], M.mavlink_map[msgid].crc_extra))


def view(msg: Any) -> dict[str, Any]:
    """Every attribute, floats by their bits (NaN equals NaN), the header by its fields."""
    out: dict[str, Any] = {}
    for k, v in vars(msg).items():
        if k == "_header":
            v = (v.msgId, v.incompat_flags, v.compat_flags, v.mlen, v.seq, v.srcSystem,
                 v.srcComponent)  # fmt: skip
        elif isinstance(v, float):
            v = ("float", struct.pack("<d", v) if not math.isnan(v) else "nan")
        out[k] = (type(v).__name__, v)
    out["class"] = type(msg)
    return out


def test_the_high_rate_types_are_decoded_here() -> None:
    for name in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "ATTITUDE", "GPS_RAW_INT",
                 "EXTENDED_SYS_STATE", "SYS_STATUS", "HEARTBEAT"):  # fmt: skip
        assert getattr(M, f"MAVLINK_MSG_ID_{name}") in PLAIN
    assert M.MAVLINK_MSG_ID_STATUSTEXT not in PLAIN  # a string: pymavlink's decoder
    assert M.MAVLINK_MSG_ID_BATTERY_STATUS not in PLAIN  # an array


@given(st.sampled_from(IDS), st.data(), st.integers(0, 255), st.integers(0, 255))
@example(M.MAVLINK_MSG_ID_GPS_RAW_INT, None, 7, 0)  # a payload cut before its extensions
def test_a_plain_frame_decodes_as_pymavlink_decodes_it(
    msgid: int, data: st.DataObject | None, seq: int, compat: int
) -> None:
    size = M.mavlink_map[msgid].unpacker.size
    if data is None:
        payload = bytes(range(1, 31))
    else:
        payload = data.draw(st.binary(min_size=0, max_size=size + 8), label="payload")
    raw = frame(msgid, payload, seq, 1 + seq % 255, 1, compat)
    ours = decode_plain(raw, PLAIN[msgid])
    theirs = M.MAVLink(None).decode(bytearray(raw))
    assert ours is not None
    assert view(ours) == view(theirs)
    assert ours.get_type() == theirs.get_type() and ours.get_msgbuf() == bytearray(raw)
    assert ours.to_dict() == pytest.approx(theirs.to_dict(), nan_ok=True)


@given(st.sampled_from(IDS), st.binary(min_size=1, max_size=40), st.data())
def test_a_wrong_checksum_is_refused_as_pymavlink_refuses_it(
    msgid: int, payload: bytes, data: st.DataObject
) -> None:
    raw = bytearray(frame(msgid, payload, 0, 1, 1, 0))
    at = data.draw(st.integers(1, len(raw) - 1).filter(lambda i: i not in (1, 2)), label="at")
    raw[at] ^= data.draw(st.integers(1, 255), label="flip")
    if at in (7, 8, 9):  # another id: the caller would look up that id's entry
        return
    assert decode_plain(bytes(raw), PLAIN[msgid]) is None
    with pytest.raises(M.MAVError):
        M.MAVLink(None).decode(raw)
