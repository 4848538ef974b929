"""Each audited parameter at its bounds, just inside and just outside, in every kind of mission.

The expectations are written out here, from the firmware documentation and the mission's needs,
not derived from the rule table: a table whose bound, severity or mission kind moved must turn
one of these red. A mission kind is (pose source, site, RC bound); ``expect`` maps a condition
to the verdict the audit must give, the first condition that matches the mission wins, and
``None`` means the audit does not judge the parameter in that mission at all.
"""

from __future__ import annotations

import itertools
from typing import Any

import pytest

from gcs.check.audit import evaluate, fixes
from gcs.check.model import MissionContext, VehicleInfo, VehiclePlan
from gcs.check.rules import RULES, Autopilot

SYSID = 3
REFS = {
    "fence_radius_m": 8.5,
    "fence_radius_max_m": 17.0,
    "fence_alt_m": 3.5,
    "fence_alt_max_m": 7.0,
    "ceiling_m": 3.0,
    # the battery rules' references: a 4S 5000 mAh pack whose landing needs 12% and which keeps
    # 40% after the mission; the GCS lands at 25%; volts per cell 3.4 (min) 3.5 (critical)
    # 3.6 (low) 4.0 (max), as gcs.check.battery reckons them. Each number differs from the
    # others, so a rule that names the wrong one is caught.
    "bat_reserve_frac": 0.12,
    "bat_gcs_land_frac": 0.25,
    "bat_end_frac": 0.4,
    "bat_reserve_mah": 600.0,
    "bat_end_mah": 2000.0,
    "batt_volt_min": 13.6,
    "batt_crt_volt": 14.0,
    "batt_low_volt": 14.4,
    "batt_volt_max": 16.0,
    "pack_capacity_mah": 5000.0,
    "pack_cells": 4.0,
    # the vision delay gcs check measured: 20 ms needed, accepted within 15-25 ms
    "ev_delay_ms": 20.0,
    "ev_delay_lo_ms": 15.0,
    "ev_delay_hi_ms": 25.0,
}
KINDS = list(itertools.product(("mocap", "gps"), ("indoor", "outdoor"), (False, True)))


def context(autopilot: Autopilot, pose: str, site: str, rc: bool) -> MissionContext:
    plan = VehiclePlan("alpha", autopilot, "udpin:127.0.0.1:14540", SYSID, REFS)
    return MissionContext(
        mission="bounds",
        pose_source=pose,  # type: ignore[arg-type]
        site=site,  # type: ignore[arg-type]
        rc=rc,
        signing=False,
        vehicles={"alpha": plan},
    )


def verdict_of(autopilot: Autopilot, param: str, value: float, kind: tuple[Any, ...]) -> Any:
    ctx = context(autopilot, *kind)
    found = [
        v
        for v in evaluate(
            RULES, {param: value}, VehicleInfo(name="alpha", link="", reachable=True), ctx
        )
        if v.parameter == param
    ]
    assert len(found) <= 1
    return found[0] if found else None


def expected(expect: dict[str, str | None], kind: tuple[Any, ...]) -> str | None:
    pose, site, rc = kind
    tags = {"*", pose, site, "rc" if rc else "no_rc"}
    for cond, verdict in expect.items():
        if all(c in tags for c in cond.split("+")):
            return verdict
    raise AssertionError(f"no expectation for {kind} in {expect}")


OK, WARN, FAIL = "ok", "warn", "fail"

