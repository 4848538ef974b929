"""Every vehicle's local frame in the mission frame, learnt at connect time and watched in flight.

Indoors (``site.kind: indoor``) every vehicle's local frame is the mission frame (the room's
motion capture feeds every estimator): the identity. Outdoors each GPS vehicle's local NED frame
starts at its own EKF origin, which it tells in GPS_GLOBAL_ORIGIN (asked for at connect time)
and implies in HOME_POSITION (home on the map, and home in the local frame: their difference is
the origin). ``learn`` places the frame; ``watch`` notices when it moves afterwards:

- a GPS_GLOBAL_ORIGIN more than ``site.origin_tolerance_m`` from the learnt origin (PX4 sends it
  when its EKF resets its origin; the runner also asks for it every few seconds in flight);
- a HOME_POSITION whose implied origin is that far off (a new home that keeps the frame, as
  PX4's home at arming does, implies the same origin and is not a change);
- a reboot (the boot clock of LOCAL_POSITION_NED went back): the frame starts afresh;
- GLOBAL_POSITION_INT disagreeing with the local position placed through the learnt origin
  by more than twice the tolerance, ``DISAGREE_SAMPLES`` times running (both are outputs of the
  same estimator, so they agree to centimetres while the origin stays put: this catches a moved
  origin that nothing announced).

Pure bookkeeping over ``VehicleState`` snapshots; times are the caller's clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gcs.config.mission import MissionConfig
from gcs.geo import FloatArray, Geodetic, TangentFrame, VehicleFrame, ned_to_geodetic
from gcs.link.vehicle_state import VehicleState

DISAGREE_SAMPLES = 5
"""GLOBAL_POSITION_INT samples in a row that must disagree before the frame counts as moved."""
SAME_INSTANT_MS = 60
"""Local and global samples this close in boot time are compared (at 5 m/s: 0.3 m apart)."""
_UNCHECKED = object()


@dataclass(frozen=True)
class FrameMove:
    """Why a vehicle's frame can no longer be trusted, and when that was noticed."""

    reason: str
    since: float


def home_origin(state: VehicleState) -> Geodetic | None:
    """The EKF origin HOME_POSITION implies: home on the map, moved back by home's local NED."""
    h = state.home
    if h is None or not np.all(np.isfinite(h.local)):
        return None
    try:
        home = Geodetic(h.latitude_deg, h.longitude_deg, h.altitude_amsl_m)
    except ValueError:
        return None
    return ned_to_geodetic(-h.local, home)


def reported_origin(state: VehicleState) -> Geodetic | None:
    o = state.origin
    if o is None:
        return None
    try:
        return Geodetic(o.latitude_deg, o.longitude_deg, o.altitude_amsl_m)
    except ValueError:
        return None


