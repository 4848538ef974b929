"""Names and versions as an operator reads them: MAVLink enum names, firmware ``1.15.2``."""

from __future__ import annotations

from pymavlink import mavutil

_mav = mavutil.mavlink


def _enum_name(enum: str, value: int | None, prefix: str) -> str | None:
    if value is None:
        return None
    entry = _mav.enums[enum].get(value)
    if entry is None:
        return f"{enum} {value}"
    return entry.name.removeprefix(prefix)


def autopilot_name(value: int | None) -> str | None:
    """``PX4`` for MAV_AUTOPILOT_PX4, ``ARDUPILOTMEGA`` for ArduPilot."""
    return _enum_name("MAV_AUTOPILOT", value, "MAV_AUTOPILOT_")


def type_name(value: int | None) -> str | None:
    return _enum_name("MAV_TYPE", value, "MAV_TYPE_")


def decode_version(v: int) -> tuple[int, int, int, int]:
    """``flight_sw_version`` -> (major, minor, patch, FIRMWARE_VERSION_TYPE)."""
    if not 0 <= v <= 0xFFFFFFFF:
        raise ValueError(f"flight_sw_version must be a uint32, got {v!r}")
    return (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF


def encode_version(major: int, minor: int, patch: int, kind: int | None = None) -> int:
    """The inverse of ``decode_version`` (``kind`` defaults to an official release)."""
    k = _mav.FIRMWARE_VERSION_TYPE_OFFICIAL if kind is None else kind
    for name, part in (("major", major), ("minor", minor), ("patch", patch), ("kind", k)):
        if not 0 <= part <= 0xFF:
            raise ValueError(f"{name} must be 0..255, got {part!r}")
    return (major << 24) | (minor << 16) | (patch << 8) | k


_KIND_SUFFIX = {
    _mav.FIRMWARE_VERSION_TYPE_DEV: "-dev",
    _mav.FIRMWARE_VERSION_TYPE_ALPHA: "-alpha",
    _mav.FIRMWARE_VERSION_TYPE_BETA: "-beta",
    _mav.FIRMWARE_VERSION_TYPE_RC: "-rc",
    _mav.FIRMWARE_VERSION_TYPE_OFFICIAL: "",
}


def firmware_string(v: int | None) -> str | None:
    """``1.15.2`` (with ``-beta``, ``-dev``... for non-release builds); None if unknown."""
    if v is None:
        return None
    major, minor, patch, kind = decode_version(v)
    return f"{major}.{minor}.{patch}{_KIND_SUFFIX.get(kind, '')}"
