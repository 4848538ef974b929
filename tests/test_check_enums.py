"""An enum parameter set to a value its firmware does not define fails the audit, named in one line.

The rules say what a mission needs ("not 4 (Terminate)"); a number the firmware has no meaning for
(PX4's GF_ACTION 6) satisfies such a rule, so the audit must refuse it on its own. The firmware
values are written out here from the parameter references, independently of gcs.check.enums.
"""

from __future__ import annotations

from typing import Any

import pytest

from gcs.check.audit import evaluate, fixes
from gcs.check.enums import ENUMS
from gcs.check.model import VehicleInfo, Verdict
from gcs.check.rules import RULES, Autopilot, Ref, Rule
from tests.test_check_rule_bounds import KINDS, context

# (autopilot, parameter): the values the firmware's parameter reference lists
FIRMWARE: dict[tuple[Autopilot, str], set[int]] = {
    ("px4", "GF_ACTION"): {0, 1, 2, 3, 4, 5},
    ("px4", "NAV_DLL_ACT"): {0, 1, 2, 3, 5, 6},
    ("px4", "NAV_RCL_ACT"): {1, 2, 3, 5, 6, 7},
    ("px4", "COM_OBL_RC_ACT"): {0, 1, 2, 3, 4, 5, 6, 7},
    ("px4", "COM_LOW_BAT_ACT"): {0, 2, 3},
    ("px4", "COM_RC_IN_MODE"): {0, 1, 2, 3, 4, 5, 6, 7, 8},
    ("px4", "EKF2_HGT_REF"): {0, 1, 2, 3},
    ("ardupilot", "FS_GCS_ENABLE"): {0, 1, 2, 3, 4, 5, 6, 7},
    ("ardupilot", "FS_THR_ENABLE"): {0, 1, 2, 3, 4, 5, 6, 7},
    ("ardupilot", "FENCE_ACTION"): {0, 1, 2, 3, 4, 5},
    ("ardupilot", "BATT_FS_LOW_ACT"): {0, 1, 2, 3, 4, 5, 6, 7},
    ("ardupilot", "BATT_FS_CRT_ACT"): {0, 1, 2, 3, 4, 5, 6, 7},
    ("ardupilot", "VISO_TYPE"): {0, 1, 2, 3},
    ("ardupilot", "EK3_SRC1_POSXY"): {0, 3, 4, 6},
    ("ardupilot", "EK3_SRC1_VELXY"): {0, 3, 4, 5, 6, 7},
    ("ardupilot", "EK3_SRC1_POSZ"): {0, 1, 2, 3, 4, 6},
    ("ardupilot", "EK3_SRC1_YAW"): {0, 1, 2, 3, 6, 8},
}


def _outside(values: set[int]) -> list[float]:
    """Just below and above the set, every hole in it, and a fraction between two values."""
    lo, hi = min(values), max(values)
    holes = [float(v) for v in range(lo, hi) if v not in values]
    return [lo - 1.0, hi + 1.0, *holes, lo + 0.5]


CASES = [
    (a, p, v, kind)
    for (a, p), values in FIRMWARE.items()
    for v in _outside(values)
    for kind in KINDS
]
INSIDE = [
    (a, p, float(v), kind)
    for (a, p), values in FIRMWARE.items()
    for v in sorted(values)
    for kind in KINDS
]


def _verdict(
    autopilot: Autopilot, param: str, value: float, kind: tuple[Any, ...]
) -> Verdict | None:
    ctx = context(autopilot, *kind)
    info = VehicleInfo(name="alpha", link="", reachable=True)
    found = [v for v in evaluate(RULES, {param: value}, info, ctx) if v.parameter == param]
    return found[0] if found else None


def test_the_audit_knows_the_firmware_values_written_here() -> None:
    listed = {(a, p): set(values) for a, table in ENUMS.items() for p, values in table.items()}
    assert listed == FIRMWARE


def test_every_listed_enum_is_a_parameter_the_audit_reads() -> None:
    read = {(r.autopilot, r.param) for r in RULES}
    assert set(FIRMWARE) <= read, sorted(set(FIRMWARE) - read)


