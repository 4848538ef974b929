"""Rule tables of ``docs/operator-guide.md`` rendered from ``gcs.check.rules``.

A section of the guide that lists rules holds the rendering between two markers,
``<!-- rules:NAME:begin -->`` and ``<!-- rules:NAME:end -->``; ``python -m gcs.check.rules_doc
docs/operator-guide.md`` rewrites every such block and the test suite fails when the guide and
the table disagree. Values the mission decides are written by their reference name
(``bat_reserve_frac``); the guide explains each name once.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping
from pathlib import Path

from gcs.check.rules import (
    ARDUPILOT_BATTERY_RULES,
    ARDUPILOT_RULES,
    PX4_BATTERY_RULES,
    PX4_RULES,
    VISION_DELAY_RULES,
    Ref,
    Rule,
    Value,
)


def _with_pilot(rules: tuple[Rule, ...]) -> tuple[Rule, ...]:
    return tuple(r for r in rules if r.applies in ("rc", "rc_indoor"))


SECTIONS: Mapping[str, tuple[Rule, ...]] = {
    "px4-battery": PX4_BATTERY_RULES,
    "ardupilot-battery": ARDUPILOT_BATTERY_RULES,
    "px4-rc": _with_pilot(PX4_RULES),
    "ardupilot-rc": _with_pilot(ARDUPILOT_RULES),
    "vision-delay": VISION_DELAY_RULES,
}


def _v(rule: Rule, v: Value) -> str:
    if isinstance(v, Ref):
        return f"`{v.name}`"
    if float(v).is_integer():
        name = rule.labels.get(int(v))
        return f"{int(v)} ({name})" if name else str(int(v))
    return f"{v:g}"


def _bits(mask: int) -> str:
    return ",".join(str(i) for i in range(mask.bit_length()) if mask >> i & 1)


def condition(rule: Rule) -> str:
    """What the rule asks, with mission-dependent values by name."""
    if rule.kind == "equals":
        text = "= " + _v(rule, rule.values[0])
    elif rule.kind == "one_of":
        text = "one of " + ", ".join(_v(rule, v) for v in rule.values)
    elif rule.kind == "none_of":
        text = "not " + ", ".join(_v(rule, v) for v in rule.values)
    elif rule.kind == "range":
        lo_inf = not isinstance(rule.lo, Ref) and math.isinf(rule.lo)
        hi_inf = not isinstance(rule.hi, Ref) and math.isinf(rule.hi)
        if lo_inf:
            text = "≤ " + _v(rule, rule.hi)
        elif hi_inf:
            text = "≥ " + _v(rule, rule.lo)
        else:
            text = f"{_v(rule, rule.lo)} … {_v(rule, rule.hi)}"
    elif rule.kind == "bits_set":
        text = f"bit {_bits(rule.mask)} set"
    else:
        text = f"bit {_bits(rule.mask)} clear"
    if rule.unless:
        text += " (or " + ", ".join(f"{u:g}" for u in rule.unless) + ")"
    return text


def _fix(rule: Rule) -> str:
    if rule.fix is not None:
        return _v(rule, rule.fix)
    if rule.kind == "range":
        return "the nearest bound"
    return "the value asked"


def table(rules: tuple[Rule, ...]) -> str:
    lines = [
        "| parameter | needs | when | verdict | `--fix` writes | why |",
        "|---|---|---|---|---|---|",
    ]
    for r in rules:
        why = r.why.replace("|", "\\|")
        when = "always" if r.applies == "always" else f"`{r.applies}`"
        lines.append(
            f"| `{r.param}` | {condition(r)} | {when} | {r.severity} | {_fix(r)} | {why} |"
        )
    return "\n".join(lines)


def markers(name: str) -> tuple[str, str]:
    return f"<!-- rules:{name}:begin -->", f"<!-- rules:{name}:end -->"


def block(name: str) -> str:
    begin, end = markers(name)
    return f"{begin}\n{table(SECTIONS[name])}\n{end}"


def current_block(text: str, name: str) -> str | None:
    begin, end = markers(name)
    m = re.search(re.escape(begin) + ".*?" + re.escape(end), text, flags=re.S)
    return m.group(0) if m else None


def rewrite(path: Path) -> list[str]:
    """Replace every rules block of the guide with a fresh rendering; the names changed."""
    text = path.read_text(encoding="utf-8")
    changed = []
    for name in SECTIONS:
        old = current_block(text, name)
        if old is None:
            raise ValueError(f"{path}: no {markers(name)[0]} block")
        new = block(name)
        if old != new:
            text = text.replace(old, new)
            changed.append(name)
    path.write_text(text, encoding="utf-8")
    return changed


if __name__ == "__main__":
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/operator-guide.md")
    done = rewrite(target)
    print(f"{target}: {'rewrote ' + ', '.join(done) if done else 'already up to date'}")
