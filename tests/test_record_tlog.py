"""The tlog writer and readers: pymavlink reads what we write; crashes and secrets are handled."""

from __future__ import annotations

import struct
import tempfile
import threading
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.record.mavframe import parse_header, split_frames
from gcs.record.tlog import TlogScan, TlogWriter, read_tlog, read_tlog_raw
from tests.test_record_helpers import (
    ML,
    encoder,
    heartbeat,
    local_position,
    setpoint,
    setup_signing,
    statustext,
    sys_status,
)

T0 = 1_765_000_000.0


def _write_fleet(
    path: Path, sysids: tuple[int, ...] = (1, 2, 3), steps: int = 20
) -> Counter[tuple[int, str]]:
    """Vehicles' telemetry plus GCS setpoints; returns the expected (sysid, type) counts."""
    vehicles = {s: encoder(s) for s in sysids}
    gcs = encoder(255, 190)
    expected: Counter[tuple[int, str]] = Counter()
    with TlogWriter(path) as w:
        for k in range(steps):
            t = T0 + 0.1 * k
            for s, mav in vehicles.items():
                packets = [("HEARTBEAT", heartbeat(mav))] if k % 10 == 0 else []
                packets.append(
                    (
                        "LOCAL_POSITION_NED",
                        local_position(mav, 100 * k, np.array([s, k, -1.0]), np.zeros(3)),
                    )
                )
                packets.append(("SYS_STATUS", sys_status(mav, 16000 - k, 90)))
                packets.append(
                    (
                        "SET_POSITION_TARGET_LOCAL_NED",
                        setpoint(gcs, s, 100 * k, np.array([0.1, 0, 0])),
                    )
                )
                for name, raw in packets:
                    assert w.write(raw, t)
                    sender = 255 if name.startswith("SET_") else s
                    expected[(sender, name)] += 1
    return expected


def _mavlogdump(path: Path) -> list[tuple[float, object]]:
    """Read the way mavlogdump.py does: mavlink_connection on the file, recv_match to the end."""
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (m := conn.recv_match(blocking=False)) is not None:
        if m.get_type() != "BAD_DATA":
            out.append((m._timestamp, m))
    conn.close()
    return out


@pytest.mark.parametrize("reader", [_mavlogdump, read_tlog])
def test_pymavlink_reads_every_message_of_every_vehicle(tmp_path: Path, reader: Any) -> None:
    path = tmp_path / "f.tlog"
    expected = _write_fleet(path)
    got: Counter[tuple[int, str]] = Counter()
    times = []
    for t, msg in reader(path):
        got[(msg.get_srcSystem(), msg.get_type())] += 1
        times.append(t)
    assert got == expected
    assert times == sorted(times) and times[0] == pytest.approx(T0, abs=1e-6)


