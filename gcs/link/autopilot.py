"""Autopilot strategies: everything that differs between PX4 and ArduPilot, in one place.

The HEARTBEAT's ``autopilot`` field picks the strategy (``STRATEGIES``); ``attach_strategy``
puts it on the vehicle's state where the vehicle is validated, after the heartbeat is heard.
Each owns all of its mode numbers (no mode number appears anywhere else in the GCS), decodes the
mode name from a heartbeat, and implements the flight procedures the mission runs: arm, disarm,
takeoff, entering offboard/guided control, land, hold, return to launch. It also exposes the
setpoint timeout after which the autopilot gives up on our setpoint stream, so the caller can
pick its stream rate.

An autopilot we cannot fly gets ``UnknownStrategy``, a null object whose capabilities are the
safe ones: not ``flyable``, and every procedure refused (``WrongAutopilot``) before anything is
sent. It is never treated as PX4 or ArduPilot.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar, Literal, NoReturn

from pymavlink import mavutil

from gcs.link.commands import CommandPolicy, request_message, send_command
from gcs.link.connection import Link
from gcs.link.errors import ModeChangeFailed, PreconditionFailed, WrongAutopilot
from gcs.link.param_codec import Encoding
from gcs.link.params import param_read
from gcs.link.vehicle_state import VehicleState
from gcs.link.waiting import wait_until

_mav = mavutil.mavlink

TakeoffReference = Literal["home", "amsl"]
"""What a takeoff altitude is measured from: the vehicle's home, or mean sea level."""

MODE_CONFIRM_TIMEOUT = 3.0
"""Clock seconds to see a requested mode (or arming state) in the heartbeat after the ACK."""
PRESTREAM_S = 1.0
"""PX4 OFFBOARD: how long our setpoint stream must already run before switching."""
PRESTREAM_MIN_HZ = 2.0
"""PX4 OFFBOARD: the least setpoint rate PX4 accepts for entering (and staying in) offboard."""
STREAM_WAIT_S = 3.0
"""How long ``start_offboard`` waits for the caller's stream to qualify before refusing."""
FORCE_ARM_DISARM = 21196
"""MAV_CMD_COMPONENT_ARM_DISARM param2 that overrides checks (both autopilots use it)."""


