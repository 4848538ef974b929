"""A simulated vehicle's state: power-on state, frames and estimates, what it reports, its outbox.

Frames: the body lives in the fleet's world frame (NED about ``sim.origin``). Like a real GPS
autopilot, a vehicle reports and takes local positions in *its own* local NED frame, which starts
at its EKF origin: where it booted (``local_frame: boot``, the default), or the world's own frame
for a vehicle fed the room's motion capture (``indoor``, or ``local_frame: room``). Its
GPS_GLOBAL_ORIGIN, HOME_POSITION and GLOBAL_POSITION_INT carry the difference.

``VehicleCore`` holds everything a (re)boot resets (``_reset``) and every query on it that
telemetry reads (landed state, system status, base mode, the ``SimVehicleState`` snapshot);
the layers above it (modes, guidance, failsafes, wire) act on that state.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl import telemetry
from sitl.battery import BatteryCharge
from sitl.bodies import Body
from sitl.config import TelemetryRates, VehicleSim, WorldOrigin
from sitl.geo import geodetic_to_ned, ned_to_geodetic
from sitl.personality import Behaviour, Mode, Personality
from sitl.rc import RcModel
from sitl.vehicle_params import VehicleParams

_M = mavutil.mavlink
EventSink = Callable[[str, str, str, int], None]  # (vehicle, kind, text, severity)

_LANDED_ALT = 0.05
_LANDED_SPEED = 0.25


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


class VehicleCore(VehicleParams):
    """The state of one simulated autopilot and the queries telemetry makes on it."""

    def __init__(
        self,
        name: str,
        sysid: int,
        personality: Personality,
        body: Body,
        sim: VehicleSim,
        rates: TelemetryRates,
        origin: WorldOrigin,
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
        super().__init__(name, sysid, personality, sim)
        self.battery = BatteryCharge(sim.battery)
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
        self._param_queue.clear()  # a reboot forgets a list it was sending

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
        if self.personality.standby_until_airborne and self.landed():
            return _M.MAV_STATE_STANDBY
        return _M.MAV_STATE_ACTIVE if self.armed else _M.MAV_STATE_STANDBY

    def fence_state(self) -> tuple[bool, bool]:
        """(geofence configured, breached now), as SYS_STATUS reports them."""
        max_hor, max_ver, _ = self.personality.geofence(self._pdict())
        return (max_hor > 0 or max_ver > 0, self._fence_breached)

    def extra_base_mode(self) -> int:
        """HEARTBEAT base_mode flags of the mode: as recorded where the recording has the mode."""
        recorded = self.personality.recorded_base_modes.get(self.mode.custom_mode)
        if recorded is not None:
            return recorded & ~_M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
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

    @property
    def last_setpoint_time(self) -> float:
        """Sim time of the newest setpoint received (-inf if none)."""
        return self._setpoint_times[-1] if self._setpoint_times else -math.inf

    @abstractmethod
    def prearm_failure(self) -> str | None:
        """Why arming would be refused now, or None (``sitl.vehicle_modes``)."""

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

    def reboot(self, now: float) -> None:
        """Power-cycle the autopilot: silent for ``boot_s``, then fresh state (params kept)."""
        self.event("reboot", "Rebooting", _M.MAV_SEVERITY_WARNING)
        self.body.command(False)
        self._reset(now)
        self.booting_until = now + self.boot_s
        self._last_update = now
