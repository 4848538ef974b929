"""Battery-failsafe rules: each bound of each rule just inside and just outside, the numbers
derived from the mission's pack and flight, and the values ``--fix`` writes."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.check.audit import evaluate, fixes, holds
from gcs.check.battery import battery_refs, flight_time_s
from gcs.check.context import mission_context
from gcs.check.model import MissionContext, VehicleInfo
from gcs.check.rules import (
    ARDUPILOT_BATTERY_RULES,
    PX4_BATTERY_RULES,
    RULES,
    Autopilot,
    Rule,
    resolve,
)
from gcs.config.mission import MissionConfig
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "mission_configs" / "missions"
BATTERY_RULES = PX4_BATTERY_RULES + ARDUPILOT_BATTERY_RULES


def _mission(autopilot: Autopilot = "px4", **changes: Any) -> MissionConfig:
    name = "indoor-px4.yaml" if autopilot == "px4" else "indoor-ardupilot.yaml"
    data: dict[str, Any] = yaml.safe_load((MISSIONS / name).read_text())
    data.pop("qtable", None)
    for k, v in changes.items():
        data[k] = v
    return MissionConfig.model_validate(data)


def _ctx(mission: MissionConfig, **kw: Any) -> MissionContext:
    return mission_context(mission, **kw)


def _verdicts(
    mission: MissionConfig, params: dict[str, float], **kw: Any
) -> dict[str, tuple[str, float | None]]:
    ctx = _ctx(mission, **kw)
    name = next(iter(mission.vehicles))
    info = VehicleInfo(name=name, link="", reachable=True)
    return {v.parameter: (v.verdict, v.fix) for v in evaluate(RULES, params, info, ctx)}


def _defaults(autopilot: Autopilot) -> dict[str, float]:
    table = PX4_PARAMS if autopilot == "px4" else ARDUPILOT_PARAMS
    return {s.name: float(s.default) for s in table}


def _refs(mission: MissionConfig) -> dict[str, float]:
    plan = next(iter(_ctx(mission).vehicles.values()))
    return {"sysid": float(plan.sysid), **plan.refs}


def _step(bound: float) -> float:
    return max(1e-3, 1e-3 * abs(bound))


@pytest.mark.parametrize("rule", [r for r in BATTERY_RULES if r.kind == "range"], ids=str)
def test_each_range_bound_holds_just_inside_and_breaks_just_outside(rule: Rule) -> None:
    refs = _refs(_mission(rule.autopilot))
    lo, hi = resolve(rule.lo, refs), resolve(rule.hi, refs)
    assert lo < hi, (rule.param, lo, hi)  # the mission's numbers leave room to comply
    for bound, outward in ((lo, -1.0), (hi, 1.0)):
        if math.isinf(bound):
            continue
        inside, outside = bound - outward * _step(bound), bound + outward * _step(bound)
        if any(math.isclose(outside, u, abs_tol=1e-9) for u in rule.unless):
            continue  # lo == 0 and 0 means "off"
        assert holds(rule, bound, refs), (rule.param, bound)
        assert holds(rule, inside, refs), (rule.param, inside)
        assert not holds(rule, outside, refs), (rule.param, outside)


@pytest.mark.parametrize("rule", [r for r in BATTERY_RULES if r.kind != "range"], ids=str)
def test_each_listed_value_is_judged_and_the_fix_complies(rule: Rule) -> None:
    refs = _refs(_mission(rule.autopilot))
    listed = [resolve(v, refs) for v in rule.values]
    for v in listed:
        assert holds(rule, v, refs) == (rule.kind != "none_of"), (rule.param, v)
    if rule.fix is not None:
        assert holds(rule, resolve(rule.fix, refs), refs)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_fixed_firmware_defaults_leave_no_battery_rule_broken(autopilot: Autopilot) -> None:
    mission = _mission(autopilot)
    ctx = _ctx(mission)
    params = _defaults(autopilot)
    name = next(iter(mission.vehicles))
    params.update(fixes(RULES, params, name, ctx))
    refs = _refs(mission)
    for r in BATTERY_RULES:
        if r.autopilot == autopilot and ctx.applies(r.applies):
            assert holds(r, params[r.param], refs), (r.param, params[r.param])


def test_px4_sitl_defaults_indoors_fail_on_return_and_fix_to_land() -> None:
    got = _verdicts(_mission("px4"), _defaults("px4"))
    assert got["COM_LOW_BAT_ACT"] == ("fail", 2.0)
    assert got["BAT1_N_CELLS"][0] == "ok"  # the simulated pack is 4S, PX4's default
    assert got["BAT1_CAPACITY"] == ("warn", 5000.0)
    assert got["BAT_CRIT_THR"][0] == "ok"  # 0.07 sits between reserve and the GCS's 0.2


def test_a_3s_pack_fails_px4s_cell_count_and_ardupilots_voltages_follow_the_pack() -> None:
    pack = {"cells": 3, "capacity_mah": 2200, "flying_current_a": 12}
    px4 = _verdicts(_mission("px4", battery=pack), _defaults("px4"))
    assert px4["BAT1_N_CELLS"] == ("fail", 3.0)
    ap = _verdicts(_mission("ardupilot", battery=pack), _defaults("ardupilot"))
    assert ap["BATT_LOW_VOLT"][0] == "ok"  # 10.5 V is 3.5 V a cell of a 3S pack
    assert ap["BATT_CRT_VOLT"] == ("warn", pytest.approx(10.5))
    six = {"cells": 6, "capacity_mah": 5000, "flying_current_a": 20}
    ap6 = _verdicts(_mission("ardupilot", battery=six), _defaults("ardupilot"))
    assert ap6["BATT_LOW_VOLT"] == ("fail", pytest.approx(21.6))


def test_with_a_safety_pilot_a_warning_only_failsafe_is_a_warning() -> None:
    params = _defaults("px4") | {"COM_LOW_BAT_ACT": 0.0}
    assert _verdicts(_mission("px4"), params)["COM_LOW_BAT_ACT"][0] == "fail"
    assert _verdicts(_mission("px4"), params, rc=True)["COM_LOW_BAT_ACT"][0] == "warn"
    ap = _defaults("ardupilot")
    assert _verdicts(_mission("ardupilot"), ap, rc=True)["BATT_FS_CRT_ACT"][0] == "warn"
    assert _verdicts(_mission("ardupilot"), ap)["BATT_FS_CRT_ACT"][0] == "fail"


def test_a_critical_level_that_fires_mid_mission_fails() -> None:
    # a small pack on a long slow path: a full pack ends the mission at about half charge
    pack = {"cells": 4, "capacity_mah": 1000, "flying_current_a": 20}
    m = _mission("px4", battery=pack)
    refs = _refs(m)
    assert 0.3 < refs["bat_end_frac"] < 0.9
    crit = refs["bat_end_frac"] + 0.05
    got = _verdicts(m, _defaults("px4") | {"BAT_CRIT_THR": crit})
    verdict, fix = got["BAT_CRIT_THR"]
    assert verdict == "fail" and fix is not None
    assert refs["bat_reserve_frac"] <= fix <= refs["bat_gcs_land_frac"]


packs = st.fixed_dictionaries(
    {
        "cells": st.integers(1, 14),
        "capacity_mah": st.floats(500, 25_000),  # x4 stays within the model's 100 Ah
        "flying_current_a": st.floats(2, 120),
    }
)


@settings(max_examples=40, deadline=None)
@given(pack=packs, speed=st.floats(0.1, 3.0), more=st.floats(1.0, 4.0))
@example(pack={"cells": 4, "capacity_mah": 500.0, "flying_current_a": 120.0}, speed=0.1, more=4.0)
@example(pack={"cells": 1, "capacity_mah": 25_000.0, "flying_current_a": 2.0}, speed=1.0, more=4.0)
def test_derived_numbers_are_physical(pack: dict[str, Any], speed: float, more: float) -> None:
    base = _mission("px4", battery=pack)
    world = base.world.model_dump()
    world["path"]["speed"] = speed
    m = _mission("px4", battery=pack, world=world)
    bigger = _mission(
        "px4", battery=pack | {"capacity_mah": pack["capacity_mah"] * more}, world=world
    )
    v = next(iter(m.vehicles.values()))
    r, rb = battery_refs(m, v), battery_refs(bigger, v)
    assert 0.0 < r["bat_reserve_frac"] <= r["bat_end_frac"] <= 1.0
    assert r["bat_reserve_frac"] <= r["bat_gcs_land_frac"] <= r["bat_end_frac"]
    # a bigger pack needs a smaller share of itself to land and keeps more after the mission
    assert rb["bat_reserve_frac"] <= r["bat_reserve_frac"]
    if r["bat_end_frac"] > r["bat_reserve_frac"]:  # the smaller pack can fly the mission
        assert rb["bat_end_frac"] >= r["bat_end_frac"]
    # ArduPilot's mAh numbers are the same fractions of the pack, on the safe side of them
    assert r["bat_reserve_mah"] >= r["bat_reserve_frac"] * pack["capacity_mah"] - 1e-6
    assert r["bat_end_mah"] <= r["bat_end_frac"] * pack["capacity_mah"] + 1e-6
    assert r["batt_volt_min"] < r["batt_crt_volt"] < r["batt_low_volt"] < r["batt_volt_max"]
    # flying slower takes longer
    slower = world | {"path": world["path"] | {"speed": speed / 2}}
    assert flight_time_s(_mission("px4", battery=pack, world=slower), v) > flight_time_s(m, v)
