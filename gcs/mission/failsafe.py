"""Per-vehicle failsafe decisions, as a pure state machine over what the GCS observes.

Each control tick the runner reports, per vehicle, how old its pose is, when it was last heard
and its battery; the monitor answers with *transitions* (HOLD, LAND, DROP, RESUME). The runner
turns them into commands. Keeping this free of I/O makes every failsafe testable in virtual time.

Rules (thresholds from ``SafetyParams``):
- stale pose > ``stale_pose_hold_s``: HOLD (zero velocity); fresh again: RESUME.
- stale pose > ``stale_pose_land_s``: LAND (final), unless the vehicle went quiet with it (see
  below).
- nothing heard for ``link_lost_s``: DROP from the formation (final; rejoin is not automatic).
- battery below ``battery_land_fraction``: LAND (final).
- its frame moved (outdoors: the EKF origin changed, the autopilot rebooted): HOLD at once, for
  ``origin_hold_s``, then LAND (final): its poses no longer say where it is in the mission frame.
Final states never go back to flying.

A pose that stopped because the whole link stopped (nothing heard since about the last pose) is
a lost link, not a stale pose: the vehicle holds until ``link_lost_s`` decides DROP. With the
default thresholds equal, which of the two a cut link triggers would otherwise depend on whether
the vehicle's last packet before the cut was its pose or another message, and the operator would
read "pose stale" for a radio that died.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from gcs.config.safety import SafetyParams


class Status(enum.Enum):
    FLYING = "flying"
    HOLDING = "holding"
    LANDING = "landing"
    DROPPED = "dropped"
    TAKEN_OVER = "taken over"  # out of the GCS's hands (gcs.mission.takeover): never commanded

    @property
    def final(self) -> bool:
        return self._value_ in _FINAL


# Asked for every vehicle several times a tick: one lookup of a string, whose hash is cached
# (hashing an enum member runs Python code in 3.11, 0.1 ms a tick for 32 vehicles).
_FINAL = frozenset(s.value for s in (Status.LANDING, Status.DROPPED, Status.TAKEN_OVER))


class Action(enum.Enum):
    HOLD = "hold"
    RESUME = "resume"
    LAND = "land"
    DROP = "drop"


@dataclass(frozen=True)
class Observation:
    """What the GCS knows about one vehicle at a tick (ages in clock seconds)."""

    pose_age: float
    heard_age: float
    battery_fraction: float | None
    frame_moved_age: float | None = None
    """Seconds since the vehicle's frame was found to have moved (None: it has not)."""
    frame_moved_reason: str = ""


@dataclass(frozen=True)
class Decision:
    vehicle: str
    action: Action
    reason: str


class FailsafeMonitor:
    """Tracks each vehicle's failsafe status and emits decisions on transitions."""

    def __init__(self, vehicles: list[str], params: SafetyParams) -> None:
        self.params = params
        self.status: dict[str, Status] = dict.fromkeys(vehicles, Status.FLYING)

    def flying(self) -> list[str]:
        """Vehicles the controller still commands (flying or holding)."""
        return [v for v, s in self.status.items() if not s.final]

    def force(self, vehicle: str, status: Status) -> None:
        """Record a status decided elsewhere (e.g. the safety filter or an operator abort)."""
        self.status[vehicle] = status

    def update(self, observations: dict[str, Observation]) -> list[Decision]:
        p = self.params
        out: list[Decision] = []
        for name, obs in observations.items():
            st = self.status[name]
            if st.final:
                continue
            if obs.heard_age > p.link_lost_s:
                self.status[name] = Status.DROPPED
                out.append(
                    Decision(
                        name, Action.DROP, f"link lost: nothing heard for {obs.heard_age:.1f} s"
                    )
                )
                continue
            if obs.battery_fraction is not None and obs.battery_fraction < p.battery_land_fraction:
                self.status[name] = Status.LANDING
                out.append(
                    Decision(
                        name,
                        Action.LAND,
                        f"low battery: {obs.battery_fraction:.0%} < {p.battery_land_fraction:.0%}",
                    )
                )
                continue
            if obs.frame_moved_age is not None:
                why = obs.frame_moved_reason or "its frame moved"
                if obs.frame_moved_age >= p.origin_hold_s:
                    self.status[name] = Status.LANDING
                    out.append(Decision(name, Action.LAND, f"{why}: landing"))
                elif st is Status.FLYING:
                    self.status[name] = Status.HOLDING
                    out.append(Decision(name, Action.HOLD, f"{why}: holding, then landing"))
                continue
            # still heard more than a hold period after its last pose: the pose, not the link,
            # is what stopped (else the link-loss rule above decides, in time)
            if (
                obs.pose_age > p.stale_pose_land_s
                and obs.heard_age + p.stale_pose_hold_s < obs.pose_age
            ):
                self.status[name] = Status.LANDING
                out.append(
                    Decision(name, Action.LAND, f"pose stale for {obs.pose_age:.1f} s: landing")
                )
            elif obs.pose_age > p.stale_pose_hold_s:
                if st is Status.FLYING:
                    self.status[name] = Status.HOLDING
                    out.append(
                        Decision(name, Action.HOLD, f"pose stale for {obs.pose_age:.2f} s: holding")
                    )
            elif st is Status.HOLDING:
                self.status[name] = Status.FLYING
                out.append(Decision(name, Action.RESUME, "pose fresh again: resuming"))
        return out
