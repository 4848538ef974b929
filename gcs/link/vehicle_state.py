"""What the GCS knows about one vehicle, updated from its telemetry.

``VehicleState`` is plain data plus one explicit ``{message type: handler}`` table
(``HANDLERS``); the link routes each packet from the vehicle's system id here. Times are clock
seconds (``spacetime.clock``) at arrival, so staleness checks scale with a sped-up clock.

The handlers store data only. The autopilot strategy that names the modes is not chosen here:
it is attached where the vehicle is validated, after its HEARTBEAT is heard
(``gcs.link.autopilot.attach_strategy``); until then ``strategy`` is ``UNIDENTIFIED``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from pymavlink import mavutil

from gcs.link.param_codec import Encoding, decode_param, encoding_for

_mav = mavutil.mavlink

STATUSTEXT_KEEP = 200
"""How many STATUSTEXT lines a vehicle keeps (oldest dropped first)."""

_SETPOINT_TYPES = frozenset(
    {"SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET"}
)


def enum_name(enum: str, value: int) -> str:
    """Name of ``value`` in the MAVLink enum ``enum``; the number when unknown."""
    entry = _mav.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


class AutopilotIdentity(Protocol):
    """What the telemetry needs of the vehicle's autopilot strategy (``gcs.link.autopilot``)."""

    @property
    def name(self) -> str: ...

    @property
    def param_encoding(self) -> Encoding:
        """How integer parameters travel when AUTOPILOT_VERSION does not say."""
        ...

    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        """Mode name from HEARTBEAT.base_mode/custom_mode."""
        ...


@dataclass(frozen=True)
class Unidentified:
    """The strategy of a vehicle not validated yet: modes by number, integers C-cast."""

    name: str = "unidentified"
    param_encoding: Encoding = "c_cast"

    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        return f"custom {custom_mode}"


UNIDENTIFIED = Unidentified()


@dataclass(frozen=True)
class Heartbeat:
    """The last HEARTBEAT of the vehicle's autopilot component."""

    autopilot: int
    type: int
    base_mode: int
    custom_mode: int
    system_status: int
    mavlink_version: int
    received: float

    @property
    def armed(self) -> bool:
        return bool(self.base_mode & _mav.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def system_status_name(self) -> str:
        return enum_name("MAV_STATE", self.system_status)

    @property
    def autopilot_name(self) -> str:
        return enum_name("MAV_AUTOPILOT", self.autopilot)


@dataclass(frozen=True)
class LocalPosition:
    """LOCAL_POSITION_NED: position (m) and velocity (m/s) in the autopilot's local NED frame."""

    position: np.ndarray
    velocity: np.ndarray
    time_boot_ms: int
    received: float


@dataclass(frozen=True)
class Attitude:
    """ATTITUDE: Euler angles (rad) and body rates (rad/s)."""

    roll: float
    pitch: float
    yaw: float
    rates: np.ndarray
    time_boot_ms: int
    received: float


@dataclass(frozen=True)
class Battery:
    """Battery figures; ``None`` where the autopilot reports 'unknown'."""

    voltage_v: float | None
    current_a: float | None
    remaining_pct: float | None
    source: str
    received: float


@dataclass(frozen=True)
class Home:
    """HOME_POSITION: geodetic home (deg, m AMSL) and its local NED coordinates (m)."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    local: np.ndarray
    received: float


@dataclass(frozen=True)
class GlobalOrigin:
    """GPS_GLOBAL_ORIGIN: where the autopilot's local NED frame starts (deg, m AMSL)."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    received: float


@dataclass(frozen=True)
class GlobalPosition:
    """GLOBAL_POSITION_INT: the fused position on the map (deg, m AMSL) and NED velocity."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    relative_altitude_m: float
    velocity: np.ndarray
    time_boot_ms: int
    received: float


@dataclass(frozen=True)
class GpsFix:
    """GPS_RAW_INT: the receiver's fix type (GPS_FIX_TYPE) and satellites."""

    fix_type: int
    satellites: int
    received: float

    @property
    def has_3d_fix(self) -> bool:
        return self.fix_type >= _mav.GPS_FIX_TYPE_3D_FIX


@dataclass(frozen=True)
class StatusText:
    severity: int
    text: str
    received: float

    @property
    def severity_name(self) -> str:
        return enum_name("MAV_SEVERITY", self.severity)


@dataclass(frozen=True)
class AutopilotVersion:
    """AUTOPILOT_VERSION: capabilities bitmask and firmware version."""

    capabilities: int
    flight_sw_version: int
    board_version: int
    vendor_id: int
    product_id: int
    uid: int
    received: float

    @property
    def firmware(self) -> str:
        """``major.minor.patch`` plus the release type (the version's low byte)."""
        v = self.flight_sw_version
        kind = v & 0xFF
        # FIRMWARE_VERSION_TYPE: 0 dev, 64 alpha, 128 beta, 192 rc, 255 official
        kinds = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: ""}
        suffix = kinds.get(kind, f"type{kind}")
        base = f"{(v >> 24) & 0xFF}.{(v >> 16) & 0xFF}.{(v >> 8) & 0xFF}"
        return f"{base}-{suffix}" if suffix else base

    def has_capability(self, flag: int) -> bool:
        return bool(self.capabilities & flag)


