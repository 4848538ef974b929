"""Partial parameter overrides from YAML, built into the frozen dataclasses that own the defaults.

A ``swarm:`` mapping in a scenario or mission file names only what it changes, section by section
(``boids``, ``obstacles``, ``leader``, ``limits``, ``formation``) plus the top-level ``leader_gain`` and
``leader_max_speed``; everything else keeps the default of ``gcs.swarm.params``. The leader's speed
is the world path's ``speed``, never an override, so it is set in one place.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from gcs.swarm.params import (
    BoidsParams,
    ControllerParams,
    FormationParams,
    LeaderParams,
    LimitParams,
    ObstacleParams,
)

SECTIONS: dict[str, type] = {
    "boids": BoidsParams,
    "obstacles": ObstacleParams,
    "leader": LeaderParams,
    "limits": LimitParams,
    "formation": FormationParams,
}
TOP_LEVEL = ("leader_gain", "leader_max_speed")


def build(cls: type, overrides: dict[str, Any], where: str) -> Any:
    """``cls(**overrides)`` with errors that name ``where.key``."""
    names = {f.name for f in dataclasses.fields(cls)}
    for key in overrides:
        if key not in names:
            raise ValueError(f"{where}.{key}: unknown key (known: {', '.join(sorted(names))})")
    try:
        return cls(**overrides)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def validate_swarm_overrides(v: dict[str, Any]) -> dict[str, Any]:
    """Check a ``swarm:`` mapping key by key (raises ValueError naming ``swarm.section.key``)."""
    for key, val in v.items():
        if key in SECTIONS:
            if not isinstance(val, dict):
                raise ValueError(f"swarm.{key}: expected a mapping of parameters")
            if key == "leader" and "speed" in val:
                raise ValueError("swarm.leader.speed: set world.path.speed instead")
            build(SECTIONS[key], val, f"swarm.{key}")
        elif key not in TOP_LEVEL:
            known = ", ".join([*SECTIONS, *TOP_LEVEL])
            raise ValueError(f"swarm.{key}: unknown key (known: {known})")
    return v


def controller_params(overrides: dict[str, Any], path_speed: float) -> ControllerParams:
    """The controller parameters of a ``swarm:`` mapping, the leader flying at ``path_speed``."""
    sections = {
        key: build(cls, overrides.get(key, {}), f"swarm.{key}") for key, cls in SECTIONS.items()
    }
    sections["leader"] = dataclasses.replace(sections["leader"], speed=path_speed)
    top = {k: overrides[k] for k in TOP_LEVEL if k in overrides}
    params: ControllerParams = build(ControllerParams, {**sections, **top}, "swarm")
    return params
