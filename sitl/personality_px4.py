"""PX4 rules: custom main/sub mode encoding, OFFBOARD entry and loss, takeoff in AMSL, auto-disarm.

PX4 packs its mode into HEARTBEAT.custom_mode as ``main << 16 | sub << 24``; the main and sub
mode numbers below are PX4's own (px4_custom_mode.h), kept in this one file.
"""

from __future__ import annotations

import math

from pymavlink import mavutil

from sitl.params import PX4_PARAMS, float32
from sitl.personality import BatteryLevel, Behaviour, Failsafe, Mode, Personality
from sitl.transport import PeerPolicy

_M = mavutil.mavlink

PX4_CUSTOM_MAIN_MODE_MANUAL = 1
PX4_CUSTOM_MAIN_MODE_ALTCTL = 2
PX4_CUSTOM_MAIN_MODE_POSCTL = 3
PX4_CUSTOM_MAIN_MODE_AUTO = 4
PX4_CUSTOM_MAIN_MODE_ACRO = 5
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
PX4_CUSTOM_MAIN_MODE_STABILIZED = 7

PX4_CUSTOM_SUB_MODE_AUTO_READY = 1
PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF = 2
PX4_CUSTOM_SUB_MODE_AUTO_LOITER = 3
PX4_CUSTOM_SUB_MODE_AUTO_MISSION = 4
PX4_CUSTOM_SUB_MODE_AUTO_RTL = 5
PX4_CUSTOM_SUB_MODE_AUTO_LAND = 6

# COM_OBL_RC_ACT values.
_OBL_ACTIONS = {
    0: Failsafe.POSITION,
    1: Failsafe.POSITION,  # Altitude mode: no RC is simulated, so sticks are centred
    2: Failsafe.POSITION,  # Manual: idem
    3: Failsafe.RTL,
    4: Failsafe.LAND,
    5: Failsafe.HOLD,
    6: Failsafe.TERMINATE,
    7: Failsafe.DISARM,
}


_U64 = 1 << 64
_I64_MIN = -(1 << 63)


def _cvttss2si64(x: float) -> int:
    """x86-64's float -> int64 truncation: out of range, NaN or infinite gives INT64_MIN."""
    if not math.isfinite(x) or not _I64_MIN <= x < -_I64_MIN:
        return _I64_MIN
    return math.trunc(x)


