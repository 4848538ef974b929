"""Preflight checks on what the vehicles report, before any motor spins.

Pure over ``VehicleState`` snapshots: each failed check names the vehicle, the check and what
was seen. The runner refuses to arm if any check fails (``PreflightFailed``).

Positions are compared in the mission frame (``MissionFrames``; without one, the local frame
is the mission frame, as indoors). Outdoors a vehicle must also have a 3D GPS fix and a known
EKF origin, and stand on the site's ground (within ``site.ground_tolerance_m`` of its altitude).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.config.mission import MissionConfig
from gcs.link.vehicle_state import VehicleState
from gcs.pose.mission_frames import MissionFrames


@dataclass(frozen=True)
class CheckFailure:
    vehicle: str
    check: str
    detail: str

    def __str__(self) -> str:
        return f"{self.vehicle}: {self.check}: {self.detail}"


class PreflightFailed(RuntimeError):
    """Preflight refused; ``failures`` lists every failed check."""

    def __init__(self, failures: list[CheckFailure]) -> None:
        self.failures = failures
        lines = "\n".join(f"  - {f}" for f in failures)
        super().__init__(f"preflight refused ({len(failures)} problem(s)):\n{lines}")


POSITION_MAX_AGE_S = 1.0
START_TOLERANCE_M = 1.0


def mission_position(
    name: str, state: VehicleState, frames: MissionFrames | None
) -> np.ndarray | None:
    """Where ``name`` stands in the mission frame (``None``: no position or no origin)."""
    if frames is None:
        return None if state.position is None else state.position.position
    return frames.position(name, state)


def check_gps(name: str, state: VehicleState, frames: MissionFrames) -> list[CheckFailure]:
    """Outdoors: a 3D fix, a known EKF origin."""
    out: list[CheckFailure] = []
    if state.gps is None:
        out.append(CheckFailure(name, "GPS", "no GPS_RAW_INT received (no GPS?)"))
    elif not state.gps.has_3d_fix:
        out.append(
            CheckFailure(name, "GPS", f"no 3D fix (fix type {state.gps.fix_type}): wait for one")
        )
    moved = frames.moved(name)
    if moved is not None:
        out.append(CheckFailure(name, "EKF origin", f"changed since connect: {moved.reason}"))
    if frames.frame(name) is None:
        out.append(
            CheckFailure(
                name,
                "EKF origin",
                "unknown: no GPS_GLOBAL_ORIGIN or HOME_POSITION heard (no GPS fix yet?)",
            )
        )
    return out


def check_vehicle(
    name: str,
    state: VehicleState,
    mission: MissionConfig,
    now: float,
    frames: MissionFrames | None = None,
) -> list[CheckFailure]:
    """Every preflight check of one vehicle (empty list: ready)."""
    out: list[CheckFailure] = []
    safety = mission.safety
    if state.heartbeat is None:
        return [CheckFailure(name, "connected", "no heartbeat")]
    if state.armed:
        out.append(CheckFailure(name, "disarmed", "vehicle is already armed"))
    if frames is not None and frames.outdoor:
        out += check_gps(name, state, frames)
    pos = state.position
    where = mission_position(name, state, frames)
    if pos is None:
        out.append(CheckFailure(name, "position estimate", "no LOCAL_POSITION_NED received"))
    elif where is not None:
        age = now - pos.received
        if age > POSITION_MAX_AGE_S:
            out.append(CheckFailure(name, "position estimate", f"last position is {age:.1f} s old"))
        ne = (float(where[0]), float(where[1]))
        if frames is not None and frames.outdoor:
            height = -float(where[2])
            tol = mission.site.ground_tolerance_m
            if abs(height) > tol:
                out.append(
                    CheckFailure(
                        name,
                        "site altitude",
                        f"stands {height:+.1f} m from the site's {mission.site.alt_amsl_m:g} m "
                        f"AMSL (more than {tol:g} m): set site.alt_amsl_m to the field's ground",
                    )
                )
        if not mission.world.arena.contains_ne(ne, margin=safety.geofence_margin):
            out.append(
                CheckFailure(
                    name,
                    "geofence",
                    f"at [{ne[0]:.2f}, {ne[1]:.2f}], outside the arena less its "
                    f"{safety.geofence_margin} m margin",
                )
            )
        start = np.asarray(mission.start_ne(name), dtype=float)
        off = float(np.linalg.norm(np.asarray(ne) - start))
        if off > START_TOLERANCE_M:
            out.append(
                CheckFailure(
                    name,
                    "start position",
                    f"at [{ne[0]:.2f}, {ne[1]:.2f}], {off:.2f} m from its mission start "
                    f"[{start[0]:.2f}, {start[1]:.2f}] (wrong vehicle on this link?)",
                )
            )
    bat = state.battery
    if bat is None or bat.remaining_pct is None:
        out.append(CheckFailure(name, "battery", "no battery level reported"))
    elif bat.remaining_pct / 100.0 < safety.battery_min_arm_fraction:
        out.append(
            CheckFailure(
                name,
                "battery",
                f"{bat.remaining_pct:.0f}% < {safety.battery_min_arm_fraction:.0%} needed to fly",
            )
        )
    return out


def check_separation(
    states: dict[str, VehicleState], mission: MissionConfig, frames: MissionFrames | None = None
) -> list[CheckFailure]:
    """Vehicles standing closer than the hard minimum separation (in the mission frame)."""
    out: list[CheckFailure] = []
    where = {n: mission_position(n, s, frames) for n, s in states.items()}
    names = [n for n, p in where.items() if p is not None]
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            pa, pb = where[a], where[b]
            assert pa is not None and pb is not None
            d = float(np.linalg.norm(pa[:2] - pb[:2]))
            if d < mission.safety.min_separation:
                out.append(
                    CheckFailure(
                        f"{a}, {b}",
                        "separation",
                        f"{d:.2f} m apart < {mission.safety.min_separation} m",
                    )
                )
    return out
