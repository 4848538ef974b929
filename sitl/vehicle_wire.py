"""One simulated autopilot: its state machine, message and command handlers, failsafes, telemetry.

Frames: the body lives in the fleet's world frame (NED about ``sim.origin``). Like a real GPS
autopilot, a vehicle reports and takes local positions in *its own* local NED frame, which starts
at its EKF origin: where it booted (``local_frame: boot``, the default), or the world's own frame
for a vehicle fed the room's motion capture (``indoor``, or ``local_frame: room``). Its
GPS_GLOBAL_ORIGIN, HOME_POSITION and GLOBAL_POSITION_INT carry the difference.

A ``SimVehicle`` is pure logic over a ``Body`` (its row of the fleet's physics arrays): feed it
decoded MAVLink messages with ``handle(msg, now)``, advance it with ``update(now)``, and collect
what it would send with ``take_outbox()``. No sockets here, so it is tested by feeding messages
directly. Which firmware it imitates is its ``Personality``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl import telemetry
from sitl.battery import SimBattery
from sitl.bodies import Body
from sitl.config import SimOrigin, TelemetryRates, VehicleSim
from sitl.geo import geodetic_to_ned, ned_to_geodetic
from sitl.params import ParamStore
from sitl.personality import Behaviour, Failsafe, Mode, Personality
from sitl.rc import RcModel

_M = mavutil.mavlink
EventSink = Callable[[str, str, str, int], None]  # (vehicle, kind, text, severity)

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
_LANDED_ALT = 0.05
_LANDED_SPEED = 0.25
_TAKEOFF_TOLERANCE = 0.1
_OFFBOARD_MIN_PERIOD = 0.5  # s: a 2 Hz setpoint stream


def _infinite(*arrays: np.ndarray) -> bool:
    return any(bool(np.any(np.isinf(a))) for a in arrays)


def _int(x: float) -> int:
    """A command parameter as an integer; NaN (\"unused\") reads as 0."""
    return round(x) if math.isfinite(x) else 0


@dataclass
class Setpoint:
    """The last setpoint from the link, NED; NaN = axis not commanded."""

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    yaw: float
    yaw_rate: float
    time: float

    @property
    def has_motion(self) -> bool:
        """Velocity or acceleration target (the kind GUID_TIMEOUT expires)."""
        return bool(np.any(~np.isnan(self.vel)) or np.any(~np.isnan(self.acc)))


@dataclass(frozen=True)
class SimVehicleState:
    """A consistent snapshot of one vehicle, for tests and the GCS's dry runs."""

    name: str
    sysid: int
    autopilot: str
    mode: str
    armed: bool
    landed_state: int
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    yaw: float
    battery_fraction: float
    position_valid: bool
    booting: bool
    time: float


class SimVehicle:
    """A simulated PX4 or ArduPilot autopilot."""

    def __init__(
        self,
        name: str,
        sysid: int,
        personality: Personality,
        body: Body,
        sim: VehicleSim,
        rates: TelemetryRates,
        origin: SimOrigin,
        now: float,
        rng: np.random.Generator,
        events: EventSink | None = None,
        boot_s: float = 2.0,
    ) -> None:
        self.name = name
        self.sysid = sysid
        self.personality = personality
        self.body = body
        self.sim = sim
        self.rates = rates
        self.origin = origin
        self.rng = rng
        self._events = events
        self.boot_s = boot_s
        self.params = ParamStore(personality.params, personality.params_bytewise)
        self.params.set(personality.sysid_param, sysid)
        for pname, value in sim.params.items():
            if pname not in self.params:
                raise ValueError(
                    f"vehicle {name!r}: sim.params.{pname}: {personality.name} has no such "
                    "parameter in the simulator's table"
                )
            self.params.set(pname, value)
        self.battery = SimBattery(sim.battery)
        self.rc = RcModel(sim.rc) if sim.rc is not None else None
        self.timesync_answers = 0  # answers to our own TIMESYNC requests
        self._timesync_asked: set[int] = set()
        self._timesync_last = -math.inf
        self._rc_loss_handled = False
        self.link_errors = 0
        self.outbox: list[Message] = []
        self.signing_rejected = 0
        self.setpoints_received = 0
        """Setpoints accepted since start-up (a reboot keeps counting)."""
        self.mocap_dropout = False
        self._start_time = now
        self.gps_fixed = sim.faults.gps_fix_at_s is None or sim.indoor
        self._reset(now)
        self._handlers: dict[str, Callable[[Any, float], None]] = {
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
        }
        self._commands: dict[int, Callable[[list[float], int, float], int | None]] = {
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

    # ----------------------------------------------------------------- state
    def _reset(self, now: float) -> None:
        """Power-on state (boot and reboot); parameters and battery persist."""
        self.boot_time = now
        self.booting_until = now
        self.armed = False
        self.mode: Mode = self.personality.boot_mode()
        self.setpoint: Setpoint | None = None
        self._setpoint_times: deque[float] = deque(maxlen=8)
        self._setpoint_lost = False
        self.hold_point = self.body.pos
        self.takeoff_target: float | None = None
        self.rtl_phase = "climb"
        self.flown = False
        self.armed_at = now
        self.landed_since: float | None = now
        self.ev_time = -math.inf
        self._ev_lost_reported = False
        self.gcs_heartbeat = -math.inf
        self._gcs_lost = False
        self._fence_breached = False
        self.home: np.ndarray | None = self.body.pos if self.gps_fixed else None
        self.ekf_origin = self._boot_origin()
        self.origin_set_at = now
        self.gps_bias = np.zeros(3)
        self._gcs_seen = False
        self.streams = telemetry.StreamSchedule(self.rates, now)
        self._last_update = now
        self._failsafe: str | None = None

    @property
    def gps(self) -> bool:
        """Whether the vehicle flies on GPS (its frame then starts at its own EKF origin)."""
        return not self.sim.indoor

    def _boot_origin(self) -> np.ndarray:
        """World-frame position of the EKF origin a (re)boot sets."""
        if not self.gps or self.sim.local_frame == "room":
            return np.zeros(3)
        # The origin is the first GPS fix: where the vehicle stands, give or take GPS noise.
        origin = np.array(self.body.pos, dtype=float)
        std = self.sim.noise.gps_std_m
        if std > 0:
            origin = origin + self.rng.normal(0.0, std, 3)
        return origin

    def gps_fix(self, now: float) -> None:
        """The first 3D fix: the EKF origin and home are set where the vehicle stands."""
        if self.gps_fixed:
            return
        self.gps_fixed = True
        self.ekf_origin = self._boot_origin()
        self.origin_set_at = now
        self.home = self.body.pos
        self.event("gps", "GPS 3D fix")

    def to_local(self, world: np.ndarray) -> np.ndarray:
        """A world-frame NED point in this vehicle's local frame."""
        return np.asarray(world, dtype=float) - self.ekf_origin

    def from_local(self, local: np.ndarray) -> np.ndarray:
        return np.asarray(local, dtype=float) + self.ekf_origin

    def origin_geodetic(self) -> tuple[float, float, float]:
        return self.to_geodetic(self.ekf_origin)

    def set_origin(self, lat: float, lon: float, alt: float, now: float) -> None:
        """Move the EKF origin (SET_GPS_GLOBAL_ORIGIN, an EKF reset): the vehicle stays put,
        its local coordinates jump."""
        o = self.origin
        self.ekf_origin = np.array(geodetic_to_ned(lat, lon, alt, o.lat_deg, o.lon_deg, o.alt_m))
        self.origin_set_at = now
        self.event("origin", "EKF origin set")
        self.send(telemetry.gps_global_origin(self))

    @property
    def booting(self) -> bool:
        return self._last_update < self.booting_until

    def time_boot_ms(self) -> int:
        return int((self._last_update - self.boot_time) * 1000) & 0xFFFFFFFF

    def time_usec(self) -> int:
        return int((self._last_update - self.boot_time) * 1e6)

    def p(self, name: str) -> float:
        return self.params.get(name)

    def _pdict(self) -> _ParamView:
        return _ParamView(self.params)

    def position_valid(self) -> bool:
        if not self.sim.indoor:
            return self.gps_fixed
        return (
            self.personality.ev_in_use(self._pdict())
            and self._last_update - self.ev_time <= self.sim.ev_timeout_s
        )

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity as the estimator reports them (truth plus configured noise)."""
        p, v = self.body.pos + self.gps_bias, self.body.vel
        n = self.sim.noise
        if n.position_std_m > 0:
            p = p + self.rng.normal(0.0, n.position_std_m, 3)
        if n.velocity_std_m_s > 0:
            v = v + self.rng.normal(0.0, n.velocity_std_m_s, 3)
        return p, v

    def to_geodetic(self, ned: np.ndarray) -> tuple[float, float, float]:
        o = self.origin
        return ned_to_geodetic(
            float(ned[0]), float(ned[1]), float(ned[2]), o.lat_deg, o.lon_deg, o.alt_m
        )

    def home_amsl(self) -> float:
        home = self.home if self.home is not None else np.zeros(3)
        return self.to_geodetic(home)[2]

    def landed(self) -> bool:
        return self.body.resting_near_ground(_LANDED_ALT, _LANDED_SPEED)

    def landed_state(self) -> int:
        if not self.armed:
            return _M.MAV_LANDED_STATE_ON_GROUND if self.landed() else _M.MAV_LANDED_STATE_IN_AIR
        behaviour = self.behaviour()
        if self.landed():
            if behaviour is Behaviour.TAKEOFF:
                return _M.MAV_LANDED_STATE_TAKEOFF
            return _M.MAV_LANDED_STATE_ON_GROUND
        if behaviour is Behaviour.TAKEOFF:
            return _M.MAV_LANDED_STATE_TAKEOFF
        if behaviour is Behaviour.LAND or (behaviour is Behaviour.RTL and self.rtl_phase == "land"):
            return _M.MAV_LANDED_STATE_LANDING
        return _M.MAV_LANDED_STATE_IN_AIR

    def behaviour(self) -> Behaviour:
        if self.takeoff_target is not None:
            return Behaviour.TAKEOFF
        return self.mode.behaviour

    def system_status(self) -> int:
        if self.booting:
            return _M.MAV_STATE_BOOT
        if self._failsafe is not None:
            return _M.MAV_STATE_CRITICAL
        return _M.MAV_STATE_ACTIVE if self.armed else _M.MAV_STATE_STANDBY

    def extra_base_mode(self) -> int:
        flags = _M.MAV_MODE_FLAG_STABILIZE_ENABLED | _M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if self.mode.behaviour is Behaviour.EXTERNAL:
            flags |= _M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif self.mode.behaviour in (Behaviour.TAKEOFF, Behaviour.LAND, Behaviour.RTL):
            flags |= _M.MAV_MODE_FLAG_AUTO_ENABLED | _M.MAV_MODE_FLAG_GUIDED_ENABLED
        return flags

    def state(self) -> SimVehicleState:
        pos, vel = self.body.pos, self.body.vel
        return SimVehicleState(
            name=self.name,
            sysid=self.sysid,
            autopilot=self.personality.name,
            mode=self.mode.name,
            armed=self.armed,
            landed_state=self.landed_state(),
            position=(float(pos[0]), float(pos[1]), float(pos[2])),
            velocity=(float(vel[0]), float(vel[1]), float(vel[2])),
            yaw=self.body.yaw,
            battery_fraction=self.battery.fraction,
            position_valid=self.position_valid(),
            booting=self.booting,
            time=self._last_update,
        )

    # ----------------------------------------------------------------- output
    def send(self, msg: Message | None) -> None:
        if msg is not None and not self.booting:
            self.outbox.append(msg)

    def take_outbox(self) -> list[Message]:
        out, self.outbox = self.outbox, []
        return out

    def event(self, kind: str, text: str, severity: int = _M.MAV_SEVERITY_INFO) -> None:
        """A notable event: into the simulator's log and out as STATUSTEXT."""
        if self._events is not None:
            self._events(self.name, kind, text, severity)
        self.send(_M.MAVLink_statustext_message(severity, text[:50].encode("utf-8"), 0, 0))

    def ack(self, command: int, result: int, src: tuple[int, int]) -> None:
        self.send(_M.MAVLink_command_ack_message(command, result, 0, 0, src[0], src[1]))

    # ------------------------------------------------------------- mode logic
    def set_mode(self, mode: Mode, now: float, reason: str = "") -> bool:
        """Enter ``mode`` if the firmware would; returns False when refused."""
        if mode.needs_position and not self.position_valid():
            self.event("mode_refused", f"{mode.name} refused: no position estimate", 4)
            return False
        if (
            mode.behaviour is Behaviour.EXTERNAL
            and self.personality.external_needs_stream
            and not self._offboard_stream_ok(now)
        ):
            self.event("mode_refused", "Switching to Offboard is currently not available", 4)
            return False
        self._enter(mode, now, reason)
        return True

    def _enter(self, mode: Mode, now: float, reason: str = "") -> None:
        changed = mode != self.mode
        self.mode = mode
        self.hold_point = self.body.pos
        self.takeoff_target = None
        self._setpoint_lost = False
        if mode.behaviour is Behaviour.RTL:
            self.rtl_phase = "climb"
        if mode.behaviour is Behaviour.TAKEOFF:
            # Switched to as a mode (SET_MODE, DO_SET_MODE) rather than by NAV_TAKEOFF, which
            # sets its own target next.
            self.takeoff_target = self._default_takeoff_target()
        if mode.behaviour is Behaviour.EXTERNAL and self.personality.external_entry_clears_setpoint:
            self.setpoint = None
        if changed:
            self.event("mode", f"mode {mode.name}" + (f" ({reason})" if reason else ""))

    def _default_takeoff_target(self) -> float:
        """Down coordinate of a takeoff nobody gave a height: PX4's MIS_TAKEOFF_ALT above home."""
        alt = self.personality.takeoff_altitude(math.nan, self.home_amsl(), self._pdict())
        home_down = float(self.home[2]) if self.home is not None else 0.0
        return home_down - alt if alt is not None else float(self.body.pos[2])

    @property
    def last_setpoint_time(self) -> float:
        """Sim time of the newest setpoint received (-inf if none)."""
        return self._setpoint_times[-1] if self._setpoint_times else -math.inf

    def _offboard_stream_ok(self, now: float) -> bool:
        """PX4 enters OFFBOARD only while a setpoint stream of at least 2 Hz is present.

        Like PX4's offboard-available check this looks at the newest setpoint: it must be
        younger than one period of a 2 Hz stream (and than COM_OF_LOSS_T). A client that sets
        one setpoint and switches at once (MAVSDK) passes; a stale one does not.
        """
        timeout = min(_OFFBOARD_MIN_PERIOD, self.personality.setpoint_timeout(self._pdict()))
        return now - self.last_setpoint_time <= timeout

    def prearm_failure(self) -> str | None:
        """Why arming would be refused now, or None."""
        if self.booting:
            return "system booting"
        if self.mode.needs_position and not self.position_valid():
            return "no position estimate" + (" (external vision)" if self.sim.indoor else "")
        if not self.landed():
            return "vehicle not landed"
        pd = self._pdict()
        if self.battery.failed or self.personality.battery_low(
            self.battery.fraction, self.battery.voltage, pd
        ):
            return "battery low"
        return None

    def arm(self, now: float, force: bool = False) -> bool:
        if self.armed:
            return True
        reason = None if force else self.prearm_failure()
        if reason is not None:
            self.event("arm_refused", f"Arming denied: {reason}", _M.MAV_SEVERITY_CRITICAL)
            return False
        self.armed = True
        self.armed_at = now
        self.flown = False
        self.landed_since = now
        self.hold_point = self.body.pos
        if self.personality.home_on_arm:
            self.home = self.body.pos
        self.event("armed", "Armed")
        return True

    def disarm(self, now: float, reason: str) -> None:
        if not self.armed:
            return
        self.armed = False
        self.takeoff_target = None
        self.event("disarmed", f"Disarmed ({reason})")

    def failsafe(self, action: Failsafe, now: float, why: str) -> None:
        self._failsafe = why
        self.event("failsafe", f"Failsafe: {why}: {action.value}", _M.MAV_SEVERITY_CRITICAL)
        if action is Failsafe.NONE:
            return
        if action in (Failsafe.DISARM, Failsafe.TERMINATE):
            self.disarm(now, f"failsafe {action.value}")
            return
        if action is Failsafe.STOP:
            # Brake to a standstill and hold where the vehicle comes to rest.
            self.setpoint = None
            vel = self.body.vel
            a_max = float(self.sim.limits.max_accel_m_s2)
            self.hold_point = self.body.pos + vel * np.linalg.norm(vel) / (2.0 * a_max)
            return
        mode = self.personality.mode_for_failsafe(action)
        if mode is not None:
            if mode.needs_position and not self.position_valid():
                mode = self.personality.land_mode()
            self._enter(mode, now, why)

    # ----------------------------------------------------------- message input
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

    # -------------------------------------------------------------- commands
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

    def reboot(self, now: float) -> None:
        """Power-cycle the autopilot: silent for ``boot_s``, then fresh state (params kept)."""
        self.event("reboot", "Rebooting", _M.MAV_SEVERITY_WARNING)
        self.body.command(False)
        self._reset(now)
        self.booting_until = now + self.boot_s
        self._last_update = now

    # ------------------------------------------------------------- setpoints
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
        if _infinite(pos, vel, acc):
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

    def _accept_setpoint(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
        mask: int,
        yaw: float,
        yaw_rate: float,
        now: float,
    ) -> None:
        if np.all(np.isnan(pos)) and np.all(np.isnan(vel)) and np.all(np.isnan(acc)):
            return
        yaw_v = np.nan if mask & _M.POSITION_TARGET_TYPEMASK_YAW_IGNORE else float(yaw)
        rate_v = np.nan if mask & _M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE else float(yaw_rate)
        if _infinite(pos, vel, acc, np.array([yaw_v, rate_v])):
            # NaN means "not commanded"; an infinity is a malformed target, and followed it
            # would turn the vehicle's state into NaN. The whole setpoint is dropped (and
            # does not count as a live stream).
            return
        if (
            not self.personality.setpoints_in_any_mode
            and self.mode.behaviour is not Behaviour.EXTERNAL
        ):
            return
        self.setpoint = Setpoint(pos, vel, acc, yaw_v, rate_v, now)
        self._setpoint_times.append(now)
        self._setpoint_lost = False
        self.setpoints_received += 1

    # ------------------------------------------------------------ parameters
    def _param_value(self, name: str) -> Message:
        spec = self.params.spec(name)
        return _M.MAVLink_param_value_message(
            name.encode("ascii"),
            self.params.wire_value(name),
            spec.type,
            len(self.params),
            self.params.index(name),
        )

    def _on_param_request_list(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1):
            return
        for name in self.params.names():
            self.send(self._param_value(name))

    def _on_param_request_read(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1):
            return
        pid = msg.param_id
        name = pid if msg.param_index < 0 else self.params.name_at(msg.param_index)
        if name is not None and name in self.params:
            self.send(self._param_value(name))

    def _on_param_set(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1) or msg.param_id not in self.params:
            return
        name = msg.param_id
        try:
            value = self.params.from_wire(name, msg.param_value, msg.param_type)
            self.params.set(name, value)
        except ValueError:
            pass
        self.send(self._param_value(name))

    # ---------------------------------------------------------------- misc in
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

    def _on_vision(self, msg: Any, now: float) -> None:
        if self.personality.ev_in_use(self._pdict()):
            self.ev_time = now
            if self._ev_lost_reported:
                self._ev_lost_reported = False
                self.event("vision", "External vision regained")

    # ------------------------------------------------------------------ tick
    _src: tuple[int, int] = (0, 0)

    def update(self, now: float) -> None:
        """Run timers, failsafes and the flight controller; queue due telemetry."""
        dt = max(0.0, now - self._last_update)
        self._last_update = now
        if now < self.booting_until:
            self.body.command(False)
            return
        pd = self._pdict()
        drift = self.sim.noise.gps_drift_m_s
        if drift > 0 and self.gps and dt > 0:
            self.gps_bias = self.gps_bias + self.rng.normal(0.0, drift * math.sqrt(dt), 3)
        self.battery.drain(dt, self.armed and not self.landed())
        self._check_battery(now, pd)
        self._ask_timesync(now)
        if self.armed:
            self._check_rc(now, pd)
            self._check_setpoint_loss(now, pd)
            self._check_vision(now, pd)
            self._check_gcs(now, pd)
            self._check_fence(now, pd)
            self._check_landed(now, pd)
        self._control(now, pd)
        for msg_id in self.streams.due(now):
            self.send(telemetry.BUILDERS[msg_id](self))

    def _check_battery(self, now: float, pd: _ParamView) -> None:
        low = self.battery.failed or self.personality.battery_low(
            self.battery.fraction, self.battery.voltage, pd
        )
        if low and not self.battery.low:
            self.battery.low = True
            if self.armed:
                self.failsafe(self.personality.battery_failsafe(pd), now, "battery low")
            else:
                self.event("battery", "Battery low", _M.MAV_SEVERITY_WARNING)

    def _check_rc(self, now: float, pd: _ParamView) -> None:
        """The safety pilot's actions (``sitl.rc``), as the firmware takes them."""
        if self.rc is None:
            return
        for action in self.rc.due(now):
            if action == "mode_switch":
                self.set_mode(self.personality.pilot_mode(), now, "RC mode switch")
            elif action == "sticks":
                if self.personality.stick_override(self.mode, pd):
                    self.set_mode(self.personality.pilot_mode(), now, "RC stick override")
            elif action == "kill":
                self.event("rc", "Kill switch engaged", _M.MAV_SEVERITY_CRITICAL)
                self.disarm(now, "kill switch")
            elif action == "loss":
                self.event("rc", "Manual control lost", _M.MAV_SEVERITY_WARNING)
        lost = self.rc.lost_since
        if lost is None or self._rc_loss_handled or not self.armed:
            return
        delay, act = self.personality.rc_loss(self.mode, pd)
        if act is Failsafe.NONE:
            return  # exempt in this mode (RC exception bits) or RC not used: nothing happens
        if now - lost >= delay:
            self._rc_loss_handled = True
            self.failsafe(act, now, "RC lost")

    def _check_setpoint_loss(self, now: float, pd: _ParamView) -> None:
        if self.mode.behaviour is not Behaviour.EXTERNAL or self.setpoint is None:
            return
        if self._setpoint_lost:
            return
        timeout = self.personality.setpoint_timeout(pd)
        if self.personality.setpoint_timeout_needs_motion and not self.setpoint.has_motion:
            return
        if now - self.setpoint.time > timeout:
            self._setpoint_lost = True
            action = self.personality.setpoint_loss_action(pd)
            self.failsafe(action, now, "setpoint stream lost")

    def _check_vision(self, now: float, pd: _ParamView) -> None:
        if not self.sim.indoor or self.position_valid() or self._ev_lost_reported:
            return
        if self.landed():
            return
        self._ev_lost_reported = True
        self.failsafe(self.personality.ev_loss_action(pd), now, "external vision lost")

    def _check_gcs(self, now: float, pd: _ParamView) -> None:
        timeout, action = self.personality.gcs_loss(pd)
        if action is Failsafe.NONE or self._gcs_lost or not math.isfinite(self.gcs_heartbeat):
            return
        if now - self.gcs_heartbeat > timeout:
            self._gcs_lost = True
            self.failsafe(action, now, "data link lost")

    def _check_fence(self, now: float, pd: _ParamView) -> None:
        max_hor, max_ver, action = self.personality.geofence(pd)
        if (max_hor <= 0 and max_ver <= 0) or self.home is None:
            return
        pos = self.body.pos
        dist = math.hypot(pos[0] - self.home[0], pos[1] - self.home[1])
        height = float(self.home[2] - pos[2])
        breach = (max_hor > 0 and dist > max_hor) or (max_ver > 0 and height > max_ver)
        if breach and not self._fence_breached:
            self._fence_breached = True
            self.failsafe(action, now, "geofence breached")
        elif not breach:
            self._fence_breached = False

    def _check_landed(self, now: float, pd: _ParamView) -> None:
        behaviour = self.behaviour()
        if not self.landed() or behaviour is Behaviour.TAKEOFF:
            if not self.landed():
                self.flown = True
            self.landed_since = None
            return
        if self.landed_since is None:
            self.landed_since = now
            if self.flown:
                self.event("landed", "Landing detected")
        landing = behaviour is Behaviour.LAND or (
            behaviour is Behaviour.RTL and self.rtl_phase == "land"
        )
        if self.flown:
            delay = self.personality.disarm_after_land_s(pd, landing)
        else:
            delay = self.personality.disarm_if_idle_s(pd)
        if delay > 0 and now - self.landed_since >= delay:
            self.disarm(now, "auto disarm on land" if self.flown else "auto disarm: no takeoff")
            self._failsafe = None

    def _control(self, now: float, pd: _ParamView) -> None:
        body = self.body
        if not self.armed:
            body.command(False)
            return
        behaviour = self.behaviour()
        hp = self.hold_point
        if behaviour is Behaviour.TAKEOFF:
            if self.takeoff_target is None:
                # armed again while still in the takeoff mode (a disarm clears the target)
                self.takeoff_target = self._default_takeoff_target()
            target = np.array([hp[0], hp[1], self.takeoff_target])
            body.command(True, pos=target)
            if abs(body.pos[2] - self.takeoff_target) < _TAKEOFF_TOLERANCE:
                self.takeoff_target = None
                self.flown = True
                if self.personality.takeoff_ends_in_hold:
                    self._enter(self.personality.hold_mode(), now, "takeoff complete")
                else:
                    self.setpoint = None
                    self.event("takeoff", "Takeoff complete")
                self.hold_point = target
            return
        if behaviour is Behaviour.LAND:
            body.command(
                True, pos=(hp[0], hp[1], np.nan), vel=(np.nan, np.nan, self._land_speed(pd))
            )
            return
        if behaviour is Behaviour.RTL:
            self._control_rtl(pd)
            return
        if behaviour is Behaviour.EXTERNAL and self.setpoint is not None:
            sp = self.setpoint
            if self.landed() and not self.flown and not self.personality.external_can_takeoff:
                body.command(True, pos=hp)
                return
            body.command(True, pos=sp.pos, vel=sp.vel, acc=sp.acc, yaw=sp.yaw, yaw_rate=sp.yaw_rate)
            return
        body.command(True, pos=hp)

    def _land_speed(self, pd: _ParamView) -> float:
        return self.personality.land_speed(pd)

    def _control_rtl(self, pd: _ParamView) -> None:
        body = self.body
        home = self.home if self.home is not None else self.hold_point
        rtl_down = float(home[2]) - self.personality.rtl_altitude(pd)
        pos = body.pos
        if self.rtl_phase == "climb":
            cruise = min(rtl_down, float(self.hold_point[2]))
            body.command(True, pos=(self.hold_point[0], self.hold_point[1], cruise))
            if pos[2] <= cruise + _TAKEOFF_TOLERANCE:
                self.rtl_phase = "return"
                self.hold_point = np.array([self.hold_point[0], self.hold_point[1], cruise])
        elif self.rtl_phase == "return":
            target = np.array([home[0], home[1], self.hold_point[2]])
            body.command(True, pos=target)
            if float(np.linalg.norm(pos[:2] - target[:2])) < 0.3:
                self.rtl_phase = "land"
        else:
            vz = self._land_speed(pd)
            body.command(True, pos=(home[0], home[1], np.nan), vel=(np.nan, np.nan, vz))


class _ParamView(dict[str, float]):
    """Read-only mapping view of a ParamStore (what personalities read)."""

    def __init__(self, store: ParamStore) -> None:
        super().__init__()
        self._store = store

    def __getitem__(self, key: str) -> float:
        return self._store.get(key)