def test_raw_reader_agrees_with_pymavlink(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    _write_fleet(path)
    a = [(t, m.get_type(), m.get_srcSystem()) for t, m in read_tlog(path)]
    scan = TlogScan()
    b = [(r.t, r.msg.get_type(), r.msg.get_srcSystem()) for r in read_tlog_raw(path, scan)]
    assert a == b
    assert scan.truncated_bytes == 0 and scan.skipped_bytes == 0


def test_truncated_mid_record_reads_up_to_last_whole_record(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    _write_fleet(path, steps=5)
    data = path.read_bytes()
    whole = list(read_tlog_raw(path))
    ends = np.cumsum([8 + len(r.raw) for r in whole])
    rng = np.random.default_rng(1)
    for cut in rng.integers(1, len(data), size=40):
        cut_path = tmp_path / "cut.tlog"
        cut_path.write_bytes(data[:cut])
        scan = TlogScan()
        got = list(read_tlog_raw(cut_path, scan))
        n_whole = int(np.searchsorted(ends, cut, side="right"))
        assert [r.raw for r in got] == [r.raw for r in whole[:n_whole]]
        assert scan.truncated_bytes == cut - (ends[n_whole - 1] if n_whole else 0)
        # pymavlink copes with the cut too, and never reports more than the whole records.
        assert len(list(read_tlog(cut_path))) == n_whole


def test_setup_signing_is_refused_and_key_absent(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    key = bytes(range(100, 132))
    gcs = encoder(255, 190)
    w = TlogWriter(path)
    assert w.write(heartbeat(gcs, gcs=True), T0)
    assert not w.write(setup_signing(gcs, 1, key), T0)
    # Hidden behind a legitimate frame in one buffer: still refused.
    assert not w.write(heartbeat(gcs, gcs=True) + setup_signing(gcs, 1, key), T0)
    w.tap("out", setup_signing(gcs, 2, key), T0)
    w.close()
    w.close()  # idempotent
    assert w.refused_signing == 3 and w.records == 1
    assert key not in path.read_bytes()
    assert [m.get_type() for _, m in read_tlog(path)] == ["HEARTBEAT"]


def test_malformed_buffers_are_refused(tmp_path: Path) -> None:
    gcs = encoder(255, 190)
    hb = heartbeat(gcs, gcs=True)
    with TlogWriter(tmp_path / "f.tlog") as w:
        assert not w.write(b"")
        assert not w.write(hb[:-1])
        assert not w.write(b"hello")
        assert w.write(hb + hb)
    assert w.refused_malformed == 3


def test_concurrent_writers_never_interleave_records(tmp_path: Path) -> None:
    path = tmp_path / "f.tlog"
    w = TlogWriter(path)

    def run(sysid: int) -> None:
        mav = encoder(sysid)
        for k in range(300):
            w.tap("in", statustext(mav, ML.MAV_SEVERITY_INFO, f"v{sysid} {k}"), T0 + k * 1e-3)

    threads = [threading.Thread(target=run, args=(s,)) for s in (1, 2, 3, 4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    w.close()
    scan = TlogScan()
    per: dict[int, list[int]] = {}
    for r in read_tlog_raw(path, scan):
        per.setdefault(r.msg.get_srcSystem(), []).append(int(r.msg.text.split()[1]))
    assert scan.skipped_bytes == 0 and scan.bad_crc == 0
    assert {s: v for s, v in per.items()} == {s: list(range(300)) for s in (1, 2, 3, 4)}


@given(st.lists(st.tuples(st.integers(1, 254), st.text(max_size=40)), min_size=1, max_size=6))
def test_frame_headers_tile_packed_messages(items: list[tuple[int, str]]) -> None:
    buf = b""
    for sysid, text in items:
        mav = encoder(sysid)
        buf += statustext(
            mav, ML.MAV_SEVERITY_INFO, text[:50].encode()[:50].decode(errors="ignore")
        )
    frames = split_frames(buf)
    assert frames is not None
    assert [f.sysid for f in frames] == [s for s, _ in items]
    assert all(f.msgid == ML.MAVLINK_MSG_ID_STATUSTEXT for f in frames)
    assert sum(f.length for f in frames) == len(buf)
    assert split_frames(buf[:-1]) is None
    assert parse_header(b"\x00" + buf) is None


def test_raw_reader_skips_garbage_and_reads_mavlink1(tmp_path: Path) -> None:
    v2 = encoder(7)
    v1 = ML.MAVLink(None, srcSystem=8, srcComponent=1)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    hb1 = bytes(
        v1.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0).pack(
            v1, force_mavlink1=True
        )
    )
    assert hb1[0] == ML.PROTOCOL_MARKER_V1
    good = [heartbeat(v2), hb1, statustext(v2, ML.MAV_SEVERITY_INFO, "after junk"), hb1]
    junk = [b"", b"\xfd\x01\x02garbage\xfe\x00", bytes(range(40)), b""]
    data = b"".join(
        j + struct.pack(">Q", int((T0 + i) * 1e6)) + g
        for i, (g, j) in enumerate(zip(good, junk, strict=True))
    )
    # A record whose frame is damaged: its checksum fails and it is skipped, not trusted.
    bad = bytearray(struct.pack(">Q", int((T0 + 9) * 1e6)) + heartbeat(v2))
    bad[-3] ^= 0x55
    path = tmp_path / "dirty.tlog"
    path.write_bytes(data + bytes(bad) + struct.pack(">Q", int((T0 + 10) * 1e6)) + heartbeat(v2))
    scan = TlogScan()
    got = [(r.msg.get_srcSystem(), r.msg.get_type()) for r in read_tlog_raw(path, scan)]
    assert got == [
        (7, "HEARTBEAT"),
        (8, "HEARTBEAT"),
        (7, "STATUSTEXT"),
        (8, "HEARTBEAT"),
        (7, "HEARTBEAT"),
    ]
    assert scan.skipped_bytes >= sum(map(len, junk)) and scan.bad_crc >= 1


def _packet(kind: str, k: int) -> bytes:
    mav = encoder(1 + k % 3)
    if kind == "position":
        return local_position(mav, 10 * k, np.array([k, 1.0, -2.0]), np.zeros(3))
    if kind == "status":
        return statustext(mav, 4, f"line {k}")
    if kind == "signing":
        return setup_signing(mav, 1, bytes(range(32)))
    if kind == "v1":
        return bytes.fromhex("fe0900010100") + bytes(9) + b"\x00\x00"  # a v1 HEARTBEAT's shape
    good = local_position(mav, 10 * k, np.zeros(3), np.zeros(3))
    return good[:-1] if kind == "short" else good + b"\x00"  # cut short / junk after it


KINDS = st.sampled_from(["position", "status", "signing", "v1", "short", "long"])


@given(st.lists(KINDS, max_size=10), st.floats(0.0, 2e9))
def test_a_datagrams_frames_written_at_once_are_each_written_alone(
    kinds: list[str], t: float
) -> None:
    """``write_frames`` (a link's tap, one datagram at a time) leaves the same bytes, counters
    and listener calls as ``write`` of each frame in turn with the same time."""
    frames = [_packet(kind, k) for k, kind in enumerate(kinds)]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for batch in (False, True):
            heard: list[tuple[int, bytes, float]] = []
            path = Path(tmp) / f"{batch}.tlog"
            listeners = {
                ML.MAVLINK_MSG_ID_STATUSTEXT: lambda h, raw, t, _h=heard: _h.append(
                    (h.sysid, raw, t)
                )
            }
            with TlogWriter(path, listeners=listeners) as w:
                n = w.write_frames(frames, t) if batch else sum(w.write(f, t) for f in frames)
                counts = (n, w.records, w.refused_signing, w.refused_malformed, w.dropped)
            results.append((path.read_bytes(), counts, heard))
    assert results[0] == results[1]
    logged, (n, *_), _ = results[0]
    assert n == sum(k in ("position", "status", "v1") for k in kinds)
    assert bytes(range(32)) not in logged
