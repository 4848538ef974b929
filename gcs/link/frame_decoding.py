"""Decode one checked, unsigned MAVLink 2 frame into the pymavlink message pymavlink would make.

The GCS reads a few message types at high rate (GLOBAL_POSITION_INT and LOCAL_POSITION_NED at
tens of Hz from every vehicle, ATTITUDE, GPS_RAW_INT...). pymavlink's general ``decode`` spends
about 4.5 us on each: it re-reads the header through ``struct``, copies the buffer several
times, checks the checksum through a CRC object, walks the fields for arrays and strings and
runs the message class's ``__init__``. For a message of scalar fields only (no arrays, no
strings: most of the dialect, every high-rate one) ``decode_plain`` does the same in one
``struct`` call, the C checksum (``fastcrc``, as ``frame_routing.crc_ok``) and a prepared
attribute dictionary: an object of the same class with the same attributes (fields, header,
``_msgbuf``, ``_payload``, ``_crc``...) as ``MAVLink.decode`` gives, which
tests/test_link_frame_decoding.py checks against pymavlink over the whole dialect.

Only frames ``frame_routing.whole_v2_frames`` found whole come here (length consistent, no
incompatibility flags, so never signed); anything else keeps to pymavlink's decoder.
"""

from __future__ import annotations

from typing import Any

from pymavlink import mavutil

from gcs.link.frame_routing import frame_crc

_mav = mavutil.mavlink
_Header = _mav.MAVLink_header
_HEADER = 10


def _is_plain(cls: Any) -> bool:
    """Scalar fields only: no arrays (``lengths`` all 1) and no characters or strings."""
    return all(n == 1 for n in cls.lengths) and not set(cls.unpacker.format) & set("sc")


def _plan(cls: Any) -> tuple[Any, ...]:
    """What decoding ``cls`` needs: its class, checksum extra, unpack, size, field order and
    names, and the attributes its ``__init__`` sets besides the fields."""
    proto = cls(*([0] * len(cls.fieldnames)))
    fixed = {k: v for k, v in vars(proto).items() if k.startswith("_") and k != "_header"}
    identity = list(cls.orders) == list(range(len(cls.orders)))
    return (
        cls,
        cls.crc_extra,
        cls.unpacker.unpack,
        cls.unpacker.size,
        None if identity else tuple(cls.orders),
        tuple(cls.fieldnames),
        fixed,
    )


PLAIN: dict[int, tuple[Any, ...]] = {
    mid: _plan(cls) for mid, cls in _mav.mavlink_map.items() if _is_plain(cls)
}
"""The message ids ``decode_plain`` decodes (those of scalar fields only)."""


def decode_plain(raw: bytes, plan: tuple[Any, ...]) -> Any | None:
    """The message of the whole unsigned MAVLink 2 frame ``raw`` (its id's ``PLAIN`` entry
    ``plan``); None when its checksum is wrong."""
    cls, extra, unpack, size, orders, names, fixed = plan
    crc = raw[-2] | (raw[-1] << 8)
    body = raw[1:-2]
    if frame_crc(body, extra) != crc:
        return None
    n = raw[1]
    payload = raw[_HEADER : _HEADER + n]
    if n < size:  # MAVLink 2 cuts trailing zero bytes: put them back
        payload += bytes(size - n)
    elif n > size:  # a longer payload (a newer dialect's extensions): pymavlink reads its own
        payload = payload[:size]
    values = unpack(payload)
    if orders is not None:
        values = [values[i] for i in orders]
    msg = cls.__new__(cls)
    d = msg.__dict__
    d.update(fixed)
    d.update(zip(names, values))  # noqa: B905 - as many names as the format has values
    buf = bytearray(raw)
    d["_msgbuf"] = buf
    d["_payload"] = buf[6:-2]  # as pymavlink slices it (from byte 6 whatever the version)
    d["_crc"] = crc
    d["_header"] = _Header(
        raw[7] | (raw[8] << 8) | (raw[9] << 16), raw[2], raw[3], n, raw[4], raw[5], raw[6]
    )
    return msg
