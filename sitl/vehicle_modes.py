"""Modes and arming: which mode the vehicle enters and when it refuses, pre-arm checks, arm/disarm.

What differs between firmwares (OFFBOARD needs a live stream, GUIDED forgets old targets, PX4
sets home on arming) is asked of the personality's capability properties.
"""

from __future__ import annotations

import math

from pymavlink import mavutil

from sitl.personality import Behaviour, Mode
from sitl.vehicle_core import VehicleCore

_M = mavutil.mavlink
_OFFBOARD_MIN_PERIOD = 0.5  # s: a 2 Hz setpoint stream


class VehicleModes(VehicleCore):
    """Mode changes and arming on top of the vehicle's state."""

    def set_mode(self, mode: Mode, now: float, reason: str = "") -> bool:
        """Enter ``mode`` if the firmware would; returns False when refused."""
        if mode.needs_position and not self.position_valid():
            self.event("mode_refused", f"{mode.name} refused: no position estimate", 4)
            return False
        if (
            mode.behaviour is Behaviour.EXTERNAL
            and self.personality.external_needs_stream
            and not self._offboard_stream_ok(now)
        ):
            self.event("mode_refused", "Switching to Offboard is currently not available", 4)
            return False
        self._enter(mode, now, reason)
        return True

    def _enter(self, mode: Mode, now: float, reason: str = "") -> None:
        changed = mode != self.mode
        self.mode = mode
        self.hold_point = self.body.pos
        self.takeoff_target = None
        self._setpoint_lost = False
        if mode.behaviour is Behaviour.RTL:
            self.rtl_phase = "climb"
        if mode.behaviour is Behaviour.TAKEOFF:
            # Switched to as a mode (SET_MODE, DO_SET_MODE) rather than by NAV_TAKEOFF, which
            # sets its own target next.
            self.takeoff_target = self._default_takeoff_target()
        if mode.behaviour is Behaviour.EXTERNAL and self.personality.external_entry_clears_setpoint:
            self.setpoint = None
        if changed:
            self.event("mode", f"mode {mode.name}" + (f" ({reason})" if reason else ""))

    def _default_takeoff_target(self) -> float:
        """Down coordinate of a takeoff nobody gave a height: PX4's MIS_TAKEOFF_ALT above home."""
        alt = self.personality.takeoff_altitude(math.nan, self.home_amsl(), self._pdict())
        home_down = float(self.home[2]) if self.home is not None else 0.0
        return home_down - alt if alt is not None else float(self.body.pos[2])

    def _offboard_stream_ok(self, now: float) -> bool:
        """PX4 enters OFFBOARD only while a setpoint stream of at least 2 Hz is present.

        Like PX4's offboard-available check this looks at the newest setpoint: it must be
        younger than one period of a 2 Hz stream (and than COM_OF_LOSS_T). A client that sets
        one setpoint and switches at once (MAVSDK) passes; a stale one does not.
        """
        last = self.last_setpoint_time
        if now - last > _OFFBOARD_MIN_PERIOD:
            return False
        return self.personality.setpoint_fresh(
            last - self.boot_time, now - self.boot_time, self._pdict()
        )

    def prearm_failure(self) -> str | None:
        """Why arming would be refused now, or None."""
        if self.booting:
            return "system booting"
        if self.mode.needs_position and not self.position_valid():
            return "no position estimate" + (" (external vision)" if self.sim.indoor else "")
        if not self.landed():
            return "vehicle not landed"
        pd = self._pdict()
        b = self.battery
        if b.failed or self.personality.battery_level(b.fraction, b.voltage, b.consumed_mah, pd):
            return "battery low"
        return None

    def arm(self, now: float, force: bool = False) -> bool:
        if self.armed:
            return True
        reason = None if force else self.prearm_failure()
        if reason is not None:
            self.event("arm_refused", f"Arming denied: {reason}", _M.MAV_SEVERITY_CRITICAL)
            return False
        self.armed = True
        self.armed_at = now
        self.flown = False
        self.landed_since = now
        self.hold_point = self.body.pos
        if self.personality.home_on_arm:
            self.home = self.body.pos
        self.event("armed", "Armed")
        return True

    def disarm(self, now: float, reason: str) -> None:
        if not self.armed:
            return
        self.armed = False
        self.takeoff_target = None
        self.event("disarmed", f"Disarmed ({reason})")
