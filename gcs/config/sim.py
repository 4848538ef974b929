"""The mission file's simulator sections (``sim:`` and ``vehicles.NAME.sim:``), GCS side.

A mission file carries the settings of the simulator a dry run flies against. The GCS reads
and validates them here, with the same keys, defaults, bounds and YAML-path errors as the
simulator's own models (``sitl.config``), so that loading a mission imports no simulator code;
``gcs.mission.dry_run_fleet`` converts them into the simulator's specs. The two stay equal by
test (``tests/test_config_sim.py`` compares their schemas), not by import.
"""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import Field, field_validator

from spacetime.loader import FrozenModel

Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
Percent = Annotated[float, Field(ge=0.0, le=100.0)]
Rate = Annotated[float, Field(ge=0.0, le=500.0)]
NonNeg = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]

_HEX_KEY = re.compile(r"^[0-9a-fA-F]{64}$")


class SimRc(FrozenModel):
    """A transmitter bound to the vehicle and what its pilot does, in sim seconds (none = never)."""

    mode_switch_at_s: float | None = Field(
        default=None, ge=0, description="the pilot switches to Position/Loiter, s"
    )
    sticks_at_s: float | None = Field(
        default=None, ge=0, description="the pilot moves the sticks, s"
    )
    kill_at_s: float | None = Field(default=None, ge=0, description="the kill switch is hit, s")
    loss_at_s: float | None = Field(
        default=None, ge=0, description="the transmitter's signal is lost, s"
    )


class SimMocapDropout(FrozenModel):
    """A window during which the motion-capture system loses sight of the vehicle."""

    at_s: NonNeg = Field(description="simulated time the dropout starts, s")
    duration_s: Positive = Field(description="how long the vehicle stays invisible, s")


class SimFaults(FrozenModel):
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
    mocap_dropout: SimMocapDropout | None = None


class SimNoise(FrozenModel):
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


class SimLimits(FrozenModel):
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


class SimBattery(FrozenModel):
    """A LiPo pack drained by a constant current in flight and at idle."""

    capacity_mah: Positive = 5000.0
    cells: Annotated[int, Field(ge=1, le=14)] = 4
    flying_current_a: NonNeg = 15.0
    idle_current_a: NonNeg = 0.5
    start_fraction: Fraction = Field(default=1.0, description="charge at start, 0..1")


class VehicleSimConfig(FrozenModel):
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
    battery: SimBattery = SimBattery()
    limits: SimLimits = SimLimits()
    noise: SimNoise = SimNoise()
    faults: SimFaults = SimFaults()
    rc: SimRc | None = Field(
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


class SimOrigin(FrozenModel):
    """Geodetic position of the local NED origin (PX4 SITL's default field)."""

    lat_deg: Annotated[float, Field(ge=-90, le=90)] = 47.397742
    lon_deg: Annotated[float, Field(ge=-180, le=180)] = 8.545594
    alt_m: Annotated[float, Field(ge=-500, le=9000)] = 488.0


class SimRates(FrozenModel):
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


class SimConfig(FrozenModel):
    """Fleet-wide simulator settings."""

    origin: SimOrigin = SimOrigin()
    rates: SimRates = SimRates()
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
