"""One simulated autopilot: the layers of ``SimVehicle`` and the tick that runs them.

A ``SimVehicle`` is pure logic over a ``Body`` (its row of the fleet's physics arrays): feed it
decoded MAVLink messages with ``handle(msg, now)``, advance it with ``update(now)``, and collect
what it would send with ``take_outbox()``. No sockets here, so it is tested by feeding messages
directly. Which firmware it imitates is its ``Personality``.

Each concern is one layer, each in its own module, each built on the one below:

    sitl.vehicle_params     parameter table and the PARAM_* protocol
    sitl.vehicle_core       power-on state, frames, estimates, reported state, outbox
    sitl.vehicle_modes      modes and arming
    sitl.vehicle_guidance   setpoints, takeoff, landing, RTL, holding: the body's command
    sitl.vehicle_failsafes  the checks on an armed vehicle and their actions
    sitl.vehicle_wire       decoding what arrives, COMMAND_LONG/INT handlers and their ACKs
"""

from __future__ import annotations

import math

from sitl import telemetry
from sitl.vehicle_core import EventSink, Setpoint, SimVehicleState
from sitl.vehicle_wire import VehicleWire

__all__ = ["EventSink", "Setpoint", "SimVehicle", "SimVehicleState"]


class SimVehicle(VehicleWire):
    """A simulated PX4 or ArduPilot autopilot."""

    def update(self, now: float) -> None:
        """Run timers, failsafes and the flight controller; queue due telemetry."""
        dt = max(0.0, now - self._last_update)
        self._last_update = now
        if now < self.booting_until:
            self.body.command(False)
            return
        pd = self._pdict()
        drift = self.sim.noise.gps_drift_m_s
        if drift > 0 and self.gps and dt > 0:
            self.gps_bias = self.gps_bias + self.rng.normal(0.0, drift * math.sqrt(dt), 3)
        self.battery.drain(dt, self.armed and not self.landed())
        self._check_battery(now, pd)
        self._ask_timesync(now)
        if self.armed:
            self._check_rc(now, pd)
            self._check_setpoint_loss(now, pd)
            self._check_vision(now, pd)
            self._check_gcs(now, pd)
            self._check_fence(now, pd)
            self._check_landed(now, pd)
        self._control(now, pd)
        self._send_queued_params(dt)
        for msg_id in self.streams.due(now):
            self.send(telemetry.BUILDERS[msg_id](self))
