"""The values each firmware defines for the enum parameters the audit reads.

A rule such as "not 5 (Terminate)" holds for any other number, including one the firmware does
not define (PX4's GF_ACTION 6): on the vehicle such a value means whatever the firmware's
``switch`` falls through to, not what the table assumed. So ``undefined`` names a value outside
its parameter's set, and the audit fails it whatever the rules say.

Each set is the union over the releases in ``TESTED_FIRMWARE`` (a value one release added or
dropped is accepted). Sources: PX4's parameter metadata (``commander_params.yaml`` and
``commander_params.c`` of 1.14-1.16, ``navigator/geofence_params``, ``ekf2/params_*.yaml``);
ArduPilot Copter's ``@Values`` (``ArduCopter/Parameters.cpp``, ``AC_Fence``,
``AP_BattMonitor_Params``, ``AP_NavEKF_Source``, ``AP_VisualOdom``). Bitmask parameters and
enums with long, growing lists (BATT_MONITOR's drivers) are not listed here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from gcs.check.rules import Autopilot

ENUMS: Mapping[Autopilot, Mapping[str, frozenset[int]]] = {
    "px4": {
        "COM_OBL_RC_ACT": frozenset(range(8)),
        "COM_RC_IN_MODE": frozenset(range(9)),  # 5-8 (priorities) since 1.16
        "NAV_DLL_ACT": frozenset({0, 1, 2, 3, 5, 6}),
        "NAV_RCL_ACT": frozenset({1, 2, 3, 5, 6, 7}),  # no 0; 7 (Hold, no failsafe) is new
        "COM_LOW_BAT_ACT": frozenset({0, 2, 3}),
        "GF_ACTION": frozenset(range(6)),
        "EKF2_HGT_REF": frozenset(range(4)),
    },
    "ardupilot": {
        "FS_GCS_ENABLE": frozenset(range(8)),
        "FS_THR_ENABLE": frozenset(range(8)),
        "FENCE_ACTION": frozenset(range(6)),
        "BATT_FS_LOW_ACT": frozenset(range(8)),
        "BATT_FS_CRT_ACT": frozenset(range(8)),
        "VISO_TYPE": frozenset(range(4)),
        "EK3_SRC1_POSXY": frozenset({0, 3, 4, 6}),
        "EK3_SRC1_VELXY": frozenset({0, 3, 4, 5, 6, 7}),
        "EK3_SRC1_POSZ": frozenset({0, 1, 2, 3, 4, 6}),
        "EK3_SRC1_YAW": frozenset({0, 1, 2, 3, 6, 8}),
    },
}

_NAMES: Mapping[Autopilot, str] = {"px4": "PX4", "ardupilot": "ArduPilot"}


def defined(autopilot: Autopilot, param: str, value: float) -> bool:
    """Whether ``value`` is one the firmware defines for ``param`` (True when not an enum).

    NaN is left to the rules (no rule holds for it).
    """
    values = ENUMS[autopilot].get(param)
    if values is None or math.isnan(value):
        return True
    return float(value).is_integer() and int(value) in values


def undefined(autopilot: Autopilot, param: str, value: float) -> str | None:
    """One line naming a value the firmware does not define for ``param``, or None."""
    if defined(autopilot, param, value):
        return None
    known = ", ".join(str(v) for v in sorted(ENUMS[autopilot][param]))
    return f"{value:g} is not a value {_NAMES[autopilot]} defines for {param} (it has {known})"