def test_the_rules_name_and_write_only_firmware_values() -> None:
    for r in RULES:
        values = FIRMWARE.get((r.autopilot, r.param))
        if values is None:
            continue
        named = {float(v) for v in r.values if not isinstance(v, Ref)}
        if r.fix is not None and not isinstance(r.fix, Ref):
            named.add(float(r.fix))
        assert named <= values, (r.param, sorted(named - values))


@pytest.mark.parametrize(("autopilot", "param", "value", "kind"), CASES)
def test_an_undefined_value_fails_in_one_line_naming_it(
    autopilot: Autopilot, param: str, value: float, kind: tuple[object, ...]
) -> None:
    got = _verdict(autopilot, param, value, kind)
    if got is None:
        return  # the parameter is not judged in this kind of mission (e.g. EK3_SRC1_YAW on GPS)
    assert got.verdict == "fail", f"{param}={value:g} in {kind}: {got.verdict} ({got.why})"
    assert "\n" not in got.why
    assert param in got.why and f"{value:g}" in got.why and "not a value" in got.why
    # the fix is a value the firmware defines and the audit accepts
    assert got.fix is not None
    assert got.fix in FIRMWARE[(autopilot, param)]
    again = _verdict(autopilot, param, got.fix, kind)
    assert again is not None and again.verdict == "ok", again


@pytest.mark.parametrize(("autopilot", "param", "value", "kind"), INSIDE)
def test_a_defined_value_is_judged_by_the_rules_alone(
    autopilot: Autopilot, param: str, value: float, kind: tuple[object, ...]
) -> None:
    got = _verdict(autopilot, param, value, kind)
    assert got is None or "not a value" not in got.why


@pytest.mark.parametrize(
    ("autopilot", "param", "value", "fixed"),
    [
        ("px4", "GF_ACTION", 6, 5),  # the rules' own fix (Land)
        ("px4", "NAV_DLL_ACT", 4, 3),
        ("px4", "COM_LOW_BAT_ACT", 1, 2),
        ("ardupilot", "FS_GCS_ENABLE", 8, 5),
        ("ardupilot", "FENCE_ACTION", 6, 2),
        ("ardupilot", "EK3_SRC1_POSXY", 5, 6),  # the equals rule's value (ExternalNav)
    ],
)
def test_fix_writes_a_defined_value(
    autopilot: Autopilot, param: str, value: float, fixed: float
) -> None:
    ctx = context(autopilot, "mocap", "indoor", False)
    assert fixes(RULES, {param: float(value)}, "alpha", ctx)[param] == fixed


def test_nan_is_left_to_the_rules() -> None:
    got = _verdict("px4", "GF_ACTION", float("nan"), ("mocap", "indoor", False))
    assert got is not None and "not a value" not in got.why


def test_the_line_names_the_value_the_parameter_and_the_firmwares_values() -> None:
    got = _verdict("px4", "GF_ACTION", 6.0, ("mocap", "indoor", False))
    assert got is not None
    assert got.why == "6 is not a value PX4 defines for GF_ACTION (it has 0, 1, 2, 3, 4, 5)"
    got = _verdict("ardupilot", "EK3_SRC1_POSXY", 5.0, ("mocap", "indoor", False))
    assert got is not None
    assert got.why == "5 is not a value ArduPilot defines for EK3_SRC1_POSXY (it has 0, 3, 4, 6)"


def test_the_fix_of_an_undefined_value_skips_rules_that_give_none_or_another_undefined() -> None:
    # a table (not the shipped one) whose first rule derives no fix and whose second would
    # write another undefined value: the fix is the third rule's, the first defined one
    rules = (
        Rule("px4", "GF_ACTION", "range", "warn", "r", lo=0, hi=9),
        Rule("px4", "GF_ACTION", "none_of", "fail", "a", values=(4,), fix=9),
        Rule("px4", "GF_ACTION", "none_of", "fail", "b", values=(3,), fix=5),
    )
    ctx = context("px4", "mocap", "indoor", False)
    info = VehicleInfo(name="alpha", link="", reachable=True)
    (got,) = evaluate(rules, {"GF_ACTION": 7.0}, info, ctx)
    assert got.verdict == "fail" and got.fix == 5.0
    # and no fix at all when no rule gives a defined value
    (got,) = evaluate(rules[:2], {"GF_ACTION": 7.0}, info, ctx)
    assert got.verdict == "fail" and got.fix is None
