"""Guidance: what the flight controller is told to do each tick in the current mode.

Setpoints from the link (accepted or dropped here, decoded in ``sitl.vehicle_wire``), takeoff
to its target height, landing, the RTL climb/return/land phases, and holding position.
"""

from __future__ import annotations

import numpy as np
from pymavlink import mavutil

from sitl.personality import Behaviour
from sitl.vehicle_core import Setpoint
from sitl.vehicle_modes import VehicleModes
from sitl.vehicle_params import ParamView

_M = mavutil.mavlink
_TAKEOFF_TOLERANCE = 0.1


def infinite(*arrays: np.ndarray) -> bool:
    """Whether any element is an infinity (NaN is "not commanded", an infinity malformed)."""
    return any(bool(np.any(np.isinf(a))) for a in arrays)


class VehicleGuidance(VehicleModes):
    """Setpoint acceptance and the per-tick motion command to the body."""

    def _accept_setpoint(
        self,
        pos: np.ndarray,
        vel: np.ndarray,
        acc: np.ndarray,
        mask: int,
        yaw: float,
        yaw_rate: float,
        now: float,
    ) -> None:
        if np.all(np.isnan(pos)) and np.all(np.isnan(vel)) and np.all(np.isnan(acc)):
            return
        yaw_v = np.nan if mask & _M.POSITION_TARGET_TYPEMASK_YAW_IGNORE else float(yaw)
        rate_v = np.nan if mask & _M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE else float(yaw_rate)
        if infinite(pos, vel, acc, np.array([yaw_v, rate_v])):
            # NaN means "not commanded"; an infinity is a malformed target, and followed it
            # would turn the vehicle's state into NaN. The whole setpoint is dropped (and
            # does not count as a live stream).
            return
        if (
            not self.personality.setpoints_in_any_mode
            and self.mode.behaviour is not Behaviour.EXTERNAL
        ):
            return
        self.setpoint = Setpoint(pos, vel, acc, yaw_v, rate_v, now)
        self._setpoint_times.append(now)
        self._setpoint_lost = False
        self.setpoints_received += 1

    def _control(self, now: float, pd: ParamView) -> None:
        body = self.body
        if not self.armed:
            body.command(False)
            return
        behaviour = self.behaviour()
        hp = self.hold_point
        if behaviour is Behaviour.TAKEOFF:
            if self.takeoff_target is None:
                # armed again while still in the takeoff mode (a disarm clears the target)
                self.takeoff_target = self._default_takeoff_target()
            target = np.array([hp[0], hp[1], self.takeoff_target])
            body.command(True, pos=target)
            if abs(body.pos[2] - self.takeoff_target) < _TAKEOFF_TOLERANCE:
                self.takeoff_target = None
                self.flown = True
                if self.personality.takeoff_ends_in_hold:
                    self._enter(self.personality.hold_mode(), now, "takeoff complete")
                else:
                    self.setpoint = None
                    self.event("takeoff", "Takeoff complete")
                self.hold_point = target
            return
        if behaviour is Behaviour.LAND:
            body.command(
                True, pos=(hp[0], hp[1], np.nan), vel=(np.nan, np.nan, self._land_speed(pd))
            )
            return
        if behaviour is Behaviour.RTL:
            self._control_rtl(pd)
            return
        if behaviour is Behaviour.EXTERNAL and self.setpoint is not None:
            sp = self.setpoint
            if self.landed() and not self.flown and not self.personality.external_can_takeoff:
                body.command(True, pos=hp)
                return
            body.command(True, pos=sp.pos, vel=sp.vel, acc=sp.acc, yaw=sp.yaw, yaw_rate=sp.yaw_rate)
            return
        body.command(True, pos=hp)

    def _land_speed(self, pd: ParamView) -> float:
        return self.personality.land_speed(pd)

    def _control_rtl(self, pd: ParamView) -> None:
        body = self.body
        home = self.home if self.home is not None else self.hold_point
        rtl_down = float(home[2]) - self.personality.rtl_altitude(pd)
        pos = body.pos
        if self.rtl_phase == "climb":
            cruise = min(rtl_down, float(self.hold_point[2]))
            body.command(True, pos=(self.hold_point[0], self.hold_point[1], cruise))
            if pos[2] <= cruise + _TAKEOFF_TOLERANCE:
                self.rtl_phase = "return"
                self.hold_point = np.array([self.hold_point[0], self.hold_point[1], cruise])
        elif self.rtl_phase == "return":
            target = np.array([home[0], home[1], self.hold_point[2]])
            body.command(True, pos=target)
            if float(np.linalg.norm(pos[:2] - target[:2])) < 0.3:
                self.rtl_phase = "land"
        else:
            vz = self._land_speed(pd)
            body.command(True, pos=(home[0], home[1], np.nan), vel=(np.nan, np.nan, vz))
