"""MAVLink 2 link layer: connections, per-vehicle telemetry, commands, parameters, autopilots.

Entry points: ``LinkManager`` (one ``Link`` per distinct URL, ``Vehicle`` handles by name),
``Link`` (one socket or serial port), ``VehicleState`` (telemetry), ``send_command`` (the request
primitive), ``Px4Strategy`` / ``ArduPilotStrategy`` (everything autopilot-specific;
``UnknownStrategy`` for an autopilot we cannot fly), ``velocity_setpoint`` (the setpoint stream).
"""

from gcs.link.autopilot import (
    STRATEGIES,
    ArduPilotStrategy,
    AutopilotStrategy,
    Px4Strategy,
    UnknownStrategy,
    attach_strategy,
    strategy_for,
)
from gcs.link.commands import CommandPolicy, request_message, send_command, set_message_interval
from gcs.link.connection import GCS_COMPID, GCS_SYSID, Link
from gcs.link.errors import (
    CommandDenied,
    CommandTimeout,
    LinkError,
    LinkOpenError,
    ModeChangeFailed,
    ParamError,
    PreconditionFailed,
    SigningFailed,
    VehicleNotFound,
    WrongAutopilot,
)
from gcs.link.manager import LinkManager
from gcs.link.params import ParamPolicy, param_list, param_read, param_set
from gcs.link.setpoints import VelocitySetpoint, velocity_setpoint
from gcs.link.vehicle import Vehicle
from gcs.link.vehicle_state import VehicleState

__all__ = [
    "GCS_COMPID",
    "GCS_SYSID",
    "STRATEGIES",
    "ArduPilotStrategy",
    "AutopilotStrategy",
    "CommandDenied",
    "CommandPolicy",
    "CommandTimeout",
    "Link",
    "LinkError",
    "LinkManager",
    "LinkOpenError",
    "ModeChangeFailed",
    "ParamError",
    "ParamPolicy",
    "PreconditionFailed",
    "Px4Strategy",
    "SigningFailed",
    "UnknownStrategy",
    "Vehicle",
    "VehicleNotFound",
    "VehicleState",
    "VelocitySetpoint",
    "WrongAutopilot",
    "attach_strategy",
    "param_list",
    "param_read",
    "param_set",
    "request_message",
    "send_command",
    "set_message_interval",
    "strategy_for",
    "velocity_setpoint",
]
