"""ArduPilot Copter rules: mode numbers, GUIDED setpoints and GUID_TIMEOUT, relative takeoff, disarm.

Mode numbers are ArduCopter's ``Mode::Number`` values, kept in this one file.
"""

from __future__ import annotations

import math

from pymavlink import mavutil

from sitl.params import ARDUPILOT_PARAMS
from sitl.personality import BatteryLevel, Behaviour, Failsafe, Mode, Personality
from sitl.transport import PeerPolicy

_M = mavutil.mavlink

COPTER_MODE_STABILIZE = 0
COPTER_MODE_ACRO = 1
COPTER_MODE_ALT_HOLD = 2
COPTER_MODE_AUTO = 3
COPTER_MODE_GUIDED = 4
COPTER_MODE_LOITER = 5
COPTER_MODE_RTL = 6
COPTER_MODE_CIRCLE = 7
COPTER_MODE_LAND = 9
COPTER_MODE_POSHOLD = 16
COPTER_MODE_BRAKE = 17
COPTER_MODE_SMART_RTL = 21

MODES = (
    Mode("STABILIZE", COPTER_MODE_STABILIZE, Behaviour.IDLE, False),
    Mode("ACRO", COPTER_MODE_ACRO, Behaviour.IDLE, False),
    Mode("ALT_HOLD", COPTER_MODE_ALT_HOLD, Behaviour.IDLE, False),
    Mode("AUTO", COPTER_MODE_AUTO, Behaviour.HOLD),
    Mode("GUIDED", COPTER_MODE_GUIDED, Behaviour.EXTERNAL),
    Mode("LOITER", COPTER_MODE_LOITER, Behaviour.HOLD),
    Mode("RTL", COPTER_MODE_RTL, Behaviour.RTL),
    Mode("CIRCLE", COPTER_MODE_CIRCLE, Behaviour.HOLD),
    Mode("LAND", COPTER_MODE_LAND, Behaviour.LAND, False),
    Mode("POSHOLD", COPTER_MODE_POSHOLD, Behaviour.HOLD),
    Mode("BRAKE", COPTER_MODE_BRAKE, Behaviour.HOLD),
    Mode("SMART_RTL", COPTER_MODE_SMART_RTL, Behaviour.RTL),
)
_BY_NUMBER = {m.custom_mode: m for m in MODES}
_BY_NAME = {m.name: m for m in MODES}

# BATT_FS_LOW_ACT / BATT_FS_CRT_ACT / FS_EKF_ACTION values (SmartRTL is flown as RTL here;
# 6 Auto DO_LAND_START or RTL, 7 Brake or Land).
_BATT_ACTIONS = {1: Failsafe.LAND, 2: Failsafe.RTL, 3: Failsafe.RTL, 4: Failsafe.RTL}
_BATT_ACTIONS.update({5: Failsafe.TERMINATE, 6: Failsafe.RTL, 7: Failsafe.LAND})


