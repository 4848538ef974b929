"""Pure evaluation of the audit: rules x parameters x what was heard -> verdicts.

Nothing here touches the network. ``evaluate`` judges one vehicle's parameters against the
rule table; ``identity_checks`` judges what the vehicle said about itself (heartbeat system
id and autopilot, MAVLink version, signing, firmware); ``swarm_checks`` adds the checks that
need every vehicle at once (duplicated system ids). ``fixes`` computes the values ``--fix``
would write. The mission context (``MissionContext``) is built from the mission file by
``gcs.check.context``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

from pymavlink import mavutil

from gcs.check.rules import (
    TESTED_FIRMWARE,
    Applies,
    Autopilot,
    Rule,
    resolve,
    rules_for,
)

_mav = mavutil.mavlink

Outcome = Literal["ok", "warn", "fail"]
_RANK: Mapping[Outcome, int] = {"ok": 0, "warn": 1, "fail": 2}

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
ROW_FIRMWARE = "firmware"
ROW_PARAMS = "parameters"

_EPS = 1e-6  # PARAM_VALUE carries float32: 0.3 reads back as 0.30000001


def worst(outcomes: Iterable[Outcome]) -> Outcome:
    """The most severe outcome (``ok`` for none)."""
    out: Outcome = "ok"
    for o in outcomes:
        if _RANK[o] > _RANK[out]:
            out = o
    return out


@dataclass(frozen=True)
class Verdict:
    """One row of the report: a parameter (or identity item) of one vehicle, judged."""

    vehicle: str
    parameter: str
    value: float | str | None
    needed: str
    verdict: Outcome
    why: str
    fix: float | None = None  # what --fix would write (parameters only, when not ok)
    reboot: bool = False  # the fix takes effect after a reboot

    def to_json(self) -> dict[str, object]:
        return {
            "vehicle": self.vehicle,
            "parameter": self.parameter,
            "value": self.value,
            "needed": self.needed,
            "verdict": self.verdict,
            "why": self.why,
            "fix": self.fix,
            "reboot": self.reboot,
        }


@dataclass(frozen=True)
class VehiclePlan:
    """What the mission says about one vehicle, plus the numbers rules refer to."""

    name: str
    autopilot: Autopilot
    link: str
    sysid: int
    refs: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class MissionContext:
    """The mission as the audit sees it: where it flies, how, and each vehicle's plan."""

    mission: str
    pose_source: Literal["mocap", "gps"]
    site: Literal["indoor", "outdoor"]
    rc: bool  # a safety pilot's RC transmitter is bound to every vehicle
    signing: bool  # the mission signs its MAVLink traffic
    vehicles: Mapping[str, VehiclePlan]
    tested_firmware: Mapping[Autopilot, tuple[str, ...]] = field(
        default_factory=lambda: dict(TESTED_FIRMWARE)
    )

    def applies(self, when: Applies) -> bool:
        if when == "always":
            return True
        if when in ("mocap", "gps"):
            return self.pose_source == when
        if when in ("indoor", "outdoor"):
            return self.site == when
        return not self.rc  # "no_rc"

    def describe(self) -> str:
        rc = "RC bound" if self.rc else "no RC"
        sign = "signed" if self.signing else "unsigned"
        return f"{self.site}, {self.pose_source}, {rc}, {sign}"


