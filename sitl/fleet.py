"""The embeddable simulator: N vehicles, their sockets, physics and world, in one thread.

    with Fleet(specs, world, clock=ScaledClock(10), sim=sim) as fleet:
        ...  # a GCS in this thread talks to the vehicles over 127.0.0.1
        fleet["alpha"].cut_link()
        fleet.true_poses()

With a ``ManualClock`` (or ``network=False``) nothing runs in the background: ``step(dt)``
advances the world in lock-step, ``deliver`` feeds decoded messages to a vehicle and
``take_sent`` returns what it sent, so vehicle logic is tested without sockets. The fleet of a
mission file is built on the GCS side (``gcs.mission.dry_run_fleet``): the simulator reads no
mission.
"""

from __future__ import annotations

import heapq
import itertools
import select
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl.bodies import Bodies
from sitl.config import SimSection, VehicleSim, resolve_signing_key
from sitl.faults import LinkFaults
from sitl.personality import Personality
from sitl.personality_ardupilot import ArduPilotPersonality
from sitl.personality_px4 import PX4Personality
from sitl.signing import SignatureChecker, SignatureVerdict
from sitl.transport import Endpoint, SimLink, endpoint_for
from sitl.vehicle import SimVehicle, SimVehicleState
from sitl.world import contacts
from spacetime.clock import Clock, ManualClock, ScaledClock
from spacetime.world import World

_M = mavutil.mavlink
_UNSIGNED_OK = frozenset({"HEARTBEAT", "RADIO_STATUS"})
_MAX_SUBSTEPS = 200
_SIGNING_EPOCH = 1_420_070_400
# Collision checks at 20 Hz of sim time: 5 cm of travel at 1 m/s between checks.
_CONTACT_PERIOD = 0.05 - 1e-9
_DATAGRAM_MAX = 1200

PERSONALITIES: dict[str, type[Personality]] = {
    "px4": PX4Personality,
    "ardupilot": ArduPilotPersonality,
}


@dataclass(frozen=True)
class VehicleSpec:
    """What the fleet needs to build one vehicle."""

    name: str
    autopilot: str
    sysid: int
    link: str
    start_ne: tuple[float, float] = (0.0, 0.0)
    sim: VehicleSim = field(default_factory=VehicleSim)


@dataclass(frozen=True)
class Event:
    """One entry of the simulator's own log."""

    time: float
    vehicle: str
    kind: str
    text: str
    severity: int