class AutopilotStrategy(ABC):
    """What the GCS does differently per autopilot. One instance per vehicle."""

    autopilot: int
    """HEARTBEAT.autopilot of the firmware this strategy flies."""
    name: ClassVar[str]
    """The mission file's spelling (``px4``, ``ardupilot``)."""
    param_encoding: ClassVar[Encoding]
    default_setpoint_timeout: ClassVar[float]
    """Seconds without a setpoint before the autopilot's offboard failsafe (its default)."""
    setpoint_timeout_param: ClassVar[str]
    external_mode: ClassVar[str]
    """The mode in which the vehicle follows our setpoint stream (OFFBOARD, GUIDED)."""
    land_mode: ClassVar[str]
    """The mode in which the vehicle lands where it is (AUTO.LAND, LAND)."""
    takeoff_param7_amsl: ClassVar[bool]
    """NAV_TAKEOFF param7 is an altitude above mean sea level (PX4); else above home (ArduPilot)."""
    flyable: ClassVar[bool] = True
    """The GCS can fly this autopilot (``UnknownStrategy``: no, and it refuses every procedure)."""

    def __init__(self, policy: CommandPolicy | None = None) -> None:
        self.policy = policy or CommandPolicy()
        self._setpoint_timeout = self.default_setpoint_timeout

    @property
    def setpoint_timeout(self) -> float:
        """Seconds of silence after which the autopilot drops out of offboard/guided control.

        The default of the firmware until ``refresh_setpoint_timeout`` read the parameter.
        Stream at several times ``1 / setpoint_timeout`` (and never below 2 Hz for PX4).
        """
        return self._setpoint_timeout

    async def refresh_setpoint_timeout(self, link: Link, state: VehicleState) -> float:
        pv = await param_read(link, state, self.setpoint_timeout_param)
        self._setpoint_timeout = float(pv.value)
        return self._setpoint_timeout

    # -- modes ----------------------------------------------------------------------------------
    @property
    @abstractmethod
    def modes(self) -> Mapping[str, Any]:
        """Mode name -> this autopilot's mode identity."""

    @abstractmethod
    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        """Mode name from HEARTBEAT.base_mode/custom_mode."""

    @abstractmethod
    def custom_mode(self, mode: str) -> int:
        """HEARTBEAT.custom_mode value of ``mode``."""

    @abstractmethod
    def set_mode_params(self, mode: str) -> tuple[float, float, float]:
        """MAV_CMD_DO_SET_MODE param1..param3 selecting ``mode``."""

    def _check_mode(self, mode: str) -> None:
        if mode not in self.modes:
            known = ", ".join(sorted(self.modes))
            raise ValueError(f"{self.name}: unknown mode {mode!r} (known: {known})")

    async def set_mode(self, link: Link, state: VehicleState, mode: str) -> None:
        """MAV_CMD_DO_SET_MODE, then wait until the heartbeat shows ``mode``."""
        self._check_mode(mode)
        self.require(state)
        await send_command(
            link, state, _mav.MAV_CMD_DO_SET_MODE, self.set_mode_params(mode), policy=self.policy
        )
        if not await wait_until(link.clock, lambda: state.mode == mode, MODE_CONFIRM_TIMEOUT):
            raise ModeChangeFailed(
                state.name, mode, f"accepted, but the heartbeat still says {state.mode}"
            )

    def require(self, state: VehicleState) -> None:
        """Raise ``WrongAutopilot`` unless ``state``'s heartbeat names this autopilot."""
        hb = state.heartbeat
        if hb is None:
            raise PreconditionFailed(state.name, "no heartbeat from the autopilot yet")
        if hb.autopilot != self.autopilot:
            raise WrongAutopilot(state.name, self.name, hb.autopilot_name)

    # -- procedures -----------------------------------------------------------------------------
    async def arm(self, link: Link, state: VehicleState, force: bool = False) -> None:
        await self._arm_disarm(link, state, True, force)

    async def disarm(self, link: Link, state: VehicleState, force: bool = False) -> None:
        await self._arm_disarm(link, state, False, force)

    async def _arm_disarm(self, link: Link, state: VehicleState, arm: bool, force: bool) -> None:
        self.require(state)
        params = (1.0 if arm else 0.0, float(FORCE_ARM_DISARM) if force else 0.0)
        await send_command(
            link, state, _mav.MAV_CMD_COMPONENT_ARM_DISARM, params, policy=self.policy
        )
        if not await wait_until(link.clock, lambda: state.armed == arm, MODE_CONFIRM_TIMEOUT):
            word = "armed" if arm else "disarmed"
            raise PreconditionFailed(state.name, f"accepted, but the heartbeat never showed {word}")

    @abstractmethod
    async def takeoff(
        self,
        link: Link,
        state: VehicleState,
        altitude: float | None,
        reference: TakeoffReference = "home",
    ) -> None:
        """Climb to ``altitude`` m above home, or above mean sea level with ``reference="amsl"``
        (``None``: the autopilot's default). Needs arming first (``arm``)."""

    async def takeoff_param7(
        self, link: Link, state: VehicleState, altitude: float, reference: TakeoffReference
    ) -> float:
        """NAV_TAKEOFF param7 for ``altitude`` (above home or AMSL) in this autopilot's convention.

        Home is asked for when the conversion needs it and it has not been heard yet.
        """
        if reference == "amsl" and self.takeoff_param7_amsl:
            return float(altitude)
        if reference == "home" and not self.takeoff_param7_amsl:
            return float(altitude)
        if state.home is None:
            await request_message(link, state, _mav.MAVLINK_MSG_ID_HOME_POSITION)
        if state.home is None:
            raise PreconditionFailed(state.name, "takeoff: home position unknown")
        home = state.home.altitude_amsl_m
        return home + float(altitude) if reference == "home" else float(altitude) - home

    @abstractmethod
    async def start_offboard(self, link: Link, state: VehicleState) -> None:
        """Hand control to our setpoint stream (PX4 OFFBOARD, ArduPilot GUIDED)."""

    @abstractmethod
    async def land(self, link: Link, state: VehicleState) -> None: ...

    @abstractmethod
    async def hold(self, link: Link, state: VehicleState) -> None:
        """Stop and hover in place under the autopilot's own control."""

    @abstractmethod
    async def return_to_launch(self, link: Link, state: VehicleState) -> None: ...

    def _require_armed(self, state: VehicleState, what: str) -> None:
        if not state.armed:
            raise PreconditionFailed(state.name, f"{what}: the vehicle is not armed (arm first)")


