"""``gcs sitl``: prints endpoints, serves heartbeats, stops cleanly on Ctrl+C, rejects bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest

from gcs.cli import main
from sitl.testing import Gcs, free_udp_ports

pytestmark = pytest.mark.slow


def test_cli_serves_px4_vehicles_and_prints_endpoints(capsys: pytest.CaptureFixture[str]) -> None:
    port, src = free_udp_ports(2)
    got: list[object] = []

    gcs = Gcs(f"udpin:127.0.0.1:{port}")  # bound before the vehicles start sending

    def listen() -> None:
        with gcs:
            got.append(gcs.heartbeat_from(1, 30.0))

    t = threading.Thread(target=listen)
    t.start()
    args = ["--vehicles", "2", "--port", str(port), "--local-port", str(src)]
    # Generous on a loaded machine: 3 wall seconds at x4 are 12 heartbeats.
    rc = main(["sitl", *args, "--speed", "4", "--duration", "3"])
    t.join(30)
    out = capsys.readouterr().out
    assert rc == 0
    assert f"v1: px4 sysid 1: UDP 127.0.0.1:{src} -> 127.0.0.1:{port}" in out
    assert f"-> 127.0.0.1:{port + 1}" in out
    assert got and got[0] is not None


def test_cli_rejects_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sitl", "--vehicles", "0"]) == 2
    assert "--vehicles" in capsys.readouterr().err
    assert main(["sitl", "no-such-mission.yaml"]) == 2
    assert "no-such-mission.yaml" in capsys.readouterr().err


def test_cli_stops_cleanly_on_ctrl_c() -> None:
    port, src = free_udp_ports(2)
    env = dict(os.environ, MAVLINK20="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--port", str(port), "--local-port", str(src)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        for _ in range(5):
            line = proc.stdout.readline()
            if "Ctrl+C" in line:
                break
        else:
            pytest.fail("no ready line")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=5) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
