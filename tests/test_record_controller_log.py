"""The controller log: bit-for-bit round trip, clean stop at a torn record, TickRecord checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gcs.record.controller_log import ControllerLogWriter, load_controller_log, read_controller_log
from gcs.record.errors import RecordingError
from gcs.record.records import TickRecord
from tests.test_record_helpers import random_tick

NAMES = ("alpha", "bravo", "charlie")
any_f64 = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)


@st.composite
def ticks(draw: st.DrawFn, n: int = 3) -> TickRecord:
    arr = hnp.arrays(np.float64, (n, 3), elements=any_f64)
    return TickRecord(
        t=draw(any_f64),
        positions=draw(arr),
        velocities=draw(arr),
        active=draw(hnp.arrays(np.bool_, (n,))),
        leader=draw(hnp.arrays(np.float64, (3,), elements=any_f64)),
        state=draw(st.integers(-1, 4)),
        action=draw(st.integers(-1, 10)),
        k_coh=draw(any_f64),
        k_rep=draw(any_f64),
        commanded=draw(arr),
        sent=draw(arr),
        events=tuple(draw(st.lists(st.text(max_size=30), max_size=3))),
    )


@settings(max_examples=25)  # each example is up to 8 ticks of ~40 arbitrary float64s
@given(st.lists(ticks(), min_size=1, max_size=8))
def test_round_trip_is_bit_for_bit(
    tmp_path_factory: pytest.TempPathFactory, recs: list[TickRecord]
) -> None:
    path = tmp_path_factory.mktemp("cl") / "controller.log"
    with ControllerLogWriter(path, NAMES) as w:
        for r in recs:
            w.write_tick(r)
    log = load_controller_log(path)
    assert log.vehicle_names == NAMES and log.torn_bytes == 0
    assert list(log.ticks) == recs
    for a, b in zip(log.ticks, recs, strict=True):
        assert a.sent.tobytes() == b.sent.tobytes() and a.k_rep.hex() == b.k_rep.hex()


def test_truncated_log_reads_up_to_last_whole_record(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    recs = [random_tick(rng, 0.02 * k, 3, ("geofence",) if k % 5 == 0 else ()) for k in range(30)]
    path = tmp_path / "controller.log"
    with ControllerLogWriter(path, NAMES) as w:
        sizes = []
        for r in recs:
            before = w._out.bytes_written + len(w._out._buf)
            w.write_tick(r)
            sizes.append(w._out.bytes_written + len(w._out._buf) - before)
    data = path.read_bytes()
    header_len = len(data) - sum(sizes)
    ends = header_len + np.cumsum(sizes)
    for cut in rng.integers(header_len, len(data), size=40):
        p = tmp_path / "cut.log"
        p.write_bytes(data[:cut])
        n_whole = int(np.searchsorted(ends, cut, side="right"))
        assert read_controller_log(p) == recs[:n_whole]
    # A torn (not just short) last record fails its CRC and is dropped.
    torn = bytearray(data)
    torn[-10] ^= 0xFF
    p.write_bytes(bytes(torn))
    log = load_controller_log(p)
    assert list(log.ticks) == recs[:-1] and log.torn_bytes == sizes[-1]


def test_bad_files_name_the_problem(tmp_path: Path) -> None:
    p = tmp_path / "x.log"
    p.write_bytes(b"not a log\n")
    with pytest.raises(RecordingError, match="not a controller log"):
        read_controller_log(p)
    with pytest.raises(RecordingError, match="cannot read"):
        read_controller_log(tmp_path / "missing.log")
    with ControllerLogWriter(p, NAMES) as w, pytest.raises(ValueError, match="2 vehicles"):
        w.write_tick(random_tick(np.random.default_rng(0), 0.0, 2))


def test_tick_record_checks_shapes_and_is_immutable() -> None:
    rng = np.random.default_rng(0)
    r = random_tick(rng, 0.0, 3)
    with pytest.raises(ValueError, match="sent"):
        TickRecord(**{**r.__dict__, "sent": np.zeros((2, 3))})
    with pytest.raises(ValueError, match="active"):
        TickRecord(**{**r.__dict__, "active": np.ones(3)})
    with pytest.raises(ValueError, match="leader"):
        TickRecord(**{**r.__dict__, "leader": np.zeros(2)})
    with pytest.raises(ValueError):
        r.positions[0, 0] = 1.0
    # Bitwise equality: -0.0 differs from 0.0, the same NaN equals itself.
    z = TickRecord(**{**r.__dict__, "k_coh": 0.0})
    assert z != TickRecord(**{**r.__dict__, "k_coh": -0.0})
    assert TickRecord(**{**r.__dict__, "k_coh": float("nan")}) == TickRecord(
        **{**r.__dict__, "k_coh": float("nan")}
    )


@given(st.integers(1, 40), st.integers(1, 20))
def test_disk_estimate_matches_the_record_size(n: int, k: int) -> None:
    from gcs.record import flight_folder as ff
    from gcs.record.controller_log import encode_tick

    rec = random_tick(np.random.default_rng(n), 0.0, n)
    assert len(encode_tick(rec)) == ff._TICK_BYTES_FIXED + n * ff._TICK_BYTES_PER_VEHICLE
    ctl_only = (
        ff.required_bytes(n, 50.0, k, margin=1.0)
        - n * (ff._TLOG_TELEMETRY_BYTES_S + 50 * ff._TLOG_SETPOINT_BYTES) * k
    )
    assert ctl_only == 50 * k * len(encode_tick(rec))


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_disk_that_fills_mid_flight_drops_ticks_without_raising(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    import os

    with pytest.raises(RecordingError, match="/dev/full: cannot write"):
        ControllerLogWriter("/dev/full", NAMES)  # full before takeoff: refused
    rng = np.random.default_rng(3)
    recs = [random_tick(rng, 0.02 * k, 3) for k in range(10)]
    path = tmp_path / "controller.log"
    w = ControllerLogWriter(path, NAMES)
    for r in recs[:4]:
        assert w.write_tick(r)
    w.flush()
    full = os.open("/dev/full", os.O_WRONLY)
    saved = os.dup(w._out._fd)
    os.dup2(full, w._out._fd)  # from now on every write hits a full disk
    try:
        assert w.write_tick(recs[4])  # buffered
        w.flush()  # the kernel says ENOSPC
        assert w.error is not None
        assert [w.write_tick(r) for r in recs[5:]] == [False] * 5
        assert w.dropped == 5
        assert "write failed" in caplog.text and str(path) in caplog.text
    finally:
        os.dup2(saved, w._out._fd)
        os.close(saved)
        os.close(full)
        w.close()
    assert read_controller_log(path) == recs[:4]
