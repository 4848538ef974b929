"""The simulated battery failsafes act at the levels and with the actions the firmware does.

PX4 (commander ``fromBatteryWarningActParam``): ``BAT_LOW_THR`` only warns; at
``BAT_CRIT_THR`` ``COM_LOW_BAT_ACT`` 1 / 3 return and 2 lands, at ``BAT_EMERGEN_THR`` 1
returns and 2 / 3 land; 0 only ever warns. ArduPilot (AP_BattMonitor): low and critical are
each reached by voltage or by the mAh left of ``BATT_CAPACITY`` (0 = off) and run
``BATT_FS_LOW_ACT`` / ``BATT_FS_CRT_ACT``. A small pack drains through every level in a hover.
"""

from __future__ import annotations

import pytest

from sitl.fleet import Fleet
from sitl.personality import BatteryLevel, Failsafe
from sitl.personality_ardupilot import ArduPilotPersonality
from sitl.personality_px4 import PX4Personality
from tests.test_sitl_vehicle import M, command, lockstep, run_for, take_off

SMALL_PACK = {"capacity_mah": 500.0, "flying_current_a": 15.0, "idle_current_a": 0.0}
PX4_THR = {"BAT_LOW_THR": 0.15, "BAT_CRIT_THR": 0.07, "BAT_EMERGEN_THR": 0.05}


def _until_level(f: Fleet, level: BatteryLevel, limit_s: float = 60.0) -> None:
    v = f["v"].vehicle
    for _ in range(round(limit_s / 0.5)):
        if v._battery_level >= level:
            return
        run_for(f, 0.5)
    raise AssertionError(f"never reached {level.name} (charge {v.battery.fraction:.3f})")


def _modes_after(autopilot: str, start: float, params: dict[str, float]) -> dict[str, str]:
    """The mode right after each battery level is reached, in a hover from ``start``."""
    f = lockstep(autopilot, params=params, battery={**SMALL_PACK, "start_fraction": start})
    take_off(f)
    hover = f["v"].state().mode
    out = {"hover": hover}
    levels = [BatteryLevel.LOW, BatteryLevel.CRITICAL]
    if autopilot == "px4":
        levels.append(BatteryLevel.EMERGENCY)
    for level in levels:
        _until_level(f, level)
        run_for(f, 0.1)
        out[level.name.lower()] = f["v"].state().mode
    return out


@pytest.mark.parametrize(
    ("act", "critical", "emergency"),
    [
        (0, "AUTO_LOITER", "AUTO_LOITER"),  # Warning: nothing but messages
        (2, "AUTO_LAND", "AUTO_LAND"),
        (3, "AUTO_RTL", "AUTO_LAND"),  # Return at critical, Land at emergency
    ],
)
def test_px4_acts_at_critical_and_emergency_not_at_low(
    act: int, critical: str, emergency: str
) -> None:
    modes = _modes_after("px4", 0.17, {**PX4_THR, "COM_LOW_BAT_ACT": act})
    assert modes["hover"] == "AUTO_LOITER"
    assert modes["low"] == "AUTO_LOITER"  # low only warns, whatever COM_LOW_BAT_ACT says
    assert modes["critical"] == critical
    # once landing, an emergency does not turn it around
    assert modes["emergency"] == (critical if critical == "AUTO_LAND" else emergency)


def test_px4_warns_at_low_with_a_message_and_names_the_level_it_acts_at() -> None:
    f = lockstep(
        "px4",
        params={**PX4_THR, "COM_LOW_BAT_ACT": 2},
        battery=SMALL_PACK | {"start_fraction": 0.16},
    )
    take_off(f)
    _until_level(f, BatteryLevel.CRITICAL)
    run_for(f, 0.1)
    texts = [e.text for e in f.events if e.kind in ("battery", "failsafe")]
    assert "Battery low" in texts
    assert any("battery critical" in t and "land" in t for t in texts), texts


@pytest.mark.parametrize(
    ("params", "low", "critical"),
    [
        # by mAh left of BATT_CAPACITY: 100 mAh left is low, 50 critical
        (
            {"BATT_LOW_MAH": 100, "BATT_CRT_MAH": 50, "BATT_FS_LOW_ACT": 2, "BATT_FS_CRT_ACT": 1},
            "RTL",
            "LAND",
        ),
        # the low action off: only the critical one acts
        (
            {"BATT_LOW_MAH": 100, "BATT_CRT_MAH": 50, "BATT_FS_LOW_ACT": 0, "BATT_FS_CRT_ACT": 1},
            "GUIDED",
            "LAND",
        ),
        # by voltage (4S: 3.5 V + 0.7 V x charge a cell): 14.4 V is low, 14.2 V critical
        (
            {
                "BATT_LOW_VOLT": 14.4,
                "BATT_CRT_VOLT": 14.2,
                "BATT_FS_LOW_ACT": 2,
                "BATT_FS_CRT_ACT": 1,
            },
            "RTL",
            "LAND",
        ),
    ],
)
def test_ardupilot_runs_its_low_and_critical_actions(
    params: dict[str, float], low: str, critical: str
) -> None:
    base = {"BATT_CAPACITY": 500, "BATT_LOW_VOLT": 0.0, "BATT_CRT_VOLT": 0.0}
    modes = _modes_after("ardupilot", 0.3, {**base, **params})
    assert modes["hover"] == "GUIDED"
    assert (modes["low"], modes["critical"]) == (low, critical)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_landing_vehicle_is_not_sent_home_by_a_later_level(autopilot: str) -> None:
    """Both firmwares rank Land above Return: a critical level's Return leaves it landing."""
    params = (
        {**PX4_THR, "COM_LOW_BAT_ACT": 3}
        if autopilot == "px4"
        else {"BATT_CAPACITY": 500, "BATT_CRT_MAH": 50, "BATT_FS_CRT_ACT": 2, "BATT_LOW_VOLT": 0}
    )
    f = lockstep(autopilot, params=params, battery=SMALL_PACK)
    take_off(f, 3.0)
    assert command(f, M.MAV_CMD_NAV_LAND) == 0
    run_for(f, 0.2)
    landing = f["v"].state().mode
    v = f["v"].vehicle
    v.battery.consumed_mah = 500.0 - 30.0  # 6 %: PX4 critical, ArduPilot 30 mAh left
    run_for(f, 0.2)
    assert v._battery_level is BatteryLevel.CRITICAL
    assert f["v"].state().mode == landing
    assert any(e.text == "Battery critical" for e in f.events)


def test_ardupilot_without_a_monitor_never_acts() -> None:
    p = ArduPilotPersonality()
    params = {
        "BATT_MONITOR": 0,
        "BATT_CAPACITY": 500,
        "BATT_LOW_VOLT": 14.0,
        "BATT_CRT_VOLT": 13.0,
        "BATT_LOW_MAH": 100,
        "BATT_CRT_MAH": 50,
    }
    assert p.battery_level(0.0, 10.0, 500.0, params) is BatteryLevel.NONE
    assert p.battery_level(0.0, 10.0, 500.0, {**params, "BATT_MONITOR": 4}) is BatteryLevel.CRITICAL


@pytest.mark.parametrize("act", [0, 1, 2, 3, 4, 5])
def test_px4_low_never_acts(act: int) -> None:
    assert PX4Personality().battery_action(BatteryLevel.LOW, {"COM_LOW_BAT_ACT": act}) is (
        Failsafe.NONE
    )