def px4_loss_window_us(com_of_loss_t: float) -> int:
    """``static_cast<hrt_abstime>(COM_OF_LOSS_T * 1_s)`` as PX4 SITL (gcc, x86-64) computes it.

    The product is a float32 (1e38 * 1e6 overflows to an infinity); gcc converts a float to
    uint64 with one signed conversion below 2^63 and a subtract-and-flip above it. So a NaN,
    -1e38 (-inf) or any negative huge value gives 2^63 us (the setpoint never goes stale: no
    offboard loss, ever), +1e38 or inf gives 0 and a small negative value wraps to just under
    2^64 (the setpoint is stale at once: OFFBOARD refused). The C++ cast is undefined
    behaviour there, so hardware (ARM, which saturates) may differ: ``gcs check`` fails such
    values before a flight.
    """
    x = float32(float32(com_of_loss_t) * 1e6)
    two63 = float(1 << 63)
    if x >= two63:  # comiss/jnb: taken only for ordered values >= 2^63
        return (_cvttss2si64(float32(x - two63)) % _U64) ^ (1 << 63)
    return _cvttss2si64(x) % _U64


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT.custom_mode for a PX4 main/sub mode."""
    return (main << 16) | (sub << 24)


def _mode(name: str, main: int, sub: int, b: Behaviour, needs_position: bool = True) -> Mode:
    return Mode(name, px4_custom_mode(main, sub), b, needs_position)


_AUTO = PX4_CUSTOM_MAIN_MODE_AUTO
MODES = (
    _mode("MANUAL", PX4_CUSTOM_MAIN_MODE_MANUAL, 0, Behaviour.IDLE, False),
    _mode("STABILIZED", PX4_CUSTOM_MAIN_MODE_STABILIZED, 0, Behaviour.IDLE, False),
    _mode("ACRO", PX4_CUSTOM_MAIN_MODE_ACRO, 0, Behaviour.IDLE, False),
    _mode("ALTCTL", PX4_CUSTOM_MAIN_MODE_ALTCTL, 0, Behaviour.IDLE, False),
    _mode("POSCTL", PX4_CUSTOM_MAIN_MODE_POSCTL, 0, Behaviour.HOLD),
    _mode("OFFBOARD", PX4_CUSTOM_MAIN_MODE_OFFBOARD, 0, Behaviour.EXTERNAL),
    _mode("AUTO_READY", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_READY, Behaviour.HOLD),
    _mode("AUTO_TAKEOFF", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF, Behaviour.TAKEOFF),
    _mode("AUTO_LOITER", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER, Behaviour.HOLD),
    _mode("AUTO_MISSION", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_MISSION, Behaviour.HOLD),
    _mode("AUTO_RTL", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_RTL, Behaviour.RTL),
    _mode("AUTO_LAND", _AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LAND, Behaviour.LAND, False),
)
_BY_CUSTOM = {m.custom_mode: m for m in MODES}
_BY_NAME = {m.name: m for m in MODES}
# The two requests PX4 answers when broadcast (evaluate_target_ok).
_BROADCAST_COMMANDS = frozenset(
    {_M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, _M.MAV_CMD_REQUEST_PROTOCOL_VERSION}
)


class PX4Personality(Personality):
    """PX4 v1.14 multicopter behaviour as seen over MAVLink."""

    name = "px4"
    autopilot = _M.MAV_AUTOPILOT_PX4
    params = PX4_PARAMS
    params_bytewise = True
    params_store_nonfinite = True
    sysid_param = "MAV_SYS_ID"
    refuse_result = _M.MAV_RESULT_TEMPORARILY_REJECTED
    # mavlink_receiver.cpp: the first datagram's sender becomes the partner for good (the
    # configured -o port until then); datagrams from anyone are parsed.
    udp_send_peer = PeerPolicy.PIN_FIRST
    udp_listen_peer = PeerPolicy.PIN_FIRST
    version = (1, 14, 3)

    @property
    def broadcast_commands(self) -> frozenset[int] | None:
        return _BROADCAST_COMMANDS

    @property
    def external_needs_stream(self) -> bool:
        return True

    @property
    def external_entry_clears_setpoint(self) -> bool:
        return False

    @property
    def setpoints_in_any_mode(self) -> bool:
        return True

    @property
    def home_on_arm(self) -> bool:
        return True

    @property
    def timesync_request_period_s(self) -> float | None:
        return 0.1

    @property
    def takeoff_ends_in_hold(self) -> bool:
        return True

    def modes(self) -> tuple[Mode, ...]:
        return MODES

    def boot_mode(self) -> Mode:
        return _BY_NAME["AUTO_LOITER"]

    def hold_mode(self) -> Mode:
        return _BY_NAME["AUTO_LOITER"]

    def position_mode(self) -> Mode:
        return _BY_NAME["POSCTL"]

    def land_mode(self) -> Mode:
        return _BY_NAME["AUTO_LAND"]

    def rtl_mode(self) -> Mode:
        return _BY_NAME["AUTO_RTL"]

    def external_mode(self) -> Mode:
        return _BY_NAME["OFFBOARD"]

    def takeoff_mode(self) -> Mode | None:
        return _BY_NAME["AUTO_TAKEOFF"]

    def mode_for_failsafe(self, action: Failsafe) -> Mode | None:
        if action is Failsafe.POSITION:
            return self.position_mode()
        return super().mode_for_failsafe(action)

    def decode_mode(self, base_mode: int, custom_mode: int, custom_sub_mode: int) -> Mode | None:
        if not base_mode & _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return None
        main = int(custom_mode)
        sub = int(custom_sub_mode)
        if main == _AUTO and sub == 0:
            sub = PX4_CUSTOM_SUB_MODE_AUTO_LOITER
        if main != _AUTO:
            sub = 0
        return _BY_CUSTOM.get(px4_custom_mode(main, sub))

    def decode_custom_mode(self, custom_mode: int) -> Mode | None:
        """SET_MODE carries the packed 32-bit form."""
        main = (custom_mode >> 16) & 0xFF
        sub = (custom_mode >> 24) & 0xFF
        return self.decode_mode(_M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def takeoff_altitude(
        self, param7: float, home_amsl: float, params: dict[str, float]
    ) -> float | None:
        # param7 is AMSL; NaN (or below home) means "use MIS_TAKEOFF_ALT above home".
        if math.isfinite(param7) and param7 - home_amsl > 0.0:
            return param7 - home_amsl
        return params["MIS_TAKEOFF_ALT"]

    def setpoint_timeout(self, params: dict[str, float]) -> float:
        return params["COM_OF_LOSS_T"]

    def setpoint_fresh(self, sent_s: float, now_s: float, params: dict[str, float]) -> bool:
        # offboardCheck.cpp: now < timestamp + static_cast<hrt_abstime>(COM_OF_LOSS_T * 1_s),
        # in microseconds since boot, unsigned 64-bit (so a huge window wraps round).
        window = px4_loss_window_us(params["COM_OF_LOSS_T"])
        sent_us, now_us = int(sent_s * 1e6), int(now_s * 1e6)
        return now_us < (sent_us + window) % _U64

    def setpoint_loss_action(self, params: dict[str, float]) -> Failsafe:
        return _OBL_ACTIONS.get(int(params["COM_OBL_RC_ACT"]), Failsafe.POSITION)

    def ev_in_use(self, params: dict[str, float]) -> bool:
        return bool(int(params["EKF2_EV_CTRL"]) & 1)

    def disarm_after_land_s(self, params: dict[str, float], landing_mode: bool) -> float:
        return params["COM_DISARM_LAND"]

    def geofence(self, params: dict[str, float]) -> tuple[float, float, Failsafe]:
        # GF_ACTION: 0 none, 1 warning, 2 Hold, 3 Return, 4 Terminate, 5 Land.
        act = {2: Failsafe.HOLD, 3: Failsafe.RTL, 4: Failsafe.TERMINATE, 5: Failsafe.LAND}
        action = act.get(int(params["GF_ACTION"]), Failsafe.NONE)
        return (params["GF_MAX_HOR_DIST"], params["GF_MAX_VER_DIST"], action)

    def gcs_loss(self, params: dict[str, float]) -> tuple[float, Failsafe]:
        # NAV_DLL_ACT: 0 disabled, 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Lockdown.
        act = {1: Failsafe.HOLD, 2: Failsafe.RTL, 3: Failsafe.LAND, 5: Failsafe.TERMINATE}
        act[6] = Failsafe.DISARM
        return (params["COM_DL_LOSS_T"], act.get(int(params["NAV_DLL_ACT"]), Failsafe.NONE))

    def disarm_if_idle_s(self, params: dict[str, float]) -> float:
        return params["COM_DISARM_PRFLT"]

    def pilot_mode(self) -> Mode:
        return self.position_mode()

    def stick_override(self, mode: Mode, params: dict[str, float]) -> bool:
        bit = 2 if mode.behaviour is Behaviour.EXTERNAL else 1  # COM_RC_OVERRIDE
        return bool(int(params["COM_RC_OVERRIDE"]) & bit)

    def rc_loss(self, mode: Mode, params: dict[str, float]) -> tuple[float, Failsafe]:
        if int(params["COM_RC_IN_MODE"]) in (1, 4):  # MAVLink only / manual control off
            return (0.0, Failsafe.NONE)
        if mode.behaviour is Behaviour.EXTERNAL and int(params["COM_RCL_EXCEPT"]) & 4:
            return (0.0, Failsafe.NONE)
        act = {1: Failsafe.HOLD, 2: Failsafe.RTL, 3: Failsafe.LAND, 5: Failsafe.TERMINATE}
        act[6] = Failsafe.DISARM
        return (params["COM_RC_LOSS_T"], act.get(int(params["NAV_RCL_ACT"]), Failsafe.NONE))

    def battery_level(
        self, fraction: float, voltage: float, consumed_mah: float, params: dict[str, float]
    ) -> BatteryLevel:
        if fraction < params["BAT_EMERGEN_THR"]:
            return BatteryLevel.EMERGENCY
        if fraction < params["BAT_CRIT_THR"]:
            return BatteryLevel.CRITICAL
        if fraction < params["BAT_LOW_THR"]:
            return BatteryLevel.LOW
        return BatteryLevel.NONE

    def battery_action(self, level: BatteryLevel, params: dict[str, float]) -> Failsafe:
        # commander's fromBatteryWarningActParam: low only warns; COM_LOW_BAT_ACT 0 Warning,
        # 1 Return, 2 Land, 3 Return at critical and Land at emergency
        act = int(params["COM_LOW_BAT_ACT"])
        if level is BatteryLevel.CRITICAL:
            return {1: Failsafe.RTL, 2: Failsafe.LAND, 3: Failsafe.RTL}.get(act, Failsafe.NONE)
        if level is BatteryLevel.EMERGENCY:
            return {1: Failsafe.RTL, 2: Failsafe.LAND, 3: Failsafe.LAND}.get(act, Failsafe.NONE)
        return Failsafe.NONE

    def takeoff_allowed(self, armed: bool, mode: Mode) -> bool:
        return True

    def rtl_altitude(self, params: dict[str, float]) -> float:
        return params["RTL_RETURN_ALT"]

    def land_speed(self, params: dict[str, float]) -> float:
        return params["MPC_LAND_SPEED"]
