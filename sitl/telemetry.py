"""Telemetry: which messages stream at which rate, and how each is built from a vehicle's state.

``StreamSchedule`` keeps one period and next-due time per message id (sim time);
``SET_MESSAGE_INTERVAL`` edits it. ``BUILDERS`` maps a message id to a function that builds that
message from a vehicle's state (a ``TelemetrySource``: what ``sitl.vehicle_core.VehicleCore``
offers, named here so that this module imports no vehicle); REQUEST_MESSAGE uses the same table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl.battery import BatteryCharge
from sitl.bodies import Body
from sitl.config import TelemetryRates, VehicleSim
from sitl.personality import Mode, Personality

_M = mavutil.mavlink


class TelemetrySource(Protocol):
    """What the message builders read of a vehicle (``sitl.vehicle_core.VehicleCore`` has it)."""

    sysid: int
    personality: Personality
    sim: VehicleSim
    body: Body
    battery: BatteryCharge
    rng: np.random.Generator
    armed: bool
    mode: Mode
    home: np.ndarray | None
    gps_fixed: bool
    link_errors: int
    boot_time: float
    origin_set_at: float

    @property
    def gps(self) -> bool: ...

    def time_boot_ms(self) -> int: ...

    def time_usec(self) -> int: ...

    def position_valid(self) -> bool: ...

    def prearm_failure(self) -> str | None: ...

    def estimate(self) -> tuple[np.ndarray, np.ndarray]: ...

    def to_local(self, world: np.ndarray) -> np.ndarray: ...

    def to_geodetic(self, ned: np.ndarray) -> tuple[float, float, float]: ...

    def origin_geodetic(self) -> tuple[float, float, float]: ...

    def home_amsl(self) -> float: ...

    def landed_state(self) -> int: ...

    def system_status(self) -> int: ...

    def extra_base_mode(self) -> int: ...

    def fence_state(self) -> tuple[bool, bool]: ...


_RATE_FIELDS = {
    _M.MAVLINK_MSG_ID_HEARTBEAT: "heartbeat",
    _M.MAVLINK_MSG_ID_SYS_STATUS: "sys_status",
    _M.MAVLINK_MSG_ID_BATTERY_STATUS: "battery_status",
    _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: "local_position_ned",
    _M.MAVLINK_MSG_ID_ATTITUDE: "attitude",
    _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: "attitude_quaternion",
    _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: "global_position_int",
    _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: "extended_sys_state",
    _M.MAVLINK_MSG_ID_HOME_POSITION: "home_position",
    _M.MAVLINK_MSG_ID_GPS_RAW_INT: "gps_raw_int",
}


class StreamSchedule:
    """Per-message periods (sim seconds) and next-due times."""

    def __init__(self, rates: TelemetryRates, now: float) -> None:
        self._defaults: dict[int, float] = {}
        for msg_id, field in _RATE_FIELDS.items():
            hz = float(getattr(rates, field))
            self._defaults[msg_id] = 1.0 / hz if hz > 0 else 0.0
        self.periods = dict(self._defaults)
        self.next_due = {k: now for k in self.periods}

    def set_interval(self, msg_id: int, interval_us: float, now: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, else microseconds."""
        if msg_id not in BUILDERS or msg_id in ONE_SHOT:
            return False
        if interval_us < 0:
            period = 0.0
        elif interval_us == 0:
            period = self._defaults.get(msg_id, 0.0)
        else:
            period = interval_us * 1e-6
        self.periods[msg_id] = period
        self.next_due[msg_id] = now
        return True

    def interval_us(self, msg_id: int) -> float:
        p = self.periods.get(msg_id, 0.0)
        return p * 1e6 if p > 0 else -1.0

    def due(self, now: float) -> list[int]:
        """Message ids due at ``now``; advances their next-due time (no burst after a stall)."""
        out = []
        for msg_id, period in self.periods.items():
            if period <= 0:
                continue
            nd = self.next_due[msg_id]
            if now >= nd:
                out.append(msg_id)
                nd += period
                self.next_due[msg_id] = nd if nd > now else now + period
        return out

    def next_time(self) -> float:
        times = [self.next_due[k] for k, p in self.periods.items() if p > 0]
        return min(times) if times else math.inf