class ArduPilotPersonality(Personality):
    """ArduCopter 4.5 behaviour as seen over MAVLink."""

    name = "ardupilot"
    autopilot = _M.MAV_AUTOPILOT_ARDUPILOTMEGA
    params = ARDUPILOT_PARAMS
    params_bytewise = False
    params_store_nonfinite = False
    # SYSID_THISMAV until 4.6; ArduCopter 4.7 (the recording) serves MAV_SYSID.
    sysid_param = "MAV_SYSID"
    refuse_result = _M.MAV_RESULT_FAILED
    # SITL's udpclient: port is a connect()ed socket (UARTDriver::_udp_start_client); a
    # UDP_SERVER port (AP_Networking) answers the last sender after 3 s of silence.
    udp_send_peer = PeerPolicy.CONNECTED
    udp_listen_peer = PeerPolicy.FOLLOW_AFTER_SILENCE
    # GCS_Signing.cpp accept_unsigned_callback: "always accept channel 0, assumed to be secure
    # channel" (USB on a flight controller; SITL's TCP 5760, the port simulated here).
    unsigned_ok_on_serial0 = True
    version = (4, 5, 7)

    def modes(self) -> tuple[Mode, ...]:
        return MODES

    def boot_mode(self) -> Mode:
        return _BY_NAME["STABILIZE"]

    def hold_mode(self) -> Mode:
        return _BY_NAME["LOITER"]

    def land_mode(self) -> Mode:
        return _BY_NAME["LAND"]

    def rtl_mode(self) -> Mode:
        return _BY_NAME["RTL"]

    def external_mode(self) -> Mode:
        return _BY_NAME["GUIDED"]

    def takeoff_mode(self) -> Mode | None:
        return None

    def mode_for_failsafe(self, action: Failsafe) -> Mode | None:
        # ArduPilot's "position" fallback without a position estimate is ALT_HOLD.
        if action is Failsafe.POSITION:
            return _BY_NAME["ALT_HOLD"]
        return super().mode_for_failsafe(action)

    def decode_mode(self, base_mode: int, custom_mode: int, custom_sub_mode: int) -> Mode | None:
        if not base_mode & _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return None
        return _BY_NUMBER.get(int(custom_mode))

    def decode_custom_mode(self, custom_mode: int) -> Mode | None:
        return _BY_NUMBER.get(int(custom_mode))

    def takeoff_altitude(
        self, param7: float, home_amsl: float, params: dict[str, float]
    ) -> float | None:
        # param7 is the altitude above home in metres; ArduPilot refuses a non-positive one.
        if not math.isfinite(param7) or param7 <= 0.0:
            return None
        return param7

    def setpoint_timeout(self, params: dict[str, float]) -> float:
        # ModeGuided::get_timeout_ms: MAX(GUID_TIMEOUT, 0.1) s (zero or negative: 0.1 s)
        return max(params["GUID_TIMEOUT"], 0.1)

    def setpoint_loss_action(self, params: dict[str, float]) -> Failsafe:
        return Failsafe.STOP

    def ev_in_use(self, params: dict[str, float]) -> bool:
        return int(params["VISO_TYPE"]) > 0 and int(params["EK3_SRC1_POSXY"]) == 6

    @property
    def external_can_takeoff(self) -> bool:
        return False

    @property
    def standby_until_airborne(self) -> bool:
        return True

    @property
    def answer_before_ack(self) -> bool:
        return False

    @property
    def origin_on_connect(self) -> bool:
        return True

    @property
    def home_has_attitude(self) -> bool:
        return False

    @property
    def accepts_origin_change(self) -> bool:
        return False

    @property
    def gps_fix_type(self) -> int:
        return _M.GPS_FIX_TYPE_RTK_FIXED

    @property
    def setpoint_timeout_needs_motion(self) -> bool:
        return True

    def disarm_after_land_s(self, params: dict[str, float], landing_mode: bool) -> float:
        # LAND mode disarms on touchdown; elsewhere the DISARM_DELAY idle timer applies.
        return 0.01 if landing_mode else params["DISARM_DELAY"]

    def ev_loss_action(self, params: dict[str, float]) -> Failsafe:
        # FS_EKF_ACTION: 1 Land, 2 AltHold, 3 Land even in Stabilize.
        return Failsafe.POSITION if int(params["FS_EKF_ACTION"]) == 2 else Failsafe.LAND

    def geofence(self, params: dict[str, float]) -> tuple[float, float, Failsafe]:
        if int(params["FENCE_ENABLE"]) == 0:
            return (0.0, 0.0, Failsafe.NONE)
        kinds = int(params["FENCE_TYPE"])  # bit 0 max altitude, bit 1 circle
        # FENCE_ACTION: 0 report, 1 RTL or Land, 2 Land, 3 SmartRTL/RTL, 4 Brake, 5 SmartRTL/Land.
        act = {1: Failsafe.RTL, 2: Failsafe.LAND, 3: Failsafe.RTL, 4: Failsafe.HOLD}
        act[5] = Failsafe.RTL
        return (
            params["FENCE_RADIUS"] if kinds & 2 else 0.0,
            params["FENCE_ALT_MAX"] if kinds & 1 else 0.0,
            act.get(int(params["FENCE_ACTION"]), Failsafe.NONE),
        )

    def gcs_loss(self, params: dict[str, float]) -> tuple[float, Failsafe]:
        # FS_GCS_ENABLE: 0 disabled, 1 RTL, 2 continue mission else RTL, 3 SmartRTL, 5 Land.
        act = {1: Failsafe.RTL, 2: Failsafe.RTL, 3: Failsafe.RTL, 4: Failsafe.RTL}
        act[5] = Failsafe.LAND
        return (params["FS_GCS_TIMEOUT"], act.get(int(params["FS_GCS_ENABLE"]), Failsafe.NONE))

    def disarm_if_idle_s(self, params: dict[str, float]) -> float:
        return params["DISARM_DELAY"]

    def pilot_mode(self) -> Mode:
        return self.hold_mode()

    def stick_override(self, mode: Mode, params: dict[str, float]) -> bool:
        return False  # Guided ignores the sticks; the pilot takes over with the mode switch

    def rc_loss(self, mode: Mode, params: dict[str, float]) -> tuple[float, Failsafe]:
        if mode.behaviour is Behaviour.EXTERNAL and int(params["FS_OPTIONS"]) & 4:
            return (0.0, Failsafe.NONE)
        act = {1: Failsafe.RTL, 3: Failsafe.LAND, 4: Failsafe.RTL, 5: Failsafe.LAND}
        act[6] = Failsafe.RTL
        act[7] = Failsafe.LAND
        return (1.0, act.get(int(params["FS_THR_ENABLE"]), Failsafe.NONE))  # RC_FS_TIMEOUT 1 s

    def battery_level(
        self, fraction: float, voltage: float, consumed_mah: float, params: dict[str, float]
    ) -> BatteryLevel:
        # AP_BattMonitor: a level is reached by voltage or by the mAh left of BATT_CAPACITY,
        # each threshold 0 = off; no monitor, no failsafe. (The firmware waits BATT_LOW_TIMER,
        # 10 s, on a low voltage; here it acts at once.)
        if int(params["BATT_MONITOR"]) == 0:
            return BatteryLevel.NONE
        left = params["BATT_CAPACITY"] - consumed_mah

        def below(volt: str, mah: str) -> bool:
            v, m = params[volt], params[mah]
            return (v > 0 and voltage < v) or (m > 0 and left < m)

        if below("BATT_CRT_VOLT", "BATT_CRT_MAH"):
            return BatteryLevel.CRITICAL
        if below("BATT_LOW_VOLT", "BATT_LOW_MAH"):
            return BatteryLevel.LOW
        return BatteryLevel.NONE

    def battery_action(self, level: BatteryLevel, params: dict[str, float]) -> Failsafe:
        key = {BatteryLevel.LOW: "BATT_FS_LOW_ACT", BatteryLevel.CRITICAL: "BATT_FS_CRT_ACT"}
        if level not in key:
            return Failsafe.NONE
        return _BATT_ACTIONS.get(int(params[key[level]]), Failsafe.NONE)

    def takeoff_allowed(self, armed: bool, mode: Mode) -> bool:
        return armed and mode.behaviour is Behaviour.EXTERNAL

    def rtl_altitude(self, params: dict[str, float]) -> float:
        return params["RTL_ALT"] / 100.0

    def land_speed(self, params: dict[str, float]) -> float:
        return params["LAND_SPEED"] / 100.0
