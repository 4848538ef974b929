"""The embeddable simulator: N vehicles, their sockets, physics and world, in one thread.

    with Fleet(specs, world, clock=ScaledClock(10), sim=sim) as fleet:
        ...  # a GCS in this thread talks to the vehicles over 127.0.0.1
        fleet["alpha"].cut_link()
        fleet.true_poses()

With a ``ManualClock`` (or ``network=False``) nothing runs in the background: ``step(dt)``
advances the world in lock-step, ``deliver`` feeds decoded messages to a vehicle and
``take_sent`` returns what it sent, so vehicle logic is tested without sockets. The fleet of a
mission file is built on the GCS side (``gcs.mission.dry_run_fleet``): the simulator reads no
mission. The bytes between the sockets and the vehicles (parsing, routing, signing, link
faults, delays) are ``sitl.radio``'s.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl.bodies import Bodies
from sitl.config import SimSection
from sitl.faults import LinkFaults
from sitl.personality import Personality
from sitl.personality_ardupilot import ArduPilotPersonality
from sitl.personality_px4 import PX4Personality
from sitl.radio import Member, Radio
from sitl.spec import VehicleSpec
from sitl.transport import Endpoint, SimLink, endpoint_for
from sitl.vehicle import SimVehicle, SimVehicleState
from sitl.world import contacts
from spacetime.clock import Clock, ManualClock, ScaledClock
from spacetime.world import World

_M = mavutil.mavlink
_MAX_SUBSTEPS = 200
# Collision checks at 20 Hz of sim time: 5 cm of travel at 1 m/s between checks.
_CONTACT_PERIOD = 0.05 - 1e-9

PERSONALITIES: dict[str, type[Personality]] = {
    "px4": PX4Personality,
    "ardupilot": ArduPilotPersonality,
}


__all__ = ["PERSONALITIES", "Event", "Fleet", "VehicleHandle", "VehicleSpec"]


@dataclass(frozen=True)
class Event:
    """One entry of the simulator's own log."""

    time: float
    vehicle: str
    kind: str
    text: str
    severity: int


