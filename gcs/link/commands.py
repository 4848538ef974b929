"""The one request primitive for MAVLink commands, and the requests built on it.

``send_command`` sends COMMAND_LONG (or COMMAND_INT), waits for the COMMAND_ACK with the same
command id from that vehicle, resends with ``confirmation`` incremented when an attempt times
out, keeps waiting while the vehicle answers MAV_RESULT_IN_PROGRESS, and raises
``CommandDenied`` (carrying the MAV_RESULT) or ``CommandTimeout``. One command id is in flight
per vehicle at a time, since a COMMAND_ACK names only the command, not the request.
The parameter protocol lives in ``gcs.link.params``.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from weakref import WeakKeyDictionary

from pymavlink import mavutil

from gcs.link.connection import Link
from gcs.link.errors import CommandDenied, CommandTimeout
from gcs.link.vehicle_state import VehicleState
from gcs.link.waiting import MessageWaiter

_mav = mavutil.mavlink

__all__ = ["CommandPolicy", "request_message", "send_command", "set_message_interval"]


@dataclass(frozen=True)
class CommandPolicy:
    """How hard ``send_command`` tries (times in clock seconds)."""

    timeout: float = 1.0
    """Per-attempt wait for a COMMAND_ACK."""
    attempts: int = 3
    """Total sends (the first plus retries)."""
    in_progress_timeout: float = 10.0
    """After MAV_RESULT_IN_PROGRESS: how long to wait for each further ACK."""

    def __post_init__(self) -> None:
        if self.attempts < 1:
            raise ValueError(f"attempts must be >= 1, got {self.attempts}")
        if not self.timeout > 0 or not self.in_progress_timeout > 0:
            raise ValueError("timeouts must be > 0")


DEFAULT_POLICY = CommandPolicy()

_locks: WeakKeyDictionary[VehicleState, dict[int, asyncio.Lock]] = WeakKeyDictionary()


def _lock_for(state: VehicleState, command: int) -> asyncio.Lock:
    per = _locks.setdefault(state, {})
    lock = per.get(command)
    if lock is None:
        lock = per[command] = asyncio.Lock()
    return lock


def _params7(params: Sequence[float]) -> list[float]:
    if len(params) > 7:
        raise ValueError(f"a command takes at most 7 parameters, got {len(params)}")
    return [float(p) for p in params] + [0.0] * (7 - len(params))


async def send_command(
    link: Link,
    state: VehicleState,
    command: int,
    params: Sequence[float] = (),
    *,
    policy: CommandPolicy = DEFAULT_POLICY,
    use_int: bool = False,
    frame: int = _mav.MAV_FRAME_GLOBAL,
) -> Any:
    """Send ``command`` to ``state``'s vehicle and return its accepting COMMAND_ACK.

    ``params`` are param1..param7 (missing ones 0). With ``use_int`` the command goes as
    COMMAND_INT (params 5 and 6 are then integers, e.g. degE7, in ``frame``); COMMAND_INT has no
    confirmation field, so retries are identical copies.
    """
    p = _params7(params)
    async with _lock_for(state, command):
        with MessageWaiter(
            link, state, "COMMAND_ACK", lambda m: m.command == command and _ack_for_us(link, m)
        ) as acks:
            for attempt in range(policy.attempts):
                link.send(_encode(link, state, command, p, attempt, use_int, frame), state)
                ack = await acks.wait(policy.timeout)
                while ack is not None and ack.result == _mav.MAV_RESULT_IN_PROGRESS:
                    ack = await acks.wait(policy.in_progress_timeout)
                    if ack is None:
                        # the vehicle went quiet mid-way: resending would restart the action
                        raise CommandTimeout(command, state.name, attempt + 1)
                if ack is None:
                    continue
                if ack.result != _mav.MAV_RESULT_ACCEPTED:
                    raise CommandDenied(ack.result, command, state.name)
                return ack
    raise CommandTimeout(command, state.name, policy.attempts)


def _ack_for_us(link: Link, ack: Any) -> bool:
    # target fields are a MAVLink 2 extension: zero means "not filled in", accept it
    ts = getattr(ack, "target_system", 0)
    tc = getattr(ack, "target_component", 0)
    return ts in (0, link.source_system) and tc in (0, link.source_component)


def _encode(
    link: Link,
    state: VehicleState,
    command: int,
    p: list[float],
    attempt: int,
    use_int: bool,
    frame: int,
) -> Any:
    if use_int:
        return link.mav.command_int_encode(
            state.sysid,
            state.compid,
            frame,
            command,
            0,
            0,
            p[0],
            p[1],
            p[2],
            p[3],
            int(p[4]),
            int(p[5]),
            p[6],
        )
    return link.mav.command_long_encode(state.sysid, state.compid, command, min(attempt, 255), *p)


async def set_message_interval(
    link: Link,
    state: VehicleState,
    msg_id: int,
    hz: float | None,
    *,
    policy: CommandPolicy = DEFAULT_POLICY,
) -> None:
    """Ask for ``msg_id`` at ``hz``; ``0`` stops it, ``None`` restores the autopilot default."""
    if hz is None:
        interval_us = 0.0
    elif hz == 0:
        interval_us = -1.0
    elif hz > 0 and math.isfinite(hz):
        interval_us = 1e6 / hz
    else:
        raise ValueError(f"vehicle {state.name!r}: message rate must be >= 0 Hz, got {hz}")
    await send_command(
        link, state, _mav.MAV_CMD_SET_MESSAGE_INTERVAL, (msg_id, interval_us), policy=policy
    )


async def request_message(
    link: Link,
    state: VehicleState,
    msg_id: int,
    params: Sequence[float] = (),
    *,
    policy: CommandPolicy = DEFAULT_POLICY,
) -> Any:
    """MAV_CMD_REQUEST_MESSAGE for ``msg_id``; returns the message once it arrives.

    Raises ``CommandTimeout`` if the ACK came but the message did not within the policy timeout.
    """
    entry = _mav.mavlink_map.get(msg_id)
    if entry is None:
        raise ValueError(f"vehicle {state.name!r}: unknown message id {msg_id}")
    msg_type = entry.msgname
    with MessageWaiter(link, state, msg_type) as waiter:
        await send_command(
            link, state, _mav.MAV_CMD_REQUEST_MESSAGE, (msg_id, *params), policy=policy
        )
        msg = await waiter.wait(policy.timeout * policy.attempts)
    if msg is None:
        raise CommandTimeout(_mav.MAV_CMD_REQUEST_MESSAGE, state.name, policy.attempts)
    return msg
