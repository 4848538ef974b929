"""What differs between autopilots, as a strategy interface the vehicle consults.

A ``Mode`` is a firmware flight mode (its name, its wire encoding, and the ``Behaviour`` the
simulated flight controller runs in it). The personality answers every "what would the
firmware do" question: which mode a command enters, which ACK a refusal gets, which timeout
applies to setpoints and what happens when it expires.
"""

from __future__ import annotations

import enum
import functools
from abc import ABC, abstractmethod
from dataclasses import dataclass

from pymavlink import mavutil

from sitl import reference
from sitl.params import ParamSpec
from sitl.reference.overrides import CAPABILITIES_NOT_SERVED
from sitl.transport import PeerPolicy


class Behaviour(enum.Enum):
    """What the simulated flight controller does in a mode."""

    IDLE = "idle"  # manual/stabilized: with centred sticks, holds position in the air
    HOLD = "hold"  # position hold (PX4 Hold/Position, ArduPilot Loiter/Brake)
    EXTERNAL = "external"  # tracks setpoints from the link (PX4 Offboard, ArduPilot Guided)
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "rtl"


@dataclass(frozen=True)
class Mode:
    """A firmware flight mode: ``custom_mode`` is the HEARTBEAT field."""

    name: str
    custom_mode: int
    behaviour: Behaviour
    needs_position: bool = True


class Failsafe(enum.Enum):
    """Actions a failsafe can take (mapped from each firmware's parameter values)."""

    NONE = "none"
    HOLD = "hold"
    POSITION = "position"
    LAND = "land"
    RTL = "rtl"
    DISARM = "disarm"
    TERMINATE = "terminate"
    STOP = "stop"  # stay in mode, drop the velocity target (ArduPilot GUIDED timeout)


class BatteryLevel(enum.IntEnum):
    """How empty the pack is, as the firmware grades it (each level acts at most once)."""

    NONE = 0
    LOW = 1
    CRITICAL = 2
    EMERGENCY = 3