class Fleet:
    """Simulated vehicles reachable over loopback MAVLink, run in a background thread."""

    def __init__(
        self,
        specs: Sequence[VehicleSpec],
        world: World | None = None,
        clock: Clock | None = None,
        sim: SimSection | None = None,
        network: bool = True,
    ) -> None:
        if not specs:
            raise ValueError("a fleet needs at least one vehicle")
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f"vehicle names must be unique, got {names}")
        self.clock: Clock = clock if clock is not None else ScaledClock(1.0)
        self.sim = sim if sim is not None else SimSection()
        self.world = world
        self.network = network
        self._lock = threading.RLock()
        self._events: list[Event] = []
        self._rng = np.random.default_rng(self.sim.seed)
        starts = np.array([[s.start_ne[0], s.start_ne[1], 0.0] for s in specs], dtype=float)
        self.bodies = Bodies(
            starts,
            [s.sim.limits for s in specs],
            self.sim.wind_ned_m_s,
            self.sim.gust_std_m_s,
            [s.sim.noise.accel_std_m_s2 for s in specs],
            self._rng,
        )
        now = self.clock.now()
        self._t0 = now
        self._t_phys = now
        self._endpoints: dict[str, Endpoint] = {}
        self._members: dict[str, Member] = {}
        self._radio = Radio(self.clock.now, self._lock, self._record)
        self._contacts: set[tuple[int, str, str]] = set()
        self._last_contact_check = -1e9
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.ticks = 0
        try:
            for i, spec in enumerate(specs):
                self._add(i, spec, now)
        except BaseException:
            self._close_links()
            raise

    def _add(self, index: int, spec: VehicleSpec, now: float) -> None:
        if spec.autopilot not in PERSONALITIES:
            raise ValueError(
                f"vehicle {spec.name!r}: autopilot {spec.autopilot!r} is not simulated "
                f"(choose from {sorted(PERSONALITIES)})"
            )
        link: SimLink | None = None
        if self.network:
            try:
                ep = endpoint_for(spec.link, index, spec.sim.local_port)
            except ValueError as exc:
                raise ValueError(f"vehicle {spec.name!r}: {exc}") from None
            link = self._radio.links.get(spec.link)
            if link is None:
                # vehicles behind one port share its socket: the first one's firmware rules it
                rules = PERSONALITIES[spec.autopilot]
                policy = rules.udp_listen_peer if ep.kind == "udp_listen" else rules.udp_send_peer
                try:
                    link = SimLink(ep, policy)
                except OSError as exc:
                    raise ValueError(
                        f"vehicle {spec.name!r}: cannot open {ep.describe()} ({exc.strerror})"
                    ) from None
                self._radio.add_link(spec.link, link)
            self._endpoints[spec.name] = link.endpoint
        peers = self._radio.by_link.get(spec.link, {})
        if spec.sysid in peers:
            raise ValueError(
                f"vehicle {spec.name!r}: sysid {spec.sysid} already used on link {spec.link!r}"
            )
        vehicle = SimVehicle(
            spec.name,
            spec.sysid,
            PERSONALITIES[spec.autopilot](),
            self.bodies.body(index),
            spec.sim,
            self.sim.rates,
            self.sim.origin,
            now,
            np.random.default_rng([self.sim.seed, index]),
            self._record,
            self.sim.boot_s,
        )
        member = Member(vehicle, spec, link, np.random.default_rng([self.sim.seed, index, 1]))
        self._members[spec.name] = member
        self._radio.add_member(member)

    # ------------------------------------------------------------- public API
    def __getitem__(self, name: str) -> VehicleHandle:
        if name not in self._members:
            raise KeyError(f"no vehicle {name!r} (have {sorted(self._members)})")
        return VehicleHandle(self, name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._members)

    def __len__(self) -> int:
        return len(self._members)

    @property
    def names(self) -> list[str]:
        return list(self._members)

    def endpoint(self, name: str) -> Endpoint:
        return self._endpoints[name]

    def local_address(self, name: str) -> tuple[str, int]:
        link = self._members[name].link
        if link is None:
            raise ValueError("fleet has no network")
        return link.local_address

    @property
    def wire_counts(self) -> Counter[str]:
        """What came off the wire: reads, bad (CRC, length, prefix), not_ours (addressed to a
        system not on that link), routed (handed to one or more vehicles)."""
        return self._radio.wire_counts

    @property
    def events(self) -> list[Event]:
        with self._lock:
            return list(self._events)

    def true_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        """Every vehicle's true (position NED (3,), quaternion wxyz (4,), sim time)."""
        with self._lock:
            s = self.bodies.state
            _, _, quats = self.bodies.attitude()
            t = self._t_phys
            return {
                name: (s.pos[m.vehicle.body.index].copy(), quats[m.vehicle.body.index].copy(), t)
                for name, m in self._members.items()
            }

    def mocap_visible(self, name: str) -> bool:
        """False while the vehicle is in a motion-capture dropout."""
        with self._lock:
            return not self._members[name].vehicle.mocap_dropout

    def start(self) -> Fleet:
        if isinstance(self.clock, ManualClock):
            raise RuntimeError("a ManualClock fleet runs in lock-step: call step(dt)")
        if self._thread is not None:
            return self
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sitl-fleet", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self._close_links()

    def __enter__(self) -> Fleet:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def step(self, dt: float) -> None:
        """Lock-step: advance a ManualClock by ``dt`` and run one tick (plus pending input)."""
        if isinstance(self.clock, ManualClock):
            self.clock.advance(dt)
        with self._lock:
            if self.network:
                self._radio.poll(0.0)
            self._tick(self.clock.now())

    def deliver(self, name: str, msg: Message) -> None:
        """Hand a decoded message straight to a vehicle (no socket, no faults, no signing)."""
        with self._lock:
            self._members[name].vehicle.handle(msg, self.clock.now())
            self._radio.flush(self._members[name], self.clock.now())

    def receive_bytes(
        self, name: str, data: bytes, peer: tuple[str, int] = ("127.0.0.1", 0)
    ) -> None:
        """Feed raw bytes to the link of vehicle ``name`` as if ``peer`` had sent them.

        The same path as a datagram off the socket (parser per peer, routing by target system,
        signing, link faults), without the socket: for fuzzing the wire handling in-process.
        """
        with self._lock:
            spec = self._members[name].spec
            self._radio.ingest(spec.link, peer, data, self.clock.now())
            for m in self._members.values():
                self._radio.flush(m, self.clock.now())

    def take_sent(self, name: str) -> list[Message]:
        """Messages a vehicle sent since the last call (kept only when ``network=False``)."""
        with self._lock:
            m = self._members[name]
            out, m.sent = m.sent, []
            return out

    # ------------------------------------------------------------- internals
    def _record(self, vehicle: str, kind: str, text: str, severity: int) -> None:
        self._events.append(Event(self.clock.now(), vehicle, kind, text, severity))

    def _run(self) -> None:
        speed = self.clock.speed
        min_wait = 1.0 / self.sim.max_tick_hz
        phys_dt = 1.0 / self.sim.physics_hz
        while not self._stop.is_set():
            start = time.monotonic()
            now = self.clock.now()
            with self._lock:
                try:
                    self._tick(now)
                except Exception as exc:
                    # Keep simulating (a real autopilot does not stop for a GCS); say so.
                    self._t_phys = max(self._t_phys, now)
                    self._record("fleet", "error", f"tick: {exc!r}", _M.MAV_SEVERITY_ERROR)
                horizon = now + phys_dt
                for m in self._members.values():
                    horizon = min(horizon, m.vehicle.streams.next_time())
                horizon = min(horizon, self._radio.next_release())
            wait = (horizon - self.clock.now()) / speed
            elapsed = time.monotonic() - start
            wait = min(max(wait, min_wait - elapsed, 0.0), 0.05)
            self._radio.poll(wait)

    def _tick(self, now: float) -> None:
        """Bring the world up to ``now`` in physics steps; vehicles run at every step so
        that failsafe timers and telemetry keep their sim-time rates at any speed-up."""
        phys_dt = 1.0 / self.sim.physics_hz
        steps = 0
        while self._t_phys + phys_dt <= now and steps < _MAX_SUBSTEPS:
            self.bodies.step(phys_dt)
            self._t_phys += phys_dt
            steps += 1
            self._run_vehicles(self._t_phys)
        if steps == _MAX_SUBSTEPS:
            # Far behind (a stalled process): drop the backlog instead of spiralling.
            self._t_phys = now
        if steps == 0 or steps == _MAX_SUBSTEPS:
            self._run_vehicles(now)
        self.ticks += 1

    def _run_vehicles(self, t: float) -> None:
        self._radio.release_delayed(t)
        for m in self._members.values():
            self._scheduled_faults(m, t)
            try:
                m.vehicle.update(t)
            except Exception as exc:
                # One vehicle's fault must not freeze the others (the tick runs them all).
                if t - m.last_error_report >= 1.0:
                    m.last_error_report = t
                    self._record(m.spec.name, "error", f"update: {exc!r}", _M.MAV_SEVERITY_ERROR)
        if t - self._last_contact_check >= _CONTACT_PERIOD:
            self._last_contact_check = t
            self._check_contacts()
        for m in self._members.values():
            self._radio.flush(m, t)

    def _scheduled_faults(self, m: Member, now: float) -> None:
        f = m.spec.sim.faults
        t = now - self._t0
        v = m.vehicle
        if f.link_cut_at_s is not None and t >= f.link_cut_at_s and "cut" not in m.fired:
            m.fired.add("cut")
            m.faults.cut = True
            self._record(v.name, "fault", "link cut", _M.MAV_SEVERITY_WARNING)
        if f.battery_fail_at_s is not None and t >= f.battery_fail_at_s and "batt" not in m.fired:
            m.fired.add("batt")
            v.battery.fail()
            v.event("fault", "Battery failure", _M.MAV_SEVERITY_CRITICAL)
        if f.reboot_at_s is not None and t >= f.reboot_at_s and "reboot" not in m.fired:
            m.fired.add("reboot")
            v.reboot(now)
        if f.gps_fix_at_s is not None and t >= f.gps_fix_at_s and "fix" not in m.fired:
            m.fired.add("fix")
            v.gps_fix(now)
        if f.origin_reset_at_s is not None and t >= f.origin_reset_at_s and "origin" not in m.fired:
            m.fired.add("origin")
            v.set_origin(*v.to_geodetic(v.body.pos), now)
        d = f.mocap_dropout
        if d is not None:
            inside = d.at_s <= t < d.at_s + d.duration_s
            if inside != v.mocap_dropout:
                v.mocap_dropout = inside
                self._record(
                    v.name, "fault", "mocap dropout" if inside else "mocap back", 4 if inside else 6
                )

    def _check_contacts(self) -> None:
        s = self.bodies.state
        found = contacts(s.pos, self.bodies.impact, self.world, self.bodies.radius)
        self.bodies.impact[:] = 0.0
        keys = {c.key for c in found}
        by_index = {m.vehicle.body.index: m for m in self._members.values()}
        for c in found:
            if c.key in self._contacts:
                continue
            m = by_index[c.index]
            detail = c.detail
            if c.kind == "vehicle":
                other = by_index[int(detail.split()[-1])]
                detail = f"vehicle {other.spec.name}"
            m.vehicle.event("collision", f"Collision: {detail}", _M.MAV_SEVERITY_CRITICAL)
        self._contacts = keys

    def move_port(self, name: str, port: int = 0) -> tuple[str, int]:
        """Move ``name``'s UDP socket (and every vehicle behind it) to another local port, as a
        vehicle whose address changes; its partner stays. Returns the new local address."""
        with self._lock:
            addr = self._radio.rebind(self._members[name], port)
            self._record(name, "fault", f"link moved to {addr[0]}:{addr[1]}", 4)
            return addr

    def _close_links(self) -> None:
        self._radio.close()