class MissionFrames:
    """The frame of each of the mission's vehicles (see the module docstring)."""

    def __init__(self, mission: MissionConfig) -> None:
        self.site = mission.site
        site = self.site.origin
        # the site's NED, set up once: GLOBAL_POSITION_INT is placed in it on every pose
        self._tangent = None if site is None else TangentFrame.at(site)
        self.names = list(mission.vehicles)
        self._frames: dict[str, VehicleFrame | None] = {
            n: (None if self.site.outdoor else VehicleFrame.identity()) for n in self.names
        }
        self._source: dict[str, str] = dict.fromkeys(self.names, "")
        self._seen: dict[str, tuple[object, object, int, object]] = {}
        self._disagree: dict[str, int] = dict.fromkeys(self.names, 0)
        self._moved: dict[str, FrameMove] = {}
        # the GPS_GLOBAL_ORIGIN and HOME_POSITION snapshots last checked and found in the frame:
        # the frame stays until ``learn``, so a snapshot found in it once is in it for good, and
        # the ellipsoid maths (``home_origin``: ~0.1 ms) is not redone on every pose
        self._checked: dict[str, tuple[object, object]] = {}

    @property
    def outdoor(self) -> bool:
        return self.site.outdoor

    def frame(self, name: str) -> VehicleFrame | None:
        """``name``'s frame; ``None`` outdoors while its origin is unknown."""
        return self._frames[name]

    def source(self, name: str) -> str:
        """Which message placed the frame (``GPS_GLOBAL_ORIGIN``, ``HOME_POSITION``, or "")."""
        return self._source[name]

    def learn(self, name: str, state: VehicleState) -> VehicleFrame | None:
        """Place ``name``'s frame from what it reported (the origin message wins over home)."""
        if not self.outdoor:
            return self._frames[name]
        site = self.site.origin
        assert site is not None  # an outdoor site has an origin (config validation)
        origin, source = reported_origin(state), "GPS_GLOBAL_ORIGIN"
        if origin is None:
            origin, source = home_origin(state), "HOME_POSITION"
        if origin is None:
            return None
        frame = VehicleFrame.between(origin, site)
        self._frames[name] = frame
        self._source[name] = source
        self._seen[name] = (state.origin, state.home, state.reboots, state.global_position)
        self._moved.pop(name, None)
        self._checked.pop(name, None)
        self._disagree[name] = 0
        return frame

    def watch(self, name: str, state: VehicleState, now: float) -> FrameMove | None:
        """Whether ``name``'s frame moved since ``learn`` (latched: once moved, stays moved)."""
        if name in self._moved:
            return self._moved[name]
        frame = self._frames[name]
        if not self.outdoor or frame is None:
            return None
        seen = (state.origin, state.home, state.reboots, state.global_position)
        last = self._seen.get(name)
        if last is not None and all(a is b for a, b in zip(seen, last, strict=True)):
            return None  # nothing new: cheap on every pose
        self._seen[name] = seen
        tol = self.site.origin_tolerance_m
        reason = ""
        if last is not None and state.reboots != last[2]:
            reason = "the autopilot rebooted (its local frame starts afresh)"
        checked_origin, checked_home = self._checked.get(name, (_UNCHECKED, _UNCHECKED))
        if not reason and state.origin is not checked_origin:
            origin = reported_origin(state)
            if origin is not None and (d := frame.origin_distance(origin)) > tol:
                reason = f"EKF origin moved {d:.1f} m (GPS_GLOBAL_ORIGIN)"
        if not reason and state.home is not checked_home:
            implied = home_origin(state)
            if implied is not None and (d := frame.origin_distance(implied)) > tol:
                reason = f"EKF origin moved {d:.1f} m (HOME_POSITION implies a new frame)"
        if not reason:
            reason = self._global_disagrees(name, frame, state)
        if not reason:
            self._checked[name] = (state.origin, state.home)
            return None
        move = FrameMove(reason, now)
        self._moved[name] = move
        return move

    def _global_disagrees(self, name: str, frame: VehicleFrame, state: VehicleState) -> str:
        g, pos, tangent = state.global_position, state.position, self._tangent
        if g is None or pos is None or tangent is None:
            return ""
        if abs(g.time_boot_ms - pos.time_boot_ms) > SAME_INSTANT_MS:
            return ""
        try:
            on_map = tangent.ned(Geodetic(g.latitude_deg, g.longitude_deg, g.altitude_amsl_m))
        except ValueError:
            return ""
        d = math.hypot(*(on_map - frame.to_mission(pos.position)).tolist())
        if d <= 2.0 * self.site.origin_tolerance_m:
            self._disagree[name] = 0
            return ""
        self._disagree[name] += 1
        if self._disagree[name] < DISAGREE_SAMPLES:
            return ""
        return f"EKF origin moved: GLOBAL_POSITION_INT is {d:.1f} m from the local position"

    def moved(self, name: str) -> FrameMove | None:
        return self._moved.get(name)

    # -- conversions ------------------------------------------------------------------------------
    def position(self, name: str, state: VehicleState) -> FloatArray | None:
        """``name``'s last local position in the mission frame (``None``: unknown)."""
        pos, frame = state.position, self._frames[name]
        if pos is None or frame is None:
            return None
        return frame.to_mission(pos.position)

    def velocity_to_local(self, name: str, velocity: FloatArray) -> FloatArray:
        """A mission-frame velocity setpoint in ``name``'s local NED (a rotation of micro-rad)."""
        frame = self._frames[name]
        return (
            np.asarray(velocity, dtype=float)
            if frame is None
            else frame.velocity_to_local(velocity)
        )