def heartbeat(v: TelemetrySource) -> Message:
    base = _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | v.extra_base_mode()
    if v.armed:
        base |= _M.MAV_MODE_FLAG_SAFETY_ARMED
    return _M.MAVLink_heartbeat_message(
        _M.MAV_TYPE_QUADROTOR,
        v.personality.autopilot,
        base,
        v.mode.custom_mode,
        v.system_status(),
        3,
    )


_GPS = _M.MAV_SYS_STATUS_SENSOR_GPS
_VISION = _M.MAV_SYS_STATUS_SENSOR_VISION_POSITION
_FENCE = _M.MAV_SYS_STATUS_GEOFENCE


def sys_status(v: TelemetrySource) -> Message:
    """The recorded sensor masks of the firmware (``Personality.sensor_masks``), with the bits
    this vehicle's state changes: position source and its health, pre-arm checks, battery and
    the geofence (enabled when configured, unhealthy while breached, as ArduCopter reports)."""
    present, enabled, health = v.personality.sensor_masks
    if v.sim.indoor:  # external vision instead of GPS
        present, enabled, health = ((m & ~_GPS) | _VISION for m in (present, enabled, health))
    if not v.position_valid():
        health &= ~(_VISION | _GPS)
    if v.prearm_failure() is not None:
        health &= ~_M.MAV_SYS_STATUS_PREARM_CHECK
    if v.battery.low:
        health &= ~_M.MAV_SYS_STATUS_SENSOR_BATTERY
    fence_on, breached = v.fence_state()
    if present & _FENCE:
        enabled = enabled | _FENCE if fence_on else enabled & ~_FENCE
        health = health & ~_FENCE if breached else health | _FENCE
    b = v.battery
    return _M.MAVLink_sys_status_message(
        present,
        enabled,
        health,
        250,
        round(b.voltage * 1000),
        round(b.current * 100),
        round(b.fraction * 100),
        0,
        v.link_errors,
        0,
        0,
        0,
        0,
    )


def battery_status(v: TelemetrySource) -> Message:
    b = v.battery
    cell_mv = min(65534, round(b.voltage / b.cells * 1000))
    cells = [cell_mv] * min(b.cells, 10) + [65535] * (10 - min(b.cells, 10))
    return _M.MAVLink_battery_status_message(
        0,
        _M.MAV_BATTERY_FUNCTION_ALL,
        _M.MAV_BATTERY_TYPE_LIPO,
        2500,
        cells,
        round(b.current * 100),
        round(b.consumed_mah),
        -1,
        round(b.fraction * 100),
        0,
        _M.MAV_BATTERY_CHARGE_STATE_EMERGENCY if b.failed else _M.MAV_BATTERY_CHARGE_STATE_OK,
        [0, 0, 0, 0],
        0,
        0,
    )


def local_position_ned(v: TelemetrySource) -> Message | None:
    if not v.position_valid():
        return None
    p, vel = v.estimate()
    p = v.to_local(p)
    return _M.MAVLink_local_position_ned_message(
        v.time_boot_ms(), p[0], p[1], p[2], vel[0], vel[1], vel[2]
    )


def attitude(v: TelemetrySource) -> Message:
    roll, pitch, _ = v.body.attitude()
    return _M.MAVLink_attitude_message(
        v.time_boot_ms(), roll, pitch, v.body.yaw, 0.0, 0.0, v.body.yaw_rate
    )


def attitude_quaternion(v: TelemetrySource) -> Message:
    _, _, q = v.body.attitude()
    return _M.MAVLink_attitude_quaternion_message(
        v.time_boot_ms(),
        float(q[0]),
        float(q[1]),
        float(q[2]),
        float(q[3]),
        0.0,
        0.0,
        v.body.yaw_rate,
        [0.0, 0.0, 0.0, 0.0],
    )


