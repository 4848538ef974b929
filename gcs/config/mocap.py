"""The ``mocap:`` section of a mission: which system, where, which rigid body is which vehicle.

``bodies`` is keyed by vehicle name, like ``vehicles:``: ``bodies: {alpha: cf1}`` means
vehicle ``alpha`` carries the rigid body named ``cf1`` in QTM / Motive / Tracker. Defaults
live here and nowhere else. A standalone file (``fileversion: 1`` plus a ``mocap:`` section)
is read by ``load_mocap_file`` for ``gcs mocap`` before a mission exists.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from spacetime.loader import ConfigError, FrozenModel, load_yaml_model

System = Literal["qualisys", "optitrack", "vicon", "vrpn", "mock"]
ForwardKind = Literal["vision_position_estimate", "odometry"]

DEFAULT_PORTS: dict[str, int] = {
    "qualisys": 22223,  # QTM RT, little-endian TCP port
    "optitrack": 1510,  # NatNet command port
    "vicon": 801,  # Vicon DataStream
    "vrpn": 3883,  # VRPN default
    "mock": 0,
}


class Origin(FrozenModel):
    """Geodetic position of the arena's NED origin, sent as SET_GPS_GLOBAL_ORIGIN."""

    lat: Annotated[float, Field(ge=-90, le=90)] = Field(description="latitude, degrees")
    lon: Annotated[float, Field(ge=-180, le=180)] = Field(description="longitude, degrees")
    alt: Annotated[float, Field(ge=-500, le=9000)] = Field(
        description="altitude above mean sea level, m"
    )


class MockPose(FrozenModel):
    """A fixed pose for the ``mock`` system (already in NED)."""

    position: tuple[float, float, float] = Field(description="[north, east, down], m")
    yaw_deg: float = 0.0


class MocapConfig(FrozenModel):
    """Motion capture as the pose source and, optionally, forwarded to the autopilots."""

    system: System = Field(description="qualisys | optitrack | vicon | vrpn | mock")
    host: str = Field(default="127.0.0.1", min_length=1, description="mocap server address")
    port: Annotated[int, Field(ge=0, le=65535)] | None = Field(
        default=None, description="server port; default per system (QTM 22223, NatNet 1510...)"
    )
    bodies: dict[str, str] = Field(
        min_length=1, description="vehicle name -> rigid-body name in the mocap software"
    )
    up_axis: Literal["y", "z"] = Field(
        default="z", description="mocap axis pointing up: y (OptiTrack) or z (Qualisys, Vicon)"
    )
    forward_axis: Literal["x", "-x", "y", "-y", "z", "-z"] = Field(
        default="x", description="mocap axis pointing to the arena's north (NED x)"
    )
    stream_hz: Annotated[float, Field(gt=0, le=1000)] | None = Field(
        default=None, description="frame rate to request from the server; none = all frames"
    )
    rate_hz: Annotated[float, Field(ge=30, le=50)] = Field(
        default=50.0, description="per-vehicle forwarding rate to the autopilot, Hz"
    )
    forward: ForwardKind = Field(
        default="odometry", description="message used to forward poses to the autopilots"
    )
    stale_after_s: Annotated[float, Field(gt=0, le=5)] = Field(
        default=0.2, description="a pose older than this is stale and is not forwarded, s"
    )
    frozen_after_s: Annotated[float, Field(gt=0, le=10)] | None = Field(
        default=0.5,
        description="bit-identical poses for this long mark a frozen body stale; none = off",
    )
    connect_timeout_s: Annotated[float, Field(gt=0, le=60)] = Field(
        default=5.0, description="give up connecting to the server after this long, s"
    )
    position_std_m: Annotated[float, Field(gt=0, le=1)] = Field(
        default=0.005, description="1-sigma position error sent as covariance, m"
    )
    attitude_std_rad: Annotated[float, Field(gt=0, le=1)] = Field(
        default=0.02, description="1-sigma attitude error sent as covariance, rad"
    )
    origin: Origin | None = Field(
        default=None, description="EKF origin sent once to each vehicle (needed by ArduPilot)"
    )
    mock: dict[str, MockPose] = Field(
        default_factory=dict, description="system: mock only: body name -> fixed pose"
    )

    @field_validator("bodies")
    @classmethod
    def _unique_bodies(cls, v: dict[str, str]) -> dict[str, str]:
        seen: dict[str, str] = {}
        for vehicle, body in v.items():
            if not body.strip():
                raise ValueError(f"{vehicle}: rigid-body name is empty")
            if body in seen:
                raise ValueError(
                    f"{vehicle}: rigid body {body!r} is already assigned to vehicle {seen[body]!r}"
                )
            seen[body] = vehicle
        return v

    @model_validator(mode="after")
    def _axes_and_mock(self) -> MocapConfig:
        if self.forward_axis.lstrip("-") == self.up_axis:
            raise ValueError(
                f"forward_axis: {self.forward_axis!r} is vertical (up_axis is {self.up_axis!r}); "
                "choose a horizontal mocap axis pointing north"
            )
        if self.system == "mock":
            missing = [b for b in self.bodies.values() if b not in self.mock]
            if missing:
                raise ValueError(f"mock: no pose given for rigid bodies {missing}")
        elif self.mock:
            raise ValueError(f"mock: only used with system: mock (system is {self.system!r})")
        return self

    @property
    def server_port(self) -> int:
        """``port``, or the system's default."""
        return self.port if self.port is not None else DEFAULT_PORTS[self.system]

    @property
    def vehicle_of_body(self) -> dict[str, str]:
        return {body: vehicle for vehicle, body in self.bodies.items()}

    def check_vehicles(self, vehicles: Iterable[str]) -> None:
        """Raise ConfigError naming ``mocap.bodies.X`` when X is not one of ``vehicles``."""
        known = list(vehicles)
        for name in self.bodies:
            if name not in known:
                raise ConfigError(
                    f"mocap.bodies.{name}: no vehicle named {name!r} (vehicles: {', '.join(known)})"
                )


class MocapFile(FrozenModel):
    """A standalone mocap file: ``fileversion: 1`` and a ``mocap:`` section."""

    fileversion: Literal[1]
    mocap: MocapConfig


def load_mocap_file(path: str | Path) -> MocapConfig:
    """Load a standalone mocap YAML file; raises ConfigError naming the YAML path."""
    return load_yaml_model(MocapFile, path).mocap
