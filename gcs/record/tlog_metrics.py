"""What a tlog says about each vehicle: message counts, link loss, setpoints, poses, battery, text.

Works on any tlog, ours or another ground station's with several vehicles in one file. A tlog
does not record direction, so sources are told apart by what they send: a sysid whose HEARTBEAT
is not a ground station's (or that reports poses/status without a HEARTBEAT) is a vehicle;
setpoints are attributed to the vehicle they target. Link loss counts gaps in each
(sysid, compid) sequence number, the standard MAVLink loss measure.

Two vehicles configured with the same system id (a real swarm failure) interleave in one sysid.
Their ``time_boot_ms`` clocks tell them apart: each message with a boot time is assigned to the
stream whose clock it continues. Streams that overlap in time are separate sources; one that
starts after another ends is a reboot. Poses come from the main stream (the most samples)
and the streams that do not overlap it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import combinations
from typing import Any

import numpy as np
from pymavlink import mavutil

from gcs.geo import Geodetic, ned_to_geodetic
from gcs.record.mavframe import severity_name
from gcs.record.tlog import RawRecord

_ML = mavutil.mavlink
_GCS_TYPES = frozenset({_ML.MAV_TYPE_GCS})
_VEHICLE_TELEMETRY = frozenset(
    {"LOCAL_POSITION_NED", "SYS_STATUS", "ATTITUDE", "GLOBAL_POSITION_INT"}
)
_SETPOINT = "SET_POSITION_TARGET_LOCAL_NED"
_SEQ_MOD = 256
_BOOT_TOLERANCE_MS = 3000  # link and logging delays seen under load reach ~2 s
_RATE_MIN_DT_S = 0.05  # closer samples say more about jitter than about clock rate
_UNKNOWN_VOLTAGE = 0xFFFF


@dataclass
class BootStream:
    """Messages of one sysid whose ``time_boot_ms`` runs on one clock (one autopilot boot)."""

    compid: int
    first_t: float
    last_t: float
    last_boot_ms: int
    count: int = 0
    rate: float = 1.0  # boot ms per log ms, learnt: a simulator may run its clock at any speed

    def overlaps(self, other: BootStream) -> bool:
        return self.first_t < other.last_t and other.first_t < self.last_t


def _stream_for(streams: list[BootStream], compid: int, boot_ms: int, t: float) -> int:
    """Index of the stream whose clock ``boot_ms`` continues, or of a new one.

    A stream's boot clock is expected at ``last_boot + rate * elapsed``; the message joins the
    stream it is closest to, within ``_BOOT_TOLERANCE_MS`` plus 10% of the expected advance
    (delays, drift). Nothing close: another source, or a reboot.
    """
    best, best_err = -1, float("inf")
    for i, s in enumerate(streams):
        if s.compid != compid:
            continue
        advance = max(0.0, t - s.last_t) * 1000.0 * s.rate
        err = abs(boot_ms - (s.last_boot_ms + advance))
        if err <= _BOOT_TOLERANCE_MS + 0.1 * advance and err < best_err:
            best, best_err = i, err
    if best < 0:
        streams.append(BootStream(compid, t, t, boot_ms, count=1))
        return len(streams) - 1
    s = streams[best]
    dt = t - s.last_t
    if dt > _RATE_MIN_DT_S:
        inst = (boot_ms - s.last_boot_ms) / (dt * 1000.0)
        s.rate = float(np.clip(0.9 * s.rate + 0.1 * inst, 0.01, 100.0))
    s.last_boot_ms = boot_ms
    s.last_t = t
    s.count += 1
    return best


@dataclass
class SourceTrack:
    """Everything one sysid sent, plus the setpoints the ground sent to it."""

    sysid: int
    counts: Counter[str] = field(default_factory=Counter)
    first_t: float = float("inf")
    last_t: float = float("-inf")
    received: int = 0
    lost: int = 0
    heartbeat_types: set[int] = field(default_factory=set)
    pose_t: list[float] = field(default_factory=list)
    pose_stream: list[int] = field(default_factory=list)
    streams: list[BootStream] = field(default_factory=list)
    pose: list[tuple[float, float, float, float, float, float]] = field(default_factory=list)
    battery_t: list[float] = field(default_factory=list)
    battery_v: list[float] = field(default_factory=list)
    battery_pct: list[float] = field(default_factory=list)
    texts: list[tuple[float, str, str]] = field(default_factory=list)
    setpoint_t: list[float] = field(default_factory=list)
    origin: tuple[float, float, float] | None = None
    """The first EKF origin the vehicle told (GPS_GLOBAL_ORIGIN, else the one its first
    HOME_POSITION implies), deg, deg, m AMSL: where its local frame starts."""
    origin_from_home: bool = False
    _last_seq: dict[int, int] = field(default_factory=dict)

    @property
    def is_vehicle(self) -> bool:
        if self.heartbeat_types:
            return bool(self.heartbeat_types - _GCS_TYPES)
        return any(self.counts[n] for n in _VEHICLE_TELEMETRY)

    @property
    def duration(self) -> float:
        return max(0.0, self.last_t - self.first_t) if self.received else 0.0

    @property
    def loss_fraction(self) -> float:
        total = self.received + self.lost
        return self.lost / total if total else 0.0

    def sources(self) -> list[BootStream]:
        """Boot-time streams that overlap the main one in time: other vehicles on this sysid."""
        main = self._main_stream()
        if main is None:
            return []
        return [s for s in self.streams if s is main or s.overlaps(main)]

    def _main_stream(self) -> BootStream | None:
        return max(self.streams, key=lambda s: s.count) if self.streams else None

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times (K,), NED positions (K,3) and velocities (K,3) from LOCAL_POSITION_NED.

        Only samples of the main boot-time stream and of streams that follow or precede it
        (reboots); another vehicle sharing the sysid is left out.
        """
        arr = np.array(self.pose, dtype=float).reshape(-1, 6)
        t = np.array(self.pose_t, dtype=float)
        main = self._main_stream()
        if main is not None and len(self.pose_stream) == len(t):
            keep_ids = [i for i, s in enumerate(self.streams) if s is main or not s.overlaps(main)]
            keep = np.isin(np.array(self.pose_stream, dtype=int), keep_ids)
            t, arr = t[keep], arr[keep]
        # A non-finite position is no position (the link layer drops them in flight too); a
        # recorded one from a faulty or hostile sender must not become a distance of NaN.
        finite = np.all(np.isfinite(arr[:, :3]), axis=1)
        t, arr = t[finite], arr[finite]
        return t, arr[:, :3], arr[:, 3:]

    def setpoint_rate(self) -> float:
        """Setpoints per second the ground sent this vehicle, over the span it sent them."""
        ts = self.setpoint_t
        if len(ts) < 2:
            return 0.0
        return (len(ts) - 1) / (ts[-1] - ts[0]) if ts[-1] > ts[0] else float("inf")

    def setpoint_latency(self) -> np.ndarray:
        """For each setpoint, the time until this vehicle's next pose arrived (s)."""
        if not self.setpoint_t or not self.pose_t:
            return np.zeros(0)
        sp = np.array(self.setpoint_t)
        pt = np.array(self.pose_t)
        idx = np.searchsorted(pt, sp, side="right")
        ok = idx < len(pt)
        return pt[idx[ok]] - sp[ok]


