"""The mission file: which vehicles fly, how to reach them, where, and with which controller.

Vehicles are keyed by name (``alpha``, ``bravo``...); names appear in every message, log and
error. Defaults live here and nowhere else. Sections owned by other parts of the system are
composed in: ``sim`` (the simulator's settings, ``gcs.config.sim``), ``site``
(``gcs.config.site``).

A vehicle's ``start`` is ``[north, east]`` in the mission frame, or, on an outdoor site,
``{lat_deg, lon_deg}`` on the map; ``start_ne`` gives every start in the mission frame.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from gcs.config.battery import BatteryPack
from gcs.config.link_guard import LinkGuardConfig
from gcs.config.mocap import MocapConfig
from gcs.config.rc import RcConfig
from gcs.config.safety import SafetyParams
from gcs.config.signing import SigningConfig
from gcs.config.sim import SimConfig, VehicleSimConfig
from gcs.config.site import GeodeticStart, SiteConfig
from gcs.geo import Geodetic, geodetic_to_ned
from gcs.swarm.overrides import controller_params, validate_swarm_overrides
from gcs.swarm.params import ControllerParams
from spacetime.loader import FrozenModel, load_yaml_model, relative_to_file
from spacetime.world import NE, World

_LINK_RE = re.compile(
    r"^(udpin|udpout|udp|tcp|tcpin):[^:\s]+:\d{1,5}$|^(serial:)?/dev/[\w./-]+(:\d+)?$|^COM\d+(:\d+)?$"
)

Autopilot = Literal["px4", "ardupilot"]
SysId = Annotated[int, Field(ge=1, le=254)]


class VehicleConfig(FrozenModel):
    """One quadcopter of the swarm."""

    autopilot: Autopilot = Field(description="firmware the vehicle runs; checked against HEARTBEAT")
    link: str = Field(
        description="pymavlink URL: udpin:HOST:PORT, udpout:, tcp:, or a serial device"
    )
    sysid: SysId = Field(description="MAVLink system id (unique in the swarm)")
    start: NE | GeodeticStart = Field(
        description="where the vehicle stands before takeoff: [north, east] in the mission "
        "frame, m, or (outdoor sites) {lat_deg, lon_deg}"
    )
    sim: VehicleSimConfig = VehicleSimConfig()

    @field_validator("link")
    @classmethod
    def _link_form(cls, v: str) -> str:
        if not _LINK_RE.match(v):
            raise ValueError(
                f"{v!r} is not a link URL (expected udpin:127.0.0.1:14540, udpout:HOST:PORT, "
                "tcp:HOST:PORT or /dev/ttyACM0:57600)"
            )
        return v


class FlightConfig(FrozenModel):
    """How the mission is flown, and how long each phase may take (clock seconds)."""

    altitude: Annotated[float, Field(gt=0.2, le=120)] = Field(
        default=1.5, description="mission altitude above ground, m"
    )
    rate_hz: Annotated[float, Field(ge=5, le=400)] = Field(
        default=50.0, description="control loop and setpoint rate, Hz"
    )
    connect_timeout_s: Annotated[float, Field(gt=0)] = Field(
        default=10.0, description="every vehicle must send a HEARTBEAT within this time"
    )
    takeoff_timeout_s: Annotated[float, Field(gt=0)] = Field(
        default=30.0, description="time allowed to arm and climb to the mission altitude"
    )
    formup_timeout_s: Annotated[float, Field(gt=0)] = Field(
        default=30.0, description="time allowed to gather round the leader's start"
    )
    formup_radius: Annotated[float, Field(gt=0)] = Field(
        default=1.5, description="form-up is done when every vehicle is this close to the leader, m"
    )
    mission_timeout_s: Annotated[float, Field(gt=0)] = Field(
        default=600.0, description="the path must be flown within this time, else all land"
    )
    land_timeout_s: Annotated[float, Field(gt=0)] = Field(
        default=40.0, description="time allowed for every vehicle to land and disarm"
    )
    base_gain: Annotated[float, Field(gt=0)] = Field(
        default=1.0,
        description="turns a Q-table action's k_coh:k_rep ratio into gains (the larger one), 1/s",
    )
    decision_period: Annotated[float, Field(gt=0)] = Field(
        default=0.5, description="time between state classifications and gain choices, s"
    )
    fixed_ratio: Annotated[float, Field(gt=0)] = Field(
        default=1.0, description="k_coh / k_rep used when the mission names no Q-table"
    )


class MissionConfig(FrozenModel):
    """A mission file (``mission_configs/missions/*.yaml``)."""

    fileversion: Literal[1]
    name: str = Field(min_length=1)
    site: SiteConfig = SiteConfig()
    world: World
    vehicles: dict[str, VehicleConfig] = Field(min_length=1)
    qtable: str | None = Field(
        default=None, description="Q-table YAML, relative to the mission file; none = fixed gains"
    )
    dqn: str | None = Field(
        default=None,
        description="Deep Q-learning network JSON (gcs train --method dqn), relative to the "
        "mission file, flown instead of a Q-table (the network's greedy action of the classified "
        "state); at most one of qtable and dqn; flying it needs no PyTorch",
    )
    flight: FlightConfig = FlightConfig()
    swarm: dict[str, Any] = Field(
        default_factory=dict,
        description="overrides of gcs.swarm.params: boids/obstacles/leader/limits sections, "
        "leader_gain, leader_max_speed",
    )
    safety: SafetyParams = SafetyParams()
    signing: SigningConfig | None = Field(
        default=None, description="MAVLink 2 signing of every link (key or key_file)"
    )
    link_guard: LinkGuardConfig = LinkGuardConfig()
    sim: SimConfig = SimConfig()
    mocap: MocapConfig | None = None
    rc: RcConfig | None = Field(
        default=None,
        description="a safety pilot's transmitter is bound to every vehicle; none = no RC",
    )
    battery: BatteryPack | None = Field(
        default=None,
        description="the pack every vehicle flies (sizes the battery failsafes `gcs check` "
        "audits); none = each vehicle's simulated pack",
    )

    @field_validator("vehicles")
    @classmethod
    def _names(cls, v: dict[str, VehicleConfig]) -> dict[str, VehicleConfig]:
        for name in v:
            if not re.match(r"^[A-Za-z][\w-]{0,31}$", name):
                raise ValueError(f"vehicle name {name!r}: use letters, digits, '-' or '_'")
        return v

    @model_validator(mode="after")
    def _mocap_indoors(self) -> MissionConfig:
        if self.mocap is not None and self.site.outdoor:
            raise ValueError(
                "site.kind: a mission with a mocap section flies in the motion-capture frame: "
                "use kind: indoor"
            )
        return self

    @model_validator(mode="after")
    def _unique_sysids(self) -> MissionConfig:
        seen: dict[int, str] = {}
        for name, veh in self.vehicles.items():
            if veh.sysid in seen:
                raise ValueError(
                    f"vehicles.{name}.sysid: {veh.sysid} is already used by vehicle {seen[veh.sysid]!r}"
                )
            seen[veh.sysid] = name
            if isinstance(veh.start, GeodeticStart) and self.site.origin is None:
                raise ValueError(
                    f"vehicles.{name}.start: a start on the map needs a site with lat_deg, "
                    "lon_deg and alt_amsl_m"
                )
            ne = self.start_ne(name)
            if not self.world.arena.contains_ne(ne):
                raise ValueError(
                    f"vehicles.{name}.start: [{ne[0]:.2f}, {ne[1]:.2f}] lies outside the arena"
                )
        return self

    def start_ne(self, name: str) -> tuple[float, float]:
        """Vehicle ``name``'s start as ``(north, east)`` in the mission frame, m."""
        start = self.vehicles[name].start
        if isinstance(start, GeodeticStart):
            origin = self.site.origin
            assert origin is not None  # the validator above
            ned = geodetic_to_ned(Geodetic(start.lat_deg, start.lon_deg, origin.alt_amsl_m), origin)
            return float(ned[0]), float(ned[1])
        return float(start[0]), float(start[1])

    @field_validator("swarm")
    @classmethod
    def _swarm(cls, v: dict[str, Any]) -> dict[str, Any]:
        return validate_swarm_overrides(v)

    def controller_params(self) -> ControllerParams:
        """Controller parameters: the swarm overrides, the leader at the path's speed."""
        return controller_params(self.swarm, self.world.path.speed)

    @field_validator("qtable", "dqn")
    @classmethod
    def _policy_relative(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None:
            return None
        if info.field_name == "dqn" and info.data.get("qtable") is not None:
            raise ValueError("a mission flies a Q-table or a DQN network, not both (qtable)")
        p = relative_to_file(v, info)
        if not p.is_file():
            what = "Q-table" if info.field_name == "qtable" else "DQN network"
            raise ValueError(f"{v!r}: no such {what} file ({p})")
        return str(p)


def load_mission(path: str | Path) -> MissionConfig:
    """Load and validate a mission file; raises ConfigError naming the YAML path."""
    return load_yaml_model(MissionConfig, path)
