"""How a parameter value travels in the one float field of PARAM_VALUE and PARAM_SET.

Pure functions over numbers, with no I/O and no vehicle: the parameter protocol
(``gcs.link.params``) and the telemetry handlers (``gcs.link.vehicle_state``) both build on it.

An integer parameter fits in the float in one of two ways, depending on the autopilot: PX4
copies the integer's bytes into the float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE),
ArduPilot converts the number to float (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST). The
vehicle's AUTOPILOT_VERSION capabilities decide when known (``encoding_for``), else its autopilot
strategy's convention.

Known limit of bytewise encoding through Python floats: integers whose bit pattern is a
signalling NaN (0x7F800001..0x7FBFFFFF and the same with the sign bit) may not survive the
float32 -> float64 -> float32 trip; no PX4 parameter uses such values.
"""

from __future__ import annotations

import math
import struct
from typing import Literal

from pymavlink import mavutil

_mav = mavutil.mavlink

Encoding = Literal["bytewise", "c_cast"]

_INT_FORMATS: dict[int, str] = {
    _mav.MAV_PARAM_TYPE_UINT8: "B",
    _mav.MAV_PARAM_TYPE_INT8: "b",
    _mav.MAV_PARAM_TYPE_UINT16: "H",
    _mav.MAV_PARAM_TYPE_INT16: "h",
    _mav.MAV_PARAM_TYPE_UINT32: "I",
    _mav.MAV_PARAM_TYPE_INT32: "i",
}
_WIDE_INTS = frozenset({_mav.MAV_PARAM_TYPE_UINT64, _mav.MAV_PARAM_TYPE_INT64})
_FLOATS = frozenset({_mav.MAV_PARAM_TYPE_REAL32, _mav.MAV_PARAM_TYPE_REAL64})


def is_int_type(param_type: int) -> bool:
    return param_type in _INT_FORMATS or param_type in _WIDE_INTS


def encoding_for(capabilities: int | None, fallback: Encoding) -> Encoding:
    """The integer encoding of a vehicle with AUTOPILOT_VERSION ``capabilities`` (``None``: not
    heard); ``fallback`` (the autopilot's convention) when the capabilities do not say."""
    if capabilities is not None:
        if capabilities & _mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE:
            return "bytewise"
        if capabilities & _mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST:
            return "c_cast"
    return fallback


def encode_param(value: float, param_type: int, encoding: Encoding) -> float:
    """The float to put in PARAM_SET.param_value for ``value`` of ``param_type``."""
    if param_type in _FLOATS:
        return float(value)
    if not is_int_type(param_type):
        raise ValueError(f"unknown MAV_PARAM_TYPE {param_type}")
    if not float(value).is_integer():
        raise ValueError(f"{value!r} is not an integer (parameter type {param_type})")
    ivalue = int(value)
    fmt = _INT_FORMATS.get(param_type)
    if encoding == "c_cast" or fmt is None:
        return float(ivalue)
    try:
        raw = struct.pack("<" + fmt, ivalue).ljust(4, b"\0")
    except struct.error:
        raise ValueError(f"{ivalue} does not fit parameter type {param_type}") from None
    return float(struct.unpack("<f", raw)[0])


def decode_param(wire: float, param_type: int, encoding: Encoding) -> int | float:
    """The value a PARAM_VALUE.param_value field carries (int for integer types)."""
    if param_type in _FLOATS or not is_int_type(param_type):
        return float(wire)
    fmt = _INT_FORMATS.get(param_type)
    if encoding == "c_cast" or fmt is None:
        return round(wire) if math.isfinite(wire) else 0
    raw = struct.pack("<f", wire)
    size = struct.calcsize(fmt)
    return int(struct.unpack("<" + fmt, raw[:size])[0])


def same_value(a: float, b: float, param_type: int) -> bool:
    """Whether a vehicle holding ``b`` holds the ``a`` we wrote (at the wire's precision)."""
    if is_int_type(param_type):
        return int(a) == int(b)
    # the value travelled as a float32: compare at that precision
    fa = struct.unpack("<f", struct.pack("<f", a))[0]
    fb = struct.unpack("<f", struct.pack("<f", b))[0]
    return bool(fa == fb or (math.isnan(fa) and math.isnan(fb)))