@dataclass
class TlogAnalysis:
    """Per-sysid tracks of one tlog and its overall time span."""

    sources: dict[int, SourceTrack]
    records: int
    t0: float
    t1: float

    @property
    def vehicles(self) -> dict[int, SourceTrack]:
        return {s: tr for s, tr in sorted(self.sources.items()) if tr.is_vehicle}


def analyse_tlog(records: Iterable[RawRecord]) -> TlogAnalysis:
    """Fold tlog records into per-source tracks."""
    sources: dict[int, SourceTrack] = {}
    setpoints: list[tuple[int, float]] = []
    n = 0
    t0, t1 = float("inf"), float("-inf")
    for rec in records:
        msg = rec.msg
        if msg is None:
            continue
        n += 1
        t = rec.t
        t0, t1 = min(t0, t), max(t1, t)
        sysid = msg.get_srcSystem()
        tr = sources.get(sysid)
        if tr is None:
            tr = sources[sysid] = SourceTrack(sysid)
        _account(tr, msg, t)
        kind = msg.get_type()
        if kind == _SETPOINT:
            setpoints.append((int(msg.target_system), t))
    for target, t in setpoints:
        if target in sources:
            sources[target].setpoint_t.append(t)
        else:
            sources.setdefault(target, SourceTrack(target)).setpoint_t.append(t)
    return TlogAnalysis(sources=sources, records=n, t0=t0, t1=t1)


def _home_origin(msg: Any) -> tuple[float, float, float] | None:
    """The origin a HOME_POSITION implies: home on the map, less home's local NED."""
    local = np.array([msg.x, msg.y, msg.z], dtype=float)
    if not np.all(np.isfinite(local)):
        return None
    try:
        home = Geodetic(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude / 1000.0)
    except ValueError:
        return None
    o = ned_to_geodetic(-local, home)
    return (o.lat_deg, o.lon_deg, o.alt_amsl_m)


