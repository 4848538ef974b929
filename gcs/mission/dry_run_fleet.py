"""The simulator a dry run flies against, built from the mission file.

The one place that turns a ``MissionConfig`` into the simulator's own specs: each vehicle's
``sitl.fleet.VehicleSpec`` (name, autopilot, sysid, link, start in the mission frame, its
``vehicles.NAME.sim`` settings) and the fleet-wide ``sitl.config.SimSection``. The mission's
sim sections are the GCS's models (``gcs.config.sim``), validated when the mission loads; here
they become the simulator's equal models by value. With ``gcs.mission.dry_run*`` and the CLI
glue (``gcs.commands.sitl``, ``gcs.commands.mocap``), these are the only GCS modules that
import ``sitl`` (the import contracts in pyproject.toml).
"""

from __future__ import annotations

from gcs.config.mission import MissionConfig
from gcs.config.sim import VehicleSimConfig
from sitl.config import SimSection, VehicleSim, WorldOrigin
from sitl.fleet import Fleet, VehicleSpec
from spacetime.clock import Clock


def vehicle_sim(cfg: VehicleSimConfig) -> VehicleSim:
    """The simulator's model of one vehicle's ``sim:`` section (same keys, same values)."""
    return VehicleSim.model_validate(cfg.model_dump())


def sim_section(mission: MissionConfig) -> SimSection:
    """The fleet-wide simulator settings of ``mission``.

    A mission whose site has a geodetic origin puts the simulated world there (its starts are
    in that frame); otherwise ``sim.origin`` places it.
    """
    sim = SimSection.model_validate(mission.sim.model_dump())
    site = mission.site
    if site.lat_deg is not None and site.lon_deg is not None and site.alt_amsl_m is not None:
        origin = WorldOrigin(lat_deg=site.lat_deg, lon_deg=site.lon_deg, alt_m=site.alt_amsl_m)
        sim = sim.model_copy(update={"origin": origin})
    return sim


def vehicle_specs(mission: MissionConfig) -> list[VehicleSpec]:
    """One simulator spec per mission vehicle, in the mission's order."""
    return [
        VehicleSpec(
            name=name,
            autopilot=v.autopilot,
            sysid=v.sysid,
            link=v.link,
            start_ne=mission.start_ne(name),
            sim=vehicle_sim(v.sim),
        )
        for name, v in mission.vehicles.items()
    ]


def mission_fleet(
    mission: MissionConfig, clock: Clock | None = None, network: bool = True
) -> Fleet:
    """A simulated fleet for every vehicle of ``mission`` (its links, starts, world, sim)."""
    return Fleet(vehicle_specs(mission), mission.world, clock, sim_section(mission), network)
