"""Audit rows that depend on who else can fly the vehicle: a safety pilot's RC rules, and a
signed mission reaching ArduPilot over its SERIAL0 (USB), which accepts unsigned packets."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.check.audit import evaluate
from gcs.check.context import mission_context
from gcs.check.identity import ROW_SIGNING_PORT, identity_checks
from gcs.check.model import MissionContext, VehicleInfo, VehiclePlan
from gcs.check.rules import RULES, Autopilot
from gcs.config.mission import load_mission
from sitl.params import ARDUPILOT_PARAMS, PX4_PARAMS

_mav = mavutil.mavlink


def _ctx(autopilot: Autopilot, link: str, **kw: object) -> MissionContext:
    plan = VehiclePlan("alpha", autopilot, link, 1, {})
    base: dict[str, object] = {
        "mission": "t",
        "pose_source": "mocap",
        "site": "indoor",
        "rc": False,
        "signing": True,
    }
    return MissionContext(vehicles={"alpha": plan}, **(base | kw))  # type: ignore[arg-type]


def _info(link: str, autopilot: int = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA) -> VehicleInfo:
    return VehicleInfo(
        name="alpha",
        link=link,
        reachable=True,
        sysid=1,
        autopilot=autopilot,
        vehicle_type=_mav.MAV_TYPE_QUADROTOR,
        mavlink_version=2,
        signed=True,
    )


@pytest.mark.parametrize(
    ("link", "usb"),
    [
        ("/dev/ttyACM0:115200", True),
        ("serial:/dev/cu.usbmodem14101", True),
        ("/dev/serial/by-id/usb-ArduPilot_Pixhawk1_1F0038-if00", True),
        ("/dev/ttyUSB0:57600", False),  # a telemetry radio: SERIAL1 or later
        ("udpin:0.0.0.0:14550", False),  # cannot be told: the guide says check by hand
        ("tcp:127.0.0.1:5760", True),  # ArduPilot SITL's SERIAL0
        ("tcp:127.0.0.1:5770", True),  # and the second instance's
        ("tcp:127.0.0.1:5762", False),  # SITL's SERIAL1
    ],
)
def test_a_signed_mission_over_ardupilots_usb_is_warned(link: str, usb: bool) -> None:
    rows = {r.parameter: r for r in identity_checks(_info(link), _ctx("ardupilot", link))}
    if usb:
        assert rows[ROW_SIGNING_PORT].verdict == "warn"
        assert "SERIAL0" in rows[ROW_SIGNING_PORT].why
    else:
        assert ROW_SIGNING_PORT not in rows
    # unsigned missions and PX4 have nothing to warn about
    unsigned = identity_checks(
        replace(_info(link), signed=False), _ctx("ardupilot", link, signing=False)
    )
    assert ROW_SIGNING_PORT not in {r.parameter for r in unsigned}
    px4 = identity_checks(_info(link, _mav.MAV_AUTOPILOT_PX4), _ctx("px4", link))
    assert ROW_SIGNING_PORT not in {r.parameter for r in px4}


MISSIONS = Path(__file__).resolve().parents[1] / "mission_configs" / "missions"


def _verdicts(autopilot: Autopilot, params: dict[str, float], **kw: Any) -> dict[str, str]:
    mission = load_mission(MISSIONS / f"indoor-{autopilot}.yaml")
    ctx = mission_context(mission, **kw)
    info = VehicleInfo(name="alpha", link="", reachable=True)
    return {v.parameter: v.verdict for v in evaluate(RULES, params, info, ctx)}


def test_a_pilot_needs_px4_to_listen_to_the_transmitter_and_not_return_indoors() -> None:
    d = {s.name: float(s.default) for s in PX4_PARAMS}
    for mode, verdict in ((0.0, "ok"), (1.0, "fail"), (3.0, "ok"), (4.0, "fail")):
        assert _verdicts("px4", d | {"COM_RC_IN_MODE": mode}, rc=True)["COM_RC_IN_MODE"] == verdict
    assert _verdicts("px4", d, rc=True)["NAV_RCL_ACT"] == "fail"  # default 2, Return, indoors
    assert _verdicts("px4", d, rc=True, site="outdoor")["NAV_RCL_ACT"] == "ok"
    assert _verdicts("px4", d | {"NAV_RCL_ACT": 3.0}, rc=True)["NAV_RCL_ACT"] == "ok"
    assert "NAV_RCL_ACT" not in _verdicts("px4", d)  # no transmitter: nothing to lose
    assert _verdicts("px4", d, rc=True)["COM_RC_OVERRIDE"] == "warn"  # default 1: auto only
    assert _verdicts("px4", d | {"COM_RC_OVERRIDE": 3.0}, rc=True)["COM_RC_OVERRIDE"] == "ok"


def test_a_pilot_needs_ardupilots_rc_failsafe_on_and_landing_indoors() -> None:
    d = {s.name: float(s.default) for s in ARDUPILOT_PARAMS}
    assert _verdicts("ardupilot", d, rc=True)["FS_THR_ENABLE"] == "fail"  # default 1, RTL
    assert _verdicts("ardupilot", d | {"FS_THR_ENABLE": 0.0}, rc=True)["FS_THR_ENABLE"] == "fail"
    assert _verdicts("ardupilot", d | {"FS_THR_ENABLE": 3.0}, rc=True)["FS_THR_ENABLE"] == "ok"
    assert _verdicts("ardupilot", d, rc=True, site="outdoor")["FS_THR_ENABLE"] == "ok"
    assert "FS_THR_ENABLE" not in _verdicts("ardupilot", d)
