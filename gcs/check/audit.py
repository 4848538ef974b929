"""Pure evaluation of one vehicle's parameters against the rule table.

Nothing here touches the network. ``holds`` and ``fix_value`` speak for one rule,
``evaluate`` gives one verdict per parameter (the worst of the rules naming it), ``fixes``
the values ``--fix`` would write. Identity and swarm checks live in ``gcs.check.identity``;
the data types in ``gcs.check.model``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

from gcs.check.enums import defined, undefined
from gcs.check.model import RANK, MissionContext, VehicleInfo, Verdict
from gcs.check.rules import MEASURED_REFS, Autopilot, Rule, resolve, rule_refs, rules_for

_EPS = 1e-6  # PARAM_VALUE carries float32: 0.3 reads back as 0.30000001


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


def _fixed_nonfinite(group: Sequence[Rule], refs: Mapping[str, float]) -> float | None:
    """The fix for a NaN or infinite value: derived as for an unknown one, and finite."""
    try:
        v = _fixed(group, math.nan, refs)
    except ValueError:  # a none_of rule alone names no value to write
        return None
    return v if v is not None and math.isfinite(v) else None


def _defined_fix(
    autopilot: Autopilot, group: Sequence[Rule], value: float, refs: Mapping[str, float]
) -> float | None:
    """A fix for a value the firmware does not define: the first rule's fix that all rules
    and the firmware accept (the rules alone may hold for the undefined value)."""
    for r in group:
        if r.fix is None and r.kind not in ("equals", "one_of"):
            continue
        fixed = _fixed(group, fix_value(r, value, refs), refs)
        if fixed is not None and defined(autopilot, group[0].param, fixed):
            return fixed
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
        if any(n in MEASURED_REFS and n not in refs for n in rule_refs(r)):
            continue  # a measured value (the vision delay) this check did not measure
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
        if not math.isfinite(value):
            # PX4 stores a NaN or an infinity sent by PARAM_SET, and its code then does what
            # C++ leaves undefined (COM_OF_LOSS_T NaN: the offboard loss never fires): never
            # acceptable, whatever the rules on the parameter would otherwise allow.
            out.append(
                Verdict(
                    vehicle=plan.name,
                    parameter=name,
                    value=value,
                    needed=combined_needed(group, refs),
                    verdict="fail",
                    why=f"{value} is not a number the firmware can act on",
                    fix=_fixed_nonfinite(group, refs),
                    reboot=any(r.reboot for r in group),
                )
            )
            continue
        unknown = undefined(plan.autopilot, param, value)
        if unknown is not None:
            out.append(
                Verdict(
                    vehicle=plan.name,
                    parameter=name,
                    value=value,
                    needed=combined_needed(group, refs),
                    verdict="fail",
                    why=unknown,
                    fix=_defined_fix(plan.autopilot, group, value, refs),
                    reboot=any(r.reboot for r in group),
                )
            )
            continue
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
        top = max(broken, key=lambda r: RANK[r.severity])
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
