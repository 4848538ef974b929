"""Parameter tables (real firmware defaults, as data) and the store served over PARAM_* messages.

PX4 sends integer parameters *byte-wise* (the int32 bits reinterpreted as the float field);
ArduPilot sends them *cast* to float. ``ParamStore`` does the right one for its autopilot, keeps
the real PARAM_VALUE type of each entry and a stable index (the table sorted by name).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from pymavlink import mavutil

from sitl import reference
from sitl.reference.overrides import OVERRIDES

_M = mavutil.mavlink
REAL32 = _M.MAV_PARAM_TYPE_REAL32
INT32 = _M.MAV_PARAM_TYPE_INT32
INT16 = _M.MAV_PARAM_TYPE_INT16
INT8 = _M.MAV_PARAM_TYPE_INT8


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name (at most 16 chars), default value and PARAM_VALUE type."""

    name: str
    default: float
    type: int


def _reference_table(firmware: str) -> tuple[ParamSpec, ...]:
    """The recorded factory parameters of ``firmware`` with the simulator's overrides applied."""
    specs = {n: ParamSpec(n, v, t) for n, v, t in reference.params(firmware)}
    for o in OVERRIDES[firmware]:
        if o.type is None and o.name not in specs:
            raise KeyError(f"{firmware} override {o.name}: not in the recording, give its type")
        ptype = o.type if o.type is not None else specs[o.name].type
        specs[o.name] = ParamSpec(o.name, o.value, ptype)
    return tuple(sorted(specs.values(), key=lambda s: s.name))


# Every parameter real PX4 v1.16 SIH and ArduCopter 4.7 SITL served (904 and 1349), with their
# factory values and types: ``sitl.reference`` (built from ../shared/golden), overridden where
# ``sitl.reference.overrides`` says why.
PX4_PARAMS: tuple[ParamSpec, ...] = _reference_table("px4")
ARDUPILOT_PARAMS: tuple[ParamSpec, ...] = _reference_table("ardupilot")

_INT_RANGES = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-(2**31), 2**31 - 1)}


def encode_bytewise(value: float, ptype: int) -> float:
    """PX4's wire form of an integer parameter: its int32 bits read as a float32.

    Integers whose bits form a signalling NaN do not survive Python's float (it quietens
    them); PX4 parameters never take those values.
    """
    if ptype == REAL32:
        return float(value)
    result: float = struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return result


def decode_bytewise(wire: float, ptype: int) -> float:
    """Inverse of ``encode_bytewise``."""
    if ptype == REAL32:
        return float(wire)
    result: int = struct.unpack("<i", struct.pack("<f", wire))[0]
    return float(result)


def float32(value: float) -> float:
    """``value`` as the float32 a firmware stores (an overflow becomes an infinity)."""
    try:
        result: float = struct.unpack("<f", struct.pack("<f", value))[0]
    except OverflowError:
        result = math.copysign(math.inf, value)
    return result


class ParamStore:
    """Values of one vehicle's parameters, indexed as the firmware would serve them.

    ``stores_nonfinite``: whether a float parameter takes NaN and infinities (PX4 v1.16 stores
    and echoes them, recorded; ArduPilot's handle_param_set drops them). Integers follow the
    firmware's conversion: exact for PX4 (byte-wise), ArduPilot's ``AP_Param::set_float``
    otherwise (add 0.01 away from zero, clamp to the type, truncate).
    """

    def __init__(
        self, table: tuple[ParamSpec, ...], bytewise: bool, stores_nonfinite: bool = False
    ) -> None:
        self._specs = {s.name: s for s in sorted(table, key=lambda s: s.name)}
        self._names = list(self._specs)
        self._index = {n: i for i, n in enumerate(self._names)}
        self._values = {s.name: float(s.default) for s in table}
        self.bytewise = bytewise
        self.stores_nonfinite = stores_nonfinite

    def __contains__(self, name: str) -> bool:
        return name in self._specs

    def __len__(self) -> int:
        return len(self._names)

    def names(self) -> list[str]:
        return list(self._names)

    def get(self, name: str) -> float:
        return self._values[name]

    def spec(self, name: str) -> ParamSpec:
        return self._specs[name]

    def index(self, name: str) -> int:
        return self._index[name]

    def name_at(self, index: int) -> str | None:
        return self._names[index] if 0 <= index < len(self._names) else None

    def set(self, name: str, value: float) -> float:
        """Set ``name`` (already decoded) as the firmware would; ValueError if it refuses."""
        if name not in self._specs:
            raise KeyError(f"no parameter {name!r}")
        spec = self._specs[name]
        if spec.type in _INT_RANGES:
            if not math.isfinite(value):
                raise ValueError(f"{name}: an integer parameter cannot be {value!r}")
            lo, hi = _INT_RANGES[spec.type]
            if self.bytewise:
                value = float(min(hi, max(lo, round(value))))
            else:
                value = float(math.trunc(min(hi, max(lo, value + math.copysign(0.01, value)))))
        elif not math.isfinite(value) and not self.stores_nonfinite:
            raise ValueError(f"{name}: value must be finite, got {value!r}")
        else:
            value = float32(value)
        self._values[name] = float(value)
        return self._values[name]

    def wire_value(self, name: str) -> float:
        spec = self._specs[name]
        v = self._values[name]
        return encode_bytewise(v, spec.type) if self.bytewise else v

    def from_wire(self, name: str, wire: float, wire_type: int) -> float:
        """Decode a PARAM_SET value as this autopilot does (byte-wise for PX4 integers)."""
        spec = self._specs[name]
        if self.bytewise and spec.type != REAL32 and wire_type != REAL32:
            return decode_bytewise(wire, spec.type)
        return float(wire)
