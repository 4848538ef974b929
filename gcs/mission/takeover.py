"""Noticing that a vehicle is no longer the GCS's to fly: a pure watch over heartbeats.

A vehicle the GCS has switched to its external mode (PX4 OFFBOARD, ArduPilot GUIDED) and seen
there, armed, is *engaged*. From then on, a heartbeat in another mode, or disarmed, that the
GCS did not ask for means someone else has it: a safety pilot's mode switch or stick override
(PX4 COM_RC_OVERRIDE switches to Position), a kill switch, or the vehicle's own failsafe (an
external-vision loss that lands it). The runner then stops streaming to it and takes it out of
the formation; it never commands that vehicle again. A vehicle that switched to its land mode
on its own (a battery or vision failsafe) is ``landing`` rather than ``taken over``. A vehicle
the GCS itself lands or holds by mode is ``release``d first, so its own requests are never
mistaken for a takeover.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Takeover:
    """One vehicle leaving the GCS's control: when (clock s), into which mode, and why."""

    vehicle: str
    t: float
    mode: str
    reason: str
    landing: bool = False  # it switched to its land mode: it lands on its own

    def __str__(self) -> str:
        return f"{self.vehicle} at {self.t:.1f} s: {self.reason}"


class TakeoverWatch:
    """Per vehicle: engaged once seen armed in its external mode; a change then is reported once."""

    def __init__(self) -> None:
        self._engaged: set[str] = set()
        self.found: dict[str, Takeover] = {}

    def engaged(self, vehicle: str) -> bool:
        return vehicle in self._engaged

    def release(self, vehicle: str) -> None:
        """The GCS itself takes the vehicle out of its external mode (a landing, a hold)."""
        self._engaged.discard(vehicle)

    def update(
        self,
        t: float,
        vehicle: str,
        mode: str,
        external_mode: str,
        armed: bool,
        land_mode: str = "",
    ) -> Takeover | None:
        """The vehicle's latest heartbeat; a ``Takeover`` the first time it left our control."""
        if vehicle in self.found:
            return None
        if mode == external_mode and armed:
            self._engaged.add(vehicle)
            return None
        if vehicle not in self._engaged:
            return None  # not handed to us yet (taking off, switching)
        landing = armed and mode == land_mode
        if not armed:
            reason = "disarmed in flight (a kill switch, or the vehicle's own failsafe)"
        elif landing:
            reason = f"landing on its own ({mode}, not asked by the GCS: its own failsafe)"
        else:
            reason = (
                f"left {external_mode} for {mode}, not asked by the GCS (a safety pilot's switch "
                "or sticks, or the vehicle's own failsafe)"
            )
        found = Takeover(vehicle, t, mode, reason, landing)
        self.found[vehicle] = found
        self._engaged.discard(vehicle)
        return found