def global_position_int(v: TelemetrySource) -> Message | None:
    if not v.position_valid():
        return None
    p, vel = v.estimate()
    lat, lon, alt = v.to_geodetic(p)
    hdg = round(math.degrees(v.body.yaw) % 360 * 100) % 36000
    return _M.MAVLink_global_position_int_message(
        v.time_boot_ms(),
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        round((v.home_amsl() - alt) * -1000),
        round(vel[0] * 100),
        round(vel[1] * 100),
        round(vel[2] * 100),
        hdg,
    )


def gps_raw_int(v: TelemetrySource) -> Message | None:
    if v.sim.indoor:
        return None
    p, _ = v.estimate()
    std = v.sim.noise.gps_std_m
    if std > 0:
        p = p + v.rng.normal(0.0, std, 3)
    lat, lon, alt = v.to_geodetic(p)
    return _M.MAVLink_gps_raw_int_message(
        v.time_usec(),
        v.personality.gps_fix_type if v.gps_fixed else _M.GPS_FIX_TYPE_NO_FIX,
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        80,
        120,
        0,
        65535,
        12,
    )


def extended_sys_state(v: TelemetrySource) -> Message:
    return _M.MAVLink_extended_sys_state_message(_M.MAV_VTOL_STATE_UNDEFINED, v.landed_state())


def home_position(v: TelemetrySource) -> Message | None:
    if v.home is None:
        return None
    h = v.home
    lat, lon, alt = v.to_geodetic(h)
    local = v.to_local(h)  # x, y, z: home in the vehicle's own local frame
    nan = math.nan
    q = [math.cos(v.body.yaw / 2), 0.0, 0.0, math.sin(v.body.yaw / 2)]
    return _M.MAVLink_home_position_message(
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        float(local[0]),
        float(local[1]),
        float(local[2]),
        q if v.personality.home_has_attitude else [nan, nan, nan, nan],
        0.0,
        0.0,
        0.0,
        v.time_usec(),
    )


def gps_global_origin(v: TelemetrySource) -> Message | None:
    """The EKF origin (none for a vehicle on external vision only: it has no geodetic frame)."""
    if not v.gps or not v.gps_fixed:
        return None
    lat, lon, alt = v.origin_geodetic()
    return _M.MAVLink_gps_global_origin_message(
        round(lat * 1e7),
        round(lon * 1e7),
        round(alt * 1000),
        int((v.origin_set_at - v.boot_time) * 1e6),
    )


def autopilot_version(v: TelemetrySource) -> Message:
    """The claimed version (``Personality.version``) in the firmware's encoding, the
    capabilities it serves, and the recorded board, OS, vendor and product fields."""
    major, minor, patch = v.personality.version
    sw = (major << 24) | (minor << 16) | (patch << 8) | _M.FIRMWARE_VERSION_TYPE_OFFICIAL
    rec = v.personality.version_fields
    middleware = sw if int(rec["middleware_sw_version"]) else 0  # PX4 repeats it, ArduPilot 0
    uid = 0x5349544C0000 + v.sysid  # one per vehicle ("SITL" + system id)
    return _M.MAVLink_autopilot_version_message(
        v.personality.capabilities,
        sw,
        middleware,
        int(rec["os_sw_version"]),
        int(rec["board_version"]),
        [0] * 8,  # no git hash: this is no build of the firmware
        [0] * 8,
        [0] * 8,
        int(rec["vendor_id"]),
        int(rec["product_id"]),
        uid,
        [0] * 18,
    )


BUILDERS: dict[int, Callable[[TelemetrySource], Message | None]] = {
    _M.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    _M.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    _M.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: local_position_ned,
    _M.MAVLINK_MSG_ID_ATTITUDE: attitude,
    _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: attitude_quaternion,
    _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    _M.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    _M.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    _M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
    _M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: gps_global_origin,
}
# Sent on request (or, for the origin, when it changes) only, never streamed.
ONE_SHOT = frozenset({_M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, _M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN})
