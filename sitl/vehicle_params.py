"""The vehicle's parameters: its firmware's table with this vehicle's overrides, and the
PARAM_* protocol (PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET answered by PARAM_VALUE;
the list at the pace the firmware was recorded sending it).

``VehicleParams`` is the root of the simulated vehicle's layers (``sitl.vehicle``): it owns the
``ParamStore`` and the read-only ``ParamView`` a personality reads its rules from.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl.config import VehicleSim
from sitl.params import ParamStore
from sitl.personality import Personality

_M = mavutil.mavlink


class ParamView(dict[str, float]):
    """Read-only mapping view of a ParamStore (what personalities read)."""

    def __init__(self, store: ParamStore) -> None:
        super().__init__()
        self._store = store

    def __getitem__(self, key: str) -> float:
        return self._store.get(key)


class VehicleParams(ABC):
    """A vehicle's parameter table and the parameter protocol on the wire."""

    def __init__(self, name: str, sysid: int, personality: Personality, sim: VehicleSim) -> None:
        self.params = ParamStore(
            personality.params, personality.params_bytewise, personality.params_store_nonfinite
        )
        self.params.set(personality.sysid_param, sysid)
        for pname, value in sim.params.items():
            if pname not in self.params:
                raise ValueError(
                    f"vehicle {name!r}: sim.params.{pname}: {personality.name} has no such "
                    "parameter in the simulator's table"
                )
            self.params.set(pname, value)
        self._param_queue: deque[str] = deque()
        self._param_budget = 0.0
        self._param_rate = personality.param_list_rate_per_s

    @abstractmethod
    def send(self, msg: Message | None) -> None:
        """Queue a message for the link (``sitl.vehicle_core``)."""

    def p(self, name: str) -> float:
        return self.params.get(name)

    def _pdict(self) -> ParamView:
        return ParamView(self.params)

    def _param_value(self, name: str) -> Message:
        spec = self.params.spec(name)
        return _M.MAVLink_param_value_message(
            name.encode("ascii"),
            self.params.wire_value(name),
            spec.type,
            len(self.params),
            self.params.index(name),
        )

    def _on_param_request_list(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1):
            return
        # a new request starts the list again (both firmwares); sent at the recorded pace
        self._param_queue = deque(self.params.names())

    def _send_queued_params(self, dt: float) -> None:
        """Send this tick's share of a requested parameter list."""
        if not self._param_queue:
            self._param_budget = 0.0
            return
        self._param_budget += self._param_rate * dt
        while self._param_queue and self._param_budget >= 1.0:
            self._param_budget -= 1.0
            self.send(self._param_value(self._param_queue.popleft()))

    def _on_param_request_read(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1):
            return
        pid = msg.param_id
        name = pid if msg.param_index < 0 else self.params.name_at(msg.param_index)
        if name is not None and name in self.params:
            self.send(self._param_value(name))

    def _on_param_set(self, msg: Any, now: float) -> None:
        if msg.target_component not in (0, 1) or msg.param_id not in self.params:
            return
        name = msg.param_id
        try:
            value = self.params.from_wire(name, msg.param_value, msg.param_type)
            self.params.set(name, value)
        except ValueError:
            # refused (ArduPilot: NaN or inf): dropped without an answer, as the firmware does
            return
        self.send(self._param_value(name))
