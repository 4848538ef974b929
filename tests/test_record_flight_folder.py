"""The flight folder: layout, preflight checks, and secrets that never reach a file."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from gcs.record.errors import RecordingError
from gcs.record.flight_folder import FlightFolder, check_writable
from gcs.record.redact import REDACTED, redact_signing
from tests.test_record_helpers import encoder, heartbeat, random_tick, setup_signing

MISSION = Path(__file__).parent.parent / "mission_configs" / "missions" / "indoor-px4.yaml"
KEY = "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08"


def test_layout_and_exact_copies(tmp_path: Path) -> None:
    qt = tmp_path / "table.yaml"
    qt.write_bytes(b"fileversion: 1\n# a comment kept verbatim\nq: [[1, 2]]\n")
    with FlightFolder.create(tmp_path / "flights", "indoor px4/test", t_wall=1_765_000_000.0) as ff:
        assert ff.path.parent == tmp_path / "flights"
        assert ff.path.name == "20251206T054640Z-indoor-px4-test"
        ff.copy_mission(MISSION)
        ff.copy_qtable(qt)
        ff.open_tlog().write(heartbeat(encoder(1)), 1_765_000_000.0)
        ff.open_controller_log(["alpha", "bravo", "charlie"]).write_tick(
            random_tick(np.random.default_rng(0), 0.0, 3)
        )
        ff.events.write("alpha", "failsafe: link lost\nsecond line")
        ff.write_summary({"duration_s": 12.5, "vehicles": {"alpha": {"min_sep_m": 0.8}}})
    assert (ff.path / "mission.yaml").read_bytes() == MISSION.read_bytes()
    assert (ff.path / "qtable.yaml").read_bytes() == qt.read_bytes()
    assert sorted(p.name for p in ff.path.iterdir()) == sorted(
        [
            "mavlink.tlog",
            "controller.log",
            "mission.yaml",
            "qtable.yaml",
            "events.log",
            "summary.json",
            "summary.txt",
        ]
    )
    assert (
        json.loads((ff.path / "summary.json").read_text())["vehicles"]["alpha"]["min_sep_m"] == 0.8
    )
    assert "min_sep_m: 0.8" in (ff.path / "summary.txt").read_text()
    (line,) = (ff.path / "events.log").read_text().splitlines()
    assert line.endswith("alpha failsafe: link lost second line")
    # Two flights in the same second get two folders.
    again = FlightFolder.create(tmp_path / "flights", "indoor px4/test", t_wall=1_765_000_000.0)
    again.close()
    assert again.path != ff.path and again.path.is_dir()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_folder_is_reported_before_takeoff(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(RecordingError, match=f"{ro}.*not writable"):
            check_writable(ro)
        with pytest.raises(RecordingError, match=f"{ro / 'flights'}.*cannot create"):
            FlightFolder.create(ro / "flights", "m")
    finally:
        ro.chmod(0o700)


def test_a_file_in_the_way_is_reported(tmp_path: Path) -> None:
    (tmp_path / "flights").write_text("x")
    with pytest.raises(RecordingError, match="flights"):
        check_writable(tmp_path / "flights")


def test_nearly_full_disk_is_reported_with_free_space(tmp_path: Path) -> None:
    free = check_writable(tmp_path, 0)
    assert free > 0
    with pytest.raises(
        RecordingError, match=rf"{tmp_path}: only [\d.]+ MiB free, at least [\d.]+ MiB needed"
    ):
        check_writable(tmp_path, free * 4 + 2**40)


def test_signing_key_never_reaches_any_file(tmp_path: Path) -> None:
    text = MISSION.read_text() + f"signing:\n  key: {KEY}  # {KEY}\n  link_id: 3\n"
    mission = tmp_path / "m.yaml"
    mission.write_text(text)
    with FlightFolder.create(tmp_path / "flights", "indoor") as ff:
        ff.copy_mission(mission)
        gcs = encoder(255, 190)
        tlog = ff.open_tlog()
        tlog.tap("out", setup_signing(gcs, 1, bytes.fromhex(KEY)), 1.0)
        tlog.tap("out", heartbeat(gcs, gcs=True), 1.0)
        ff.events.write("gcs", "signing enabled on alpha")
        ff.write_summary({"mission": "indoor"})
    copy = (ff.path / "mission.yaml").read_text()
    assert yaml.safe_load(copy)["signing"] == {"key": REDACTED, "link_id": 3}
    assert yaml.safe_load(copy)["world"] == yaml.safe_load(text)["world"]
    for p in ff.path.iterdir():
        data = p.read_bytes()
        assert KEY.encode() not in data, p
        assert bytes.fromhex(KEY) not in data, p


_secret = st.text(alphabet="abcdefABCDEF0123456789+/=_-", min_size=8, max_size=64)


@given(_secret, st.sampled_from(["block", "flow", "nested", "list"]))
def test_redaction_removes_the_secret_in_any_layout(secret: str, layout: str) -> None:
    if layout == "block":
        text = f"name: x\nsigning:\n  key: '{secret}'\n  other: 1\n"
    elif layout == "flow":
        text = f'name: x\nsigning: {{key: "{secret}", other: 1}}\n'
    elif layout == "nested":
        text = f"vehicles:\n  alpha:\n    signing:\n      key: {secret!r}\n"
    else:
        text = f"links:\n  - signing:\n      secret_key: '{secret}'\n"
    out = redact_signing(text)
    assert secret not in out
    assert REDACTED in yaml.safe_load(out).__repr__()


def test_redaction_leaves_other_keys_alone() -> None:
    text = "key: visible\nsigning:\n  key_file: /etc/gcs/key.bin\n"
    assert redact_signing(text) == text


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc")
def test_a_read_only_filesystem_is_reported_even_to_root() -> None:
    with pytest.raises(RecordingError, match="/proc: flight log folder is not writable"):
        check_writable("/proc")


def test_vehicle_statustext_is_copied_to_events_log(tmp_path: Path) -> None:
    from tests.test_record_helpers import ML, statustext

    with FlightFolder.create(tmp_path, "indoor") as ff:
        ff.copy_mission(MISSION)  # alpha is sysid 1
        tap = ff.open_tlog().tap
        tap(
            "in",
            statustext(encoder(1), ML.MAV_SEVERITY_CRITICAL, "Failsafe enabled: no RC"),
            1_765_000_000.5,
        )
        tap("in", heartbeat(encoder(2)), 1_765_000_001.0)
        tap("in", statustext(encoder(42), ML.MAV_SEVERITY_INFO, "hello"), 1_765_000_002.0)
    lines = (ff.path / "events.log").read_text().splitlines()
    assert lines == [
        "1765000000.500000 alpha STATUSTEXT CRITICAL: Failsafe enabled: no RC",
        "1765000002.000000 sys42 STATUSTEXT INFO: hello",
    ]
    assert ff.tlog is not None and ff.tlog.records == 3 and ff.tlog.listener_errors == 0
