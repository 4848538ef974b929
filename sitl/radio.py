"""The fleet's radio: every byte between the sockets and the vehicles, with its faults.

Inbound: ``poll`` waits on the sockets, ``ingest`` parses each peer's bytes (one parser per
peer), routes each message by target system to the vehicles behind that link, checks its
signature and passes it through the link faults (loss, latency, duplicates, cut); late ones
wait in a time-ordered queue. Outbound: ``flush`` packs a vehicle's outbox into as few
datagrams as fit and sends them through the same faults. ``release_delayed`` hands over
whatever the queue holds that is due. Without a network, a vehicle's messages are kept for
``Fleet.take_sent``.
"""

from __future__ import annotations

import heapq
import itertools
import select
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20.ardupilotmega import MAVLink_message as Message

from sitl.config import resolve_signing_key
from sitl.faults import LinkFaults
from sitl.signing import SignatureChecker, SignatureVerdict
from sitl.spec import VehicleSpec
from sitl.transport import SimLink
from sitl.vehicle import SimVehicle

_M = mavutil.mavlink
_UNSIGNED_OK = frozenset({"HEARTBEAT", "RADIO_STATUS"})
_SIGNING_EPOCH = 1_420_070_400
_DATAGRAM_MAX = 1200

Recorder = Callable[[str, str, str, int], None]  # (vehicle, kind, text, severity)


class Member:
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
        self.fired: set[str] = set()  # the fleet's scheduled faults already fired
        self.last_reject_report = -1e9
        self.last_error_report = -1e9


class Radio:
    """Sockets, parsers, routing and the delay queue of one fleet."""

    def __init__(self, now: Callable[[], float], lock: threading.RLock, record: Recorder) -> None:
        self._now = now
        self._lock = lock
        self._record = record
        self.links: dict[str, SimLink] = {}
        self.by_link: dict[str, dict[int, Member]] = {}
        self._parsers: dict[tuple[str, tuple[str, int]], Any] = {}
        self._sock_link: dict[Any, tuple[str, SimLink]] = {}
        self._delayed: list[tuple[float, int, Member, str, Any]] = []
        self._seq = itertools.count()
        self.wire_counts: Counter[str] = Counter()
        """What came off the wire: reads, bad (CRC, length, prefix), not_ours (addressed to a
        system not on that link), routed (handed to one or more vehicles)."""

    def add_link(self, url: str, link: SimLink) -> None:
        """Watch a newly opened link's sockets."""
        self.links[url] = link
        for sock in link.sockets():
            self._sock_link[sock] = (url, link)

    def add_member(self, m: Member) -> None:
        """Route what arrives on ``m``'s link for its system id to it (the fleet has checked
        that no other vehicle on that link has the id)."""
        self.by_link.setdefault(m.spec.link, {})[m.spec.sysid] = m

    def next_release(self) -> float:
        """Sim time the next delayed message is due (inf if none)."""
        return self._delayed[0][0] if self._delayed else float("inf")

    def poll(self, wait: float) -> None:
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
            now = self._now()
            for sock in readable:
                url, link = self._sock_link.get(sock, ("", None))
                if link is None:
                    continue
                for peer, data in link.read(sock, now):
                    self.ingest(url, peer, data, now)
                # An accepted TCP client is a new socket to watch.
                for s in link.sockets():
                    self._sock_link.setdefault(s, (url, link))
            for s in [s for s in self._sock_link if s.fileno() < 0]:
                del self._sock_link[s]

    def ingest(self, url: str, peer: tuple[str, int], data: bytes, now: float) -> None:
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
        members = self.by_link.get(url, {})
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

    def handle(self, m: Member, msg: Message, now: float) -> None:
        # A malformed message must not take the whole simulator down.
        try:
            m.vehicle.handle(msg, now)
        except Exception as exc:
            self._record(m.spec.name, "error", f"{msg.get_type()}: {exc!r}", _M.MAV_SEVERITY_ERROR)

    def _receive(self, m: Member, msg: Message, now: float) -> None:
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
                self.handle(m, msg, now)
            else:
                heapq.heappush(self._delayed, (t, next(self._seq), m, "in", msg))

    def flush(self, m: Member, now: float) -> None:
        msgs = m.vehicle.take_outbox()
        if not msgs:
            return
        if m.link is None:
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
                    heapq.heappush(self._delayed, (t, next(self._seq), m, "out", data))

    def release_delayed(self, now: float) -> None:
        while self._delayed and self._delayed[0][0] <= now:
            _, _, m, direction, item = heapq.heappop(self._delayed)
            if direction == "out":
                if m.link is not None:
                    m.link.send(item)
            else:
                self.handle(m, item, now)

    def rebind(self, m: Member, port: int) -> tuple[str, int]:
        """Move ``m``'s UDP socket (shared by every vehicle behind it) to another local port."""
        if m.link is None or m.link.udp is None:
            raise ValueError(f"vehicle {m.spec.name!r} has no UDP link to move")
        entry = self._sock_link.pop(m.link.udp, None)
        _old, new = m.link.rebind(port)
        if entry is not None:
            self._sock_link[new] = entry
        return m.link.local_address

    def close(self) -> None:
        for link in self.links.values():
            link.close()
        self._sock_link.clear()
