"""What a vehicle said about itself, judged: link, system id, autopilot, type, MAVLink 2,
signing, firmware; and the swarm-wide check of duplicated system ids. Pure."""

from __future__ import annotations

import re
from collections.abc import Mapping

from pymavlink import mavutil

from gcs.check.model import MissionContext, Outcome, VehicleInfo, Verdict
from gcs.check.names import autopilot_name, decode_version, firmware_string, type_name
from gcs.check.rules import Autopilot

_mav = mavutil.mavlink

AUTOPILOT_IDS: Mapping[Autopilot, int] = {
    "px4": _mav.MAV_AUTOPILOT_PX4,
    "ardupilot": _mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
}
MULTIROTOR_TYPES = frozenset(
    {
        _mav.MAV_TYPE_QUADROTOR,
        _mav.MAV_TYPE_HEXAROTOR,
        _mav.MAV_TYPE_OCTOROTOR,
        _mav.MAV_TYPE_TRICOPTER,
        _mav.MAV_TYPE_DODECAROTOR,
        _mav.MAV_TYPE_COAXIAL,
    }
)

# Rows that are not parameters carry these names in the table and the JSON report.

ROW_LINK = "link"
ROW_SYSID = "system id"
ROW_AUTOPILOT = "autopilot"
ROW_TYPE = "vehicle type"
ROW_MAVLINK = "MAVLink version"
ROW_SIGNING = "signing"
ROW_SIGNING_PORT = "signing port"
# An autopilot's own USB port: Linux ttyACM, macOS usbmodem, a by-id name from the firmware;
# and ArduPilot SITL's SERIAL0, TCP 5760 + 10 i. A telemetry radio or a UART adapter (ttyUSB,
# ttyAMA, ttyS) reaches SERIAL1 or later.
_USB_LINK = re.compile(r"ttyACM|usbmodem|usb-ArduPilot|^tcp:[^:]+:5[78][0-9]0$", re.IGNORECASE)
ROW_FIRMWARE = "firmware"
ROW_PARAMS = "parameters"


def _row(
    info: VehicleInfo, parameter: str, value: object, needed: str, verdict: Outcome, why: str
) -> Verdict:
    v = value if value is None or isinstance(value, (float, str)) else str(value)
    return Verdict(info.name, parameter, v, needed, verdict, why)


def identity_checks(info: VehicleInfo, ctx: MissionContext) -> list[Verdict]:
    """Reachability, heartbeat system id and autopilot, type, MAVLink 2, signing, firmware."""
    plan = ctx.vehicles[info.name]
    if not info.reachable:
        why = info.error or f"no HEARTBEAT from system {plan.sysid} on {plan.link}"
        return [_row(info, ROW_LINK, "silent", "HEARTBEAT heard", "fail", why)]
    out = [_row(info, ROW_LINK, "heard", "HEARTBEAT heard", "ok", f"answers on {plan.link}")]

    if info.sysid == plan.sysid:
        out.append(_row(info, ROW_SYSID, str(info.sysid), f"= {plan.sysid}", "ok", "as planned"))
    else:
        out.append(
            _row(
                info,
                ROW_SYSID,
                str(info.sysid),
                f"= {plan.sysid}",
                "fail",
                f"heartbeat on {plan.link} says system id {info.sysid}, the mission gives "
                f"{plan.name} {plan.sysid}",
            )
        )

    want = AUTOPILOT_IDS[plan.autopilot]
    got = autopilot_name(info.autopilot)
    if info.autopilot == want:
        out.append(_row(info, ROW_AUTOPILOT, got, plan.autopilot, "ok", "as planned"))
    else:
        out.append(
            _row(
                info,
                ROW_AUTOPILOT,
                got,
                plan.autopilot,
                "fail",
                f"heartbeat says {got}, the mission says {plan.autopilot}: wrong modes and rules",
            )
        )

    tname = type_name(info.vehicle_type)
    if info.vehicle_type in MULTIROTOR_TYPES:
        out.append(_row(info, ROW_TYPE, tname, "multirotor", "ok", "a multirotor"))
    else:
        out.append(
            _row(info, ROW_TYPE, tname, "multirotor", "warn", "the GCS flies multirotors only")
        )

    if info.mavlink_version == 2:
        out.append(_row(info, ROW_MAVLINK, "2", "2", "ok", "MAVLink 2 packets"))
    else:
        out.append(
            _row(
                info,
                ROW_MAVLINK,
                None if info.mavlink_version is None else str(info.mavlink_version),
                "2",
                "fail",
                "the vehicle sends MAVLink 1: signing and extension fields need MAVLink 2 "
                "(set the telemetry port's protocol to MAVLink 2)",
            )
        )

    want_sign = "signed" if ctx.signing else "unsigned"
    got_sign = None if info.signed is None else ("signed" if info.signed else "unsigned")
    if info.signed is None or info.signed == ctx.signing:
        verdict: Outcome = "ok" if info.signed is not None else "warn"
        why = "matches the mission" if info.signed is not None else "could not tell"
        out.append(_row(info, ROW_SIGNING, got_sign, want_sign, verdict, why))
    elif ctx.signing:
        out.append(
            _row(
                info,
                ROW_SIGNING,
                got_sign,
                want_sign,
                "fail",
                "the mission signs its traffic but the vehicle does not: set up signing on it "
                "with the mission's key",
            )
        )
    else:
        out.append(
            _row(
                info,
                ROW_SIGNING,
                got_sign,
                want_sign,
                "fail",
                "the vehicle signs its packets and will reject the mission's unsigned commands: "
                "give the mission its key",
            )
        )

    if ctx.signing and plan.autopilot == "ardupilot" and _USB_LINK.search(plan.link):
        out.append(
            _row(
                info,
                ROW_SIGNING_PORT,
                plan.link,
                "a telemetry port (SERIAL1 or later)",
                "warn",
                "ArduPilot accepts unsigned packets on SERIAL0 (USB) even with signing set up: "
                "over this link the mission's signing protects nothing",
            )
        )

    fw = firmware_string(info.flight_sw_version)
    tested = ctx.tested_firmware.get(plan.autopilot, ())
    needed = "tested: " + ", ".join(tested)
    if info.flight_sw_version is None:
        out.append(
            _row(info, ROW_FIRMWARE, None, needed, "warn", "no AUTOPILOT_VERSION: version unknown")
        )
    else:
        major, minor, _, _ = decode_version(info.flight_sw_version)
        if f"{major}.{minor}" in tested:
            out.append(_row(info, ROW_FIRMWARE, fw, needed, "ok", "a tested release"))
        else:
            out.append(
                _row(
                    info,
                    ROW_FIRMWARE,
                    fw,
                    needed,
                    "warn",
                    f"{plan.autopilot} {fw} has not been tested with this GCS: parameters may "
                    "have moved",
                )
            )
    return out


def swarm_checks(infos: Mapping[str, VehicleInfo], ctx: MissionContext) -> list[Verdict]:
    """Checks across vehicles: two vehicles answering with the same heartbeat system id."""
    by_id: dict[int, list[str]] = {}
    for name, info in infos.items():
        if info.reachable and info.sysid is not None:
            by_id.setdefault(info.sysid, []).append(name)
    out: list[Verdict] = []
    for sysid, names in sorted(by_id.items()):
        if len(names) < 2:
            continue
        for name in names:
            others = ", ".join(n for n in names if n != name)
            out.append(
                _row(
                    infos[name],
                    ROW_SYSID,
                    str(sysid),
                    "unique in the swarm",
                    "fail",
                    f"system id {sysid} is also used by {others}: commands would reach both",
                )
            )
    return out
