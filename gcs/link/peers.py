"""Who a ``udpin`` link talks to: one pinned address per vehicle, and everyone else.

pymavlink's ``udpin`` connection sends to every address that ever spoke to its port, so a
stranger who sends anything at all receives the setpoint stream meant for a vehicle (and
starves the vehicle into its offboard-loss failsafe). A link that owns a ``PeerTable`` instead:

- learns a vehicle's address from the first HEARTBEAT of its system id (signed, once the link
  signs) and from then on sends to that address only;
- drops datagrams from any other address *before parsing them*, unless they may hold a
  HEARTBEAT of an attached system id (``may_hold_heartbeat``: a walk over the frame headers,
  no decoding), and then only as many a second as ``probe_hz`` allows;
- re-pins a vehicle (its address really changed: DHCP on a companion computer) only on a
  valid HEARTBEAT of the same system id from the new address: signed with the mission key on
  a signing link; on an unsigned link only once the pinned address has been silent for
  ``repin_silence_s`` (while the vehicle still talks from its pinned address, a HEARTBEAT of
  its system id from elsewhere is a spoof). ``repin: false`` forbids re-pinning;
- counts every dropped datagram by source address (``Source``), for the live view, the summary
  and the events log.

Pure bookkeeping with the clock's ``now`` passed in: the socket work is ``gcs.link.connection``.
"""

from __future__ import annotations

import enum
from collections.abc import Container
from dataclasses import dataclass, field

from gcs.config.link_guard import LinkGuardConfig

Addr = tuple[str, int]

PENDING_S = 2.0
"""How long a HEARTBEAT from a new address stays a re-pin candidate, clock seconds."""
REPORT_AFTER_S = 1.5
"""A source is reported once it has been dropped for this long, clock seconds: a vehicle's own
telemetry before its first HEARTBEAT (at most a heartbeat period) is not a stranger."""
_MAX_FRAMES = 64
MAX_SOURCES = 1024
"""Sources counted one by one; past that, the rest are counted together under ``OTHERS``, so a
flood from ever new addresses cannot grow the table without bound."""
OTHERS: Addr = ("other addresses", 0)


DEFAULT_GUARD = LinkGuardConfig()


class Offer(enum.Enum):
    """What a HEARTBEAT of an attached system id from some address does to the table."""

    SAME = "same"  # from the pinned address: nothing changes
    PINNED = "pinned"  # the first address of this system id
    REPINNED = "re-pinned"  # the system id moved to this address
    SPOOF = "spoof"  # the system id is pinned elsewhere and stays there
    FORBIDDEN = "forbidden"  # it would re-pin, but the mission forbids re-pinning
    UNSIGNED = "unsigned"  # a signing link pins and re-pins on signed HEARTBEATs only


@dataclass
class Source:
    """Everything dropped from one address that is not (or not for these packets) pinned."""

    address: Addr
    datagrams: int = 0
    bytes: int = 0
    spoofs: int = 0
    """Packets claiming the system id of an attached vehicle pinned at another address."""
    claimed: set[int] = field(default_factory=set)
    first_t: float = 0.0
    last_t: float = 0.0
    reported: bool = False

    def describe(self, names: dict[int, str]) -> str:
        host, port = self.address
        where = host if self.address == OTHERS else f"{host}:{port}"
        text = f"{where}: {self.datagrams} datagrams"
        if self.spoofs:
            who = ", ".join(names.get(s, f"sysid {s}") for s in sorted(self.claimed))
            text += f" ({self.spoofs} packets claiming {who})"
        return text


@dataclass
class _Pending:
    address: Addr
    heartbeat_t: float


class RateAlarm:
    """True once when ``threshold`` hits fall within ``window_s``; quiet for ``cooldown_s``."""

    def __init__(self, threshold: int, window_s: float = 1.0, cooldown_s: float = 5.0) -> None:
        self.threshold = threshold
        self.window_s = window_s
        self.cooldown_s = cooldown_s
        self._start = -1e18
        self._count = 0
        self._quiet_until = -1e18

    def hit(self, now: float) -> bool:
        if now - self._start > self.window_s:
            self._start, self._count = now, 0
        self._count += 1
        if self._count >= self.threshold and now >= self._quiet_until:
            self._quiet_until = now + self.cooldown_s
            return True
        return False


