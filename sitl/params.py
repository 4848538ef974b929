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


PX4_PARAMS: tuple[ParamSpec, ...] = (
    # Offboard loss: after COM_OF_LOSS_T s without setpoints, COM_OBL_RC_ACT
    # (0 Position, 1 Altitude, 2 Manual, 3 Return, 4 Land, 5 Hold, 6 Terminate, 7 Disarm).
    ParamSpec("COM_OF_LOSS_T", 1.0, REAL32),
    ParamSpec("COM_OBL_RC_ACT", 0, INT32),
    ParamSpec("COM_RC_IN_MODE", 0, INT32),
    ParamSpec("COM_RCL_EXCEPT", 0, INT32),
    ParamSpec("COM_RC_LOSS_T", 0.5, REAL32),
    # bit 0: sticks take over in auto modes, bit 1: in Offboard (1 as PX4 1.16 SITL reports)
    ParamSpec("COM_RC_OVERRIDE", 1, INT32),
    ParamSpec("RC_MAP_KILL_SW", 0, INT32),
    ParamSpec("COM_DL_LOSS_T", 10.0, REAL32),
    ParamSpec("COM_DISARM_LAND", 2.0, REAL32),
    ParamSpec("COM_DISARM_PRFLT", 10.0, REAL32),
    ParamSpec("COM_ARM_WO_GPS", 1, INT32),
    # 3 as PX4 1.16 SITL reports it (the firmware's own default is 0, Warning).
    ParamSpec("COM_LOW_BAT_ACT", 3, INT32),
    ParamSpec("COM_POS_FS_DELAY", 1.0, REAL32),
    ParamSpec("NAV_DLL_ACT", 0, INT32),
    ParamSpec("NAV_RCL_ACT", 2, INT32),
    ParamSpec("EKF2_EV_CTRL", 0, INT32),
    ParamSpec("EKF2_HGT_REF", 1, INT32),
    ParamSpec("EKF2_GPS_CTRL", 7, INT32),
    ParamSpec("EKF2_EV_DELAY", 0.0, REAL32),
    ParamSpec("MAV_SYS_ID", 1, INT32),
    ParamSpec("MAV_COMP_ID", 1, INT32),
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, REAL32),
    ParamSpec("GF_ACTION", 2, INT32),
    ParamSpec("GF_MAX_HOR_DIST", 0.0, REAL32),
    ParamSpec("GF_MAX_VER_DIST", 0.0, REAL32),
    ParamSpec("RTL_RETURN_ALT", 60.0, REAL32),
    ParamSpec("RTL_DESCEND_ALT", 30.0, REAL32),
    ParamSpec("MPC_XY_VEL_MAX", 12.0, REAL32),
    ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, REAL32),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, REAL32),
    ParamSpec("MPC_TKO_SPEED", 1.5, REAL32),
    ParamSpec("MPC_LAND_SPEED", 0.7, REAL32),
    ParamSpec("BAT_LOW_THR", 0.15, REAL32),
    ParamSpec("BAT_CRIT_THR", 0.07, REAL32),
    ParamSpec("BAT_EMERGEN_THR", 0.05, REAL32),
    ParamSpec("BAT1_N_CELLS", 4, INT32),
    ParamSpec("BAT1_CAPACITY", -1.0, REAL32),
    ParamSpec("SYS_AUTOSTART", 4001, INT32),
)

ARDUPILOT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SYSID_THISMAV", 1, INT8),
    ParamSpec("SYSID_MYGCS", 255, INT16),
    # GUIDED velocity/acceleration targets are dropped after GUID_TIMEOUT s.
    ParamSpec("GUID_TIMEOUT", 3.0, REAL32),
    ParamSpec("VISO_TYPE", 0, INT8),
    ParamSpec("EK3_SRC1_POSXY", 3, INT8),
    ParamSpec("EK3_SRC1_VELXY", 3, INT8),
    ParamSpec("EK3_SRC1_POSZ", 1, INT8),
    ParamSpec("EK3_SRC1_VELZ", 3, INT8),
    ParamSpec("EK3_SRC1_YAW", 1, INT8),
    ParamSpec("FS_GCS_ENABLE", 0, INT8),
    ParamSpec("FS_GCS_TIMEOUT", 5.0, REAL32),
    # RC failsafe: 0 off, 1 RTL, 3 Land, 4 SmartRTL or RTL, 5 SmartRTL or Land, 7 Brake or Land
    ParamSpec("FS_THR_ENABLE", 1, INT8),
    # bit 2 (4): continue in Guided on an RC failsafe (16, bit 4, as Copter 4.7 SITL reports)
    ParamSpec("FS_OPTIONS", 16, INT32),
    ParamSpec("FS_EKF_ACTION", 1, INT8),
    ParamSpec("ARMING_CHECK", 1, INT32),
    ParamSpec("DISARM_DELAY", 10, INT8),
    ParamSpec("FENCE_ENABLE", 0, INT8),
    ParamSpec("FENCE_TYPE", 7, INT8),
    ParamSpec("FENCE_ACTION", 1, INT8),
    ParamSpec("FENCE_ALT_MAX", 100.0, REAL32),
    ParamSpec("FENCE_RADIUS", 300.0, REAL32),
    ParamSpec("BATT_MONITOR", 4, INT8),
    ParamSpec("BATT_CAPACITY", 3300, INT32),
    ParamSpec("BATT_LOW_VOLT", 10.5, REAL32),
    ParamSpec("BATT_CRT_VOLT", 0.0, REAL32),
    ParamSpec("BATT_LOW_MAH", 0.0, REAL32),
    ParamSpec("BATT_CRT_MAH", 0.0, REAL32),
    ParamSpec("BATT_FS_LOW_ACT", 0, INT8),
    ParamSpec("BATT_FS_CRT_ACT", 0, INT8),
    ParamSpec("RTL_ALT", 1500, INT16),
    ParamSpec("LAND_SPEED", 50, INT16),
    ParamSpec("WPNAV_SPEED", 1000.0, REAL32),
    ParamSpec("WPNAV_SPEED_UP", 250.0, REAL32),
    ParamSpec("WPNAV_SPEED_DN", 150.0, REAL32),
    ParamSpec("PILOT_TKOFF_ALT", 0.0, REAL32),
    ParamSpec("FRAME_CLASS", 1, INT8),
)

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


class ParamStore:
    """Values of one vehicle's parameters, indexed as the firmware would serve them."""

    def __init__(self, table: tuple[ParamSpec, ...], bytewise: bool) -> None:
        self._specs = {s.name: s for s in sorted(table, key=lambda s: s.name)}
        self._names = list(self._specs)
        self._values = {s.name: float(s.default) for s in table}
        self.bytewise = bytewise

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
        return self._names.index(name)

    def name_at(self, index: int) -> str | None:
        return self._names[index] if 0 <= index < len(self._names) else None

    def set(self, name: str, value: float) -> float:
        """Set ``name`` (already decoded); integers are rounded and range-checked."""
        if name not in self._specs:
            raise KeyError(f"no parameter {name!r}")
        if not math.isfinite(value):
            raise ValueError(f"{name}: value must be finite, got {value!r}")
        spec = self._specs[name]
        if spec.type in _INT_RANGES:
            lo, hi = _INT_RANGES[spec.type]
            value = float(min(hi, max(lo, round(value))))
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
