"""Simulator settings that a mission file may carry (``sim:`` and ``vehicles.NAME.sim:``).

``SimSection`` is fleet-wide (geodetic origin, telemetry rates, wind, physics rate, seed);
``VehicleSim`` is per vehicle (indoor mode, battery, limits, noise, faults, signing key,
parameter overrides). Every simulator default lives in this file; the ground station reads the
same sections of a mission file with its own models, held equal to these by its tests.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator

from sitl.rc import RcSim
from spacetime.loader import FrozenModel

Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
Percent = Annotated[float, Field(ge=0.0, le=100.0)]
Rate = Annotated[float, Field(ge=0.0, le=500.0)]
NonNeg = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]

_HEX_KEY = re.compile(r"^[0-9a-fA-F]{64}$")


class MocapDropout(FrozenModel):
    """A window during which the motion-capture system loses sight of the vehicle."""

    at_s: NonNeg = Field(description="simulated time the dropout starts, s")
    duration_s: Positive = Field(description="how long the vehicle stays invisible, s")


class FaultConfig(FrozenModel):
    """Faults injected into one vehicle's link and hardware (all off by default)."""

    loss_pct: Percent = Field(default=0.0, description="packets dropped, each direction, %")
    latency_ms: NonNeg = Field(default=0.0, description="added one-way latency, ms (sim time)")
    duplicate_pct: Percent = Field(default=0.0, description="packets sent twice, each direction, %")
    link_cut_at_s: NonNeg | None = Field(
        default=None, description="sim time the link goes dead (both directions), s"
    )
    battery_fail_at_s: NonNeg | None = Field(
        default=None, description="sim time the battery collapses to its emergency level, s"
    )
    reboot_at_s: NonNeg | None = Field(
        default=None, description="sim time the autopilot reboots (even in flight), s"
    )
    gps_fix_at_s: NonNeg | None = Field(
        default=None,
        description="sim time the GPS gets its first 3D fix; until then no fix, no position, "
        "no EKF origin, no home (none: a fix from boot), s",
    )
    origin_reset_at_s: NonNeg | None = Field(
        default=None,
        description="sim time the EKF moves its origin to where the vehicle then is (as an EKF "
        "reset or a SET_GPS_GLOBAL_ORIGIN from elsewhere does), s",
    )
    mocap_dropout: MocapDropout | None = None


class NoiseConfig(FrozenModel):
    """Estimator and process noise (zero = a perfect estimate)."""

    position_std_m: NonNeg = Field(default=0.0, description="noise on reported position, m")
    gps_std_m: NonNeg = Field(
        default=0.0,
        description="GPS noise: on each raw fix (GPS_RAW_INT) and on where the EKF origin lands "
        "at boot, m",
    )
    gps_drift_m_s: NonNeg = Field(
        default=0.0,
        description="slow GPS drift: a random walk of the whole position estimate (local and "
        "global alike), m per square-root second",
    )
    velocity_std_m_s: NonNeg = Field(default=0.0, description="noise on reported velocity, m/s")
    accel_std_m_s2: NonNeg = Field(default=0.0, description="process noise on acceleration")


class LimitsConfig(FrozenModel):
    """Point-mass flight envelope (PX4 MPC_* defaults; ArduPilot flies within them too)."""

    max_speed_xy_m_s: Positive = 12.0
    max_speed_up_m_s: Positive = 3.0
    max_speed_down_m_s: Positive = 1.5
    max_accel_m_s2: Positive = 5.0
    max_yaw_rate_deg_s: Positive = 200.0
    pos_gain: Positive = Field(default=1.0, description="position loop P gain, 1/s")
    vel_gain: Positive = Field(default=4.0, description="velocity loop P gain, 1/s")
    drag_per_s: NonNeg = Field(default=0.3, description="air drag towards wind velocity, 1/s")
    radius_m: Positive = Field(default=0.15, description="collision radius of the airframe, m")


class BatteryConfig(FrozenModel):
    """A LiPo pack drained by a constant current in flight and at idle."""

    capacity_mah: Positive = 5000.0
    cells: Annotated[int, Field(ge=1, le=14)] = 4
    flying_current_a: NonNeg = 15.0
    idle_current_a: NonNeg = 0.5
    start_fraction: Fraction = Field(default=1.0, description="charge at start, 0..1")