@dataclass(frozen=True)
class VehicleInfo:
    """What a vehicle said about itself on its link (``None`` = not heard)."""

    name: str
    link: str
    reachable: bool
    sysid: int | None = None  # HEARTBEAT source system
    autopilot: int | None = None  # HEARTBEAT.autopilot (MAV_AUTOPILOT)
    vehicle_type: int | None = None  # HEARTBEAT.type (MAV_TYPE)
    flight_sw_version: int | None = None  # AUTOPILOT_VERSION.flight_sw_version
    mavlink_version: int | None = None  # 2 when its packets start with the v2 magic
    signed: bool | None = None  # its packets carry a MAVLink 2 signature
    armed: bool | None = None
    error: str | None = None  # why it was not reachable / not identified

    def to_json(self) -> dict[str, object]:
        return {
            "link": self.link,
            "reachable": self.reachable,
            "sysid": self.sysid,
            "autopilot": autopilot_name(self.autopilot),
            "vehicle_type": type_name(self.vehicle_type),
            "firmware": firmware_string(self.flight_sw_version),
            "mavlink_version": self.mavlink_version,
            "signed": self.signed,
            "armed": self.armed,
            "error": self.error,
        }


# -- names and versions ---------------------------------------------------------------------


def _enum_name(enum: str, value: int | None, prefix: str) -> str | None:
    if value is None:
        return None
    entry = _mav.enums[enum].get(value)
    if entry is None:
        return f"{enum} {value}"
    return entry.name.removeprefix(prefix)


def autopilot_name(value: int | None) -> str | None:
    """``PX4`` for MAV_AUTOPILOT_PX4, ``ARDUPILOTMEGA`` for ArduPilot."""
    return _enum_name("MAV_AUTOPILOT", value, "MAV_AUTOPILOT_")


def type_name(value: int | None) -> str | None:
    return _enum_name("MAV_TYPE", value, "MAV_TYPE_")


def decode_version(v: int) -> tuple[int, int, int, int]:
    """``flight_sw_version`` -> (major, minor, patch, FIRMWARE_VERSION_TYPE)."""
    if not 0 <= v <= 0xFFFFFFFF:
        raise ValueError(f"flight_sw_version must be a uint32, got {v!r}")
    return (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF, v & 0xFF


def encode_version(major: int, minor: int, patch: int, kind: int | None = None) -> int:
    """The inverse of ``decode_version`` (``kind`` defaults to an official release)."""
    k = _mav.FIRMWARE_VERSION_TYPE_OFFICIAL if kind is None else kind
    for name, part in (("major", major), ("minor", minor), ("patch", patch), ("kind", k)):
        if not 0 <= part <= 0xFF:
            raise ValueError(f"{name} must be 0..255, got {part!r}")
    return (major << 24) | (minor << 16) | (patch << 8) | k


_KIND_SUFFIX = {
    _mav.FIRMWARE_VERSION_TYPE_DEV: "-dev",
    _mav.FIRMWARE_VERSION_TYPE_ALPHA: "-alpha",
    _mav.FIRMWARE_VERSION_TYPE_BETA: "-beta",
    _mav.FIRMWARE_VERSION_TYPE_RC: "-rc",
    _mav.FIRMWARE_VERSION_TYPE_OFFICIAL: "",
}


def firmware_string(v: int | None) -> str | None:
    """``1.15.2`` (with ``-beta``, ``-dev``... for non-release builds); None if unknown."""
    if v is None:
        return None
    major, minor, patch, kind = decode_version(v)
    return f"{major}.{minor}.{patch}{_KIND_SUFFIX.get(kind, '')}"


# -- one rule ----------------------------------------------------------------------------------


def _label(rule: Rule, v: float) -> str:
    if float(v).is_integer():
        name = rule.labels.get(int(v))
        return f"{int(v)} ({name})" if name else str(int(v))
    return f"{v:g}"


def _bits(mask: int) -> str:
    return ",".join(str(i) for i in range(mask.bit_length()) if mask >> i & 1)


def needed_text(rule: Rule, refs: Mapping[str, float]) -> str:
    """What the rule asks for, in words an operator reads in the table."""
    vals = [_label(rule, resolve(v, refs)) for v in rule.values]
    if rule.kind == "equals":
        text = f"= {vals[0]}"
    elif rule.kind == "one_of":
        text = "one of " + ", ".join(vals)
    elif rule.kind == "none_of":
        text = "not " + ", ".join(vals)
    elif rule.kind == "range":
        lo, hi = resolve(rule.lo, refs), resolve(rule.hi, refs)
        if math.isinf(lo):
            text = f"≤ {hi:g}"
        elif math.isinf(hi):
            text = f"≥ {lo:g}"
        else:
            text = f"{lo:g} … {hi:g}"
    elif rule.kind == "bits_set":
        text = f"bit {_bits(rule.mask)} set"
    else:
        text = f"bit {_bits(rule.mask)} clear"
    if rule.unless:
        text += " (or " + ", ".join(f"{u:g}" for u in rule.unless) + ")"
    return text


def combined_needed(group: Sequence[Rule], refs: Mapping[str, float]) -> str:
    """What all rules on one parameter ask for together, stated once.

    The strictest statement wins: an ``equals`` says it all; ranges are intersected; excluded
    values and required bits are merged.
    """
    equals = [r for r in group if r.kind == "equals"]
    if equals:
        return needed_text(equals[-1], refs)
    parts: list[str] = []
    ranges = [r for r in group if r.kind == "range"]
    if ranges:
        lo = max(resolve(r.lo, refs) for r in ranges)
        hi = min(resolve(r.hi, refs) for r in ranges)
        unless = tuple(sorted(set.intersection(*(set(r.unless) for r in ranges))))
        parts.append(needed_text(replace(ranges[0], lo=lo, hi=hi, unless=unless), refs))
    one_of = [r for r in group if r.kind == "one_of"]
    excluded = {resolve(v, refs) for r in group if r.kind == "none_of" for v in r.values}
    if one_of:
        allowed = set.intersection(*({resolve(v, refs) for v in r.values} for r in one_of))
        keep = tuple(sorted(allowed - excluded))
        parts.append(needed_text(replace(one_of[0], values=keep or (0.0,)), refs))
    elif excluded:
        first = next(r for r in group if r.kind == "none_of")
        parts.append(needed_text(replace(first, values=tuple(sorted(excluded))), refs))
    for kind in ("bits_set", "bits_clear"):
        masks = [r.mask for r in group if r.kind == kind]
        if masks:
            first = next(r for r in group if r.kind == kind)
            mask = 0
            for m in masks:
                mask |= m
            parts.append(needed_text(replace(first, mask=mask), refs))
    return "; ".join(parts)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=_EPS, abs_tol=_EPS)


