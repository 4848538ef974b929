"""Typed errors of the MAVLink link layer; every message names the vehicle it concerns."""

from __future__ import annotations

from pymavlink import mavutil

_mav = mavutil.mavlink


def command_name(command: int) -> str:
    """``MAV_CMD_COMPONENT_ARM_DISARM`` for 400; the number when the dialect does not know it."""
    entry = _mav.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def result_name(result: int) -> str:
    """``MAV_RESULT_DENIED`` for 2; the number when unknown."""
    entry = _mav.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_RESULT {result}"


class LinkError(Exception):
    """Base of every link-layer failure."""


class LinkOpenError(LinkError):
    """A link URL could not be opened (bad URL, port in use, device missing)."""

    def __init__(self, url: str, reason: str) -> None:
        super().__init__(f"link {url!r}: cannot open: {reason}")
        self.url = url
        self.reason = reason


class VehicleNotFound(LinkError):
    """A vehicle the mission names was never heard (or is not attached to any link)."""

    def __init__(self, vehicle: str, detail: str) -> None:
        super().__init__(f"vehicle {vehicle!r}: {detail}")
        self.vehicle = vehicle


class VehiclesNotFound(VehicleNotFound):
    """Several vehicles were never heard: one message listing each one's own reason."""

    def __init__(self, errors: list[BaseException]) -> None:
        LinkError.__init__(self, "; ".join(str(e) for e in errors))
        self.vehicle = ", ".join(getattr(e, "vehicle", "?") for e in errors)
        self.errors = errors


class WrongAutopilot(LinkError):
    """The HEARTBEAT names another autopilot than the mission expects, or one we cannot fly."""

    def __init__(self, vehicle: str, expected: str, found: str) -> None:
        super().__init__(
            f"vehicle {vehicle!r}: expected autopilot {expected}, heartbeat says {found}"
        )
        self.vehicle = vehicle
        self.expected = expected
        self.found = found


class CommandDenied(LinkError):
    """The vehicle answered a command with a final MAV_RESULT other than ACCEPTED."""

    def __init__(self, result: int, command: int, vehicle: str) -> None:
        self.result = result
        self.result_name = result_name(result)
        self.command = command
        self.command_name = command_name(command)
        self.vehicle = vehicle
        super().__init__(
            f"vehicle {vehicle!r}: {self.command_name} refused with {self.result_name}"
        )


class CommandTimeout(LinkError):
    """No final COMMAND_ACK arrived after every attempt."""

    def __init__(self, command: int, vehicle: str, attempts: int) -> None:
        self.command = command
        self.command_name = command_name(command)
        self.vehicle = vehicle
        self.attempts = attempts
        super().__init__(
            f"vehicle {vehicle!r}: no COMMAND_ACK for {self.command_name} after {attempts} attempt(s)"
        )


class ParamError(LinkError):
    """A parameter transaction failed (not answered, unknown name, value not taken)."""

    def __init__(self, vehicle: str, name: str, detail: str) -> None:
        super().__init__(f"vehicle {vehicle!r}: parameter {name}: {detail}")
        self.vehicle = vehicle
        self.name = name
        self.detail = detail


class ModeChangeFailed(LinkError):
    """The mode was accepted or requested but the heartbeat never showed it."""

    def __init__(self, vehicle: str, mode: str, detail: str) -> None:
        super().__init__(f"vehicle {vehicle!r}: mode {mode}: {detail}")
        self.vehicle = vehicle
        self.mode = mode


class PreconditionFailed(LinkError):
    """A procedure's precondition is not met (no setpoint stream, unknown home, not armed...)."""

    def __init__(self, vehicle: str, detail: str) -> None:
        super().__init__(f"vehicle {vehicle!r}: {detail}")
        self.vehicle = vehicle
        self.detail = detail


class SigningFailed(LinkError):
    """Signing could not start: the mission's key could not be read (the message never holds
    the key itself). A ``SigningKeyError`` (``gcs.config.signing``) raised at flight time."""
