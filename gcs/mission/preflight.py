"""Preflight checks on what the vehicles report, before any motor spins.

Pure over ``VehicleState`` snapshots: each failed check names the vehicle, the check and what
was seen. The runner refuses to arm if any check fails (``PreflightFailed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs.config.mission import MissionConfig
from gcs.link.vehicle_state import VehicleState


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


def check_vehicle(
    name: str, state: VehicleState, mission: MissionConfig, now: float
) -> list[CheckFailure]:
    """Every preflight check of one vehicle (empty list: ready)."""
    out: list[CheckFailure] = []
    safety = mission.safety
    if state.heartbeat is None:
        return [CheckFailure(name, "connected", "no heartbeat")]
    if state.armed:
        out.append(CheckFailure(name, "disarmed", "vehicle is already armed"))
    pos = state.position
    if pos is None:
        out.append(CheckFailure(name, "position estimate", "no LOCAL_POSITION_NED received"))
    else:
        age = now - pos.received
        if age > POSITION_MAX_AGE_S:
            out.append(CheckFailure(name, "position estimate", f"last position is {age:.1f} s old"))
        ne = (float(pos.position[0]), float(pos.position[1]))
        if not mission.world.arena.contains_ne(ne, margin=safety.geofence_margin):
            out.append(
                CheckFailure(
                    name,
                    "geofence",
                    f"at [{ne[0]:.2f}, {ne[1]:.2f}], outside the arena less its "
                    f"{safety.geofence_margin} m margin",
                )
            )
        start = np.asarray(mission.vehicles[name].start, dtype=float)
        off = float(np.linalg.norm(np.asarray(ne) - start))
        if off > START_TOLERANCE_M:
            out.append(
                CheckFailure(
                    name,
                    "start position",
                    f"at [{ne[0]:.2f}, {ne[1]:.2f}], {off:.2f} m from its mission start "
                    f"{list(start)} (wrong vehicle on this link?)",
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


def check_separation(states: dict[str, VehicleState], mission: MissionConfig) -> list[CheckFailure]:
    """Vehicles standing closer than the hard minimum separation."""
    out: list[CheckFailure] = []
    names = [n for n, s in states.items() if s.position is not None]
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            pa, pb = states[a].position, states[b].position
            assert pa is not None and pb is not None
            d = float(np.linalg.norm(pa.position[:2] - pb.position[:2]))
            if d < mission.safety.min_separation:
                out.append(
                    CheckFailure(
                        f"{a}, {b}",
                        "separation",
                        f"{d:.2f} m apart < {mission.safety.min_separation} m",
                    )
                )
    return out