def holds(rule: Rule, value: float, refs: Mapping[str, float]) -> bool:
    """True when ``value`` satisfies ``rule`` (NaN never does)."""
    if math.isnan(value):
        return False
    if any(_close(value, u) for u in rule.unless):
        return True
    if rule.kind == "equals":
        return _close(value, resolve(rule.values[0], refs))
    if rule.kind == "one_of":
        return any(_close(value, resolve(v, refs)) for v in rule.values)
    if rule.kind == "none_of":
        return not any(_close(value, resolve(v, refs)) for v in rule.values)
    if rule.kind == "range":
        lo, hi = resolve(rule.lo, refs), resolve(rule.hi, refs)
        return lo - _EPS * max(1.0, abs(lo)) <= value <= hi + _EPS * max(1.0, abs(hi))
    if not math.isfinite(value):
        return False
    bits = round(value)
    if rule.kind == "bits_set":
        return bits & rule.mask == rule.mask
    return bits & rule.mask == 0


def fix_value(rule: Rule, value: float, refs: Mapping[str, float]) -> float:
    """The value ``--fix`` writes for ``rule`` given the current ``value``."""
    if rule.fix is not None:
        return resolve(rule.fix, refs)
    if rule.kind in ("equals", "one_of"):
        return resolve(rule.values[0], refs)
    if rule.kind == "range":
        lo, hi = resolve(rule.lo, refs), resolve(rule.hi, refs)
        return min(max(0.0 if math.isnan(value) else value, lo), hi)
    current = round(value) if math.isfinite(value) else 0
    if rule.kind == "bits_set":
        return float(current | rule.mask)
    if rule.kind == "bits_clear":
        return float(current & ~rule.mask)
    raise ValueError(f"{rule.param}: cannot derive a fix for {rule.kind!r}")  # none_of


