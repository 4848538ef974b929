"""What the audit says a parameter needs, how it derives a fix, and its tolerances, rule by rule.

Synthetic rules exercise each kind of condition on its own (the shipped table has no
``bits_clear`` and every range in it names its fix); the shipped table's combined statements
are checked for the parameters several rules share.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import pytest

from gcs.check.audit import combined_needed, evaluate, fix_value, fixes, holds, needed_text
from gcs.check.model import MissionContext, VehicleInfo, VehiclePlan
from gcs.check.rules import RULES, Autopilot, Ref, Rule, parameter_names, rules_for
from tests.test_check_rule_bounds import REFS as RULE_REFS

REFS = {"lo_m": 2.0, "hi_m": 6.0, "sysid": 3.0}
TABLE_REFS = {"sysid": 3.0, **RULE_REFS}


def rule(kind: str, **kw: Any) -> Rule:
    return Rule("px4", "P", kind, kw.pop("severity", "fail"), "why", **kw)  # type: ignore[arg-type]


def group(
    autopilot: Autopilot, param: str, site: str = "indoor", pose: str = "mocap"
) -> list[Rule]:
    ctx = MissionContext("m", pose, site, False, False, {})  # type: ignore[arg-type]
    return [r for r in rules_for(autopilot) if r.param == param and ctx.applies(r.applies)]


# -- needed_text, one kind at a time ----------------------------------------------------------
@pytest.mark.parametrize(
    ("r", "text"),
    [
        (rule("equals", values=(4,), labels={4: "Land"}), "= 4 (Land)"),
        (rule("equals", values=(7,)), "= 7"),
        (rule("equals", values=(0.25,)), "= 0.25"),
        (rule("equals", values=(Ref("sysid"),)), "= 3"),
        (rule("one_of", values=(3, 5), labels={3: "Return"}), "one of 3 (Return), 5"),
        (rule("none_of", values=(5, 6), fix=1), "not 5, 6"),
        (rule("range", lo=0.1, hi=2.0), "0.1 … 2"),
        (rule("range", hi=2.5), "≤ 2.5"),
        (rule("range", lo=Ref("lo_m")), "≥ 2"),
        (rule("range", lo=Ref("lo_m"), hi=Ref("hi_m"), unless=(0,)), "2 … 6 (or 0)"),
        (rule("bits_set", mask=0b1011), "bit 0,1,3 set"),
        (rule("bits_clear", mask=0b100), "bit 2 clear"),
    ],
)
def test_needed_text_states_each_kind(r: Rule, text: str) -> None:
    assert needed_text(r, REFS) == text


# -- combined_needed: several rules on one parameter of the shipped table ------------------------
@pytest.mark.parametrize(
    ("autopilot", "param", "site", "pose", "text"),
    [
        ("px4", "COM_OF_LOSS_T", "indoor", "mocap", "0.3 … 1"),  # the ranges intersected
        ("px4", "COM_OBL_RC_ACT", "indoor", "mocap", "= 4 (Land)"),  # an equals says it all
        (
            "px4",
            "NAV_DLL_ACT",
            "indoor",
            "mocap",
            "not 0 (Disabled), 2 (Return), 5 (Terminate), 6 (Disarm)",
        ),
        ("px4", "NAV_DLL_ACT", "outdoor", "gps", "not 0 (Disabled), 5 (Terminate), 6 (Disarm)"),
        ("px4", "EKF2_EV_CTRL", "indoor", "mocap", "bit 0,1,3 set"),  # masks merged
        ("px4", "GF_MAX_HOR_DIST", "indoor", "mocap", "8.5 … 17"),  # warn's range has no 'unless'
        ("ardupilot", "GUID_TIMEOUT", "indoor", "mocap", "0.1 … 1"),
        ("ardupilot", "GUID_TIMEOUT", "outdoor", "gps", "0.1 … 3"),
        ("ardupilot", "VISO_TYPE", "indoor", "mocap", "one of 1 (MAVLink), 3 (VOXL)"),
        ("ardupilot", "FENCE_ALT_MAX", "indoor", "mocap", "3 … 7"),
    ],
)
def test_combined_needed_states_the_strictest_requirement_once(
    autopilot: Autopilot, param: str, site: str, pose: str, text: str
) -> None:
    assert combined_needed(group(autopilot, param, site, pose), TABLE_REFS) == text


def test_combined_needed_of_synthetic_groups() -> None:
    one_of = rule("one_of", values=(1, 2, 3))
    assert combined_needed([one_of, rule("none_of", values=(2,), fix=1)], {}) == "one of 1, 3"
    # nothing left once the exclusions are taken out: say so rather than list nothing
    assert (
        combined_needed([rule("one_of", values=(2,)), rule("none_of", values=(2,), fix=1)], {})
        == "one of 0"
    )
    ranges = [
        rule("range", lo=1.0, hi=9.0, unless=(0,)),
        rule("range", lo=2.0, hi=5.0, unless=(0, 7)),
    ]
    assert combined_needed(ranges, {}) == "2 … 5 (or 0)"
    both = [rule("bits_set", mask=1), rule("bits_clear", mask=4), rule("bits_clear", mask=8)]
    assert combined_needed(both, {}) == "bit 0 set; bit 2,3 clear"
    mixed = [rule("range", lo=1.0, hi=4.0), rule("none_of", values=(3,), fix=1)]
    assert combined_needed(mixed, {}) == "1 … 4; not 3"


# -- holds: tolerances and odd values ---------------------------------------------------------
def f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def test_ranges_hold_at_their_bounds_as_read_back_in_float32_and_not_beyond() -> None:
    r = rule("range", lo=0.3, hi=1.7)
    for x in (0.3, f32(0.3), 1.7, f32(1.7)):
        assert holds(r, x, {})
    for x in (0.3 - 1e-5, 1.7 + 1e-5, 0.299, 1.701):
        assert not holds(r, x, {})
    big = rule("range", lo=100.0, hi=5000.0)  # the tolerance scales with the bound
    assert holds(big, 5000.0 + 4e-3, {}) and not holds(big, 5000.0 + 6e-3, {})
    assert holds(big, 100.0 - 9e-5, {}) and not holds(big, 100.0 - 2e-4, {})


def test_values_match_within_float32_precision() -> None:
    assert holds(rule("equals", values=(0.7,)), f32(0.7), {})
    assert not holds(rule("equals", values=(0.7,)), 0.7001, {})
    assert holds(rule("equals", values=(3000.0,)), 3000.002, {})  # relative, not absolute
    assert holds(rule("one_of", values=(Ref("lo_m"), 9)), 2.0, REFS)
    assert not holds(rule("none_of", values=(Ref("lo_m"),), fix=1), 2.0, REFS)


def test_unless_exempts_its_values_only() -> None:
    r = rule("range", lo=5.0, unless=(0,))
    assert holds(r, 0.0, {}) and holds(r, 1e-9, {}) and not holds(r, 1.0, {})


def test_bits_with_odd_values() -> None:
    s, c = rule("bits_set", mask=0b101), rule("bits_clear", mask=0b010)
    assert holds(s, 5.0, {}) and holds(s, 7.0, {}) and not holds(s, 4.0, {})
    assert holds(c, 5.0, {}) and not holds(c, 2.0, {}) and not holds(c, 3.0, {})
    assert holds(s, 4.9999999, {})  # a float32 read-back of 5
    for bad in (math.inf, -math.inf, math.nan):
        assert not holds(s, bad, {}) and not holds(c, bad, {})


# -- fix_value: derived fixes ------------------------------------------------------------------
def test_derived_fixes() -> None:
    assert fix_value(rule("equals", values=(Ref("sysid"),)), 9.0, REFS) == 3.0
    assert fix_value(rule("one_of", values=(4, 5)), 0.0, {}) == 4.0
    r = rule("range", lo=Ref("lo_m"), hi=Ref("hi_m"))
    assert [fix_value(r, v, REFS) for v in (0.5, 4.0, 9.0)] == [2.0, 4.0, 6.0]
    assert fix_value(r, math.nan, REFS) == 2.0  # unknown: the nearest bound to zero
    assert fix_value(rule("range", lo=-5.0, hi=5.0), math.nan, {}) == 0.0
    assert fix_value(rule("bits_set", mask=0b100), 3.0, {}) == 7.0
    assert fix_value(rule("bits_set", mask=0b100), math.nan, {}) == 4.0
    assert fix_value(rule("bits_clear", mask=0b110), 7.0, {}) == 1.0
    assert fix_value(rule("bits_clear", mask=0b110), math.inf, {}) == 0.0
    assert fix_value(rule("none_of", values=(5,), fix=Ref("lo_m")), 5.0, REFS) == 2.0


# -- evaluate and fixes ------------------------------------------------------------------------
def ctx(autopilot: Autopilot = "px4") -> MissionContext:
    plan = VehiclePlan("alpha", autopilot, "udpin:127.0.0.1:1", 3, TABLE_REFS)
    return MissionContext("m", "mocap", "indoor", False, False, {"alpha": plan})


def info() -> VehicleInfo:
    return VehicleInfo(name="alpha", link="", reachable=True)


def test_verdict_rows_carry_the_vehicle_value_need_and_reason() -> None:
    rows = {
        v.parameter: v
        for v in evaluate(
            RULES, {"COM_OF_LOSS_T": 60.0, "NAV_DLL_ACT": 3.0, "EKF2_HGT_REF": 1.0}, info(), ctx()
        )
    }
    bad, good = rows["COM_OF_LOSS_T"], rows["NAV_DLL_ACT"]
    assert (bad.vehicle, bad.value, bad.verdict, bad.needed, bad.fix) == (
        "alpha",
        60.0,
        "fail",
        "0.1 … 2",
        1.0,
    )
    assert bad.why.startswith("seconds without setpoints")
    assert (good.vehicle, good.value, good.verdict, good.why, good.fix) == (
        "alpha",
        3.0,
        "ok",
        "as needed",
        None,
    )
    missing = rows["COM_OBL_RC_ACT"]
    assert (missing.vehicle, missing.value, missing.verdict) == ("alpha", None, "warn")
    assert missing.needed == "= 4 (Land)"
    assert missing.why == (
        "not reported by the vehicle (another firmware may name it differently; check it by hand)"
    )
    assert rows["EKF2_HGT_REF"].reboot and not bad.reboot


def test_an_alias_answers_for_its_parameter() -> None:
    rows = {v.parameter: v for v in evaluate(RULES, {"MAV_SYSID": 3.0}, info(), ctx("ardupilot"))}
    assert rows["MAV_SYSID"].verdict == "ok" and "SYSID_THISMAV" not in rows


def test_a_vehicle_not_in_the_mission_is_named() -> None:
    with pytest.raises(KeyError, match="vehicle 'zulu' is not in mission 'm'"):
        evaluate(RULES, {}, VehicleInfo(name="zulu", link="", reachable=True), ctx())


def test_fixes_are_only_for_bad_rows_with_a_value_to_write() -> None:
    got = fixes(
        RULES, {"COM_OF_LOSS_T": 60.0, "NAV_DLL_ACT": 3.0, "MAV_SYS_ID": 3.0}, "alpha", ctx()
    )
    assert got["COM_OF_LOSS_T"] == 1.0
    assert "NAV_DLL_ACT" not in got and "MAV_SYS_ID" not in got  # ok
    assert "COM_OBL_RC_ACT" not in got  # not reported: nothing to start from


def test_a_custom_rule_table_is_used_as_given() -> None:
    mine = (Rule("px4", "ONLY_ME", "equals", "fail", "why", values=(1,)),)
    assert parameter_names("px4", mine) == ["ONLY_ME"]
    assert [v.parameter for v in evaluate(mine, {"ONLY_ME": 1.0}, info(), ctx())] == ["ONLY_ME"]


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"kind": "equals", "values": (1, 2)}, "P: 'equals' takes exactly one value"),
        ({"kind": "one_of"}, "P: 'one_of' needs at least one value"),
        ({"kind": "none_of"}, "P: 'none_of' needs at least one value"),
        ({"kind": "bits_set", "mask": 0}, "P: 'bits_set' needs a positive mask"),
        ({"kind": "bits_clear", "mask": -1}, "P: 'bits_clear' needs a positive mask"),
        ({"kind": "none_of", "values": (1,)}, "P: 'none_of' cannot derive a fix; give one"),
        ({"kind": "equals", "values": (1,), "applies": "moon"}, "P: unknown 'applies' 'moon'"),
    ],
)
def test_a_malformed_rule_is_refused_by_name(kw: dict, message: str) -> None:
    rest = {k: v for k, v in kw.items() if k != "kind"}
    with pytest.raises(ValueError, match=message):
        Rule("px4", "P", kw["kind"], "fail", "why", **rest)


def test_a_one_bit_mask_is_a_rule() -> None:
    assert rule("bits_set", mask=1).mask == 1


def test_the_float32_tolerance_is_a_millionth_below_one() -> None:
    r = rule("range", lo=0.3, hi=0.7)
    assert holds(r, 0.3 - 0.9e-6, {}) and not holds(r, 0.3 - 1.5e-6, {})
    assert holds(r, 0.7 + 0.9e-6, {}) and not holds(r, 0.7 + 1.5e-6, {})


def test_combined_statements_resolve_mission_values() -> None:
    one_of = rule("one_of", values=(Ref("lo_m"), Ref("hi_m"), 9))
    none_of = rule("none_of", values=(Ref("hi_m"),), fix=1)
    assert combined_needed([one_of, none_of], REFS) == "one of 2, 9"
    assert combined_needed([none_of], REFS) == "not 6"


def test_an_ok_row_states_what_all_its_rules_need() -> None:
    rows = {v.parameter: v for v in evaluate(RULES, {"NAV_DLL_ACT": 3.0}, info(), ctx())}
    assert rows["NAV_DLL_ACT"].needed == "not 0 (Disabled), 2 (Return), 5 (Terminate), 6 (Disarm)"
