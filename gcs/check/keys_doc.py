"""The mission-file reference table of ``docs/operator-guide.md``, rendered from the models.

Every key a mission may carry, with its default and meaning, comes from the pydantic models
(``gcs.config.mission.MissionConfig`` and the sections composed into it) and, for the
dataclass sections, from their fields and ``Attributes:`` docstrings. Meanings the models do
not carry are in ``EXTRA``. The guide holds the rendered table between two markers;
``python -m gcs.check.keys_doc docs/operator-guide.md`` rewrites it, and the test suite fails
when the guide and the models disagree.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import sys
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from gcs.config.mission import MissionConfig

BEGIN = "<!-- mission-keys:begin -->"
END = "<!-- mission-keys:end -->"

EXTRA: dict[str, str] = {
    "fileversion": "file format version; must be 1",
    "name": "mission name, shown in logs and reports",
    "site": "where the mission frame is and whether it is indoor (mocap) or outdoor (GPS); none "
    "= indoor",
    "world": "arena, obstacles and the leader's path",
    "world.arena": "the box the swarm must stay in",
    "world.obstacles": "list of obstacles, each `kind: cylinder` or `kind: sphere`",
    "world.obstacles[].kind": "`cylinder` (standing on the ground) or `sphere`",
    "world.obstacles[].radius": "m",
    "world.path": "the virtual leader's route",
    "vehicles": "one entry per quadcopter, keyed by its name (letters, digits, `-`, `_`)",
    "vehicles.NAME.sim": "simulator settings for this vehicle (dry runs only)",
    "vehicles.NAME.sim.battery": "simulated LiPo pack",
    "vehicles.NAME.sim.battery.capacity_mah": "mAh",
    "vehicles.NAME.sim.battery.cells": "cells in series",
    "vehicles.NAME.sim.battery.flying_current_a": "current drawn in flight, A",
    "vehicles.NAME.sim.battery.idle_current_a": "current drawn on the ground, A",
    "vehicles.NAME.sim.limits": "simulated flight envelope",
    "vehicles.NAME.sim.limits.max_speed_xy_m_s": "m/s",
    "vehicles.NAME.sim.limits.max_speed_up_m_s": "m/s",
    "vehicles.NAME.sim.limits.max_speed_down_m_s": "m/s",
    "vehicles.NAME.sim.limits.max_accel_m_s2": "m/s²",
    "vehicles.NAME.sim.limits.max_yaw_rate_deg_s": "deg/s",
    "vehicles.NAME.sim.noise": "simulated estimator noise",
    "vehicles.NAME.sim.faults": "fault injection (all off by default)",
    "vehicles.NAME.sim.faults.mocap_dropout": "a window with the vehicle invisible to mocap",
    "flight": "how the mission is flown",
    "safety": "hard limits of the safety filter and the failsafes",
    "link_guard": "how udpin links pin each vehicle's address (docs/link.md, Pinned peers)",
    "sim": "fleet-wide simulator settings (dry runs only)",
    "sim.origin": "geodetic position of the simulated arena origin (a site with an origin "
    "overrides it)",
    "sim.origin.lat_deg": "degrees",
    "sim.origin.lon_deg": "degrees",
    "sim.origin.alt_m": "m above mean sea level",
    "sim.rates": "simulated telemetry rates per message, Hz of sim time",
    "mocap": "motion capture as the pose source (section 3); none = poses from MAVLink telemetry",
    "mocap.mock.NAME.yaw_deg": "heading, degrees",
}
PREFIX_MEANING: dict[str, str] = {
    "sim.rates.": "Hz of sim time",
}
OVERRIDE: dict[str, str] = {
    # one key, two shapes: the models' descriptions would each tell half of it
    "world.obstacles[].center": "cylinder: [north, east] of its axis; sphere: [north, east, "
    "altitude], m",
}


@dataclasses.dataclass(frozen=True)
class KeyRow:
    key: str
    default: str
    meaning: str


def _models(ann: Any) -> list[type[BaseModel]]:
    out: list[type[BaseModel]] = []
    for a in typing.get_args(ann):
        out += _models(a)
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        out.append(ann)
    return out


def _attributes(cls: type) -> dict[str, str]:
    """``name: text`` from a Google-style ``Attributes:`` docstring section."""
    doc = inspect.getdoc(cls) or ""
    if "Attributes:" not in doc:
        return {}
    out: dict[str, str] = {}
    current = None
    for line in doc.split("Attributes:", 1)[1].splitlines():
        m = re.match(r"^\s{4}(\w+): (.*)$", line)
        if m:
            current = m.group(1)
            out[current] = m.group(2).strip()
        elif current and line.strip():
            out[current] += " " + line.strip()
    return out


def stated(value: Any) -> str:
    """A default as the table writes it."""
    if isinstance(value, BaseModel) or dataclasses.is_dataclass(value):
        return "—"
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        value = list(value)
    if value == [] or value == {}:
        return "empty"
    return f"`{value}`"


def _meaning(key: str, description: str | None) -> str:
    by_prefix = next((t for p, t in PREFIX_MEANING.items() if key.startswith(p)), "")
    text = OVERRIDE.get(key) or description or EXTRA.get(key) or by_prefix
    return text.replace("|", "\\|")


def rows(model: type[BaseModel] = MissionConfig) -> list[KeyRow]:
    """Every key of ``model`` (nested sections, ``NAME`` for mappings, ``[]`` for lists)."""
    out: list[KeyRow] = []
    seen: set[str] = set()

    def walk(m: type[BaseModel], prefix: str) -> None:
        for name, f in m.model_fields.items():
            key = prefix + name
            if key in seen:
                continue
            seen.add(key)
            if f.is_required():
                default = "**required**"
            else:
                value = f.default_factory() if f.default_factory is not None else f.default  # type: ignore[call-arg]
                default = stated(value)
            out.append(KeyRow(key, default, _meaning(key, f.description)))
            ann = f.annotation
            if isinstance(ann, type) and dataclasses.is_dataclass(ann):
                attrs = _attributes(ann)
                for df in dataclasses.fields(ann):
                    sub = f"{key}.{df.name}"
                    out.append(KeyRow(sub, stated(df.default), _meaning(sub, attrs.get(df.name))))
            origin = typing.get_origin(ann)
            for sub_model in _models(ann):
                if origin is dict:
                    walk(sub_model, key + ".NAME.")
                elif origin in (tuple, list) or "tuple" in str(ann):
                    walk(sub_model, key + "[].")
                else:
                    walk(sub_model, key + ".")

    walk(model, "")
    return out


def table(model: type[BaseModel] = MissionConfig) -> str:
    lines = ["| key | default | meaning |", "|---|---|---|"]
    lines += [f"| `{r.key}` | {r.default} | {r.meaning} |" for r in rows(model)]
    return "\n".join(lines)


def block(model: type[BaseModel] = MissionConfig) -> str:
    return f"{BEGIN}\n{table(model)}\n{END}"


def current_block(text: str) -> str | None:
    """The table block as the guide has it now (None when the markers are missing)."""
    m = re.search(re.escape(BEGIN) + ".*?" + re.escape(END), text, flags=re.S)
    return m.group(0) if m else None


def rewrite(path: Path) -> bool:
    """Replace the guide's table with a fresh rendering; True if it changed."""
    text = path.read_text(encoding="utf-8")
    old = current_block(text)
    if old is None:
        raise ValueError(f"{path}: no {BEGIN} ... {END} block")
    new = block()
    if old == new:
        return False
    path.write_text(text.replace(old, new), encoding="utf-8")
    return True


if __name__ == "__main__":
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/operator-guide.md")
    print(f"{target}: {'rewritten' if rewrite(target) else 'already up to date'}")