class _Member:
    """A vehicle with its wire-side state: link, encoder, faults, signing, schedule."""

    def __init__(
        self, vehicle: SimVehicle, spec: VehicleSpec, link: SimLink | None, rng: Any
    ) -> None:
        self.vehicle = vehicle
        self.spec = spec
        self.link = link
        self.faults = LinkFaults.from_config(spec.sim.faults, rng)
        self.encoder = _M.MAVLink(None, srcSystem=spec.sysid, srcComponent=1)
        self.checker: SignatureChecker | None = None
        if spec.sim.signing_key is not None:
            try:
                key = resolve_signing_key(spec.sim.signing_key)
            except ValueError as exc:
                raise ValueError(f"vehicle {spec.name!r}: {exc}") from None
            self.checker = SignatureChecker(key)
            signing = self.encoder.signing
            signing.secret_key = key
            signing.sign_outgoing = True
            signing.link_id = 0
            # MAVLink signing timestamps count 10 us units since 2015-01-01.
            signing.timestamp = int((time.time() - _SIGNING_EPOCH) * 100_000)
        self.sent: list[Message] = []
        self.fired: set[str] = set()
        self.last_reject_report = -1e9
        self.last_error_report = -1e9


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
        self._links: dict[str, SimLink] = {}
        self._endpoints: dict[str, Endpoint] = {}
        self._members: dict[str, _Member] = {}
        self._by_link: dict[str, dict[int, _Member]] = {}
        self._parsers: dict[tuple[str, tuple[str, int]], Any] = {}
        self._sock_link: dict[Any, tuple[str, SimLink]] = {}
        self._delayed: list[tuple[float, int, str, str, Any]] = []
        self._seq = itertools.count()
        self._contacts: set[tuple[int, str, str]] = set()
        self._last_contact_check = -1e9
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.ticks = 0
        self.wire_counts: Counter[str] = Counter()
        """What came off the wire: reads, bad (CRC, length, prefix), not_ours (addressed to a
        system not on that link), routed (handed to one or more vehicles)."""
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
            link = self._links.get(spec.link)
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
                self._links[spec.link] = link
                for sock in link.sockets():
                    self._sock_link[sock] = (spec.link, link)
            self._endpoints[spec.name] = link.endpoint
        peers = self._by_link.setdefault(spec.link, {})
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
        member = _Member(vehicle, spec, link, np.random.default_rng([self.sim.seed, index, 1]))
        self._members[spec.name] = member
        peers[spec.sysid] = member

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
                self._poll(0.0)
            self._tick(self.clock.now())

    def deliver(self, name: str, msg: Message) -> None:
        """Hand a decoded message straight to a vehicle (no socket, no faults, no signing)."""
        with self._lock:
            self._members[name].vehicle.handle(msg, self.clock.now())
            self._flush(self._members[name], self.clock.now())

    def receive_bytes(
        self, name: str, data: bytes, peer: tuple[str, int] = ("127.0.0.1", 0)
    ) -> None:
        """Feed raw bytes to the link of vehicle ``name`` as if ``peer`` had sent them.

        The same path as a datagram off the socket (parser per peer, routing by target system,
        signing, link faults), without the socket: for fuzzing the wire handling in-process.
        """
        with self._lock:
            spec = self._members[name].spec
            self._ingest(spec.link, peer, data, self.clock.now())
            for m in self._members.values():
                self._flush(m, self.clock.now())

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
                if self._delayed:
                    horizon = min(horizon, self._delayed[0][0])
            wait = (horizon - self.clock.now()) / speed
            elapsed = time.monotonic() - start
            wait = min(max(wait, min_wait - elapsed, 0.0), 0.05)
            self._poll(wait)

    def _poll(self, wait: float) -> None:
        socks = list(self._sock_link)
        if not socks:
            if wait > 0:
                time.sleep(wait)
            return
        try:
            readable, _, _ = select.select(socks, [], [], wait)
        except (OSError, ValueError):
            return
        if not readable:
            return
        with self._lock:
            now = self.clock.now()
            for sock in readable:
                url, link = self._sock_link.get(sock, ("", None))
                if link is None:
                    continue
                for peer, data in link.read(sock, now):
                    self._ingest(url, peer, data, now)
                # An accepted TCP client is a new socket to watch.
                for s in link.sockets():
                    self._sock_link.setdefault(s, (url, link))
            for s in [s for s in self._sock_link if s.fileno() < 0]:
                del self._sock_link[s]

    def _ingest(self, url: str, peer: tuple[str, int], data: bytes, now: float) -> None:
        key = (url, peer)
        parser = self._parsers.get(key)
        if parser is None:
            parser = _M.MAVLink(None, srcSystem=0, srcComponent=0)
            parser.robust_parsing = True
            self._parsers[key] = parser
        counts = self.wire_counts
        counts["reads"] += 1
        try:
            msgs = parser.parse_buffer(data) or []
        except _M.MAVError:
            counts["bad"] += 1
            return
        members = self._by_link.get(url, {})
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                counts["bad"] += 1
                continue
            target = getattr(msg, "target_system", 0) if "target_system" in msg.fieldnames else 0
            if target:
                dest = [members[target]] if target in members else []
            else:
                dest = list(members.values())
            counts["routed" if dest else "not_ours"] += 1
            for m in dest:
                self._receive(m, msg, now)

    def _handle(self, m: _Member, msg: Message, now: float) -> None:
        # A malformed message must not take the whole simulator down.
        try:
            m.vehicle.handle(msg, now)
        except Exception as exc:
            self._record(m.spec.name, "error", f"{msg.get_type()}: {exc!r}", _M.MAV_SEVERITY_ERROR)

    def _receive(self, m: _Member, msg: Message, now: float) -> None:
        if m.checker is not None:
            verdict = m.checker.check(msg.get_msgbuf())
            # ArduPilot's callback accepts anything at all on channel 0, which is what the
            # simulated TCP server stands for (SITL's SERIAL0, 5760 + 10i)
            serial0 = m.vehicle.personality.unsigned_ok_on_serial0 and (
                m.link is not None and m.link.endpoint.kind == "tcp_serve"
            )
            if verdict is not SignatureVerdict.OK and not (
                (verdict is SignatureVerdict.UNSIGNED and msg.get_type() in _UNSIGNED_OK) or serial0
            ):
                m.vehicle.signing_rejected += 1
                if now - m.last_reject_report >= 1.0:
                    m.last_reject_report = now
                    m.vehicle.event(
                        "signing",
                        f"Rejected {msg.get_type()}: {verdict.value}",
                        _M.MAV_SEVERITY_WARNING,
                    )
                return
        times = m.faults.pass_through(now, outgoing=False)
        for t in times:
            if t <= now:
                self._handle(m, msg, now)
            else:
                heapq.heappush(self._delayed, (t, next(self._seq), m.spec.name, "in", msg))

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
        self._release_delayed(t)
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
            self._flush(m, t)

    def _scheduled_faults(self, m: _Member, now: float) -> None:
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

    def _flush(self, m: _Member, now: float) -> None:
        msgs = m.vehicle.take_outbox()
        if not msgs:
            return
        if not self.network or m.link is None:
            m.sent.extend(msgs)
            return
        # Like PX4's MAVLink module, a tick's messages leave in as few datagrams as fit.
        datagrams: list[bytes] = []
        buf = bytearray()
        for msg in msgs:
            packed = msg.pack(m.encoder)
            m.encoder.seq = (m.encoder.seq + 1) % 256
            if buf and len(buf) + len(packed) > _DATAGRAM_MAX:
                datagrams.append(bytes(buf))
                buf = bytearray()
            buf += packed
        if buf:
            datagrams.append(bytes(buf))
        clean = m.faults.clean
        for data in datagrams:
            if clean:
                m.faults.sent.passed += 1
                m.link.send(data)
                continue
            for t in m.faults.pass_through(now, outgoing=True):
                if t <= now:
                    m.link.send(data)
                else:
                    heapq.heappush(self._delayed, (t, next(self._seq), m.spec.name, "out", data))

    def _release_delayed(self, now: float) -> None:
        while self._delayed and self._delayed[0][0] <= now:
            _, _, name, direction, item = heapq.heappop(self._delayed)
            m = self._members[name]
            if direction == "out":
                if m.link is not None:
                    m.link.send(item)
            else:
                self._handle(m, item, now)

    def move_port(self, name: str, port: int = 0) -> tuple[str, int]:
        """Move ``name``'s UDP socket (and every vehicle behind it) to another local port, as a
        vehicle whose address changes; its partner stays. Returns the new local address."""
        with self._lock:
            m = self._members[name]
            if m.link is None or m.link.udp is None:
                raise ValueError(f"vehicle {name!r} has no UDP link to move")
            entry = self._sock_link.pop(m.link.udp, None)
            _old, new = m.link.rebind(port)
            if entry is not None:
                self._sock_link[new] = entry
            addr = m.link.local_address
            self._record(name, "fault", f"link moved to {addr[0]}:{addr[1]}", 4)
            return addr

    def _close_links(self) -> None:
        for link in self._links.values():
            link.close()
        self._sock_link.clear()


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