def _account(tr: SourceTrack, msg: Any, t: float) -> None:
    kind = msg.get_type()
    tr.counts[kind] += 1
    tr.received += 1
    tr.first_t = min(tr.first_t, t)
    tr.last_t = max(tr.last_t, t)
    comp = msg.get_srcComponent()
    seq = msg.get_seq()
    last = tr._last_seq.get(comp)
    if last is not None:
        gap = (seq - last - 1) % _SEQ_MOD
        if gap != _SEQ_MOD - 1:  # 255 means a repeated sequence number, not 255 losses
            tr.lost += gap
    tr._last_seq[comp] = seq
    boot = getattr(msg, "time_boot_ms", None)
    stream = _stream_for(tr.streams, comp, int(boot), t) if isinstance(boot, int) else -1
    if kind == "HEARTBEAT":
        tr.heartbeat_types.add(int(msg.type))
    elif kind == "GPS_GLOBAL_ORIGIN" and (tr.origin is None or tr.origin_from_home):
        tr.origin = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude / 1000.0)
        tr.origin_from_home = False
    elif kind == "HOME_POSITION" and tr.origin is None:
        tr.origin = _home_origin(msg)
        tr.origin_from_home = tr.origin is not None
    elif kind == "LOCAL_POSITION_NED":
        tr.pose_t.append(t)
        tr.pose_stream.append(stream)
        tr.pose.append((msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))
    elif kind == "SYS_STATUS" or (kind == "BATTERY_STATUS" and not tr.counts["SYS_STATUS"]):
        if kind == "SYS_STATUS":
            v = msg.voltage_battery
            volts = v / 1000.0 if v != _UNKNOWN_VOLTAGE else float("nan")
        else:
            cells = [c for c in msg.voltages if c != _UNKNOWN_VOLTAGE]
            volts = sum(cells) / 1000.0 if cells else float("nan")
        pct = float(msg.battery_remaining) if msg.battery_remaining >= 0 else float("nan")
        tr.battery_t.append(t)
        tr.battery_v.append(volts)
        tr.battery_pct.append(pct)
    elif kind == "STATUSTEXT":
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode(errors="replace")
        tr.texts.append((t, severity_name(msg.severity), text.rstrip("\x00")))


@dataclass(frozen=True)
class PairDistances:
    """Distances between every pair of vehicles on a common time grid (NaN where unknown)."""

    t: np.ndarray  # (T,)
    pairs: tuple[tuple[int, int], ...]  # indices into ``ids``
    ids: tuple[int, ...]
    distance: np.ndarray  # (T, P)

    def minimum(self) -> tuple[float, float, tuple[int, int]] | None:
        """(distance, time, (id_a, id_b)) of the closest approach, or None without data."""
        if self.distance.size == 0 or np.all(np.isnan(self.distance)):
            return None
        k, p = np.unravel_index(int(np.nanargmin(self.distance)), self.distance.shape)
        a, b = self.pairs[p]
        return float(self.distance[k, p]), float(self.t[k]), (self.ids[a], self.ids[b])


def pair_distances(
    tracks: dict[int, tuple[np.ndarray, np.ndarray]], rate_hz: float = 20.0, max_gap_s: float = 1.0
) -> PairDistances:
    """Pairwise distances from asynchronous pose streams ``{id: (t (K,), pos (K,3))}``.

    Each stream is linearly interpolated onto a common ``rate_hz`` grid; a grid time further
    than ``max_gap_s`` from the stream's nearest sample has no position (a lost link must
    not look like a vehicle frozen in place).
    """
    ids = tuple(sorted(i for i, (t, _) in tracks.items() if len(t) > 0))
    pairs = tuple(combinations(range(len(ids)), 2))
    if len(ids) < 2:
        return PairDistances(np.zeros(0), pairs, ids, np.zeros((0, len(pairs))))
    start = min(float(tracks[i][0][0]) for i in ids)
    stop = max(float(tracks[i][0][-1]) for i in ids)
    grid = np.arange(start, stop + 0.5 / rate_hz, 1.0 / rate_hz)
    pos = np.full((len(ids), len(grid), 3), np.nan)
    for k, i in enumerate(ids):
        t, p = tracks[i]
        order = np.argsort(t, kind="stable")
        t, p = t[order], p[order]
        for ax in range(3):
            pos[k, :, ax] = np.interp(grid, t, p[:, ax])
        j = (
            np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
            if len(t) > 1
            else np.zeros(len(grid), int)
        )
        near = np.minimum(np.abs(grid - t[j]), np.abs(grid - t[np.maximum(j - 1, 0)]))
        outside = (grid < t[0] - max_gap_s) | (grid > t[-1] + max_gap_s) | (near > max_gap_s)
        pos[k, outside] = np.nan
    dist = np.stack([np.linalg.norm(pos[a] - pos[b], axis=1) for a, b in pairs], axis=1)
    return PairDistances(grid, pairs, ids, dist)
