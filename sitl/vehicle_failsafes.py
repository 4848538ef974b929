"""Failsafes: the checks each tick runs on an armed vehicle and the action each one takes.

Battery, the safety pilot's RC, the setpoint stream, external vision, the GCS data link, the
geofence and the landing detector's auto-disarm; ``failsafe`` carries out the action the
personality maps from that firmware's parameters.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink import mavutil

from sitl.personality import BatteryLevel, Behaviour, Failsafe
from sitl.vehicle_guidance import VehicleGuidance
from sitl.vehicle_params import ParamView

_M = mavutil.mavlink


class VehicleFailsafes(VehicleGuidance):
    """Failsafe checks and actions."""

    def failsafe(self, action: Failsafe, now: float, why: str) -> None:
        self._failsafe = why
        self.event("failsafe", f"Failsafe: {why}: {action.value}", _M.MAV_SEVERITY_CRITICAL)
        if action is Failsafe.NONE:
            return
        if action in (Failsafe.DISARM, Failsafe.TERMINATE):
            self.disarm(now, f"failsafe {action.value}")
            return
        if action is Failsafe.STOP:
            # Brake to a standstill and hold where the vehicle comes to rest.
            self.setpoint = None
            vel = self.body.vel
            a_max = float(self.sim.limits.max_accel_m_s2)
            self.hold_point = self.body.pos + vel * np.linalg.norm(vel) / (2.0 * a_max)
            return
        mode = self.personality.mode_for_failsafe(action)
        if mode is not None:
            if mode.needs_position and not self.position_valid():
                mode = self.personality.land_mode()
            self._enter(mode, now, why)

    _battery_level = BatteryLevel.NONE  # the worst level reached (each acts once)

    def battery_level(self, pd: ParamView) -> BatteryLevel:
        b = self.battery
        return self.personality.battery_level(b.fraction, b.voltage, b.consumed_mah, pd)

    def _check_battery(self, now: float, pd: ParamView) -> None:
        """Each level the firmware grades, once, as it grades it (PX4: low only warns)."""
        level = self.battery_level(pd)
        if level <= self._battery_level:
            return
        self._battery_level = level
        self.battery.low = True
        name = level.name.lower()
        action = self.personality.battery_action(level, pd)
        if action is Failsafe.RTL and self.mode.behaviour is Behaviour.LAND:
            action = Failsafe.NONE  # both firmwares rank Land above Return: it keeps landing
        if self.armed and action is not Failsafe.NONE:
            self.failsafe(action, now, f"battery {name}")
        else:
            self.event("battery", f"Battery {name}", _M.MAV_SEVERITY_WARNING)

    def _check_rc(self, now: float, pd: ParamView) -> None:
        """The safety pilot's actions (``sitl.rc``), as the firmware takes them."""
        if self.rc is None:
            return
        for action in self.rc.due(now):
            if action == "mode_switch":
                self.set_mode(self.personality.pilot_mode(), now, "RC mode switch")
            elif action == "sticks":
                if self.personality.stick_override(self.mode, pd):
                    self.set_mode(self.personality.pilot_mode(), now, "RC stick override")
            elif action == "kill":
                self.event("rc", "Kill switch engaged", _M.MAV_SEVERITY_CRITICAL)
                self.disarm(now, "kill switch")
            elif action == "loss":
                self.event("rc", "Manual control lost", _M.MAV_SEVERITY_WARNING)
        lost = self.rc.lost_since
        if lost is None or self._rc_loss_handled or not self.armed:
            return
        delay, act = self.personality.rc_loss(self.mode, pd)
        if act is Failsafe.NONE:
            return  # exempt in this mode (RC exception bits) or RC not used: nothing happens
        if now - lost >= delay:
            self._rc_loss_handled = True
            self.failsafe(act, now, "RC lost")

    def _check_setpoint_loss(self, now: float, pd: ParamView) -> None:
        if self.mode.behaviour is not Behaviour.EXTERNAL or self.setpoint is None:
            return
        if self._setpoint_lost:
            return
        if self.personality.setpoint_timeout_needs_motion and not self.setpoint.has_motion:
            return
        sent, now_s = self.setpoint.time - self.boot_time, now - self.boot_time
        if not self.personality.setpoint_fresh(sent, now_s, pd):
            self._setpoint_lost = True
            action = self.personality.setpoint_loss_action(pd)
            self.failsafe(action, now, "setpoint stream lost")

    def _check_vision(self, now: float, pd: ParamView) -> None:
        if not self.sim.indoor or self.position_valid() or self._ev_lost_reported:
            return
        if self.landed():
            return
        self._ev_lost_reported = True
        self.failsafe(self.personality.ev_loss_action(pd), now, "external vision lost")

    def _check_gcs(self, now: float, pd: ParamView) -> None:
        timeout, action = self.personality.gcs_loss(pd)
        if action is Failsafe.NONE or self._gcs_lost or not math.isfinite(self.gcs_heartbeat):
            return
        if now - self.gcs_heartbeat > timeout:
            self._gcs_lost = True
            self.failsafe(action, now, "data link lost")

    def _check_fence(self, now: float, pd: ParamView) -> None:
        max_hor, max_ver, action = self.personality.geofence(pd)
        if (max_hor <= 0 and max_ver <= 0) or self.home is None:
            return
        pos = self.body.pos
        dist = math.hypot(pos[0] - self.home[0], pos[1] - self.home[1])
        height = float(self.home[2] - pos[2])
        breach = (max_hor > 0 and dist > max_hor) or (max_ver > 0 and height > max_ver)
        if breach and not self._fence_breached:
            self._fence_breached = True
            self.failsafe(action, now, "geofence breached")
        elif not breach:
            self._fence_breached = False

    def _check_landed(self, now: float, pd: ParamView) -> None:
        behaviour = self.behaviour()
        if not self.landed() or behaviour is Behaviour.TAKEOFF:
            if not self.landed():
                self.flown = True
            self.landed_since = None
            return
        if self.landed_since is None:
            self.landed_since = now
            if self.flown:
                self.event("landed", "Landing detected")
        landing = behaviour is Behaviour.LAND or (
            behaviour is Behaviour.RTL and self.rtl_phase == "land"
        )
        if self.flown:
            delay = self.personality.disarm_after_land_s(pd, landing)
        else:
            delay = self.personality.disarm_if_idle_s(pd)
        if delay > 0 and now - self.landed_since >= delay:
            self.disarm(now, "auto disarm on land" if self.flown else "auto disarm: no takeoff")
            self._failsafe = None
