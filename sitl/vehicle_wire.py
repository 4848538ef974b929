"""The wire side of a simulated vehicle: what arrives, decoded and dispatched, and the commands.

``handle`` routes each decoded message to its handler: HEARTBEAT (the GCS link), COMMAND_LONG
and COMMAND_INT (to one ``_cmd_*`` handler each, answered with COMMAND_ACK), SET_MODE, the
position targets (decoded here into a ``Setpoint`` for ``sitl.vehicle_guidance``), the
parameter protocol (``sitl.vehicle_params``), TIMESYNC, external vision and the GPS origin.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl import ground_services, telemetry
from sitl.geo import geodetic_to_ned
from sitl.vehicle_failsafes import VehicleFailsafes
from sitl.vehicle_guidance import infinite

_M = mavutil.mavlink

_POS_BITS = (
    _M.POSITION_TARGET_TYPEMASK_X_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_Z_IGNORE,
)
_VEL_BITS = (
    _M.POSITION_TARGET_TYPEMASK_VX_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_VY_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_VZ_IGNORE,
)
_ACC_BITS = (
    _M.POSITION_TARGET_TYPEMASK_AX_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_AY_IGNORE,
    _M.POSITION_TARGET_TYPEMASK_AZ_IGNORE,
)
_LOCAL_FRAMES = frozenset(
    {
        _M.MAV_FRAME_LOCAL_NED,
        _M.MAV_FRAME_LOCAL_OFFSET_NED,
        _M.MAV_FRAME_BODY_NED,
        _M.MAV_FRAME_BODY_OFFSET_NED,
    }
)
_GLOBAL_FRAMES = frozenset(
    {
        _M.MAV_FRAME_GLOBAL,
        _M.MAV_FRAME_GLOBAL_INT,
        _M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        _M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        _M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        _M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
_AMSL_FRAMES = frozenset({_M.MAV_FRAME_GLOBAL, _M.MAV_FRAME_GLOBAL_INT})
_FORCE_ARM_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 that skips checks


def _int(x: float) -> int:
    """A command parameter as an integer; NaN (\"unused\") reads as 0."""
    return round(x) if math.isfinite(x) else 0


class VehicleWire(VehicleFailsafes):
    """Message and command handling of one simulated autopilot."""

    @functools.cached_property
    def _handlers(self) -> dict[str, Callable[[Any, float], None]]:
        """Handler of each message type the vehicle takes (others are ignored)."""
        return {
            "HEARTBEAT": self._on_heartbeat,
            "COMMAND_LONG": self._on_command_long,
            "COMMAND_INT": self._on_command_int,
            "SET_MODE": self._on_set_mode,
            "SET_POSITION_TARGET_LOCAL_NED": self._on_position_target_local,
            "SET_POSITION_TARGET_GLOBAL_INT": self._on_position_target_global,
            "PARAM_REQUEST_LIST": self._on_param_request_list,
            "PARAM_REQUEST_READ": self._on_param_request_read,
            "PARAM_SET": self._on_param_set,
            "TIMESYNC": self._on_timesync,
            "VISION_POSITION_ESTIMATE": self._on_vision,
            "ODOMETRY": self._on_vision,
            "SET_GPS_GLOBAL_ORIGIN": self._on_set_gps_global_origin,
            "MISSION_REQUEST_LIST": self._on_mission_request_list,
            "FILE_TRANSFER_PROTOCOL": self._on_ftp,
        }

    @functools.cached_property
    def _commands(self) -> dict[int, Callable[[list[float], int, float], int | None]]:
        """Handler of each MAV_CMD it carries out; None from one = it sent its own ACK."""
        return {
            _M.MAV_CMD_COMPONENT_ARM_DISARM: self._cmd_arm,
            _M.MAV_CMD_NAV_TAKEOFF: self._cmd_takeoff,
            _M.MAV_CMD_NAV_LAND: self._cmd_land,
            _M.MAV_CMD_NAV_RETURN_TO_LAUNCH: self._cmd_rtl,
            _M.MAV_CMD_DO_SET_MODE: self._cmd_set_mode,
            _M.MAV_CMD_SET_MESSAGE_INTERVAL: self._cmd_message_interval,
            _M.MAV_CMD_GET_MESSAGE_INTERVAL: self._cmd_get_message_interval,
            _M.MAV_CMD_REQUEST_MESSAGE: self._cmd_request_message,
            _M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._cmd_capabilities,
            _M.MAV_CMD_GET_HOME_POSITION: self._cmd_get_home,
            _M.MAV_CMD_DO_SET_HOME: self._cmd_set_home,
            _M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._cmd_reboot,
        }

    _src: tuple[int, int] = (0, 0)

    def handle(self, msg: Message, now: float) -> None:
        """Process one decoded message addressed to this vehicle."""
        if self.booting:
            return
        handler = self._handlers.get(msg.get_type())
        if handler is not None:
            handler(msg, now)

    def _on_heartbeat(self, msg: Any, now: float) -> None:
        if msg.type == _M.MAV_TYPE_GCS:
            if not self._gcs_seen and self.personality.origin_on_connect:
                self.send(telemetry.gps_global_origin(self))
                self.send(telemetry.home_position(self))
            self._gcs_seen = True
            self.gcs_heartbeat = now
            if self._gcs_lost:
                self._gcs_lost = False
                self.event("link", "Data link regained")

    def _on_command_long(self, msg: Any, now: float) -> None:
        params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6]
        params.append(msg.param7)
        self._run_command(msg, msg.command, params, _M.MAV_FRAME_GLOBAL, now)

    def _on_command_int(self, msg: Any, now: float) -> None:
        if msg.frame in _GLOBAL_FRAMES:
            x, y = msg.x / 1e7, msg.y / 1e7
        else:
            x, y = float(msg.x), float(msg.y)
        params = [msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z]
        self._run_command(msg, msg.command, params, msg.frame, now)

    def _run_command(
        self, msg: Any, command: int, params: list[float], frame: int, now: float
    ) -> None:
        if msg.target_component not in (0, 1):
            return
        allowed = self.personality.broadcast_commands
        if msg.target_system == 0 and allowed is not None and command not in allowed:
            return  # a broadcast order PX4 does not take (no ACK either)
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self._src = src
        handler = self._commands.get(command)
        if handler is None:
            self.ack(command, _M.MAV_RESULT_UNSUPPORTED, src)
            return
        result = handler(params, frame, now)
        if result is not None:
            self.ack(command, result, src)
            # A reboot goes silent only after its ACK is out.
            if command == _M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and result == 0:
                self.reboot(now)

    def _on_set_mode(self, msg: Any, now: float) -> None:
        mode = self.personality.decode_custom_mode(msg.custom_mode)
        if mode is not None:
            self.set_mode(mode, now, "SET_MODE")

    def _cmd_arm(self, p: list[float], frame: int, now: float) -> int:
        force = _int(p[1]) == _FORCE_ARM_MAGIC
        if _int(p[0]) == 1:
            return _M.MAV_RESULT_ACCEPTED if self.arm(now, force) else self._refused()
        if not force and not self.landed():
            self.event("disarm_refused", "Disarming denied: not landed", 4)
            return self._refused()
        self.disarm(now, "command")
        return _M.MAV_RESULT_ACCEPTED

    def _refused(self) -> int:
        return self.personality.refuse_result

    def _cmd_takeoff(self, p: list[float], frame: int, now: float) -> int:
        pd = self._pdict()
        if not self.personality.takeoff_allowed(self.armed, self.mode):
            self.event("takeoff_refused", "Takeoff refused: not armed in guided mode", 4)
            return _M.MAV_RESULT_FAILED
        if not self.position_valid():
            return self._refused()
        alt = self.personality.takeoff_altitude(p[6], self.home_amsl(), pd)
        if alt is None:
            return _M.MAV_RESULT_DENIED
        mode = self.personality.takeoff_mode()
        if mode is not None and not self.set_mode(mode, now, "takeoff"):
            return self._refused()
        self.hold_point = self.body.pos
        home_down = float(self.home[2]) if self.home is not None else 0.0
        self.takeoff_target = home_down - alt
        self.event("takeoff", f"Takeoff to {alt:.1f} m")
        return _M.MAV_RESULT_ACCEPTED

    def _cmd_land(self, p: list[float], frame: int, now: float) -> int:
        ok = self.set_mode(self.personality.land_mode(), now, "command")
        return _M.MAV_RESULT_ACCEPTED if ok else self._refused()

    def _cmd_rtl(self, p: list[float], frame: int, now: float) -> int:
        ok = self.set_mode(self.personality.rtl_mode(), now, "command")
        return _M.MAV_RESULT_ACCEPTED if ok else self._refused()

    def _cmd_set_mode(self, p: list[float], frame: int, now: float) -> int:
        mode = self.personality.decode_mode(_int(p[0]), _int(p[1]), _int(p[2]))
        if mode is None:
            return _M.MAV_RESULT_UNSUPPORTED
        ok = self.set_mode(mode, now, "command")
        return _M.MAV_RESULT_ACCEPTED if ok else self._refused()

    def _cmd_message_interval(self, p: list[float], frame: int, now: float) -> int:
        ok = self.streams.set_interval(_int(p[0]), p[1] if math.isfinite(p[1]) else 0.0, now)
        return _M.MAV_RESULT_ACCEPTED if ok else _M.MAV_RESULT_UNSUPPORTED

    def _cmd_get_message_interval(self, p: list[float], frame: int, now: float) -> int:
        msg_id = _int(p[0])
        self.send(
            _M.MAVLink_message_interval_message(msg_id, int(self.streams.interval_us(msg_id)))
        )
        return _M.MAV_RESULT_ACCEPTED

    def _cmd_request_message(self, p: list[float], frame: int, now: float) -> int | None:
        builder = telemetry.BUILDERS.get(_int(p[0]))
        if builder is None:
            return _M.MAV_RESULT_UNSUPPORTED
        msg = builder(self)
        if msg is None:
            return _M.MAV_RESULT_FAILED
        if self.personality.answer_before_ack:
            self.send(msg)
        self.ack(_M.MAV_CMD_REQUEST_MESSAGE, _M.MAV_RESULT_ACCEPTED, self._src)
        if not self.personality.answer_before_ack:
            self.send(msg)
        return None

    def _cmd_capabilities(self, p: list[float], frame: int, now: float) -> int | None:
        self.ack(_M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, _M.MAV_RESULT_ACCEPTED, self._src)
        self.send(telemetry.autopilot_version(self))
        return None

    def _cmd_get_home(self, p: list[float], frame: int, now: float) -> int | None:
        msg = telemetry.home_position(self)
        if msg is None:
            return _M.MAV_RESULT_FAILED
        self.ack(_M.MAV_CMD_GET_HOME_POSITION, _M.MAV_RESULT_ACCEPTED, self._src)
        self.send(msg)
        return None

    def _cmd_set_home(self, p: list[float], frame: int, now: float) -> int:
        if _int(p[0]) == 1:
            self.home = self.body.pos
        else:
            if not all(math.isfinite(x) for x in p[4:7]):
                return _M.MAV_RESULT_DENIED
            o = self.origin
            alt = p[6]
            if frame in _GLOBAL_FRAMES and frame not in _AMSL_FRAMES:
                alt = self.home_amsl() + alt
            n, e, d = geodetic_to_ned(p[4], p[5], alt, o.lat_deg, o.lon_deg, o.alt_m)
            self.home = np.array([n, e, d])
        self.event("home", "Home position set")
        self.send(telemetry.home_position(self))
        return _M.MAV_RESULT_ACCEPTED

    def _cmd_reboot(self, p: list[float], frame: int, now: float) -> int:
        if _int(p[0]) != 1:
            return _M.MAV_RESULT_UNSUPPORTED
        if self.armed:
            return self._refused()
        return _M.MAV_RESULT_ACCEPTED

    def _on_position_target_local(self, msg: Any, now: float) -> None:
        # Like PX4's and ArduPilot's receivers: for the autopilot component or every component
        if msg.target_component not in (0, 1) or msg.coordinate_frame not in _LOCAL_FRAMES:
            return
        mask = msg.type_mask
        pos = np.array(
            [
                np.nan if mask & b else v
                for b, v in zip(_POS_BITS, (msg.x, msg.y, msg.z), strict=True)
            ]
        )
        vel = np.array(
            [
                np.nan if mask & b else v
                for b, v in zip(_VEL_BITS, (msg.vx, msg.vy, msg.vz), strict=True)
            ]
        )
        acc = np.array(
            [
                np.nan if mask & b else v
                for b, v in zip(_ACC_BITS, (msg.afx, msg.afy, msg.afz), strict=True)
            ]
        )
        frame = msg.coordinate_frame
        if infinite(pos, vel, acc):
            return  # checked before the rotation below turns an infinity into NaN ("unset")
        if frame in (_M.MAV_FRAME_BODY_NED, _M.MAV_FRAME_BODY_OFFSET_NED):
            yaw = self.body.yaw
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            pos, vel, acc = rot @ pos, rot @ vel, rot @ acc
        # LOCAL_NED targets are in the vehicle's own frame; offset frames are relative to it.
        pos = self.from_local(pos) if frame == _M.MAV_FRAME_LOCAL_NED else pos + self.body.pos
        self._accept_setpoint(pos, vel, acc, mask, msg.yaw, msg.yaw_rate, now)

    def _on_position_target_global(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1) or msg.coordinate_frame not in _GLOBAL_FRAMES:
            return
        mask = msg.type_mask
        pos = np.full(3, np.nan)
        if not mask & _POS_BITS[0] and not mask & _POS_BITS[1]:
            alt = msg.alt
            if msg.coordinate_frame not in _AMSL_FRAMES:
                alt = self.home_amsl() + alt
            o = self.origin
            n, e, d = geodetic_to_ned(
                msg.lat_int / 1e7, msg.lon_int / 1e7, alt, o.lat_deg, o.lon_deg, o.alt_m
            )
            pos = np.array([n, e, np.nan if mask & _POS_BITS[2] else d])
        vel = np.array(
            [
                np.nan if mask & b else v
                for b, v in zip(_VEL_BITS, (msg.vx, msg.vy, msg.vz), strict=True)
            ]
        )
        acc = np.array(
            [
                np.nan if mask & b else v
                for b, v in zip(_ACC_BITS, (msg.afx, msg.afy, msg.afz), strict=True)
            ]
        )
        self._accept_setpoint(pos, vel, acc, mask, msg.yaw, msg.yaw_rate, now)

    def _on_timesync(self, msg: Any, now: float) -> None:
        if msg.tc1 == 0:
            tc1 = int((now - self._start_time) * 1e9) + 1
            self.send(_M.MAVLink_timesync_message(tc1, msg.ts1))
        elif msg.ts1 in self._timesync_asked:
            self._timesync_asked.discard(msg.ts1)
            self.timesync_answers += 1

    def _ask_timesync(self, now: float) -> None:
        """Ask the partner for TIMESYNC, as often as the firmware does (PX4: 10 Hz)."""
        period = self.personality.timesync_request_period_s
        if period is None or now - self._timesync_last < period:
            return
        self._timesync_last = now
        ts1 = int((now - self._start_time) * 1e9) + 1
        if len(self._timesync_asked) > 64:
            self._timesync_asked.clear()  # nobody answers: keep the set bounded
        self._timesync_asked.add(ts1)
        self.send(_M.MAVLink_timesync_message(0, ts1))

    def _on_set_gps_global_origin(self, msg: Any, now: float) -> None:
        if msg.target_system not in (0, self.sysid) or not self.gps:
            return
        if not self.personality.accepts_origin_change:
            self.event("origin_refused", "EKF origin not changed: GPS in use", 4)
            return
        self.set_origin(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0, now)

    def _on_mission_request_list(self, msg: Any, now: float) -> None:
        if msg.target_component in (0, 1):
            self.send(ground_services.mission_count(msg))

    def _on_ftp(self, msg: Any, now: float) -> None:
        self.send(ground_services.ftp_nak(msg, self.sysid))

    def _on_vision(self, msg: Any, now: float) -> None:
        if self.personality.ev_in_use(self._pdict()):
            self.ev_time = now
            if self._ev_lost_reported:
                self._ev_lost_reported = False
                self.event("vision", "External vision regained")