# --------------------------------------------------------------------------------------------
class Px4Strategy(AutopilotStrategy):
    """PX4: custom_mode packs main mode in byte 2 and sub mode in byte 3 (px4_custom_mode.h)."""

    autopilot = _mav.MAV_AUTOPILOT_PX4
    name = "px4"
    param_encoding = "bytewise"
    default_setpoint_timeout = 1.0
    setpoint_timeout_param = "COM_OF_LOSS_T"
    external_mode = "OFFBOARD"
    land_mode = "AUTO.LAND"
    takeoff_param7_amsl = True

    # PX4_CUSTOM_MAIN_MODE_*
    MAIN_MANUAL = 1
    MAIN_ALTCTL = 2
    MAIN_POSCTL = 3
    MAIN_AUTO = 4
    MAIN_ACRO = 5
    MAIN_OFFBOARD = 6
    MAIN_STABILIZED = 7
    # PX4_CUSTOM_SUB_MODE_AUTO_*
    SUB_AUTO_READY = 1
    SUB_AUTO_TAKEOFF = 2
    SUB_AUTO_LOITER = 3
    SUB_AUTO_MISSION = 4
    SUB_AUTO_RTL = 5
    SUB_AUTO_LAND = 6
    SUB_AUTO_PRECLAND = 9

    MODES: ClassVar[dict[str, tuple[int, int]]] = {
        "MANUAL": (MAIN_MANUAL, 0),
        "ALTCTL": (MAIN_ALTCTL, 0),
        "POSCTL": (MAIN_POSCTL, 0),
        "ACRO": (MAIN_ACRO, 0),
        "OFFBOARD": (MAIN_OFFBOARD, 0),
        "STABILIZED": (MAIN_STABILIZED, 0),
        "AUTO.READY": (MAIN_AUTO, SUB_AUTO_READY),
        "AUTO.TAKEOFF": (MAIN_AUTO, SUB_AUTO_TAKEOFF),
        "AUTO.LOITER": (MAIN_AUTO, SUB_AUTO_LOITER),
        "AUTO.MISSION": (MAIN_AUTO, SUB_AUTO_MISSION),
        "AUTO.RTL": (MAIN_AUTO, SUB_AUTO_RTL),
        "AUTO.LAND": (MAIN_AUTO, SUB_AUTO_LAND),
        "AUTO.PRECLAND": (MAIN_AUTO, SUB_AUTO_PRECLAND),
    }
    _BY_IDS: ClassVar[dict[tuple[int, int], str]] = {v: k for k, v in MODES.items()}

    @property
    def modes(self) -> Mapping[str, tuple[int, int]]:
        return self.MODES

    @staticmethod
    def pack(main: int, sub: int) -> int:
        return ((main & 0xFF) << 16) | ((sub & 0xFF) << 24)

    @staticmethod
    def unpack(custom_mode: int) -> tuple[int, int]:
        return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF

    def custom_mode(self, mode: str) -> int:
        self._check_mode(mode)
        return self.pack(*self.MODES[mode])

    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        if not base_mode & _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return "UNKNOWN"
        main, sub = self.unpack(custom_mode)
        if main != self.MAIN_AUTO:
            sub = 0  # only AUTO's sub mode is meaningful here; PX4 may leave others nonzero
        return self._BY_IDS.get((main, sub), f"PX4 main {main} sub {sub}")

    def set_mode_params(self, mode: str) -> tuple[float, float, float]:
        self._check_mode(mode)
        main, sub = self.MODES[mode]
        return float(_mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub)

    async def takeoff(
        self,
        link: Link,
        state: VehicleState,
        altitude: float | None,
        reference: TakeoffReference = "home",
    ) -> None:
        self.require(state)
        self._require_armed(state, "takeoff")
        if altitude is None:
            amsl = math.nan  # PX4 then climbs to MIS_TAKEOFF_ALT
        else:
            amsl = await self.takeoff_param7(link, state, altitude, reference)
        nan = math.nan
        await send_command(
            link,
            state,
            _mav.MAV_CMD_NAV_TAKEOFF,
            (nan, 0.0, 0.0, nan, nan, nan, amsl),
            policy=self.policy,
        )

    async def start_offboard(self, link: Link, state: VehicleState) -> None:
        self.require(state)
        clock = link.clock

        def streaming() -> bool:
            now = clock.now()
            return (
                state.setpoint_stream_age(now) >= PRESTREAM_S
                and state.setpoint_rate(now, PRESTREAM_S) >= PRESTREAM_MIN_HZ
            )

        if not await wait_until(clock, streaming, STREAM_WAIT_S):
            rate = state.setpoint_rate(clock.now(), PRESTREAM_S)
            raise PreconditionFailed(
                state.name,
                f"OFFBOARD needs our setpoint stream running >= {PRESTREAM_MIN_HZ:g} Hz for "
                f"{PRESTREAM_S:g} s first (now {rate:.1f} Hz)",
            )
        await self.set_mode(link, state, "OFFBOARD")

    async def land(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, "AUTO.LAND")

    async def hold(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, "AUTO.LOITER")

    async def return_to_launch(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, "AUTO.RTL")