@dataclass(frozen=True)
class ParamValue:
    """One parameter as the vehicle reported it, already decoded to int or float."""

    name: str
    value: int | float
    type: int
    index: int
    count: int
    received: float


@dataclass
class LinkStats:
    """Per-vehicle link quality: packets, sequence-gap losses, last heard (clock s)."""

    received: int = 0
    lost: int = 0
    last_heard: float | None = None
    sent: int = 0
    mavlink1: int = 0
    """Packets that came as MAVLink 1 (the GCS expects 2 throughout)."""
    signed: int = 0
    """Packets that carried a (verified, if we sign) MAVLink 2 signature."""
    rejected: int = 0
    """Packets that parsed but carried values no autopilot sends (``SANE``): dropped."""
    _last_seq: dict[int, int] = field(default_factory=dict, repr=False)

    @property
    def loss_pct(self) -> float:
        total = self.received + self.lost
        return 100.0 * self.lost / total if total else 0.0

    def on_packet(self, compid: int, seq: int, now: float) -> None:
        last = self._last_seq.get(compid)
        if last is not None:
            # MAVLink's sequence byte wraps at 256; a gap of 255 is a duplicate or reorder, not loss
            gap = (seq - last - 1) % 256
            if gap < 128:
                self.lost += gap
        self._last_seq[compid] = seq
        self.received += 1
        self.last_heard = now

    def age(self, now: float) -> float:
        """Seconds since the vehicle was last heard (inf if never)."""
        return float("inf") if self.last_heard is None else now - self.last_heard


Handler = Callable[["VehicleState", Any, float], None]


@dataclass(eq=False)
class VehicleState:
    """Telemetry of one vehicle (system id ``sysid``), named ``name`` in every message."""

    name: str
    sysid: int
    compid: int = _mav.MAV_COMP_ID_AUTOPILOT1
    heartbeat: Heartbeat | None = None
    strategy: AutopilotIdentity = UNIDENTIFIED
    """Attached on validation (``gcs.link.autopilot.attach_strategy``), never by a handler."""
    position: LocalPosition | None = None
    attitude: Attitude | None = None
    battery: Battery | None = None
    landed_state: int = _mav.MAV_LANDED_STATE_UNDEFINED
    landed_state_received: float | None = None
    home: Home | None = None
    origin: GlobalOrigin | None = None
    global_position: GlobalPosition | None = None
    gps: GpsFix | None = None
    reboots: int = 0
    """How often the autopilot's boot clock went back (a reboot: its frame starts afresh)."""
    version: AutopilotVersion | None = None
    statustext: deque[StatusText] = field(default_factory=lambda: deque(maxlen=STATUSTEXT_KEEP))
    params: dict[str, ParamValue] = field(default_factory=dict)
    stats: LinkStats = field(default_factory=LinkStats)
    setpoints_sent: deque[float] = field(default_factory=lambda: deque(maxlen=256))
    last: dict[str, Any] = field(default_factory=dict, repr=False)

    # -- derived ---------------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.heartbeat is not None and self.heartbeat.armed

    @property
    def mode(self) -> str:
        """Mode name decoded by the autopilot strategy (``OFFBOARD``, ``GUIDED``...)."""
        hb = self.heartbeat
        if hb is None:
            return "UNKNOWN"
        return self.strategy.decode_mode(hb.base_mode, hb.custom_mode)

    @property
    def param_encoding(self) -> Encoding:
        """How this vehicle's integer parameters travel: its capabilities, else its autopilot's."""
        v = self.version
        return encoding_for(None if v is None else v.capabilities, self.strategy.param_encoding)

    @property
    def landed_state_name(self) -> str:
        return enum_name("MAV_LANDED_STATE", self.landed_state)

    @property
    def landed(self) -> bool:
        return self.landed_state == _mav.MAV_LANDED_STATE_ON_GROUND

    def setpoint_rate(self, now: float, window: float = 1.0) -> float:
        """Setpoints per clock second sent to this vehicle over the last ``window`` s."""
        n = sum(1 for t in self.setpoints_sent if now - t <= window)
        return n / window

    def setpoint_stream_age(self, now: float) -> float:
        """How long (s) the current unbroken setpoint stream has run; gaps > 0.5 s break it."""
        times = list(self.setpoints_sent)
        if not times or now - times[-1] > 0.5:
            return 0.0
        start = times[-1]
        for t in reversed(times[:-1]):
            if start - t > 0.5:
                break
            start = t
        return now - start

    # -- updates ---------------------------------------------------------------------------------
    def handle(self, msg: Any, now: float) -> bool:
        """Apply one packet from this vehicle (routing by type through ``HANDLERS``).

        False, and nothing changed, when ``SANE`` rejects it (a NaN position is no pose).
        """
        mtype = msg.get_type()
        sane = SANE.get(mtype)
        if sane is not None and not sane(msg):
            self.stats.rejected += 1
            return False
        self.last[mtype] = msg
        handler = HANDLERS.get(mtype)
        if handler is not None:
            handler(self, msg, now)
        return True

    def note_sent(self, msg_type: str, now: float) -> None:
        self.stats.sent += 1
        if msg_type in _SETPOINT_TYPES:
            self.setpoints_sent.append(now)


