"""Ctrl+C in a real ``gcs dry-run`` process: every vehicle lands, the flight log stays whole."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs.record.controller_log import read_controller_log
from tests.flight_helpers import mission_variant

pytestmark = pytest.mark.slow


def _start(tmp_path: Path) -> subprocess.Popen[str]:
    mission = mission_variant(tmp_path)
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "MAVLINK20": "1"}
    cmd = [sys.executable, "-m", "gcs.cli", "dry-run", str(mission), "--speed", "4", "--quiet"]
    cmd += ["--flights", str(tmp_path / "flights")]
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env
    )


def _read_until(proc: subprocess.Popen[str], marker: str, timeout: float) -> list[str]:
    assert proc.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if marker in line:
            return lines
    proc.kill()
    raise AssertionError(f"{marker!r} not seen in time:\n{''.join(lines)}")


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_lands_every_vehicle(tmp_path: Path, presses: int) -> None:
    proc = _start(tmp_path)
    try:
        _read_until(proc, "leader migrating", timeout=60)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        if presses == 2:
            time.sleep(0.2)
            proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "landing every vehicle" in out
    if presses == 2:
        assert "landing in place NOW" in out
    assert "all landed" in out, out
    assert proc.returncode == 1  # an aborted mission is not a completed one
    folder = next((tmp_path / "flights").iterdir())
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["aborted"] == "Ctrl+C"
    assert all(v["landed"] and not v["armed"] for v in summary["vehicles"].values())
    ticks = read_controller_log(folder / "controller.log")
    assert ticks and ticks[-1].t > ticks[0].t