class VehicleSim(FrozenModel):
    """Per-vehicle simulator settings."""

    indoor: bool = Field(
        default=False,
        description="no GPS: the position estimate comes only from external vision (its local "
        "frame is the vision frame)",
    )
    local_frame: Literal["boot", "room"] = Field(
        default="boot",
        description="boot: like a real GPS autopilot, the local NED frame starts where the "
        "vehicle booted (its EKF origin); room: the local frame is the simulated world's (a "
        "room's motion capture fed to the EKF by something other than the GCS)",
    )
    ev_timeout_s: Positive = Field(
        default=0.5, description="external vision older than this is stale, s"
    )
    battery: BatteryConfig = BatteryConfig()
    limits: LimitsConfig = LimitsConfig()
    noise: NoiseConfig = NoiseConfig()
    faults: FaultConfig = FaultConfig()
    rc: RcSim | None = Field(
        default=None, description="a safety pilot's transmitter and what the pilot does"
    )
    signing_key: str | None = Field(
        default=None,
        description="MAVLink 2 signing secret: 'hex:<64 hex digits>', 'env:VAR' or 'file:PATH' "
        "(a passphrase is hashed with SHA-256, as MAVProxy does)",
    )
    params: dict[str, float] = Field(
        default_factory=dict, description="parameter overrides applied at boot (by name)"
    )
    local_port: Annotated[int, Field(ge=1, le=65535)] | None = Field(
        default=None, description="source UDP port for udpin links (default 14580 + index)"
    )

    @field_validator("signing_key")
    @classmethod
    def _key_form(cls, v: str | None) -> str | None:
        if v is None:
            return None
        kind, _, rest = v.partition(":")
        if kind not in ("hex", "env", "file") or not rest:
            raise ValueError(f"{v!r}: expected 'hex:<64 hex digits>', 'env:VAR' or 'file:PATH'")
        if kind == "hex" and not _HEX_KEY.match(rest):
            raise ValueError("hex: signing key must be exactly 64 hex digits (32 bytes)")
        return v

    @field_validator("params")
    @classmethod
    def _param_names(cls, v: dict[str, float]) -> dict[str, float]:
        for name in v:
            if not re.match(r"^[A-Z0-9_]{1,16}$", name):
                raise ValueError(f"parameter {name!r}: names are upper case, at most 16 chars")
        return v


def resolve_signing_key(source: str) -> bytes:
    """Turn a ``signing_key`` source into the 32-byte secret; ValueError names what is wrong."""
    kind, _, rest = source.partition(":")
    if kind == "hex":
        return bytes.fromhex(rest)
    if kind == "env":
        text = os.environ.get(rest)
        if text is None:
            raise ValueError(f"signing_key: environment variable {rest!r} is not set")
    elif kind == "file":
        try:
            text = Path(rest).read_text(encoding="utf-8").strip()
        except OSError as exc:
            raise ValueError(f"signing_key: cannot read {rest!r} ({exc.strerror or exc})") from exc
    else:
        raise ValueError(f"signing_key: unknown source {kind!r}")
    if _HEX_KEY.match(text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


class WorldOrigin(FrozenModel):
    """Geodetic position of the local NED origin (PX4 SITL's default field)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90)] = 47.397742
    lon_deg: Annotated[float, Field(ge=-180, le=180)] = 8.545594
    alt_m: Annotated[float, Field(ge=-500, le=9000)] = 488.0


class TelemetryRates(FrozenModel):
    """Default stream rates in Hz (sim time); SET_MESSAGE_INTERVAL changes them at run time."""

    heartbeat: Rate = 1.0
    sys_status: Rate = 2.0
    battery_status: Rate = 1.0
    local_position_ned: Rate = 30.0
    attitude: Rate = 30.0
    attitude_quaternion: Rate = 30.0
    global_position_int: Rate = 10.0
    extended_sys_state: Rate = 2.0
    home_position: Rate = 0.5
    gps_raw_int: Rate = 2.0


class SimSection(FrozenModel):
    """Fleet-wide simulator settings."""

    origin: WorldOrigin = WorldOrigin()
    rates: TelemetryRates = TelemetryRates()
    wind_ned_m_s: tuple[float, float, float] = Field(
        default=(0.0, 0.0, 0.0), description="steady wind, NED m/s"
    )
    gust_std_m_s: NonNeg = Field(default=0.0, description="random gusts around the wind, m/s")
    physics_hz: Annotated[float, Field(ge=10, le=1000)] = Field(
        default=50.0,
        description="physics and autopilot-logic rate, Hz of sim time (also the highest "
        "telemetry rate a stream reaches)",
    )
    max_tick_hz: Annotated[float, Field(ge=10, le=5000)] = Field(
        default=1000.0, description="upper bound on the simulator loop's wall-clock rate"
    )
    seed: int = Field(default=0, description="seed of the simulator's random generator")
    boot_s: NonNeg = Field(default=2.0, description="silence after a reboot, s (sim time)")