class PeerTable:
    """The pinned address of each system id on one ``udpin`` link, and the dropped rest."""

    def __init__(self, guard: LinkGuardConfig = DEFAULT_GUARD) -> None:
        self.guard = guard
        self.address: dict[int, Addr] = {}
        """system id -> its pinned address"""
        self._by_addr: dict[Addr, set[int]] = {}
        self._heard: dict[Addr, float] = {}
        self._pending: dict[int, _Pending] = {}
        self._pending_addrs: set[Addr] = set()
        self.sources: dict[Addr, Source] = {}
        self.early = 0
        """Datagrams dropped from an address before a HEARTBEAT pinned a vehicle there."""
        self.repins = 0
        self._tokens = guard.probe_hz
        self._tokens_t: float | None = None

    # -- the fast path --------------------------------------------------------------------------
    def sysids_at(self, addr: Addr) -> set[int] | None:
        """The system ids pinned at ``addr`` (None: not a pinned address)."""
        return self._by_addr.get(addr)

    def heard(self, addr: Addr, now: float) -> None:
        self._heard[addr] = now

    def is_pending(self, addr: Addr) -> bool:
        return addr in self._pending_addrs

    @property
    def destinations(self) -> tuple[Addr, ...]:
        """Every pinned address, once each (where a broadcast goes)."""
        return tuple(self._by_addr)

    # -- dropping -------------------------------------------------------------------------------
    def drop(self, addr: Addr, nbytes: int, now: float) -> bool:
        """Count a dropped datagram from ``addr``; True once, when it is time to report it."""
        src = self._source(addr, now)
        src.datagrams += 1
        src.bytes += nbytes
        src.last_t = now
        if not src.reported and now - src.first_t >= REPORT_AFTER_S:
            src.reported = True
            return True
        return False

    def spoof(self, addr: Addr, sysid: int, now: float) -> bool:
        """Count a packet from ``addr`` claiming ``sysid``; True the first time for that pair."""
        src = self._source(addr, now)
        src.spoofs += 1
        src.last_t = now
        first = sysid not in src.claimed
        src.claimed.add(sysid)
        return first

    def _source(self, addr: Addr, now: float) -> Source:
        src = self.sources.get(addr)
        if src is None:
            if len(self.sources) >= MAX_SOURCES:
                addr = OTHERS
                src = self.sources.get(addr)
            if src is None:
                src = self.sources[addr] = Source(addr, first_t=now)
        return src

    @property
    def dropped(self) -> int:
        return sum(s.datagrams for s in self.sources.values())

    def may_probe(self, now: float) -> bool:
        """Token bucket (``probe_hz``, burst of one second's worth) for decoding unpinned datagrams."""
        rate = self.guard.probe_hz
        if self._tokens_t is not None:
            self._tokens = min(rate, self._tokens + (now - self._tokens_t) * rate)
        self._tokens_t = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False

    # -- pinning --------------------------------------------------------------------------------
    def offer(self, sysid: int, addr: Addr, now: float, signing: bool, signed: bool) -> Offer:
        """A valid HEARTBEAT of attached ``sysid`` came from ``addr`` (``signed``: with a good
        signature of the mission key; ``signing``: the link requires one)."""
        current = self.address.get(sysid)
        if current == addr:
            return Offer.SAME
        if signing and not signed:
            return Offer.UNSIGNED
        if current is None:
            self._pin(sysid, addr, now)
            return Offer.PINNED
        if not self.guard.repin:
            return Offer.FORBIDDEN
        if signed or self.silence(current, now) >= self.guard.repin_silence_s:
            self._pin(sysid, addr, now)
            return Offer.REPINNED
        self._pending[sysid] = _Pending(addr, now)
        self._pending_addrs = {p.address for p in self._pending.values()}
        return Offer.SPOOF

    def promote(self, addr: Addr, now: float) -> list[tuple[int, Addr]]:
        """Re-pin the system ids whose recent HEARTBEAT came from ``addr`` once their pinned
        address has gone silent; returns ``(sysid, old address)`` of each one moved."""
        moved: list[tuple[int, Addr]] = []
        for sysid, p in list(self._pending.items()):
            if p.address != addr:
                continue
            if now - p.heartbeat_t > PENDING_S:
                del self._pending[sysid]
                continue
            old = self.address[sysid]
            if self.silence(old, now) >= self.guard.repin_silence_s:
                self._pin(sysid, addr, now)
                moved.append((sysid, old))
        self._pending_addrs = {p.address for p in self._pending.values()}
        return moved

    def silence(self, addr: Addr, now: float) -> float:
        """Clock seconds since ``addr`` was last heard."""
        return now - self._heard.get(addr, -1e18)

    def _pin(self, sysid: int, addr: Addr, now: float) -> None:
        old = self.address.get(sysid)
        if old is not None:
            self.repins += 1
            left = self._by_addr.get(old)
            if left is not None:
                left.discard(sysid)
                if not left:
                    del self._by_addr[old]
        self.address[sysid] = addr
        self._by_addr.setdefault(addr, set()).add(sysid)
        # what this address sent before its HEARTBEAT was the vehicle's own, not a stranger's
        src = self.sources.pop(addr, None)
        if src is not None:
            self.early += src.datagrams
        self._heard[addr] = now
        self._pending.pop(sysid, None)
        self._pending_addrs = {p.address for p in self._pending.values()}


def heartbeat_sysids(data: bytes | memoryview) -> list[int]:
    """The system ids of the HEARTBEAT frames ``data`` (one datagram) seems to hold.

    Walks the MAVLink 1/2 frame headers by their length bytes without decoding anything; junk
    fails at its first byte. A hit still needs the full decode (CRC, signature) to count.
    """
    out: list[int] = []
    i, n = 0, len(data)
    for _ in range(_MAX_FRAMES):
        if i + 6 > n:
            break
        magic = data[i]
        if magic == 0xFD:
            if i + 10 > n:
                break
            sysid = data[i + 5]
            msgid = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            size = data[i + 1] + 12 + (13 if data[i + 2] & 0x01 else 0)
        elif magic == 0xFE:
            sysid = data[i + 3]
            msgid = data[i + 5]
            size = data[i + 1] + 8
        else:
            break
        if msgid == 0:
            out.append(sysid)
        i += size
    return out


def may_hold_heartbeat(data: bytes | memoryview, sysids: Container[int]) -> bool:
    """Whether ``data`` may hold a HEARTBEAT of one of ``sysids`` (``heartbeat_sysids``)."""
    return any(s in sysids for s in heartbeat_sysids(data))