def _on_heartbeat(s: VehicleState, m: Any, now: float) -> None:
    # Only the autopilot's heartbeat describes the vehicle; cameras, companions, gimbals and
    # other GCSs on the same system id say MAV_AUTOPILOT_INVALID or a non-vehicle type.
    if m.autopilot == _mav.MAV_AUTOPILOT_INVALID or m.type in (
        _mav.MAV_TYPE_GCS,
        _mav.MAV_TYPE_ONBOARD_CONTROLLER,
        _mav.MAV_TYPE_GIMBAL,
        _mav.MAV_TYPE_CAMERA,
    ):
        return
    s.compid = m.get_srcComponent()
    s.heartbeat = Heartbeat(
        autopilot=m.autopilot,
        type=m.type,
        base_mode=m.base_mode,
        custom_mode=m.custom_mode,
        system_status=m.system_status,
        mavlink_version=m.mavlink_version,
        received=now,
    )


def _rebooted(s: VehicleState, time_boot_ms: int) -> None:
    last = s.position
    if last is not None and time_boot_ms + 1000 < last.time_boot_ms:
        s.reboots += 1


def _on_local_position(s: VehicleState, m: Any, now: float) -> None:
    _rebooted(s, m.time_boot_ms)
    s.position = LocalPosition(
        position=np.array([m.x, m.y, m.z], dtype=float),
        velocity=np.array([m.vx, m.vy, m.vz], dtype=float),
        time_boot_ms=m.time_boot_ms,
        received=now,
    )


def _on_attitude(s: VehicleState, m: Any, now: float) -> None:
    s.attitude = Attitude(
        roll=m.roll,
        pitch=m.pitch,
        yaw=m.yaw,
        rates=np.array([m.rollspeed, m.pitchspeed, m.yawspeed], dtype=float),
        time_boot_ms=m.time_boot_ms,
        received=now,
    )


def _current_a(current_ca: int) -> float | None:
    """A pack's current (A) from MAVLink's centiamperes; None when the autopilot does not know.

    MAVLink's "unknown" is -1 cA, but PX4 multiplies its own "unknown" (battery_status.msg:
    current_a = -1 A) by 100 and sends -100 (the PX4 v1.16 SIH recordings do). A flying
    quadcopter's pack only discharges, so any negative reading is a sentinel, not a current.
    """
    return None if current_ca < 0 else current_ca / 100.0


def _on_sys_status(s: VehicleState, m: Any, now: float) -> None:
    # BATTERY_STATUS is richer; SYS_STATUS only fills in when no BATTERY_STATUS was seen
    if s.battery is not None and s.battery.source == "BATTERY_STATUS":
        return
    s.battery = Battery(
        voltage_v=None if m.voltage_battery == 0xFFFF else m.voltage_battery / 1000.0,
        current_a=_current_a(m.current_battery),
        remaining_pct=None if m.battery_remaining == -1 else float(m.battery_remaining),
        source="SYS_STATUS",
        received=now,
    )


def _on_battery_status(s: VehicleState, m: Any, now: float) -> None:
    if m.id != 0:  # the main battery only; the swarm's quadcopters carry one
        return
    cells = [v for v in m.voltages if v != 0xFFFF]
    s.battery = Battery(
        voltage_v=sum(cells) / 1000.0 if cells else None,
        current_a=_current_a(m.current_battery),
        remaining_pct=None if m.battery_remaining == -1 else float(m.battery_remaining),
        source="BATTERY_STATUS",
        received=now,
    )


