"""The telemetry log (``.tlog``): every MAVLink packet in and out, as other tools expect it.

A record is an 8-byte big-endian count of microseconds since the UNIX epoch followed by the raw
frame; pymavlink, ``mavlogdump.py``, MAVExplorer and QGroundControl read that format. The
writer refuses SETUP_SIGNING (it carries the signing key) and anything that is not whole frames,
so the log stays well formed. ``read_tlog`` reads through pymavlink; ``read_tlog_raw`` is the
tolerant reader that stops cleanly at a record cut short by a crash.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import struct
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from gcs.record.durable import FLUSH_PERIOD_S, DurableAppender, DurableWriter
from gcs.record.errors import RecordingError
from gcs.record.mavframe import (
    MARKER_V1,
    MARKER_V2,
    Bytes,
    FrameHeader,
    parse_header,
    single_frame_msgid,
    split_frames,
)

_STAMP = struct.Struct(">Q")
_SETUP_SIGNING: int = mavutil.mavlink.MAVLINK_MSG_ID_SETUP_SIGNING


FrameListener = Callable[[FrameHeader, bytes, float], None]
"""Called with (header, frame, t_wall) for each frame written; must be quick and not raise."""


class TlogTap:
    """A ``TlogWriter``'s link-layer tap: ``tap(direction, raw, t_wall)`` for one packet, and
    ``tap.frames(direction, frames, t_wall)`` for the frames of one datagram in one call (the
    link offers a tap that has it a datagram's frames at once). A tlog does not record the
    direction; a failing disk must not take the link down (``TlogWriter.error`` keeps it)."""

    __slots__ = ("_writer",)

    def __init__(self, writer: TlogWriter) -> None:
        self._writer = writer

    def __call__(self, direction: str, raw_bytes: bytes, t_wall: float) -> None:
        with contextlib.suppress(RecordingError):
            self._writer.write(raw_bytes, t_wall)

    def frames(self, direction: str, frames: Sequence[bytes], t_wall: float) -> None:
        try:  # noqa: SIM105 - not contextlib.suppress: this runs for every datagram
            self._writer.write_frames(frames, t_wall)
        except RecordingError:
            pass


class TlogWriter(DurableWriter):
    """Thread-safe appender of tlog records; pass ``writer.tap`` to ``link.add_tap``.

    ``listeners`` maps message ids to callbacks run after a frame of that id is written (the
    flight folder copies STATUSTEXT to ``events.log`` this way).
    """

    def __init__(
        self,
        path: str | Path,
        flush_period: float = FLUSH_PERIOD_S,
        listeners: Mapping[int, FrameListener] | None = None,
    ) -> None:
        self._out = DurableAppender(path, flush_period)
        self.path = self._out.path
        self._lock = threading.Lock()
        self._listeners = dict(listeners or {})
        self.records = 0
        self.refused_signing = 0
        self.refused_malformed = 0
        self.listener_errors = 0
        self.dropped = 0  # packets lost to a failing disk
        self.tap = TlogTap(self)
        """The link-layer tap (``link.add_tap(writer.tap)``)."""

    def write(self, raw: bytes | bytearray, t_wall: float | None = None) -> bool:
        """Append one packet (or whole frames back to back) stamped ``t_wall`` UNIX seconds.

        Returns False, and writes nothing, for SETUP_SIGNING, bytes that are not whole MAVLink
        frames, or once the disk is failing (``error``). Time defaults to the system wall clock.
        """
        data = bytes(raw)
        # one whole frame is the usual case (a link's tap): its id without a header object
        single = single_frame_msgid(data)
        frames = None if single is not None else split_frames(data)
        with self._lock:
            if single is None and frames is None:
                self.refused_malformed += 1
                return False
            if (
                single == _SETUP_SIGNING
                if single is not None
                else any(f.msgid == _SETUP_SIGNING for f in frames or ())
            ):
                self.refused_signing += 1
                return False
            if self._out.failing and not self._out.closed:
                self.dropped += 1
                return False
            t = time.time() if t_wall is None else t_wall
            self._out.append(_STAMP.pack(max(0, round(t * 1e6))) + data)
            self.records += 1
        if self._listeners and single is not None:
            listener = self._listeners.get(single)
            header = parse_header(data) if listener is not None else None
            if listener is not None and header is not None:
                self._notify(listener, header, data, t)
        elif self._listeners and frames is not None:
            off = 0
            for f in frames:
                listener = self._listeners.get(f.msgid)
                if listener is not None:
                    self._notify(listener, f, data[off : off + f.length], t)
                off += f.length
        return True

    def _notify(self, listener: FrameListener, header: FrameHeader, frame: bytes, t: float) -> None:
        """Call ``listener`` with a frame just written."""
        try:
            listener(header, frame, t)
        except Exception:  # the packet is logged; a side channel must not break that
            self.listener_errors += 1

    def write_frames(self, frames: Sequence[bytes], t_wall: float | None = None) -> int:
        """Append each of ``frames`` (one whole MAVLink frame each) as its own record, all
        stamped ``t_wall``: what ``write`` does for each in turn, under one lock and in one
        append. A frame that is not one whole frame, or is SETUP_SIGNING, is refused alone (and
        counted); returns how many were written."""
        t = time.time() if t_wall is None else t_wall
        stamp = _STAMP.pack(max(0, round(t * 1e6)))
        kept: list[bytes] = []
        ids: list[int] = []
        malformed = signing = 0
        for f in frames:
            msgid = single_frame_msgid(f)
            if msgid is None:
                malformed += 1
            elif msgid == _SETUP_SIGNING:
                signing += 1
            else:
                kept.append(f)
                ids.append(msgid)
        n = len(kept)
        with self._lock:
            self.refused_malformed += malformed
            self.refused_signing += signing
            if not n:
                return 0
            if self._out.failing and not self._out.closed:
                self.dropped += n
                return 0
            # stamp, frame, stamp, frame...: the records back to back
            self._out.append(stamp + stamp.join(kept))
            self.records += n
        if self._listeners and not self._listeners.keys().isdisjoint(ids):
            for f, msgid in zip(kept, ids, strict=True):
                listener = self._listeners.get(msgid)
                header = parse_header(f) if listener is not None else None
                if listener is not None and header is not None:
                    self._notify(listener, header, bytes(f), t)
        return n


@dataclass
class RawRecord:
    """One tlog record: UNIX time, the raw frame, its decoded message (None if undecodable)."""

    t: float
    raw: bytes
    msg: Any = None


@dataclass
class TlogScan:
    """Tally of a tolerant read: how many records, and what was skipped or cut short."""

    records: int = 0
    bad_crc: int = 0
    skipped_bytes: int = 0
    truncated_bytes: int = 0
    unknown_ids: dict[int, int] = field(default_factory=dict)


def read_tlog(path: str | Path) -> Iterator[tuple[float, Any]]:
    """(UNIX time, message) for every message pymavlink decodes in ``path``.

    Uses pymavlink's streaming log reader: ``mavutil.mavlink_connection`` picks the mmap reader
    for ``.tlog`` files, which raises on a log whose last record is cut short.
    """
    if not Path(path).is_file():
        raise RecordingError(f"{path}: no such tlog file")
    conn = mavutil.mavlogfile(str(path), robust_parsing=True)
    try:
        while True:
            msg = conn.recv_match(blocking=False)
            if msg is None:
                return
            if msg.get_type() == "BAD_DATA":
                continue
            yield float(msg._timestamp), msg
    finally:
        conn.close()


def read_tlog_raw(path: str | Path, scan: TlogScan | None = None) -> Iterator[RawRecord]:
    """Every whole record of ``path``, decoded; stops without error at a truncated last record.

    A record whose checksum fails is skipped by searching forward for the next plausible
    record (the timestamp within three days of the last good one), as pymavlink does.
    """
    scan = scan if scan is not None else TlogScan()
    with _mapped(path) as data:
        yield from _records(data, scan)


def _records(data: Bytes, scan: TlogScan) -> Iterator[RawRecord]:
    mav = mavutil.mavlink.MAVLink(None)
    mav.robust_parsing = True
    off = 0
    n = len(data)
    last_t: float | None = None
    while off + _STAMP.size < n:
        (tusec,) = _STAMP.unpack_from(data, off)
        t = tusec * 1e-6
        h = parse_header(data, off + _STAMP.size)
        plausible = last_t is None or abs(t - last_t) <= 3 * 86400
        if h is None or not plausible:
            if h is None and _header_cut_short(data, off + _STAMP.size):
                scan.truncated_bytes = n - off
                return
            off += 1
            scan.skipped_bytes += 1
            continue
        end = off + _STAMP.size + h.length
        if end > n:
            scan.truncated_bytes = n - off
            return
        frame = bytes(data[off + _STAMP.size : end])
        try:
            msg = mav.decode(bytearray(frame))
        except mavutil.mavlink.MAVError:
            scan.bad_crc += 1
            off += 1
            scan.skipped_bytes += 1
            continue
        if isinstance(msg, mavutil.mavlink.MAVLink_unknown):
            scan.unknown_ids[h.msgid] = scan.unknown_ids.get(h.msgid, 0) + 1
            msg = None
        else:
            msg._timestamp = t
        scan.records += 1
        last_t = t
        off = end
        yield RawRecord(t=t, raw=frame, msg=msg)
    if off < n:
        scan.truncated_bytes = n - off


def _header_cut_short(data: Bytes, off: int) -> bool:
    """True when the bytes at ``off`` start a MAVLink header that the file ends inside."""
    if off >= len(data):
        return True
    return data[off] in (MARKER_V1, MARKER_V2) and parse_header(data, off) is None


@contextlib.contextmanager
def _mapped(path: str | Path) -> Iterator[bytes | mmap.mmap]:
    """The file's bytes, memory-mapped (a long flight's log need not fit in memory)."""
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below, after the map
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    with f:
        if os.fstat(f.fileno()).st_size == 0:
            yield b""
            return
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            yield m