# (autopilot, parameter, value, {condition: verdict})
SPEC: list[tuple[Autopilot, str, float, dict[str, str | None]]] = [
    # PX4 offboard loss: fail outside 0.1-2 s, warn outside 0.3-1 s
    ("px4", "COM_OF_LOSS_T", 0.05, {"*": FAIL}),
    ("px4", "COM_OF_LOSS_T", 0.1, {"*": WARN}),
    ("px4", "COM_OF_LOSS_T", 0.25, {"*": WARN}),
    ("px4", "COM_OF_LOSS_T", 0.3, {"*": OK}),
    ("px4", "COM_OF_LOSS_T", 1.0, {"*": OK}),
    ("px4", "COM_OF_LOSS_T", 1.05, {"*": WARN}),
    ("px4", "COM_OF_LOSS_T", 2.0, {"*": WARN}),
    ("px4", "COM_OF_LOSS_T", 2.05, {"*": FAIL}),
    ("px4", "COM_OF_LOSS_T", 60.0, {"*": FAIL}),
    ("px4", "COM_OBL_RC_ACT", 0, {"*": FAIL}),
    ("px4", "COM_OBL_RC_ACT", 1, {"*": FAIL}),
    ("px4", "COM_OBL_RC_ACT", 2, {"*": FAIL}),
    ("px4", "COM_OBL_RC_ACT", 3, {"indoor": FAIL, "outdoor": WARN}),
    ("px4", "COM_OBL_RC_ACT", 4, {"*": OK}),
    ("px4", "COM_OBL_RC_ACT", 5, {"*": WARN}),
    ("px4", "COM_OBL_RC_ACT", 6, {"*": FAIL}),
    ("px4", "COM_OBL_RC_ACT", 7, {"*": FAIL}),
    # no RC transmitter: PX4 must not expect sticks, and RC loss must not fire in offboard
    # with a transmitter bound, PX4 must read it (not 1 = MAVLink only, not 4 = none)
    ("px4", "COM_RC_IN_MODE", 4, {"no_rc": OK, "rc": FAIL}),
    ("px4", "COM_RC_IN_MODE", 3, {"no_rc": FAIL, "rc": OK}),
    ("px4", "COM_RC_IN_MODE", 1, {"no_rc": FAIL, "rc": FAIL}),
    ("px4", "COM_RC_IN_MODE", 0, {"no_rc": FAIL, "rc": OK}),
    ("px4", "COM_RCL_EXCEPT", 4, {"no_rc": OK, "rc": None}),
    ("px4", "COM_RCL_EXCEPT", 7, {"no_rc": OK, "rc": None}),
    ("px4", "COM_RCL_EXCEPT", 3, {"no_rc": FAIL, "rc": None}),
    ("px4", "COM_RCL_EXCEPT", 0, {"no_rc": FAIL, "rc": None}),
    # GCS loss
    ("px4", "NAV_DLL_ACT", 0, {"*": WARN}),
    ("px4", "NAV_DLL_ACT", 1, {"*": OK}),
    ("px4", "NAV_DLL_ACT", 2, {"indoor": FAIL, "outdoor": OK}),
    ("px4", "NAV_DLL_ACT", 3, {"*": OK}),
    ("px4", "NAV_DLL_ACT", 5, {"*": FAIL}),
    ("px4", "NAV_DLL_ACT", 6, {"*": FAIL}),
    # estimator
    ("px4", "EKF2_EV_CTRL", 11, {"mocap": OK, "gps": None}),
    ("px4", "EKF2_EV_CTRL", 15, {"mocap": OK, "gps": None}),
    ("px4", "EKF2_EV_CTRL", 3, {"mocap": WARN, "gps": None}),
    ("px4", "EKF2_EV_CTRL", 9, {"mocap": FAIL, "gps": None}),
    ("px4", "EKF2_EV_CTRL", 10, {"mocap": FAIL, "gps": None}),
    ("px4", "EKF2_HGT_REF", 3, {"mocap": OK, "gps": WARN}),
    ("px4", "EKF2_HGT_REF", 0, {"mocap": FAIL, "gps": OK}),
    ("px4", "EKF2_HGT_REF", 1, {"mocap": FAIL, "gps": OK}),
    ("px4", "EKF2_HGT_REF", 2, {"mocap": FAIL, "gps": WARN}),
    ("px4", "EKF2_GPS_CTRL", 0, {"mocap": OK, "gps": FAIL}),
    ("px4", "EKF2_GPS_CTRL", 7, {"mocap": WARN, "gps": OK}),
    ("px4", "EKF2_GPS_CTRL", 5, {"mocap": WARN, "gps": OK}),
    ("px4", "EKF2_GPS_CTRL", 1, {"mocap": WARN, "gps": FAIL}),
    ("px4", "EKF2_GPS_CTRL", 4, {"mocap": WARN, "gps": FAIL}),
    ("px4", "MAV_SYS_ID", SYSID, {"*": OK}),
    ("px4", "MAV_SYS_ID", SYSID + 1, {"*": FAIL}),
    # geofence
    ("px4", "GF_ACTION", 0, {"*": WARN}),
    ("px4", "GF_ACTION", 1, {"*": WARN}),
    ("px4", "GF_ACTION", 2, {"*": OK}),
    ("px4", "GF_ACTION", 3, {"indoor": FAIL, "outdoor": OK}),
    ("px4", "GF_ACTION", 4, {"*": FAIL}),
    ("px4", "GF_ACTION", 5, {"*": OK}),
    ("px4", "GF_MAX_HOR_DIST", 0, {"*": WARN}),
    ("px4", "GF_MAX_HOR_DIST", 8.4, {"*": FAIL}),
    ("px4", "GF_MAX_HOR_DIST", 8.5, {"*": OK}),
    ("px4", "GF_MAX_HOR_DIST", 17.0, {"*": OK}),
    ("px4", "GF_MAX_HOR_DIST", 17.1, {"*": WARN}),
    ("px4", "GF_MAX_VER_DIST", 0, {"*": WARN}),
    ("px4", "GF_MAX_VER_DIST", 2.9, {"*": FAIL}),
    ("px4", "GF_MAX_VER_DIST", 3.0, {"*": OK}),
    ("px4", "GF_MAX_VER_DIST", 7.0, {"*": OK}),
    ("px4", "GF_MAX_VER_DIST", 7.1, {"*": WARN}),
    # safety pilot's transmitter: with one bound, its sticks take over in Offboard (bit 1) and
    # losing it neither drops the vehicle nor flies it into the ceiling; without one, PX4's
    # RC-loss action is switched off by COM_RC_IN_MODE / COM_RCL_EXCEPT above
    ("px4", "COM_RC_OVERRIDE", 0, {"no_rc": None, "rc": WARN}),
    ("px4", "COM_RC_OVERRIDE", 1, {"no_rc": None, "rc": WARN}),
    ("px4", "COM_RC_OVERRIDE", 2, {"no_rc": None, "rc": OK}),
    ("px4", "COM_RC_OVERRIDE", 3, {"no_rc": None, "rc": OK}),
    ("px4", "COM_RC_OVERRIDE", 5, {"no_rc": None, "rc": WARN}),
    ("px4", "NAV_RCL_ACT", 1, {"no_rc": None, "rc": OK}),
    ("px4", "NAV_RCL_ACT", 2, {"no_rc": None, "rc+indoor": FAIL, "rc": OK}),
    ("px4", "NAV_RCL_ACT", 3, {"no_rc": None, "rc": OK}),
    ("px4", "NAV_RCL_ACT", 5, {"no_rc": None, "rc": FAIL}),
    ("px4", "NAV_RCL_ACT", 6, {"no_rc": None, "rc": FAIL}),
    # battery failsafe: something must land the vehicle at critical charge, and indoors that
    # is not a return flight
    ("px4", "COM_LOW_BAT_ACT", 0, {"no_rc": FAIL, "rc": WARN}),
    ("px4", "COM_LOW_BAT_ACT", 2, {"*": OK}),
    ("px4", "COM_LOW_BAT_ACT", 3, {"indoor": FAIL, "outdoor": OK}),
    # critical level: fail outside [reserve 0.12, end 0.4], warn above the GCS's 0.25
    ("px4", "BAT_CRIT_THR", 0.11, {"*": FAIL}),
    ("px4", "BAT_CRIT_THR", 0.12, {"*": OK}),
    ("px4", "BAT_CRIT_THR", 0.25, {"*": OK}),
    ("px4", "BAT_CRIT_THR", 0.26, {"*": WARN}),
    ("px4", "BAT_CRIT_THR", 0.4, {"*": WARN}),
    ("px4", "BAT_CRIT_THR", 0.41, {"*": FAIL}),
    # emergency level: warn above the GCS's landing level (0 is the lowest PX4 takes)
    ("px4", "BAT_EMERGEN_THR", -0.01, {"*": WARN}),
    ("px4", "BAT_EMERGEN_THR", 0.0, {"*": OK}),
    ("px4", "BAT_EMERGEN_THR", 0.05, {"*": OK}),
    ("px4", "BAT_EMERGEN_THR", 0.25, {"*": OK}),
    ("px4", "BAT_EMERGEN_THR", 0.26, {"*": WARN}),
    # low level (a warning only): warn outside [reserve, end]
    ("px4", "BAT_LOW_THR", 0.11, {"*": WARN}),
    ("px4", "BAT_LOW_THR", 0.12, {"*": OK}),
    ("px4", "BAT_LOW_THR", 0.4, {"*": OK}),
    ("px4", "BAT_LOW_THR", 0.41, {"*": WARN}),
    ("px4", "BAT1_N_CELLS", 4, {"*": OK}),
    ("px4", "BAT1_N_CELLS", 3, {"*": FAIL}),
    ("px4", "BAT1_N_CELLS", 5, {"*": FAIL}),
    ("px4", "BAT1_CAPACITY", 5000, {"*": OK}),
    ("px4", "BAT1_CAPACITY", 4990, {"*": WARN}),
    ("px4", "BAT1_CAPACITY", -1, {"*": WARN}),
    # ArduPilot GUIDED timeout: fail outside 0.1-3 s, indoors warn above 1 s
    ("ardupilot", "GUID_TIMEOUT", 0.05, {"*": FAIL}),
    ("ardupilot", "GUID_TIMEOUT", 0.1, {"*": OK}),
    ("ardupilot", "GUID_TIMEOUT", 1.0, {"*": OK}),
    ("ardupilot", "GUID_TIMEOUT", 1.05, {"indoor": WARN, "outdoor": OK}),
    ("ardupilot", "GUID_TIMEOUT", 3.0, {"indoor": WARN, "outdoor": OK}),
    ("ardupilot", "GUID_TIMEOUT", 3.05, {"*": FAIL}),
    ("ardupilot", "GUID_TIMEOUT", 30.0, {"*": FAIL}),
    ("ardupilot", "VISO_TYPE", 1, {"mocap": OK, "gps": None}),
    ("ardupilot", "VISO_TYPE", 3, {"mocap": OK, "gps": None}),
    ("ardupilot", "VISO_TYPE", 0, {"mocap": FAIL, "gps": None}),
    ("ardupilot", "VISO_TYPE", 2, {"mocap": FAIL, "gps": None}),
    ("ardupilot", "EK3_SRC1_POSXY", 6, {"mocap": OK, "gps": FAIL}),
    ("ardupilot", "EK3_SRC1_POSXY", 3, {"mocap": FAIL, "gps": OK}),
    ("ardupilot", "EK3_SRC1_VELXY", 6, {"mocap": OK, "gps": WARN}),
    ("ardupilot", "EK3_SRC1_VELXY", 0, {"mocap": OK, "gps": WARN}),
    ("ardupilot", "EK3_SRC1_VELXY", 3, {"mocap": FAIL, "gps": OK}),
    ("ardupilot", "EK3_SRC1_POSZ", 6, {"mocap": OK, "gps": None}),
    ("ardupilot", "EK3_SRC1_POSZ", 1, {"mocap": WARN, "gps": None}),
    ("ardupilot", "EK3_SRC1_YAW", 6, {"mocap": OK, "gps": None}),
    ("ardupilot", "EK3_SRC1_YAW", 1, {"mocap": FAIL, "gps": None}),
    # GCS failsafe: never disabled; indoors never a return flight
    ("ardupilot", "FS_GCS_ENABLE", 0, {"*": WARN}),
    ("ardupilot", "FS_GCS_ENABLE", 1, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 2, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 3, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 4, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 5, {"*": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 6, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FS_GCS_ENABLE", 7, {"*": OK}),
    ("ardupilot", "ARMING_CHECK", 0, {"*": FAIL}),
    ("ardupilot", "ARMING_CHECK", 1, {"*": OK}),
    ("ardupilot", "ARMING_CHECK", 2, {"*": WARN}),
    ("ardupilot", "FENCE_ENABLE", 1, {"*": OK}),
    ("ardupilot", "FENCE_ENABLE", 0, {"*": WARN}),
    ("ardupilot", "FENCE_TYPE", 3, {"*": OK}),
    ("ardupilot", "FENCE_TYPE", 7, {"*": OK}),
    ("ardupilot", "FENCE_TYPE", 1, {"*": WARN}),
    ("ardupilot", "FENCE_TYPE", 2, {"*": WARN}),
    ("ardupilot", "FENCE_ACTION", 0, {"*": WARN}),
    ("ardupilot", "FENCE_ACTION", 1, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FENCE_ACTION", 2, {"*": OK}),
    ("ardupilot", "FENCE_ACTION", 3, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FENCE_ACTION", 4, {"*": OK}),
    ("ardupilot", "FENCE_ACTION", 5, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "FENCE_ALT_MAX", 2.9, {"*": FAIL}),
    ("ardupilot", "FENCE_ALT_MAX", 3.0, {"*": OK}),
    ("ardupilot", "FENCE_ALT_MAX", 7.0, {"*": OK}),
    ("ardupilot", "FENCE_ALT_MAX", 7.1, {"*": WARN}),
    ("ardupilot", "FENCE_RADIUS", 8.4, {"*": FAIL}),
    ("ardupilot", "FENCE_RADIUS", 8.5, {"*": OK}),
    ("ardupilot", "FENCE_RADIUS", 17.0, {"*": OK}),
    ("ardupilot", "FENCE_RADIUS", 17.1, {"*": WARN}),
    # RC failsafe with a safety pilot: on, and indoors not a return flight
    ("ardupilot", "FS_THR_ENABLE", 0, {"no_rc": None, "rc": FAIL}),
    ("ardupilot", "FS_THR_ENABLE", 1, {"no_rc": None, "rc+indoor": FAIL, "rc": OK}),
    ("ardupilot", "FS_THR_ENABLE", 3, {"no_rc": None, "rc": OK}),
    ("ardupilot", "FS_THR_ENABLE", 4, {"no_rc": None, "rc+indoor": FAIL, "rc": OK}),
    ("ardupilot", "FS_THR_ENABLE", 5, {"no_rc": None, "rc+indoor": FAIL, "rc": OK}),
    ("ardupilot", "FS_THR_ENABLE", 6, {"no_rc": None, "rc+indoor": FAIL, "rc": OK}),
    ("ardupilot", "FS_THR_ENABLE", 7, {"no_rc": None, "rc": OK}),
    # battery monitor, pack and failsafe actions
    ("ardupilot", "BATT_MONITOR", 0, {"*": FAIL}),
    ("ardupilot", "BATT_MONITOR", 3, {"*": OK}),
    ("ardupilot", "BATT_MONITOR", 4, {"*": OK}),
    ("ardupilot", "BATT_CAPACITY", 5000, {"*": OK}),
    ("ardupilot", "BATT_CAPACITY", 3300, {"*": WARN}),
    ("ardupilot", "BATT_FS_LOW_ACT", 0, {"*": WARN}),
    ("ardupilot", "BATT_FS_LOW_ACT", 1, {"*": OK}),
    ("ardupilot", "BATT_FS_LOW_ACT", 2, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_LOW_ACT", 3, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_LOW_ACT", 4, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_LOW_ACT", 5, {"*": FAIL}),
    ("ardupilot", "BATT_FS_LOW_ACT", 6, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_LOW_ACT", 7, {"*": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 0, {"no_rc": FAIL, "rc": WARN}),
    ("ardupilot", "BATT_FS_CRT_ACT", 1, {"*": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 2, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 3, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 4, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 5, {"*": FAIL}),
    ("ardupilot", "BATT_FS_CRT_ACT", 6, {"indoor": FAIL, "outdoor": OK}),
    ("ardupilot", "BATT_FS_CRT_ACT", 7, {"*": OK}),
    # voltages: fail outside [3.4, 4.0] V a cell of the 4S pack (13.6-16.0 V); 0 = off, which
    # for the critical voltage is a warning
    ("ardupilot", "BATT_LOW_VOLT", 0, {"*": OK}),
    ("ardupilot", "BATT_LOW_VOLT", 13.5, {"*": FAIL}),
    ("ardupilot", "BATT_LOW_VOLT", 13.6, {"*": OK}),
    ("ardupilot", "BATT_LOW_VOLT", 16.0, {"*": OK}),
    ("ardupilot", "BATT_LOW_VOLT", 16.1, {"*": FAIL}),
    ("ardupilot", "BATT_CRT_VOLT", 0, {"*": WARN}),
    ("ardupilot", "BATT_CRT_VOLT", 13.5, {"*": FAIL}),
    ("ardupilot", "BATT_CRT_VOLT", 13.6, {"*": OK}),
    ("ardupilot", "BATT_CRT_VOLT", 16.0, {"*": OK}),
    ("ardupilot", "BATT_CRT_VOLT", 16.1, {"*": FAIL}),
    # charge left, mAh: outside [reserve 600, end 2000] the critical fails, the low warns
    ("ardupilot", "BATT_CRT_MAH", 0, {"*": OK}),
    ("ardupilot", "BATT_CRT_MAH", 590, {"*": FAIL}),
    ("ardupilot", "BATT_CRT_MAH", 600, {"*": OK}),
    ("ardupilot", "BATT_CRT_MAH", 2000, {"*": OK}),
    ("ardupilot", "BATT_CRT_MAH", 2010, {"*": FAIL}),
    ("ardupilot", "BATT_LOW_MAH", 0, {"*": OK}),
    ("ardupilot", "BATT_LOW_MAH", 590, {"*": WARN}),
    ("ardupilot", "BATT_LOW_MAH", 600, {"*": OK}),
    ("ardupilot", "BATT_LOW_MAH", 2000, {"*": OK}),
    ("ardupilot", "BATT_LOW_MAH", 2010, {"*": WARN}),
    # vision delay against the measured pipeline (warn only: the EKF copes, less well)
    ("px4", "EKF2_EV_DELAY", 0.0, {"mocap": WARN, "gps": None}),
    ("px4", "EKF2_EV_DELAY", 14.9, {"mocap": WARN, "gps": None}),
    ("px4", "EKF2_EV_DELAY", 15.0, {"mocap": OK, "gps": None}),
    ("px4", "EKF2_EV_DELAY", 25.0, {"mocap": OK, "gps": None}),
    ("px4", "EKF2_EV_DELAY", 25.1, {"mocap": WARN, "gps": None}),
    ("ardupilot", "VISO_DELAY_MS", 10, {"mocap": WARN, "gps": None}),
    ("ardupilot", "VISO_DELAY_MS", 15, {"mocap": OK, "gps": None}),
    ("ardupilot", "VISO_DELAY_MS", 25, {"mocap": OK, "gps": None}),
    ("ardupilot", "VISO_DELAY_MS", 26, {"mocap": WARN, "gps": None}),
    ("ardupilot", "SYSID_THISMAV", SYSID, {"*": OK}),
    ("ardupilot", "SYSID_THISMAV", SYSID + 1, {"*": FAIL}),
]


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: f"{k[0]}-{k[1]}-{'rc' if k[2] else 'norc'}")
@pytest.mark.parametrize(
    ("autopilot", "param", "value", "expect"),
    SPEC,
    ids=[f"{a}-{p}={v:g}" for a, p, v, _ in SPEC],
)
def test_a_parameter_at_its_bound(
    autopilot: Autopilot,
    param: str,
    value: float,
    expect: dict[str, str | None],
    kind: tuple[Any, ...],
) -> None:
    got = verdict_of(autopilot, param, float(value), kind)
    want = expected(expect, kind)
    if want is None:
        assert got is None, f"{param}={value:g} judged in a {kind} mission: {got}"
        return
    assert got is not None, f"{param} not judged in a {kind} mission"
    assert got.verdict == want, f"{param}={value:g} in {kind}: {got.verdict} ({got.why})"
    if want == OK:
        assert got.fix is None
        return
    # not ok: the fix the audit offers is itself judged ok in the same mission
    assert got.fix is not None
    again = verdict_of(autopilot, param, got.fix, kind)
    assert again is not None and again.verdict == OK, f"fix {got.fix} of {param}: {again}"


def test_the_spec_names_every_parameter_of_the_table() -> None:
    # a new rule comes with its bounds here
    named = {(a, p) for a, p, _, _ in SPEC}
    table = {(r.autopilot, r.param) for r in RULES}
    assert table <= named, sorted(table - named)


@pytest.mark.parametrize(
    ("autopilot", "param", "value", "fixed"),
    [
        ("px4", "COM_OF_LOSS_T", 60.0, 1.0),
        ("px4", "COM_OF_LOSS_T", 0.05, 1.0),
        ("px4", "COM_OBL_RC_ACT", 0, 4),
        ("px4", "NAV_DLL_ACT", 0, 3),
        ("px4", "COM_RCL_EXCEPT", 3, 7),  # bit 2 added, the others kept
        ("px4", "EKF2_EV_CTRL", 8, 11),
        ("px4", "GF_MAX_HOR_DIST", 0, 8.5),
        ("px4", "GF_MAX_VER_DIST", 0, 3.5),
        ("ardupilot", "GUID_TIMEOUT", 30.0, 1.0),
        ("ardupilot", "FS_GCS_ENABLE", 1, 5),
        ("ardupilot", "FENCE_ACTION", 1, 2),
        ("ardupilot", "FENCE_TYPE", 1, 3),
        ("ardupilot", "FENCE_RADIUS", 300, 8.5),
        ("px4", "COM_LOW_BAT_ACT", 3, 2),
        ("px4", "BAT_CRIT_THR", 0.5, 0.25),  # clamped to the fail range, then to the GCS's
        ("px4", "BAT_CRIT_THR", 0.05, 0.12),
        ("px4", "BAT1_N_CELLS", 3, 4),
        ("ardupilot", "BATT_MONITOR", 0, 4),
        ("ardupilot", "BATT_FS_CRT_ACT", 0, 1),
        ("ardupilot", "BATT_FS_LOW_ACT", 2, 1),
        ("ardupilot", "BATT_CRT_VOLT", 0, 14.0),
        ("ardupilot", "BATT_LOW_VOLT", 10.5, 14.4),
        ("px4", "EKF2_EV_DELAY", 0, 20),
        ("ardupilot", "VISO_DELAY_MS", 10, 20),
    ],
)
def test_the_fix_written_for_an_indoor_mocap_mission(
    autopilot: Autopilot, param: str, value: float, fixed: float
) -> None:
    ctx = context(autopilot, "mocap", "indoor", False)
    assert fixes(RULES, {param: float(value)}, "alpha", ctx)[param] == pytest.approx(fixed)
