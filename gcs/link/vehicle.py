"""``Vehicle``: one named vehicle of the mission, its link, telemetry state and autopilot strategy.

The handle the mission runner works with: every procedure and request of the link layer as a
method, with the vehicle's name in every error.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gcs.link import commands, params
from gcs.link.autopilot import (
    STRATEGIES_BY_NAME,
    AutopilotStrategy,
    TakeoffReference,
    attach_strategy,
)
from gcs.link.commands import DEFAULT_POLICY, CommandPolicy
from gcs.link.connection import Link
from gcs.link.errors import VehicleNotFound, WrongAutopilot
from gcs.link.params import DEFAULT_PARAM_POLICY, ParamPolicy, Progress
from gcs.link.setpoints import send_velocity_setpoint
from gcs.link.vehicle_state import ParamValue, VehicleState
from gcs.link.waiting import wait_until


class Vehicle:
    """A vehicle named ``name`` with system id ``sysid``, reached through ``link``."""

    def __init__(self, name: str, link: Link, sysid: int, autopilot: str | None = None) -> None:
        if autopilot is not None and autopilot not in STRATEGIES_BY_NAME:
            known = ", ".join(sorted(STRATEGIES_BY_NAME))
            raise ValueError(f"vehicle {name!r}: unknown autopilot {autopilot!r} ({known})")
        self.name = name
        self.link = link
        self.sysid = sysid
        self.expected_autopilot = autopilot
        self.state: VehicleState = link.attach(sysid, name)

    def __repr__(self) -> str:
        return f"Vehicle({self.name!r}, sysid={self.sysid}, link={self.link.url!r})"

    # -- identity -------------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self.state.heartbeat is not None

    @property
    def strategy(self) -> AutopilotStrategy:
        """The strategy of the autopilot the heartbeat names, validated against the mission's.

        This is where the vehicle is validated: the strategy is attached to its state here
        (``attach_strategy``), and an autopilot we cannot fly is refused (``WrongAutopilot``).
        """
        s = self.state
        if s.heartbeat is None:
            raise VehicleNotFound(
                self.name, f"no heartbeat on {self.link.url} (sysid {self.sysid})"
            )
        found = attach_strategy(s)
        if not found.flyable:
            raise WrongAutopilot(
                self.name, self.expected_autopilot or "px4 or ardupilot", s.heartbeat.autopilot_name
            )
        if self.expected_autopilot is not None and found.name != self.expected_autopilot:
            raise WrongAutopilot(self.name, self.expected_autopilot, found.name)
        return found

    async def wait_heartbeat(self, timeout: float) -> None:
        """Wait for the autopilot's heartbeat; ``VehicleNotFound`` naming what was heard instead."""
        if await wait_until(self.link.clock, lambda: self.connected, timeout):
            _ = self.strategy  # raises WrongAutopilot early
            return
        heard = sorted(self.link.unknown_systems)
        extra = f"; heard system id(s) {heard} there instead" if heard else ""
        link = self.link
        if link.unsigned_rejected or link.bad_signatures:
            extra += (
                f"; dropped {link.unsigned_rejected} unsigned and {link.bad_signatures} badly "
                "signed packets there (does the vehicle hold the mission's key?)"
            )
        raise VehicleNotFound(
            self.name,
            f"no heartbeat from sysid {self.sysid} on {self.link.url} in {timeout:g} s{extra}",
        )

    async def wait_until(self, predicate: Callable[[VehicleState], bool], timeout: float) -> bool:
        """Whether ``predicate(state)`` became true within ``timeout`` clock seconds."""
        return await wait_until(self.link.clock, lambda: predicate(self.state), timeout)

    # -- sending --------------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        self.link.send(msg, self.state)

    def send_velocity(
        self,
        velocity_ned: Sequence[float] | np.ndarray,
        yaw_rate_rad_s: float | None = None,
        time_boot_ms: int = 0,
    ) -> None:
        """One velocity setpoint (m/s, local NED); stream it above the strategy's rate."""
        send_velocity_setpoint(self.link, self.state, velocity_ned, yaw_rate_rad_s, time_boot_ms)

    # -- requests -------------------------------------------------------------------------------
    async def command(
        self,
        command: int,
        params_: Sequence[float] = (),
        *,
        policy: CommandPolicy = DEFAULT_POLICY,
        use_int: bool = False,
    ) -> Any:
        return await commands.send_command(
            self.link, self.state, command, params_, policy=policy, use_int=use_int
        )

    async def set_message_interval(self, msg_id: int, hz: float | None) -> None:
        await commands.set_message_interval(self.link, self.state, msg_id, hz)

    async def request_message(self, msg_id: int, params_: Sequence[float] = ()) -> Any:
        return await commands.request_message(self.link, self.state, msg_id, params_)

    async def param_read(
        self, name: str, *, policy: ParamPolicy = DEFAULT_PARAM_POLICY
    ) -> ParamValue:
        return await params.param_read(self.link, self.state, name, policy=policy)

    async def param_set(
        self,
        name: str,
        value: float,
        *,
        param_type: int | None = None,
        allow_armed: bool = False,
        policy: ParamPolicy = DEFAULT_PARAM_POLICY,
    ) -> ParamValue:
        return await params.param_set(
            self.link,
            self.state,
            name,
            value,
            param_type=param_type,
            allow_armed=allow_armed,
            policy=policy,
        )

    async def param_list(
        self, *, progress: Progress | None = None, policy: ParamPolicy = DEFAULT_PARAM_POLICY
    ) -> dict[str, ParamValue]:
        return await params.param_list(self.link, self.state, progress=progress, policy=policy)

    # -- procedures (delegated to the autopilot strategy) ---------------------------------------
    async def set_mode(self, mode: str) -> None:
        await self.strategy.set_mode(self.link, self.state, mode)

    async def arm(self, force: bool = False) -> None:
        await self.strategy.arm(self.link, self.state, force)

    async def disarm(self, force: bool = False) -> None:
        await self.strategy.disarm(self.link, self.state, force)

    async def takeoff(self, altitude: float | None, reference: TakeoffReference = "home") -> None:
        """Climb to ``altitude`` m above home (or mean sea level, ``reference="amsl"``)."""
        await self.strategy.takeoff(self.link, self.state, altitude, reference)

    async def start_offboard(self) -> None:
        await self.strategy.start_offboard(self.link, self.state)

    async def land(self) -> None:
        await self.strategy.land(self.link, self.state)

    async def hold(self) -> None:
        await self.strategy.hold(self.link, self.state)

    async def return_to_launch(self) -> None:
        await self.strategy.return_to_launch(self.link, self.state)

    @property
    def setpoint_timeout(self) -> float:
        return self.strategy.setpoint_timeout
