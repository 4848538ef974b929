"""``LinkManager``: opens each distinct link URL of a mission once and hands out ``Vehicle``s.

Vehicles sharing a URL share one ``Link`` (routed by system id); vehicles on their own URL get
their own. Taps and signing added here apply to every link, present and future.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from gcs.config.link_guard import LinkGuardConfig
from gcs.config.signing import SigningKeyError
from gcs.link.connection import HEARTBEAT_HZ, EventListener, Link, Tap, normalize_url
from gcs.link.errors import SigningFailed, VehicleNotFound, VehiclesNotFound
from gcs.link.peers import DEFAULT_GUARD
from gcs.link.timesync import TimesyncResult, answer_requests
from gcs.link.vehicle import Vehicle
from gcs.link.vehicle_clock import VehicleClock, VehicleClocks
from spacetime.clock import Clock

if TYPE_CHECKING:
    from pathlib import Path

    from gcs.config.mission import MissionConfig
    from gcs.config.signing import SigningConfig, SigningKey


class LinkManager:
    """The mission's links and vehicles."""

    def __init__(
        self,
        clock: Clock,
        *,
        heartbeat_hz: float = HEARTBEAT_HZ,
        guard: LinkGuardConfig = DEFAULT_GUARD,
    ) -> None:
        self.clock = clock
        self.heartbeat_hz = heartbeat_hz
        self.guard = guard
        self.links: dict[str, Link] = {}
        self.vehicles: dict[str, Vehicle] = {}
        self._taps: list[Tap] = []
        self._listeners: list[EventListener] = []
        self._signing: tuple[SigningKey, int, bool | list[str]] | None = None
        self.vehicle_clocks = VehicleClocks()

    @classmethod
    def from_mission(
        cls, mission: MissionConfig, clock: Clock, *, heartbeat_hz: float = HEARTBEAT_HZ
    ) -> LinkManager:
        mgr = cls(clock, heartbeat_hz=heartbeat_hz, guard=mission.link_guard)
        for name, v in mission.vehicles.items():
            mgr.add_vehicle(name, v.link, v.sysid, v.autopilot)
        return mgr

    def add_vehicle(self, name: str, url: str, sysid: int, autopilot: str | None = None) -> Vehicle:
        if name in self.vehicles:
            raise ValueError(f"vehicle {name!r} is already added")
        key = normalize_url(url)
        link = self.links.get(key)
        if link is None:
            link = Link(key, clock=self.clock, heartbeat_hz=self.heartbeat_hz, guard=self.guard)
            for tap in self._taps:
                link.add_tap(tap)
            for listener in self._listeners:
                link.add_event_listener(listener)
            self.links[key] = link
        veh = Vehicle(name, link, sysid, autopilot)
        self.vehicles[name] = veh
        return veh

    def clock_of(self, name: str) -> VehicleClock:
        """``name``'s clock as TIMESYNC showed it (unknown until ``clock_measured``)."""
        v = self.vehicle(name)
        return self.vehicle_clocks.get(v.link.url, v.state.sysid)

    def clock_measured(self, name: str, result: TimesyncResult | None) -> None:
        """From now on stamp ``name``'s poses, and answer its TIMESYNC, on its own clock."""
        v = self.vehicle(name)
        offset = None if result is None else result.offset_ns
        self.vehicle_clocks.measured(v.link.url, v.state.sysid, offset)

    def vehicle(self, name: str) -> Vehicle:
        try:
            return self.vehicles[name]
        except KeyError:
            known = ", ".join(self.vehicles) or "none"
            raise VehicleNotFound(name, f"not in this mission (vehicles: {known})") from None

    def add_tap(self, tap: Tap) -> Callable[[], None]:
        """``tap(direction, raw, t_wall)`` on every link (see ``Link.add_tap``)."""
        self._taps.append(tap)
        removers = [link.add_tap(tap) for link in self.links.values()]

        def remove() -> None:
            if tap in self._taps:
                self._taps.remove(tap)
            for r in removers:
                r()

        return remove

    def add_event_listener(self, listener: EventListener) -> None:
        """``listener(text)`` for every event of every link (see ``Link.add_event_listener``)."""
        self._listeners.append(listener)
        for link in self.links.values():
            link.add_event_listener(listener)

    def drop_report(self) -> list[dict[str, object]]:
        """Every link's dropped sources (``Link.drop_report``), busiest first per link."""
        return [row for link in self.links.values() for row in link.drop_report()]

    def enable_signing(
        self,
        key: SigningKey,
        first_link_id: int = 0,
        accept_unsigned: bool | list[str] = False,
    ) -> None:
        """Sign on every link; link ids ``first_link_id``, +1 per link in URL order."""
        self._signing = (key, first_link_id, accept_unsigned)
        self._apply_signing()

    def start_signing(self, cfg: SigningConfig, base_dir: str | Path | None = None) -> SigningKey:
        """Apply a mission's ``signing:`` section once the vehicles are connected.

        With ``setup_vehicles`` each vehicle first gets the key (SETUP_SIGNING, unsigned, as a
        vehicle without a key expects); then every link signs. Returns the key (masked repr).
        ``SigningFailed`` (a link error, as every failure to fly) if the key cannot be read.
        """
        try:
            key = cfg.load_key(base_dir)
        except SigningKeyError as e:
            raise SigningFailed(str(e)) from None
        if cfg.setup_vehicles:
            for veh in self.vehicles.values():
                veh.link.send_setup_signing(veh.state, key)
        self.enable_signing(key, cfg.link_id, cfg.accept_unsigned)
        return key

    def _apply_signing(self) -> None:
        if self._signing is None:
            return
        key, first, accept = self._signing
        for i, link in enumerate(self.links.values()):
            if link.is_open:
                link.enable_signing(key, (first + i) % 256, accept)

    async def open(self) -> None:
        """Open every link (all of them or none: a failure closes those already open)."""
        try:
            for link in self.links.values():
                await link.open()
        except BaseException:
            await self.close()
            raise
        self._apply_signing()
        # PX4 fuses forwarded vision at its capture time only once its TIMESYNC with us works
        for link in self.links.values():
            answer_requests(link, self.clock, self.vehicle_clocks)

    async def close(self) -> None:
        await asyncio.gather(*(link.close() for link in self.links.values()))

    async def __aenter__(self) -> LinkManager:
        await self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def wait_connected(
        self,
        timeout: float,
        names: Iterable[str] | None = None,
        on_heard: Callable[[Vehicle], None] | None = None,
    ) -> None:
        """Wait for a heartbeat from every vehicle (or ``names``); one error naming all missing.

        ``on_heard(vehicle)`` is called as each one is heard, so an operator sees progress.
        """
        vehicles = (
            [self.vehicle(n) for n in names] if names is not None else list(self.vehicles.values())
        )

        async def one(v: Vehicle) -> None:
            await v.wait_heartbeat(timeout)
            if on_heard is not None:
                on_heard(v)

        results = await asyncio.gather(*(one(v) for v in vehicles), return_exceptions=True)
        errors = [r for r in results if isinstance(r, BaseException)]
        if len(errors) == 1:
            raise errors[0]
        if errors:
            raise VehiclesNotFound(errors)