class VehicleHandle:
    """Run-time access to one simulated vehicle: state, parameters, fault injection."""

    def __init__(self, fleet: Fleet, name: str) -> None:
        self._fleet = fleet
        self.name = name
        self._m = fleet._members[name]

    def state(self) -> SimVehicleState:
        with self._fleet._lock:
            return self._m.vehicle.state()

    @property
    def vehicle(self) -> SimVehicle:
        """The logic object itself (hold ``fleet.lock`` when the fleet thread runs)."""
        return self._m.vehicle

    def param(self, name: str) -> float:
        with self._fleet._lock:
            return self._m.vehicle.params.get(name)

    def set_param(self, name: str, value: float) -> None:
        with self._fleet._lock:
            self._m.vehicle.params.set(name, value)

    @property
    def link_stats(self) -> LinkFaults:
        return self._m.faults

    @property
    def signing_rejected(self) -> int:
        with self._fleet._lock:
            return self._m.vehicle.signing_rejected

    def set_loss(self, pct: float) -> None:
        with self._m.faults.lock:
            self._m.faults.loss_pct = float(pct)

    def set_latency(self, ms: float) -> None:
        with self._m.faults.lock:
            self._m.faults.latency_s = float(ms) / 1000.0

    def set_duplicates(self, pct: float) -> None:
        with self._m.faults.lock:
            self._m.faults.duplicate_pct = float(pct)

    def cut_link(self) -> None:
        with self._m.faults.lock:
            self._m.faults.cut = True
        with self._fleet._lock:
            self._fleet._record(self.name, "fault", "link cut", _M.MAV_SEVERITY_WARNING)

    def move_port(self, port: int = 0) -> tuple[str, int]:
        """Send from another local port from now on (see ``Fleet.move_port``)."""
        return self._fleet.move_port(self.name, port)

    def restore_link(self) -> None:
        with self._m.faults.lock:
            self._m.faults.cut = False
        with self._fleet._lock:
            self._fleet._record(self.name, "fault", "link restored", _M.MAV_SEVERITY_INFO)

    def fail_battery(self) -> None:
        with self._fleet._lock:
            self._m.vehicle.battery.fail()
            self._m.vehicle.event("fault", "Battery failure", _M.MAV_SEVERITY_CRITICAL)

    def reboot(self) -> None:
        with self._fleet._lock:
            self._m.vehicle.reboot(self._fleet.clock.now())

    @property
    def mocap_dropout(self) -> bool:
        with self._fleet._lock:
            return self._m.vehicle.mocap_dropout

    @mocap_dropout.setter
    def mocap_dropout(self, value: bool) -> None:
        with self._fleet._lock:
            self._m.vehicle.mocap_dropout = bool(value)
            self._fleet._record(
                self.name, "fault", "mocap dropout" if value else "mocap back", 4 if value else 6
            )
