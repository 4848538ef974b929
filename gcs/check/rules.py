"""The autopilot parameter rules ``gcs check`` audits, kept as one table of data.

Each ``Rule`` says, for one autopilot and one parameter: the condition the mission needs
(``equals``, ``one_of``, ``none_of``, ``range``, ``bits_set``, ``bits_clear``), how bad a
violation is (``fail`` stops ``gcs fly``, ``warn`` is shown), one line of why an operator
should care, the value ``--fix`` writes, and which missions it applies to (``always``,
``mocap``/``gps`` by pose source, ``indoor``/``outdoor`` by site, ``no_rc`` when no safety
pilot's transmitter is bound, ``rc`` when one is, ``rc_indoor`` when one is and the site is
indoors). Several rules may name the same parameter (a hard limit and
a recommendation); the audit reports the worst.

Values that depend on the mission (the vehicle's system id, a fence sized to the arena) are
written ``Ref("name")`` and resolved from the mission context at evaluation time.

Sources for meanings, values and defaults: PX4 parameter reference
(``commander_params.yaml``, ``ekf2/params_*.yaml``, ``navigator/geofence_params.yaml``) and
ArduPilot Copter parameter docs (``ArduCopter/Parameters.cpp``, ``AC_Fence``,
``AP_NavEKF_Source``, ``AP_VisualOdom``). Defaults quoted in ``why`` are those of current
releases (PX4 1.15/1.16, Copter 4.5/4.6).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

Autopilot = Literal["px4", "ardupilot"]
Severity = Literal["fail", "warn"]
Kind = Literal["equals", "one_of", "none_of", "range", "bits_set", "bits_clear"]
Applies = Literal["always", "mocap", "gps", "indoor", "outdoor", "no_rc", "rc", "rc_indoor"]

APPLIES: tuple[Applies, ...] = (
    "always",
    "mocap",
    "gps",
    "indoor",
    "outdoor",
    "no_rc",
    "rc",
    "rc_indoor",
)


@dataclass(frozen=True)
class Ref:
    """A value taken from the mission context (``sysid``, ``fence_radius_m``...)."""

    name: str

    def __str__(self) -> str:
        return self.name


Value = float | Ref


def resolve(v: Value, refs: Mapping[str, float]) -> float:
    """The number ``v`` stands for; a ``Ref`` missing from ``refs`` is a programming error."""
    if isinstance(v, Ref):
        if v.name not in refs:
            raise KeyError(f"rule refers to {v.name!r}, which the mission context does not define")
        return float(refs[v.name])
    return float(v)


@dataclass(frozen=True)
class Rule:
    """One condition on one autopilot parameter."""

    autopilot: Autopilot
    param: str
    kind: Kind
    severity: Severity
    why: str
    values: tuple[Value, ...] = ()  # equals: one value; one_of / none_of: the set
    lo: Value = -math.inf  # range bounds, inclusive
    hi: Value = math.inf
    mask: int = 0  # bits_set / bits_clear
    fix: Value | None = None  # None: derived (set/clear the bits, the only value, the bound)
    applies: Applies = "always"
    unless: tuple[float, ...] = ()  # values for which this rule does not speak (e.g. 0 = off)
    aliases: tuple[str, ...] = ()  # other names of the same parameter in other releases
    reboot: bool = False  # a change takes effect after a reboot
    labels: Mapping[int, str] = field(default_factory=dict)  # value names for the table

    def __post_init__(self) -> None:
        if self.kind == "equals" and len(self.values) != 1:
            raise ValueError(f"{self.param}: 'equals' takes exactly one value")
        if self.kind in ("one_of", "none_of") and not self.values:
            raise ValueError(f"{self.param}: {self.kind!r} needs at least one value")
        if self.kind in ("bits_set", "bits_clear") and self.mask <= 0:
            raise ValueError(f"{self.param}: {self.kind!r} needs a positive mask")
        if self.kind == "none_of" and self.fix is None:
            raise ValueError(f"{self.param}: 'none_of' cannot derive a fix; give one")
        if self.applies not in APPLIES:
            raise ValueError(f"{self.param}: unknown 'applies' {self.applies!r}")

    @property
    def names(self) -> tuple[str, ...]:
        return (self.param, *self.aliases)


# -- value names used in the table (for messages, not for logic) ----------------------------

PX4_OBL_ACT = {
    0: "Position",
    1: "Altitude",
    2: "Stabilized",
    3: "Return",
    4: "Land",
    5: "Hold",
    6: "Terminate",
    7: "Disarm",
}
PX4_DLL_ACT = {0: "Disabled", 1: "Hold", 2: "Return", 3: "Land", 5: "Terminate", 6: "Disarm"}
# NAV_RCL_ACT has no 0 (Disabled), unlike NAV_DLL_ACT; 7 is "Hold mode (no failsafe)"
PX4_RCL_ACT = {
    1: "Hold",
    2: "Return",
    3: "Land",
    5: "Terminate",
    6: "Disarm",
    7: "Hold, no failsafe",
}
PX4_GF_ACTION = {0: "None", 1: "Warning", 2: "Hold", 3: "Return", 4: "Terminate", 5: "Land"}
PX4_HGT_REF = {0: "Baro", 1: "GPS", 2: "Range", 3: "Vision"}
PX4_RC_IN_MODE = {
    0: "RC only",
    1: "MAVLink only",
    2: "RC or MAVLink with fallback",
    3: "RC or MAVLink keep first",
    4: "Disable manual control",
}
AP_SRC_XY = {0: "None", 3: "GPS", 4: "Beacon", 5: "OpticalFlow", 6: "ExternalNav"}
AP_SRC_Z = {0: "None", 1: "Baro", 2: "RangeFinder", 3: "GPS", 4: "Beacon", 6: "ExternalNav"}
AP_SRC_YAW = {0: "None", 1: "Compass", 2: "GPS", 3: "GPS+Compass", 6: "ExternalNav", 8: "GSF"}
AP_VISO = {0: "None", 1: "MAVLink", 2: "IntelT265", 3: "VOXL"}
PX4_LOW_BAT_ACT = {0: "Warning", 2: "Land", 3: "Return at critical, Land at emergency"}
AP_BATT_FS = {
    0: "None",
    1: "Land",
    2: "RTL",
    3: "SmartRTL or RTL",
    4: "SmartRTL or Land",
    5: "Terminate",
    6: "Auto DO_LAND_START or RTL",
    7: "Brake or Land",
}
AP_BATT_MONITOR = {0: "Disabled", 3: "Analog voltage only", 4: "Analog voltage and current"}
AP_FS_GCS = {
    0: "Disabled",
    1: "RTL",
    2: "RTL or continue",
    3: "SmartRTL or RTL",
    4: "SmartRTL or Land",
    5: "Land",
    6: "Auto DO_LAND_START or RTL",
    7: "Brake or Land",
}
AP_FS_THR = {
    0: "Disabled",
    1: "RTL",
    3: "Land",
    4: "SmartRTL or RTL",
    5: "SmartRTL or Land",
    6: "Auto DO_LAND_START or RTL",
    7: "Brake or Land",
}
AP_FENCE_ACTION = {
    0: "Report only",
    1: "RTL or Land",
    2: "Always Land",
    3: "SmartRTL or RTL or Land",
    4: "Brake or Land",
    5: "SmartRTL or Land",
}

# Bit masks, named after the parameter documentation.
EV_HPOS, EV_VPOS, EV_VEL, EV_YAW = 1 << 0, 1 << 1, 1 << 2, 1 << 3  # EKF2_EV_CTRL
GPS_LONLAT, GPS_ALT, GPS_VEL = 1 << 0, 1 << 1, 1 << 2  # EKF2_GPS_CTRL
RCL_EXCEPT_OFFBOARD = 1 << 2  # COM_RCL_EXCEPT bit 2
RC_OVERRIDE_OFFBOARD = 1 << 1  # COM_RC_OVERRIDE bit 1
FENCE_TYPE_ALT_MAX, FENCE_TYPE_CIRCLE = 1 << 0, 1 << 1  # ArduPilot FENCE_TYPE

SYSID = Ref("sysid")
FENCE_RADIUS = Ref("fence_radius_m")  # farthest arena corner from the vehicle's start + margin
FENCE_RADIUS_MAX = Ref("fence_radius_max_m")
FENCE_ALT = Ref("fence_alt_m")  # the arena ceiling + margin
FENCE_ALT_MAX = Ref("fence_alt_max_m")
CEILING = Ref("ceiling_m")
# battery numbers (gcs.check.battery): the pack, and fractions of it the mission needs
PACK_CELLS = Ref("pack_cells")
PACK_MAH = Ref("pack_capacity_mah")
BAT_RESERVE = Ref("bat_reserve_frac")  # a landing from mission altitude plus a reserve
BAT_END = Ref("bat_end_frac")  # left in a full pack when the mission is flown
BAT_GCS_LAND = Ref("bat_gcs_land_frac")  # where the GCS lands the vehicle itself
BAT_RESERVE_MAH = Ref("bat_reserve_mah")
BAT_END_MAH = Ref("bat_end_mah")
BATT_LOW_V = Ref("batt_low_volt")
BATT_CRT_V = Ref("batt_crt_volt")
BATT_V_MIN = Ref("batt_volt_min")
BATT_V_MAX = Ref("batt_volt_max")

# measured by ``gcs check`` (``gcs.check.vision_delay``), not taken from the mission file: a rule
# naming one is not applied to a vehicle it could not measure
EV_DELAY = Ref("ev_delay_ms")  # the delay the autopilot should assume
EV_DELAY_LO = Ref("ev_delay_lo_ms")
EV_DELAY_HI = Ref("ev_delay_hi_ms")
MEASURED_REFS = frozenset({EV_DELAY.name, EV_DELAY_LO.name, EV_DELAY_HI.name})

_RTL_INDOORS = (
    "climbs to the return altitude (tens of metres by default): indoors that is the ceiling"
)

PX4_RULES: tuple[Rule, ...] = (
    # -- offboard loss: what the vehicle does when the GCS stops streaming setpoints ---------
    Rule(
        "px4",
        "COM_OF_LOSS_T",
        "range",
        "fail",
        "seconds without setpoints before the offboard-loss action; long = flies on the last "
        "velocity, too short = trips on network jitter",
        lo=0.1,
        hi=2.0,
        fix=1.0,
    ),
    Rule(
        "px4",
        "COM_OF_LOSS_T",
        "range",
        "warn",
        "the swarm flies metres from walls and each other: 0.3-1 s bounds the drift on the "
        "last velocity setpoint (default 1 s)",
        lo=0.3,
        hi=1.0,
        fix=1.0,
    ),
    Rule(
        "px4",
        "COM_OBL_RC_ACT",
        "one_of",
        "fail",
        "offboard-loss action: Position/Altitude/Stabilized need a pilot on the sticks "
        "(default 0 = Position), Terminate/Disarm drop the vehicle",
        values=(3, 4, 5),
        fix=4,
        labels=PX4_OBL_ACT,
    ),
    Rule(
        "px4",
        "COM_OBL_RC_ACT",
        "none_of",
        "fail",
        f"offboard-loss action Return {_RTL_INDOORS}",
        values=(3,),
        fix=4,
        applies="indoor",
        labels=PX4_OBL_ACT,
    ),
    Rule(
        "px4",
        "COM_OBL_RC_ACT",
        "equals",
        "warn",
        "Land is the predictable end when the GCS is gone; Hold hovers until the battery failsafe",
        values=(4,),
        labels=PX4_OBL_ACT,
    ),
    # -- flying with no RC transmitter ------------------------------------------------------
    Rule(
        "px4",
        "COM_RC_IN_MODE",
        "equals",
        "fail",
        "no RC transmitter in this mission: PX4 must not expect stick input (4 = disable manual "
        "control), else it refuses to arm or fires the RC-loss failsafe (default 3)",
        values=(4,),
        applies="no_rc",
        labels=PX4_RC_IN_MODE,
    ),
    Rule(
        "px4",
        "COM_RCL_EXCEPT",
        "bits_set",
        "fail",
        "bit 2 (Offboard) must be set so a missing RC does not trigger the RC-loss failsafe in "
        "offboard (default 0)",
        mask=RCL_EXCEPT_OFFBOARD,
        applies="no_rc",
    ),
    # -- flying with a safety pilot's transmitter (the mission's rc: section) ----------------
    Rule(
        "px4",
        "COM_RC_IN_MODE",
        "none_of",
        "fail",
        "a safety pilot flies this mission: 1 (MAVLink only) and 4 (manual control disabled) "
        "ignore the transmitter, so the pilot cannot take over (0 = RC only)",
        values=(1, 4),
        fix=0,
        applies="rc",
        labels=PX4_RC_IN_MODE,
    ),
    Rule(
        "px4",
        "COM_RC_OVERRIDE",
        "bits_set",
        "warn",
        "bit 1 lets the pilot's sticks take over in Offboard (default 1: auto modes only); "
        "without it only the mode switch does",
        mask=RC_OVERRIDE_OFFBOARD,
        applies="rc",
    ),
    Rule(
        "px4",
        "NAV_RCL_ACT",
        "none_of",
        "fail",
        "RC-loss action Terminate/Disarm drops the vehicle when the transmitter fades",
        values=(5, 6),
        fix=3,
        applies="rc",
        labels=PX4_RCL_ACT,
    ),
    Rule(
        "px4",
        "NAV_RCL_ACT",
        "none_of",
        "fail",
        f"RC-loss action Return (default 2) {_RTL_INDOORS}",
        values=(2,),
        fix=3,
        applies="rc_indoor",
        labels=PX4_RCL_ACT,
    ),
    # -- GCS link loss ---------------------------------------------------------------------
    Rule(
        "px4",
        "NAV_DLL_ACT",
        "none_of",
        "fail",
        "GCS-loss action Terminate/Disarm drops the vehicle out of the air",
        values=(5, 6),
        fix=3,
        labels=PX4_DLL_ACT,
    ),
    Rule(
        "px4",
        "NAV_DLL_ACT",
        "none_of",
        "fail",
        f"GCS-loss action Return {_RTL_INDOORS}",
        values=(2,),
        fix=3,
        applies="indoor",
        labels=PX4_DLL_ACT,
    ),
    Rule(
        "px4",
        "NAV_DLL_ACT",
        "none_of",
        "warn",
        "GCS-loss action disabled (default 0): outside offboard (takeoff, hold) a vehicle that "
        "loses the GCS hovers until its battery runs out",
        values=(0,),
        fix=3,
        labels=PX4_DLL_ACT,
    ),
    # -- estimator: external vision from mocap, or GPS --------------------------------------
    Rule(
        "px4",
        "EKF2_EV_CTRL",
        "bits_set",
        "fail",
        "mocap mission: EKF2 must fuse external-vision horizontal (bit 0) and vertical (bit 1) "
        "position, or it has no position indoors",
        mask=EV_HPOS | EV_VPOS,
        applies="mocap",
    ),
    Rule(
        "px4",
        "EKF2_EV_CTRL",
        "bits_set",
        "warn",
        "mocap mission: fuse external-vision yaw (bit 3); indoors the magnetometer disagrees with "
        "the mocap frame and velocity setpoints come out rotated",
        mask=EV_YAW,
        applies="mocap",
    ),
    Rule(
        "px4",
        "EKF2_HGT_REF",
        "equals",
        "fail",
        "mocap mission: height must come from vision (3); baro or GPS height drifts against the "
        "mocap altitudes the mission flies (default 1 = GPS)",
        values=(3,),
        applies="mocap",
        reboot=True,
        labels=PX4_HGT_REF,
    ),
    Rule(
        "px4",
        "EKF2_GPS_CTRL",
        "equals",
        "warn",
        "mocap mission: indoors GPS has no fix or a reflected one; fusing it beside vision makes "
        "the estimate jump (default 7)",
        values=(0,),
        applies="mocap",
    ),
    Rule(
        "px4",
        "EKF2_GPS_CTRL",
        "bits_set",
        "fail",
        "GPS mission: EKF2 must fuse GPS position (bit 0) and velocity (bit 2)",
        mask=GPS_LONLAT | GPS_VEL,
        applies="gps",
    ),
    Rule(
        "px4",
        "EKF2_HGT_REF",
        "one_of",
        "warn",
        "GPS mission: height from Baro (0) or GPS (1); vision height needs a vision source",
        values=(0, 1),
        fix=1,
        applies="gps",
        reboot=True,
        labels=PX4_HGT_REF,
    ),
    # -- identity --------------------------------------------------------------------------
    Rule(
        "px4",
        "MAV_SYS_ID",
        "equals",
        "fail",
        "the system id must be the one the mission gives this vehicle, or commands go to another "
        "vehicle (or none)",
        values=(SYSID,),
        reboot=True,
    ),
    # -- geofence: the autopilot's own backstop behind the GCS safety filter ---------------
    Rule(
        "px4",
        "GF_ACTION",
        "none_of",
        "fail",
        "geofence action Terminate cuts the motors: a breach drops the vehicle",
        values=(4,),
        fix=5,
        labels=PX4_GF_ACTION,
    ),
    Rule(
        "px4",
        "GF_ACTION",
        "none_of",
        "fail",
        f"geofence action Return {_RTL_INDOORS}",
        values=(3,),
        fix=5,
        applies="indoor",
        labels=PX4_GF_ACTION,
    ),
    Rule(
        "px4",
        "GF_ACTION",
        "none_of",
        "warn",
        "geofence action None/Warning only reports a breach; Hold (default 2) or Land stops it",
        values=(0, 1),
        fix=5,
        labels=PX4_GF_ACTION,
    ),
    Rule(
        "px4",
        "GF_MAX_HOR_DIST",
        "range",
        "fail",
        "horizontal fence smaller than the arena seen from this vehicle's start: it would trip "
        "in the middle of the mission",
        lo=FENCE_RADIUS,
        unless=(0,),
        fix=FENCE_RADIUS,
    ),
    Rule(
        "px4",
        "GF_MAX_HOR_DIST",
        "range",
        "warn",
        "horizontal fence off (0, the default) or far beyond the arena: no backstop if the GCS "
        "loses control",
        lo=FENCE_RADIUS,
        hi=FENCE_RADIUS_MAX,
        fix=FENCE_RADIUS,
    ),
    Rule(
        "px4",
        "GF_MAX_VER_DIST",
        "range",
        "fail",
        "vertical fence below the arena ceiling: it would trip at mission altitude",
        lo=CEILING,
        unless=(0,),
        fix=FENCE_ALT,
    ),
    Rule(
        "px4",
        "GF_MAX_VER_DIST",
        "range",
        "warn",
        "vertical fence off (0, the default) or far above the ceiling: no backstop on a climb-away",
        lo=CEILING,
        hi=FENCE_ALT_MAX,
        fix=FENCE_ALT,
    ),
)

ARDUPILOT_RULES: tuple[Rule, ...] = (
    # -- guided-mode setpoint timeout ------------------------------------------------------
    Rule(
        "ardupilot",
        "GUID_TIMEOUT",
        "range",
        "fail",
        "seconds without a velocity setpoint before GUIDED stops the vehicle; above 3 s it flies "
        "on the last velocity too long (default 3 s)",
        lo=0.1,
        hi=3.0,
        fix=1.0,
    ),
    Rule(
        "ardupilot",
        "GUID_TIMEOUT",
        "range",
        "warn",
        "indoors 3 s on the last velocity is metres: 1 s or less bounds the drift",
        lo=0.1,
        hi=1.0,
        fix=1.0,
        applies="indoor",
    ),
    # -- estimator sources: external navigation from mocap, or GPS --------------------------
    Rule(
        "ardupilot",
        "VISO_TYPE",
        "one_of",
        "fail",
        "mocap mission: VISION_POSITION_ESTIMATE/ODOMETRY are ignored unless a visual-odometry "
        "source is set (1 = MAVLink; default 0 = None)",
        values=(1, 3),
        fix=1,
        applies="mocap",
        reboot=True,
        labels=AP_VISO,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_POSXY",
        "equals",
        "fail",
        "mocap mission: horizontal position must come from ExternalNav (6; default 3 = GPS)",
        values=(6,),
        applies="mocap",
        labels=AP_SRC_XY,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_VELXY",
        "one_of",
        "fail",
        "mocap mission: horizontal velocity from ExternalNav (6) or None (0); GPS (default 3) has "
        "no fix indoors",
        values=(6, 0),
        fix=6,
        applies="mocap",
        labels=AP_SRC_XY,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_POSZ",
        "equals",
        "warn",
        "mocap mission: height from ExternalNav (6) matches the mocap altitudes flown; Baro "
        "(default 1) drifts",
        values=(6,),
        applies="mocap",
        labels=AP_SRC_Z,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_YAW",
        "equals",
        "fail",
        "mocap mission: yaw from ExternalNav (6); compass yaw (default 1) disagrees with the "
        "mocap frame indoors and velocity setpoints come out rotated",
        values=(6,),
        applies="mocap",
        labels=AP_SRC_YAW,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_POSXY",
        "equals",
        "fail",
        "GPS mission: horizontal position must come from GPS (3)",
        values=(3,),
        applies="gps",
        labels=AP_SRC_XY,
    ),
    Rule(
        "ardupilot",
        "EK3_SRC1_VELXY",
        "equals",
        "warn",
        "GPS mission: horizontal velocity from GPS (3)",
        values=(3,),
        applies="gps",
        labels=AP_SRC_XY,
    ),
    # -- GCS failsafe ----------------------------------------------------------------------
    Rule(
        "ardupilot",
        "FS_GCS_ENABLE",
        "none_of",
        "fail",
        "GCS failsafe RTL/SmartRTL flies back along or above the path, through the other "
        "vehicles and into the ceiling",
        values=(1, 2, 3, 4, 6),
        fix=5,
        applies="indoor",
        labels=AP_FS_GCS,
    ),
    Rule(
        "ardupilot",
        "FS_GCS_ENABLE",
        "none_of",
        "warn",
        "GCS failsafe disabled (default 0): a vehicle that loses the GCS hovers until its "
        "battery runs out (5 = Land)",
        values=(0,),
        fix=5,
        labels=AP_FS_GCS,
    ),
    # -- RC failsafe with a safety pilot ---------------------------------------------------
    Rule(
        "ardupilot",
        "FS_THR_ENABLE",
        "none_of",
        "fail",
        "a safety pilot flies this mission: with the RC failsafe off a vehicle whose "
        "transmitter fades keeps flying as nobody's (3 = Land)",
        values=(0,),
        fix=3,
        applies="rc",
        labels=AP_FS_THR,
    ),
    Rule(
        "ardupilot",
        "FS_THR_ENABLE",
        "none_of",
        "fail",
        f"RC failsafe RTL/SmartRTL (default 1 = RTL) {_RTL_INDOORS}",
        values=(1, 4, 5, 6),
        fix=3,
        applies="rc_indoor",
        labels=AP_FS_THR,
    ),
    # -- pre-arm checks ----------------------------------------------------------------------
    Rule(
        "ardupilot",
        "ARMING_CHECK",
        "none_of",
        "fail",
        "every pre-arm check is disabled (0): a vehicle with no position estimate would arm",
        values=(0,),
        fix=1,
    ),
    Rule(
        "ardupilot",
        "ARMING_CHECK",
        "equals",
        "warn",
        "some pre-arm checks are disabled; 1 (the default) runs them all",
        values=(1,),
    ),
    # -- geofence ----------------------------------------------------------------------------
    Rule(
        "ardupilot",
        "FENCE_ENABLE",
        "equals",
        "warn",
        "the fence is off (default 0): no autopilot backstop behind the GCS safety filter",
        values=(1,),
    ),
    Rule(
        "ardupilot",
        "FENCE_TYPE",
        "bits_set",
        "warn",
        "fence types should include max altitude (bit 0) and the circle around home (bit 1)",
        mask=FENCE_TYPE_ALT_MAX | FENCE_TYPE_CIRCLE,
    ),
    Rule(
        "ardupilot",
        "FENCE_ACTION",
        "none_of",
        "fail",
        f"fence action RTL/SmartRTL (default 1) {_RTL_INDOORS}",
        values=(1, 3, 5),
        fix=2,
        applies="indoor",
        labels=AP_FENCE_ACTION,
    ),
    Rule(
        "ardupilot",
        "FENCE_ACTION",
        "none_of",
        "warn",
        "fence action Report only: a breach is not stopped",
        values=(0,),
        fix=2,
        labels=AP_FENCE_ACTION,
    ),
    Rule(
        "ardupilot",
        "FENCE_ALT_MAX",
        "range",
        "fail",
        "fence ceiling below the arena ceiling: it would trip at mission altitude",
        lo=CEILING,
        fix=FENCE_ALT,
    ),
    Rule(
        "ardupilot",
        "FENCE_ALT_MAX",
        "range",
        "warn",
        "fence ceiling far above the arena (default 100 m): no backstop on a climb-away",
        lo=CEILING,
        hi=FENCE_ALT_MAX,
        fix=FENCE_ALT,
    ),
    Rule(
        "ardupilot",
        "FENCE_RADIUS",
        "range",
        "fail",
        "circle fence smaller than the arena seen from this vehicle's start: it would trip in "
        "the middle of the mission",
        lo=FENCE_RADIUS,
        fix=FENCE_RADIUS,
    ),
    Rule(
        "ardupilot",
        "FENCE_RADIUS",
        "range",
        "warn",
        "circle fence far beyond the arena (default 300 m): no backstop if the GCS loses control",
        lo=FENCE_RADIUS,
        hi=FENCE_RADIUS_MAX,
        fix=FENCE_RADIUS,
    ),
    # -- identity --------------------------------------------------------------------------
    Rule(
        "ardupilot",
        "SYSID_THISMAV",
        "equals",
        "fail",
        "the system id must be the one the mission gives this vehicle, or commands go to another "
        "vehicle (or none)",
        values=(SYSID,),
        aliases=("MAV_SYSID",),
        reboot=True,
    ),
)

# -- battery failsafes (numbers from gcs.check.battery: the pack and the mission's flight) -----

_BAT_MID_MISSION = "it fires during the mission on a full pack"
_BAT_TOO_LOW = "too little charge is left to land from mission altitude"

PX4_BATTERY_RULES: tuple[Rule, ...] = (
    Rule(
        "px4",
        "COM_LOW_BAT_ACT",
        "none_of",
        "fail",
        "battery failsafe Warning only (firmware default 0): with no pilot to land it, a vehicle "
        "the GCS lost hovers until the pack dies (2 = Land at critical)",
        values=(0,),
        fix=2,
        applies="no_rc",
        labels=PX4_LOW_BAT_ACT,
    ),
    Rule(
        "px4",
        "COM_LOW_BAT_ACT",
        "none_of",
        "fail",
        f"battery failsafe 3 returns at critical battery and {_RTL_INDOORS}",
        values=(3,),
        fix=2,
        applies="indoor",
        labels=PX4_LOW_BAT_ACT,
    ),
    Rule(
        "px4",
        "COM_LOW_BAT_ACT",
        "none_of",
        "warn",
        "battery failsafe Warning only (firmware default 0): nothing lands the vehicle at "
        "critical battery but the pilot",
        values=(0,),
        fix=2,
        labels=PX4_LOW_BAT_ACT,
    ),
    Rule(
        "px4",
        "BAT_CRIT_THR",
        "range",
        "fail",
        "critical level (the failsafe action fires here; default 0.07): below the lower bound "
        f"{_BAT_TOO_LOW}, above the upper one {_BAT_MID_MISSION}",
        lo=BAT_RESERVE,
        hi=BAT_END,
    ),
    Rule(
        "px4",
        "BAT_CRIT_THR",
        "range",
        "warn",
        "critical level above the GCS's own landing level (safety.battery_land_fraction): the "
        "autopilot's failsafe, a backstop, would act before the GCS lands the swarm in order",
        lo=BAT_RESERVE,
        hi=BAT_GCS_LAND,
    ),
    Rule(
        "px4",
        "BAT_EMERGEN_THR",
        "range",
        "warn",
        "emergency level (default 0.05; Land with COM_LOW_BAT_ACT 3): above the GCS's own "
        "landing level it lands the vehicle before the GCS does",
        lo=0.0,
        hi=BAT_GCS_LAND,
    ),
    Rule(
        "px4",
        "BAT_LOW_THR",
        "range",
        "warn",
        "low level (a warning only; default 0.15): above what a full pack keeps after the "
        "mission it warns during every flight and the warning stops meaning anything",
        lo=BAT_RESERVE,
        hi=BAT_END,
    ),
    Rule(
        "px4",
        "BAT1_N_CELLS",
        "equals",
        "fail",
        "cells in series of the mission's pack: with another count PX4 misreads the charge "
        "from the voltage and its battery failsafe fires far too early or too late (default 4)",
        values=(PACK_CELLS,),
    ),
    Rule(
        "px4",
        "BAT1_CAPACITY",
        "equals",
        "warn",
        "the pack's capacity, mAh: unknown (-1, the default), PX4 estimates the charge from the "
        "voltage alone, which sags under load",
        values=(PACK_MAH,),
    ),
)

ARDUPILOT_BATTERY_RULES: tuple[Rule, ...] = (
    Rule(
        "ardupilot",
        "BATT_MONITOR",
        "none_of",
        "fail",
        "no battery monitor: no voltage, no charge, and no battery failsafe at all (4 = the "
        "usual power module, analog voltage and current)",
        values=(0,),
        fix=4,
        reboot=True,
        labels=AP_BATT_MONITOR,
    ),
    Rule(
        "ardupilot",
        "BATT_CAPACITY",
        "equals",
        "warn",
        "the pack's capacity, mAh: the remaining charge and the mAh thresholds are reckoned "
        "from it (default 3300)",
        values=(PACK_MAH,),
    ),
    Rule(
        "ardupilot",
        "BATT_FS_LOW_ACT",
        "none_of",
        "fail",
        "low-battery action Terminate cuts the motors in the air",
        values=(5,),
        fix=1,
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_LOW_ACT",
        "none_of",
        "fail",
        f"low-battery action RTL/SmartRTL {_RTL_INDOORS}",
        values=(2, 3, 4, 6),
        fix=1,
        applies="indoor",
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_LOW_ACT",
        "none_of",
        "warn",
        "low-battery action None (the default): only a message; 1 = Land",
        values=(0,),
        fix=1,
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_CRT_ACT",
        "none_of",
        "fail",
        "critical-battery action Terminate cuts the motors in the air",
        values=(5,),
        fix=1,
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_CRT_ACT",
        "none_of",
        "fail",
        f"critical-battery action RTL/SmartRTL {_RTL_INDOORS}",
        values=(2, 3, 4, 6),
        fix=1,
        applies="indoor",
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_CRT_ACT",
        "none_of",
        "fail",
        "critical-battery action None (the default): with no pilot to land it, a vehicle the "
        "GCS lost hovers until the pack dies (1 = Land)",
        values=(0,),
        fix=1,
        applies="no_rc",
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_FS_CRT_ACT",
        "none_of",
        "warn",
        "critical-battery action None (the default): nothing lands the vehicle but the pilot",
        values=(0,),
        fix=1,
        labels=AP_BATT_FS,
    ),
    Rule(
        "ardupilot",
        "BATT_LOW_VOLT",
        "range",
        "fail",
        "low-battery voltage not meant for this pack (default 10.5 V is 3.5 V a cell of a 3S "
        "pack): below 3.4 V a cell it fires on an empty pack, above 4.0 V on a full one",
        lo=BATT_V_MIN,
        hi=BATT_V_MAX,
        unless=(0,),
        fix=BATT_LOW_V,
    ),
    Rule(
        "ardupilot",
        "BATT_CRT_VOLT",
        "range",
        "fail",
        "critical-battery voltage not meant for this pack: below 3.4 V a cell it fires on an "
        "empty pack, above 4.0 V on a full one",
        lo=BATT_V_MIN,
        hi=BATT_V_MAX,
        unless=(0,),
        fix=BATT_CRT_V,
    ),
    Rule(
        "ardupilot",
        "BATT_CRT_VOLT",
        "range",
        "warn",
        "critical-battery voltage off (0, the default): the critical action fires only on "
        "BATT_CRT_MAH; 3.5 V a cell is the usual level",
        lo=BATT_V_MIN,
        hi=BATT_V_MAX,
        fix=BATT_CRT_V,
    ),
    Rule(
        "ardupilot",
        "BATT_CRT_MAH",
        "range",
        "fail",
        f"critical-battery charge, mAh left: below the lower bound {_BAT_TOO_LOW}, above the "
        f"upper one {_BAT_MID_MISSION} (0 = off)",
        lo=BAT_RESERVE_MAH,
        hi=BAT_END_MAH,
        unless=(0,),
    ),
    Rule(
        "ardupilot",
        "BATT_LOW_MAH",
        "range",
        "warn",
        f"low-battery charge, mAh left: above the upper bound {_BAT_MID_MISSION} (0 = off)",
        lo=BAT_RESERVE_MAH,
        hi=BAT_END_MAH,
        unless=(0,),
    ),
)

# -- the vision delay: what the autopilot assumes against the measured pipeline latency -------
VISION_DELAY_RULES: tuple[Rule, ...] = (
    Rule(
        "px4",
        "EKF2_EV_DELAY",
        "range",
        "warn",
        "mocap mission: EKF2 fuses each pose this long before its time stamp (ms, default 0); "
        "with TIMESYNC under 10 ms the stamp is the capture time and nothing is left to add, "
        "over a slower link PX4 stamps on arrival and it must be the whole measured pipeline",
        lo=EV_DELAY_LO,
        hi=EV_DELAY_HI,
        fix=EV_DELAY,
        applies="mocap",
    ),
    Rule(
        "ardupilot",
        "VISO_DELAY_MS",
        "range",
        "warn",
        "mocap mission: EKF3 takes a pose as this old on arrival (ms, default 10); ArduPilot "
        "keeps only the jitter of the pose's stamp, so it must be the whole measured pipeline "
        "(mocap + link)",
        lo=EV_DELAY_LO,
        hi=EV_DELAY_HI,
        fix=EV_DELAY,
        applies="mocap",
    ),
)

RULES: tuple[Rule, ...] = (
    PX4_RULES + PX4_BATTERY_RULES + ARDUPILOT_RULES + ARDUPILOT_BATTERY_RULES + VISION_DELAY_RULES
)


def rule_refs(rule: Rule) -> set[str]:
    """The reference names a rule's values, bounds and fix use."""
    return {v.name for v in (*rule.values, rule.lo, rule.hi, rule.fix) if isinstance(v, Ref)}


def rules_for(autopilot: Autopilot, rules: tuple[Rule, ...] = RULES) -> tuple[Rule, ...]:
    """The rules of one autopilot, in table order."""
    return tuple(r for r in rules if r.autopilot == autopilot)


def parameter_names(autopilot: Autopilot, rules: tuple[Rule, ...] = RULES) -> list[str]:
    """Every parameter name (aliases included) the audit reads on this autopilot, in order."""
    out: list[str] = []
    for r in rules_for(autopilot, rules):
        for n in r.names:
            if n not in out:
                out.append(n)
    return out


# Firmware releases (major.minor) the GCS has been flown against; others get a warning.
TESTED_FIRMWARE: Mapping[Autopilot, tuple[str, ...]] = {
    "px4": ("1.14", "1.15", "1.16"),
    "ardupilot": ("4.5", "4.6"),
}
