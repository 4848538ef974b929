"""The mission's sim sections (``gcs.config.sim``) and the simulator's models (``sitl.config``)
are two models of one YAML format: same keys, defaults, bounds and errors, and the dry run's
conversion from one to the other keeps every value."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

from gcs.config.mission import load_mission
from gcs.config.sim import SimConfig, VehicleSimConfig
from gcs.mission.dry_run_fleet import sim_section, vehicle_sim
from sitl.config import SimSection, VehicleSim


def _schema(model: type[BaseModel]) -> Any:
    """The model's JSON schema with every ``$ref`` inlined and class names (titles) dropped."""
    raw = model.model_json_schema()
    defs = raw.get("$defs", {})

    def inline(node: Any) -> Any:
        if isinstance(node, dict):
            if "$ref" in node:
                return inline(defs[node["$ref"].rsplit("/", 1)[1]])
            return {k: inline(v) for k, v in node.items() if k not in ("title", "$defs")}
        if isinstance(node, list):
            return [inline(v) for v in node]
        return node

    return inline(raw)


def test_the_gcs_models_of_the_sim_sections_match_the_simulators() -> None:
    assert _schema(VehicleSimConfig) == _schema(VehicleSim)
    assert _schema(SimConfig) == _schema(SimSection)


def _errors(model: type[BaseModel], data: dict[str, Any]) -> list[tuple[Any, str]] | None:
    try:
        model.model_validate(data)
    except ValidationError as exc:
        return [(e["loc"], e["type"]) for e in exc.errors()]
    return None


NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-1000, 100_000), st.none()
)
VEHICLE_SIM = st.fixed_dictionaries(
    {},
    optional={
        "indoor": st.booleans(),
        "local_frame": st.sampled_from(["boot", "room", "world"]),
        "ev_timeout_s": NUMBER,
        "battery": st.fixed_dictionaries(
            {}, optional={"cells": st.integers(0, 16), "start_fraction": NUMBER}
        ),
        "limits": st.fixed_dictionaries({}, optional={"max_speed_xy_m_s": NUMBER}),
        "faults": st.fixed_dictionaries(
            {},
            optional={
                "loss_pct": NUMBER,
                "mocap_dropout": st.fixed_dictionaries({"at_s": NUMBER, "duration_s": NUMBER}),
            },
        ),
        "rc": st.fixed_dictionaries({}, optional={"kill_at_s": NUMBER, "lost": NUMBER}),
        "signing_key": st.sampled_from(["hex:" + "ab" * 32, "hex:abc", "env:KEY", "pass", "file:"]),
        "params": st.dictionaries(st.sampled_from(["GUID_TIMEOUT", "bad name"]), NUMBER),
        "local_port": st.integers(-1, 70_000),
    },
)


@settings(max_examples=200, deadline=None)
@given(VEHICLE_SIM)
@example({"faults": {"loss_pct": 101.0}})
@example({"signing_key": "hex:abc", "rc": {"lost": 1.0}})
def test_both_models_accept_and_reject_the_same_vehicle_sim_sections(data: dict) -> None:
    assert _errors(VehicleSimConfig, data) == _errors(VehicleSim, data)
    if _errors(VehicleSimConfig, data) is None:
        cfg = VehicleSimConfig.model_validate(data)
        assert vehicle_sim(cfg) == VehicleSim.model_validate(data)


MISSIONS = sorted(
    (Path(__file__).resolve().parents[1] / "mission_configs" / "missions").glob("*.yaml")
)


@pytest.mark.parametrize("path", MISSIONS, ids=lambda p: p.name)
def test_every_mission_sim_section_reaches_the_simulator_unchanged(path: Path) -> None:
    mission = load_mission(path)
    for v in mission.vehicles.values():
        assert vehicle_sim(v.sim).model_dump() == v.sim.model_dump()
    got = sim_section(mission).model_dump()
    want = mission.sim.model_dump()
    site = mission.site
    if site.lat_deg is not None:  # the simulated world stands where the mission's site is
        want["origin"] = {
            "lat_deg": site.lat_deg,
            "lon_deg": site.lon_deg,
            "alt_m": site.alt_amsl_m,
        }
    assert got == want