# -- one vehicle's parameters -------------------------------------------------------------------


def applicable(rules: Sequence[Rule], autopilot: Autopilot, ctx: MissionContext) -> list[Rule]:
    """The rules of ``autopilot`` that this mission's context switches on, in table order."""
    return [r for r in rules_for(autopilot, tuple(rules)) if ctx.applies(r.applies)]


def _lookup(rule: Rule, params: Mapping[str, float]) -> tuple[str, float] | None:
    for name in rule.names:
        if name in params:
            return name, float(params[name])
    return None


def _fixed(group: Sequence[Rule], value: float, refs: Mapping[str, float]) -> float | None:
    """Apply each violated rule's fix in turn until all hold; None if they never agree."""
    v = value
    for _ in range(len(group) + 1):
        broken = [r for r in group if not holds(r, v, refs)]
        if not broken:
            return v
        v = fix_value(broken[0], v, refs)
    return None


def evaluate(
    rules: Sequence[Rule],
    params: Mapping[str, float],
    vehicle_info: VehicleInfo,
    mission_context: MissionContext,
) -> list[Verdict]:
    """Judge one vehicle's ``params`` against the rules its mission context switches on.

    One verdict per parameter (the worst of the rules naming it). A parameter the vehicle does
    not have is a ``warn`` (a firmware that renamed it must be checked by hand).
    """
    plan = mission_context.vehicles.get(vehicle_info.name)
    if plan is None:
        raise KeyError(
            f"vehicle {vehicle_info.name!r} is not in mission {mission_context.mission!r}"
        )
    refs = {"sysid": float(plan.sysid), **plan.refs}
    groups: dict[str, list[Rule]] = {}
    for r in applicable(rules, plan.autopilot, mission_context):
        groups.setdefault(r.param, []).append(r)
    out: list[Verdict] = []
    for param, group in groups.items():
        found = _lookup(group[0], params)
        if found is None:
            out.append(
                Verdict(
                    vehicle=plan.name,
                    parameter=param,
                    value=None,
                    needed=combined_needed(group, refs),
                    verdict="warn",
                    why="not reported by the vehicle (another firmware may name it differently; "
                    "check it by hand)",
                )
            )
            continue
        name, value = found
        broken = [r for r in group if not holds(r, value, refs)]
        if not broken:
            out.append(
                Verdict(
                    vehicle=plan.name,
                    parameter=name,
                    value=value,
                    needed=combined_needed(group, refs),
                    verdict="ok",
                    why="as needed",
                )
            )
            continue
        top = max(broken, key=lambda r: _RANK[r.severity])
        fixed = _fixed(group, value, refs)
        out.append(
            Verdict(
                vehicle=plan.name,
                parameter=name,
                value=value,
                needed=needed_text(top, refs),
                verdict=top.severity,
                why=top.why,
                fix=fixed,
                reboot=any(r.reboot for r in group),
            )
        )
    return out


def fixes(
    rules: Sequence[Rule],
    params: Mapping[str, float],
    vehicle: str,
    mission_context: MissionContext,
) -> dict[str, float]:
    """``{parameter: value}`` that ``--fix`` would write to ``vehicle`` given its ``params``.

    Applied on top of ``params`` they leave no parameter rule broken (a simulated vehicle
    configured with them starts as a correctly set-up real one would).
    """
    info = VehicleInfo(name=vehicle, link="", reachable=True)
    return {
        v.parameter: v.fix
        for v in evaluate(rules, params, info, mission_context)
        if v.verdict != "ok" and v.fix is not None
    }


# -- identity, per vehicle and across the swarm -----------------------------------------------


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