# --------------------------------------------------------------------------------------------
class ArduPilotStrategy(AutopilotStrategy):
    """ArduPilot Copter: custom_mode is the mode number itself."""

    autopilot = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    name = "ardupilot"
    param_encoding = "c_cast"
    default_setpoint_timeout = 3.0
    setpoint_timeout_param = "GUID_TIMEOUT"
    external_mode = "GUIDED"
    land_mode = "LAND"
    takeoff_param7_amsl = False

    MODES: ClassVar[dict[str, int]] = {
        "STABILIZE": 0,
        "ACRO": 1,
        "ALT_HOLD": 2,
        "AUTO": 3,
        "GUIDED": 4,
        "LOITER": 5,
        "RTL": 6,
        "CIRCLE": 7,
        "LAND": 9,
        "DRIFT": 11,
        "SPORT": 13,
        "FLIP": 14,
        "AUTOTUNE": 15,
        "POSHOLD": 16,
        "BRAKE": 17,
        "THROW": 18,
        "AVOID_ADSB": 19,
        "GUIDED_NOGPS": 20,
        "SMART_RTL": 21,
    }
    _BY_NUM: ClassVar[dict[int, str]] = {v: k for k, v in MODES.items()}

    def __init__(self, policy: CommandPolicy | None = None, hold_mode: str = "BRAKE") -> None:
        super().__init__(policy)
        if hold_mode not in ("BRAKE", "LOITER"):
            raise ValueError(f"ardupilot hold_mode must be BRAKE or LOITER, got {hold_mode!r}")
        self.hold_mode = hold_mode

    @property
    def modes(self) -> Mapping[str, int]:
        return self.MODES

    def custom_mode(self, mode: str) -> int:
        self._check_mode(mode)
        return self.MODES[mode]

    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        if not base_mode & _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return "UNKNOWN"
        return self._BY_NUM.get(custom_mode, f"ArduPilot mode {custom_mode}")

    def set_mode_params(self, mode: str) -> tuple[float, float, float]:
        self._check_mode(mode)
        return float(_mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(self.MODES[mode]), 0.0

    async def arm(self, link: Link, state: VehicleState, force: bool = False) -> None:
        # GUIDED first: an ArduPilot takeoff is only taken in GUIDED, and arming there keeps
        # the sequence arm -> takeoff identical to PX4's for the caller.
        self.require(state)
        if state.mode != "GUIDED":
            await self.set_mode(link, state, "GUIDED")
        await super().arm(link, state, force)

    async def takeoff(
        self,
        link: Link,
        state: VehicleState,
        altitude: float | None,
        reference: TakeoffReference = "home",
    ) -> None:
        self.require(state)
        if state.mode != "GUIDED":
            await self.set_mode(link, state, "GUIDED")
        self._require_armed(state, "takeoff")
        if altitude is None:
            raise PreconditionFailed(state.name, "takeoff: ArduPilot needs an explicit altitude")
        relative = await self.takeoff_param7(link, state, altitude, reference)
        if not relative > 0:
            raise PreconditionFailed(
                state.name, f"takeoff: {relative:.2f} m above home is not a climb"
            )
        await send_command(
            link,
            state,
            _mav.MAV_CMD_NAV_TAKEOFF,
            (0.0, 0.0, 0.0, math.nan, 0.0, 0.0, relative),
            policy=self.policy,
        )

    async def start_offboard(self, link: Link, state: VehicleState) -> None:
        self.require(state)
        if state.mode != "GUIDED":
            await self.set_mode(link, state, "GUIDED")

    async def land(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, "LAND")

    async def hold(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, self.hold_mode)

    async def return_to_launch(self, link: Link, state: VehicleState) -> None:
        await self.set_mode(link, state, "RTL")


STRATEGIES: dict[int, type[AutopilotStrategy]] = {
    _mav.MAV_AUTOPILOT_PX4: Px4Strategy,
    _mav.MAV_AUTOPILOT_ARDUPILOTMEGA: ArduPilotStrategy,
}
"""HEARTBEAT.autopilot -> strategy class."""
STRATEGIES_BY_NAME: dict[str, type[AutopilotStrategy]] = {s.name: s for s in STRATEGIES.values()}
"""The mission file's ``autopilot:`` value -> strategy class."""


# --------------------------------------------------------------------------------------------
class UnknownStrategy(AutopilotStrategy):
    """An autopilot the GCS cannot fly (neither PX4 nor ArduPilot): the null object.

    Its telemetry still reads (modes by number, integer parameters C-cast, as MAVLink's default);
    every procedure raises ``WrongAutopilot`` naming the vehicle before a packet is sent.
    """

    name = "unknown"
    param_encoding = "c_cast"
    default_setpoint_timeout = 0.0
    """No setpoint stream is ever started, so none can time out."""
    setpoint_timeout_param = ""
    external_mode = ""
    """No mode of an unknown autopilot follows our setpoints (no decoded mode is empty)."""
    land_mode = ""
    takeoff_param7_amsl = False
    flyable = False

    def __init__(self, autopilot: int, policy: CommandPolicy | None = None) -> None:
        super().__init__(policy)
        self.autopilot = autopilot

    @property
    def modes(self) -> Mapping[str, Any]:
        return {}

    def decode_mode(self, base_mode: int, custom_mode: int) -> str:
        return f"custom {custom_mode}"

    def custom_mode(self, mode: str) -> NoReturn:
        raise ValueError(f"autopilot {self.autopilot}: no mode {mode!r} known (not PX4/ArduPilot)")

    def set_mode_params(self, mode: str) -> NoReturn:
        self.custom_mode(mode)

    def require(self, state: VehicleState) -> NoReturn:
        hb = state.heartbeat
        found = hb.autopilot_name if hb is not None else "nothing (no heartbeat yet)"
        raise WrongAutopilot(state.name, "px4 or ardupilot", found)

    async def refresh_setpoint_timeout(self, link: Link, state: VehicleState) -> float:
        self.require(state)

    async def set_mode(self, link: Link, state: VehicleState, mode: str) -> None:
        self.require(state)

    async def arm(self, link: Link, state: VehicleState, force: bool = False) -> None:
        self.require(state)

    async def disarm(self, link: Link, state: VehicleState, force: bool = False) -> None:
        self.require(state)

    async def takeoff(
        self,
        link: Link,
        state: VehicleState,
        altitude: float | None,
        reference: TakeoffReference = "home",
    ) -> None:
        self.require(state)

    async def start_offboard(self, link: Link, state: VehicleState) -> None:
        self.require(state)

    async def land(self, link: Link, state: VehicleState) -> None:
        self.require(state)

    async def hold(self, link: Link, state: VehicleState) -> None:
        self.require(state)

    async def return_to_launch(self, link: Link, state: VehicleState) -> None:
        self.require(state)


def strategy_for(autopilot: int) -> AutopilotStrategy:
    """A fresh strategy for a HEARTBEAT's ``autopilot`` field (``UnknownStrategy`` if we cannot
    fly it)."""
    cls = STRATEGIES.get(autopilot)
    return cls() if cls is not None else UnknownStrategy(autopilot)


def attach_strategy(state: VehicleState) -> AutopilotStrategy:
    """The strategy of the autopilot ``state``'s HEARTBEAT names, attached to ``state``.

    Called where a vehicle is validated, after its heartbeat is heard; the one attached earlier
    is kept while the heartbeat still names the same autopilot (it holds what was read from the
    vehicle, such as its setpoint timeout). ``PreconditionFailed`` before any heartbeat.
    """
    hb = state.heartbeat
    if hb is None:
        raise PreconditionFailed(state.name, "no heartbeat from the autopilot yet")
    current = state.strategy
    if isinstance(current, AutopilotStrategy) and current.autopilot == hb.autopilot:
        return current
    fresh = strategy_for(hb.autopilot)
    state.strategy = fresh
    return fresh