class Personality(ABC):
    """The firmware rules one simulated vehicle follows."""

    name: str
    autopilot: int
    params: tuple[ParamSpec, ...]
    params_bytewise: bool
    # Whether PARAM_SET stores NaN and infinities in a float parameter (PX4 v1.16 does, recorded;
    # ArduPilot's GCS_MAVLINK::handle_param_set drops the message, with no PARAM_VALUE answer).
    params_store_nonfinite: bool
    sysid_param: str
    # ACK for a refused arm or mode change.
    refuse_result: int
    # Firmware version reported in AUTOPILOT_VERSION (major, minor, patch); the other fields
    # come from the recording (``sitl.reference``), whose firmware is newer.
    version: tuple[int, int, int]
    # Whom a UDP port talks to when the vehicle sends first (udp_send) or listens (udp_listen).
    udp_send_peer: PeerPolicy
    udp_listen_peer: PeerPolicy
    # Whether a signing vehicle still takes every unsigned packet on its first MAVLink port.
    unsigned_ok_on_serial0: bool = False

    @abstractmethod
    def modes(self) -> tuple[Mode, ...]: ...

    @abstractmethod
    def boot_mode(self) -> Mode: ...

    @abstractmethod
    def hold_mode(self) -> Mode: ...

    @abstractmethod
    def land_mode(self) -> Mode: ...

    @abstractmethod
    def rtl_mode(self) -> Mode: ...

    @abstractmethod
    def external_mode(self) -> Mode: ...

    @abstractmethod
    def takeoff_mode(self) -> Mode | None:
        """The mode NAV_TAKEOFF switches to (None: stay in the current mode)."""

    @abstractmethod
    def decode_mode(self, base_mode: int, custom_mode: int, custom_sub_mode: int) -> Mode | None:
        """The mode a SET_MODE / DO_SET_MODE asks for, or None if unknown."""

    @abstractmethod
    def decode_custom_mode(self, custom_mode: int) -> Mode | None:
        """The mode a SET_MODE message's 32-bit custom_mode names, or None."""

    @abstractmethod
    def takeoff_altitude(
        self, param7: float, home_amsl: float, params: dict[str, float]
    ) -> float | None:
        """Takeoff height above home from NAV_TAKEOFF's altitude parameter (None = invalid)."""

    @abstractmethod
    def setpoint_timeout(self, params: dict[str, float]) -> float:
        """Seconds without a setpoint before ``setpoint_loss_action`` runs."""

    def setpoint_fresh(self, sent_s: float, now_s: float, params: dict[str, float]) -> bool:
        """Whether a setpoint sent at ``sent_s`` still counts at ``now_s`` (seconds since boot).

        The firmware's own comparison: PX4 overrides it with the exact arithmetic of its
        offboard check (what a NaN or out-of-range COM_OF_LOSS_T then does)."""
        return now_s - sent_s <= self.setpoint_timeout(params)

    @abstractmethod
    def setpoint_loss_action(self, params: dict[str, float]) -> Failsafe: ...

    @abstractmethod
    def ev_in_use(self, params: dict[str, float]) -> bool:
        """Whether the estimator is configured to fuse external-vision position."""

    @abstractmethod
    def disarm_after_land_s(self, params: dict[str, float], landing_mode: bool) -> float:
        """Seconds on the ground after a flight before auto-disarm (<= 0: never)."""

    @abstractmethod
    def disarm_if_idle_s(self, params: dict[str, float]) -> float:
        """Seconds after arming without a takeoff before auto-disarm (0 = never)."""

    @abstractmethod
    def pilot_mode(self) -> Mode:
        """The mode a safety pilot's mode switch selects (Position, Loiter)."""

    @abstractmethod
    def stick_override(self, mode: Mode, params: dict[str, float]) -> bool:
        """Whether moving the sticks in ``mode`` hands control to the pilot."""

    @abstractmethod
    def rc_loss(self, mode: Mode, params: dict[str, float]) -> tuple[float, Failsafe]:
        """Seconds of lost RC before the action, and the action, in ``mode``."""

    @abstractmethod
    def battery_level(
        self, fraction: float, voltage: float, consumed_mah: float, params: dict[str, float]
    ) -> BatteryLevel:
        """The level the firmware's battery monitor reports for this charge."""

    @abstractmethod
    def battery_action(self, level: BatteryLevel, params: dict[str, float]) -> Failsafe:
        """What the firmware does on reaching ``level`` (NONE: a warning only)."""

    @abstractmethod
    def takeoff_allowed(self, armed: bool, mode: Mode) -> bool: ...

    def mode_by_name(self, name: str) -> Mode:
        for m in self.modes():
            if m.name == name:
                return m
        raise KeyError(f"{self.name}: no mode {name!r}")

    def mode_for_failsafe(self, action: Failsafe) -> Mode | None:
        if action in (Failsafe.HOLD, Failsafe.POSITION):
            return self.hold_mode()
        if action is Failsafe.LAND:
            return self.land_mode()
        if action is Failsafe.RTL:
            return self.rtl_mode()
        return None

    # ---- what the recordings say (sitl.reference: the table of this firmware)
    @functools.cached_property
    def capabilities(self) -> int:
        """AUTOPILOT_VERSION.capabilities: the recorded flags less those the simulator does not
        serve (``sitl.reference.overrides.CAPABILITIES_NOT_SERVED``, each with its reason)."""
        recorded = int(reference.autopilot_version(self.name)["fields"]["capabilities"])
        enum_ = mavutil.mavlink.enums["MAV_PROTOCOL_CAPABILITY"]
        unserved = sum(v for v, e in enum_.items() if e.name in CAPABILITIES_NOT_SERVED)
        return recorded & ~unserved

    @functools.cached_property
    def param_list_rate_per_s(self) -> float:
        """How fast PARAM_REQUEST_LIST is answered (recorded: PX4 ~1000/s, ArduCopter ~2200/s
        over loopback): the list is paced, not one burst of a thousand datagrams."""
        return reference.param_list_rate(self.name)

    @functools.cached_property
    def version_fields(self) -> dict[str, int]:
        """The recorded AUTOPILOT_VERSION integer fields (board, OS, vendor, product...)."""
        fields = reference.autopilot_version(self.name)["fields"]
        return {k: int(v) for k, v in fields.items() if isinstance(v, int)}

    @functools.cached_property
    def recorded_base_modes(self) -> dict[int, int]:
        """custom_mode -> the HEARTBEAT base_mode flags (SAFETY_ARMED aside) recorded in it.

        PX4 v1.16: 29 (custom, stabilize, guided, auto) in its auto modes, 17 in OFFBOARD;
        ArduCopter 4.7: 81 (custom, stabilize, manual input) in STABILIZE, 89 (+ guided) in
        GUIDED and LAND."""
        armed = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        out: dict[int, int] = {}
        for h in reference.heartbeat_states(self.name):
            out.setdefault(int(h["custom_mode"]), int(h["base_mode"]) & ~armed)
        return out

    @functools.cached_property
    def sensor_masks(self) -> tuple[int, int, int]:
        """SYS_STATUS (present, enabled, health) as recorded on the ground, disarmed.

        ArduCopter reports the geofence present and healthy (enabled with FENCE_ENABLE): a
        client such as MAVProxy reads a missing health bit as a fence breach."""
        first = reference.table(self.name)["sys_status"]["sensors"][0]
        return (int(first["present"]), int(first["enabled"]), int(first["health"]))

    # ---- capabilities: what differs, named (each firmware's class overrides the ones it changes)
    @property
    def standby_until_airborne(self) -> bool:
        """Whether HEARTBEAT.system_status stays STANDBY on the ground even when armed.

        ArduCopter's vehicle_system_status is STANDBY while land_complete (the recording:
        ACTIVE only once it flies); PX4 reports ACTIVE from the moment it arms."""
        return False

    @property
    def external_can_takeoff(self) -> bool:
        """Whether a setpoint in the external mode lifts a landed vehicle off the ground.

        PX4 flies an OFFBOARD setpoint from the ground; ArduCopter's GUIDED keeps a landed
        vehicle on the ground until MAV_CMD_NAV_TAKEOFF."""
        return True

    @property
    def broadcast_commands(self) -> frozenset[int] | None:
        """The commands (COMMAND_LONG/INT) addressed to target system 0 it carries out; None = all.

        ArduPilot's routing takes broadcasts as its own; PX4's evaluate_target_ok takes only
        its own system id, but for two requests."""
        return None

    @property
    def answer_before_ack(self) -> bool:
        """Whether a requested message (REQUEST_MESSAGE) leaves before its COMMAND_ACK.

        The recordings (../shared/golden): PX4 sends the message first, ArduPilot the ACK."""
        return True

    @property
    def origin_on_connect(self) -> bool:
        """Whether GPS_GLOBAL_ORIGIN and HOME_POSITION go out unasked when a GCS first appears.

        ArduPilot sends them on the first GCS heartbeat; PX4 only streams or answers."""
        return False

    @property
    def home_has_attitude(self) -> bool:
        """Whether HOME_POSITION.q carries the heading at home (PX4) or NaN (ArduPilot)."""
        return True

    @property
    def accepts_origin_change(self) -> bool:
        """Whether SET_GPS_GLOBAL_ORIGIN moves the EKF origin of a vehicle flying on GPS.

        PX4's EKF2 moves its origin on request (even in flight); ArduPilot's EKF3 refuses
        while it has a GPS origin of its own."""
        return True

    @property
    def gps_fix_type(self) -> int:
        """GPS_RAW_INT.fix_type with a fix (PX4 SIH: 3D fix; ArduPilot SITL: RTK fixed)."""
        return 3

    @property
    def external_needs_stream(self) -> bool:
        """Whether switching to the external mode needs a live setpoint stream first.

        PX4 refuses OFFBOARD ("Switching to Offboard is currently not available") unless
        setpoints arrive at 2 Hz or more; ArduCopter enters GUIDED without any."""
        return False

    @property
    def external_entry_clears_setpoint(self) -> bool:
        """Whether entering the external mode forgets the previous target and holds in place.

        ArduCopter's ModeGuided::init starts at the current position (old targets do not
        carry over); PX4 keeps tracking the offboard stream it was already receiving."""
        return True

    @property
    def setpoints_in_any_mode(self) -> bool:
        """Whether a position target is recorded outside the external mode.

        PX4's mavlink receiver takes SET_POSITION_TARGET_* in any mode (that is how a stream
        exists before the OFFBOARD switch); ArduCopter ignores them unless in GUIDED."""
        return False

    @property
    def home_on_arm(self) -> bool:
        """Whether arming moves home to where the vehicle stands.

        PX4's commander sets home on arming (the v1.16 recording: HOME_POSITION moves at the
        arm). ArduCopter 4.7 does too unless home is locked (AP_Arming_Copter::arm,
        set_home_to_current_location), but the simulated ArduPilot keeps the home of its GPS
        fix: False for it, a known gap (the same spot unless the vehicle moved disarmed)."""
        return False

    @property
    def timesync_request_period_s(self) -> float | None:
        """How often it asks its partner for TIMESYNC (None: never, only answers).

        PX4 v1.16 asks about ten times a second (recorded). ArduCopter 4.7 asks every 10 s
        (the one-vehicle flight recording); the simulated ArduPilot never asks: None for it,
        a known gap."""
        return None

    @property
    def setpoint_timeout_needs_motion(self) -> bool:
        """Whether only velocity/acceleration targets expire after ``setpoint_timeout``.

        ArduCopter's GUID_TIMEOUT stops velocity and acceleration targets but holds a position
        target for ever; PX4's COM_OF_LOSS_T applies to any offboard setpoint."""
        return False

    @property
    def takeoff_ends_in_hold(self) -> bool:
        """Whether a completed takeoff switches to the hold mode.

        PX4's AUTO_TAKEOFF hands over to AUTO_LOITER; ArduCopter stays in GUIDED, holding
        the takeoff point (any earlier target dropped)."""
        return False

    def ev_loss_action(self, params: dict[str, float]) -> Failsafe:
        """What happens when the external-vision position goes stale in flight."""
        return Failsafe.LAND

    def geofence(self, params: dict[str, float]) -> tuple[float, float, Failsafe]:
        """(max horizontal distance from home, max height above home, breach action); 0 = off."""
        return (0.0, 0.0, Failsafe.NONE)

    def gcs_loss(self, params: dict[str, float]) -> tuple[float, Failsafe]:
        """(timeout, action) of the data-link-loss failsafe; NONE = disabled."""
        return (0.0, Failsafe.NONE)

    def rtl_altitude(self, params: dict[str, float]) -> float:
        """Height above home to return at, m."""
        return 15.0

    def land_speed(self, params: dict[str, float]) -> float:
        return 0.7
