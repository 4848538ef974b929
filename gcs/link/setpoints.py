"""Velocity setpoints: the one builder of the SET_POSITION_TARGET_LOCAL_NED the swarm streams.

Velocity-only (type_mask 3527: position, acceleration and yaw ignored; yaw rate only when
given) in MAV_FRAME_LOCAL_NED, the frame both PX4 OFFBOARD and ArduPilot GUIDED take velocity
setpoints in. ``VelocitySetpoint`` is the checked value (finite, units in its field names, as
MAVSDK's ``VelocityNedYaw``); ``velocity_setpoint`` encodes one for a vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from pymavlink import mavutil

if TYPE_CHECKING:
    from gcs.link.connection import Link
    from gcs.link.vehicle_state import VehicleState

_mav = mavutil.mavlink

VELOCITY_TYPE_MASK = (
    _mav.POSITION_TARGET_TYPEMASK_X_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_Y_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_Z_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    | _mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)
"""Velocity only: 3527."""
VELOCITY_YAW_RATE_TYPE_MASK = VELOCITY_TYPE_MASK & ~_mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
"""Velocity and yaw rate."""
FRAME = _mav.MAV_FRAME_LOCAL_NED
MSG_ID = _mav.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED
_PAYLOAD = _mav.MAVLink_set_position_target_local_ned_message.unpacker
"""pymavlink's own struct of the message's wire order (the fields sorted by size)."""


@dataclass(frozen=True)
class VelocitySetpoint:
    """A velocity in the autopilot's local NED frame, and optionally a yaw rate."""

    north_m_s: float
    east_m_s: float
    down_m_s: float
    yaw_rate_rad_s: float | None = None

    @classmethod
    def from_ned(
        cls, vehicle: str, velocity_ned: Sequence[float] | np.ndarray, yaw_rate_rad_s: float | None
    ) -> VelocitySetpoint:
        """From a (3,) north/east/down velocity (m/s); ``ValueError`` naming ``vehicle`` for a
        wrong shape or a non-finite value (it would reach the motors)."""
        if np.shape(velocity_ned) != (3,):
            raise ValueError(
                f"vehicle {vehicle!r}: velocity_ned must have shape (3,), "
                f"got {np.shape(velocity_ned)}"
            )
        if isinstance(velocity_ned, np.ndarray):
            vn, ve, vd = (float(v) for v in velocity_ned.tolist())  # one call, not three
        else:
            vn, ve, vd = (float(v) for v in velocity_ned)
        if not (math.isfinite(vn) and math.isfinite(ve) and math.isfinite(vd)):
            raise ValueError(f"vehicle {vehicle!r}: non-finite velocity setpoint {velocity_ned}")
        rate = None if yaw_rate_rad_s is None else float(yaw_rate_rad_s)
        return cls(vn, ve, vd, rate)

    @property
    def type_mask(self) -> int:
        return VELOCITY_TYPE_MASK if self.yaw_rate_rad_s is None else VELOCITY_YAW_RATE_TYPE_MASK

    def payload(self, target_system: int, target_component: int, time_boot_ms: int) -> bytes:
        """The packed SET_POSITION_TARGET_LOCAL_NED payload (the fields ``encode`` sets)."""
        return _PAYLOAD.pack(
            time_boot_ms & 0xFFFFFFFF,
            0.0,
            0.0,
            0.0,
            self.north_m_s,
            self.east_m_s,
            self.down_m_s,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0 if self.yaw_rate_rad_s is None else self.yaw_rate_rad_s,
            self.type_mask,
            target_system,
            target_component,
            FRAME,
        )

    def encode(self, mav: Any, target_system: int, target_component: int, time_boot_ms: int) -> Any:
        """The SET_POSITION_TARGET_LOCAL_NED message, from pymavlink encoder ``mav``."""
        return mav.set_position_target_local_ned_encode(
            time_boot_ms & 0xFFFFFFFF,
            target_system,
            target_component,
            FRAME,
            self.type_mask,
            0.0,
            0.0,
            0.0,
            self.north_m_s,
            self.east_m_s,
            self.down_m_s,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0 if self.yaw_rate_rad_s is None else self.yaw_rate_rad_s,
        )


def send_velocity_setpoint(
    link: Link,
    state: VehicleState,
    velocity_ned: Sequence[float] | np.ndarray,
    yaw_rate_rad_s: float | None = None,
    time_boot_ms: int = 0,
) -> None:
    """Send ``state`` the setpoint ``velocity_setpoint`` builds, packed without a message
    object where the link allows it (``Link.send_packed``)."""
    sp = VelocitySetpoint.from_ned(state.name, velocity_ned, yaw_rate_rad_s)
    link.send_packed(
        MSG_ID,
        sp.payload(state.sysid, state.compid, time_boot_ms),
        state,
        lambda: sp.encode(link.mav, state.sysid, state.compid, time_boot_ms),
    )


def velocity_setpoint(
    link: Link,
    state: VehicleState,
    velocity_ned: Sequence[float] | np.ndarray,
    yaw_rate_rad_s: float | None = None,
    time_boot_ms: int = 0,
) -> Any:
    """SET_POSITION_TARGET_LOCAL_NED commanding ``velocity_ned`` (m/s) in MAV_FRAME_LOCAL_NED."""
    sp = VelocitySetpoint.from_ned(state.name, velocity_ned, yaw_rate_rad_s)
    return sp.encode(link.mav, state.sysid, state.compid, time_boot_ms)