def _on_extended_sys_state(s: VehicleState, m: Any, now: float) -> None:
    s.landed_state = m.landed_state
    s.landed_state_received = now


def _on_home_position(s: VehicleState, m: Any, now: float) -> None:
    s.home = Home(
        latitude_deg=m.latitude * 1e-7,
        longitude_deg=m.longitude * 1e-7,
        altitude_amsl_m=m.altitude / 1000.0,
        local=np.array([m.x, m.y, m.z], dtype=float),
        received=now,
    )


def _on_gps_global_origin(s: VehicleState, m: Any, now: float) -> None:
    s.origin = GlobalOrigin(
        latitude_deg=m.latitude * 1e-7,
        longitude_deg=m.longitude * 1e-7,
        altitude_amsl_m=m.altitude / 1000.0,
        received=now,
    )


def _on_global_position(s: VehicleState, m: Any, now: float) -> None:
    s.global_position = GlobalPosition(
        latitude_deg=m.lat * 1e-7,
        longitude_deg=m.lon * 1e-7,
        altitude_amsl_m=m.alt / 1000.0,
        relative_altitude_m=m.relative_alt / 1000.0,
        velocity=np.array([m.vx / 100.0, m.vy / 100.0, m.vz / 100.0]),  # cm/s
        time_boot_ms=m.time_boot_ms,
        received=now,
    )


def _on_gps_raw(s: VehicleState, m: Any, now: float) -> None:
    s.gps = GpsFix(fix_type=m.fix_type, satellites=m.satellites_visible, received=now)


def _on_statustext(s: VehicleState, m: Any, now: float) -> None:
    text = m.text if isinstance(m.text, str) else bytes(m.text).decode("utf-8", "replace")
    s.statustext.append(StatusText(severity=m.severity, text=text.rstrip("\x00"), received=now))


def _on_autopilot_version(s: VehicleState, m: Any, now: float) -> None:
    s.version = AutopilotVersion(
        capabilities=m.capabilities,
        flight_sw_version=m.flight_sw_version,
        board_version=m.board_version,
        vendor_id=m.vendor_id,
        product_id=m.product_id,
        uid=m.uid,
        received=now,
    )


def _on_param_value(s: VehicleState, m: Any, now: float) -> None:
    name = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode()
    name = name.rstrip("\x00")
    s.params[name] = ParamValue(
        name=name,
        value=decode_param(m.param_value, m.param_type, s.param_encoding),
        type=m.param_type,
        index=m.param_index,
        count=m.param_count,
        received=now,
    )


HANDLERS: dict[str, Handler] = {
    "HEARTBEAT": _on_heartbeat,
    "LOCAL_POSITION_NED": _on_local_position,
    "ATTITUDE": _on_attitude,
    "SYS_STATUS": _on_sys_status,
    "BATTERY_STATUS": _on_battery_status,
    "EXTENDED_SYS_STATE": _on_extended_sys_state,
    "HOME_POSITION": _on_home_position,
    "GPS_GLOBAL_ORIGIN": _on_gps_global_origin,
    "GLOBAL_POSITION_INT": _on_global_position,
    "GPS_RAW_INT": _on_gps_raw,
    "STATUSTEXT": _on_statustext,
    "AUTOPILOT_VERSION": _on_autopilot_version,
    "PARAM_VALUE": _on_param_value,
}
"""Which telemetry updates which part of the state; anything else decoded only lands in ``last``
(a link decodes these types, ``SANE``'s and the subscribed ones: ``gcs.link.frame_routing``)."""


def _finite(*values: float) -> bool:
    return all(map(math.isfinite, values))


SANE: dict[str, Callable[[Any], bool]] = {
    "LOCAL_POSITION_NED": lambda m: _finite(m.x, m.y, m.z, m.vx, m.vy, m.vz),
    "ATTITUDE": lambda m: _finite(m.roll, m.pitch, m.yaw, m.rollspeed, m.pitchspeed, m.yawspeed),
    "HOME_POSITION": lambda m: _finite(m.x, m.y, m.z),
}
"""Checks a packet must pass before it updates the state or reaches a subscriber.

An autopilot without a valid estimate stops sending these rather than send NaN or infinity,
so a non-finite field means a corrupted or forged packet; as a pose it would poison the
controller and the failsafes (an infinitely distant neighbour is never too close).
PARAM_VALUE is not checked: PX4 v1.16 stores a NaN or infinity that a PARAM_SET sent and echoes
it (``../shared/golden/README.md``), so a non-finite real parameter is what the vehicle holds,
and ``gcs check`` must see it to fail it.
"""
