"""``gcs mocap``: live table against the simulated QTM, exit codes, clear errors."""

from __future__ import annotations

import math
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gcs.cli import main
from gcs.commands.mocap import EXIT_ERROR, EXIT_OK, status_rows
from gcs.config.mocap import MocapConfig
from gcs.pose.mock import MockPoseSource, ScriptPose
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock

MISSION = (
    Path(__file__).resolve().parent.parent / "mission_configs" / "missions" / "indoor-px4.yaml"
)
BODIES3 = {"alpha": "cf1", "bravo": "cf2", "charlie": "cf3"}


def mission_copy(
    tmp_path: Path, mocap: dict[str, Any], ports: list[int] | None = None, indoor: bool = False
) -> Path:
    """The indoor mission with a mocap section, written to ``tmp_path`` (paths made absolute)."""
    data = yaml.safe_load(MISSION.read_text(encoding="utf-8"))
    if data.get("qtable"):
        data["qtable"] = str((MISSION.parent / data["qtable"]).resolve())
    n = len(data["vehicles"])
    fresh = free_udp_ports(2 * n)  # one call, so the two lists cannot share a port
    ports = ports or fresh[:n]
    local_ports = [p for p in fresh if p not in ports][:n]
    for k, veh in enumerate(data["vehicles"].values()):
        # Free ports at both ends: the simulator must not take PX4 SITL's 14580+i.
        veh["link"] = f"udpin:127.0.0.1:{ports[k]}"
        # a copy: the YAML anchor (&sim / *sim) makes every vehicle share one dict
        veh["sim"] = {**veh.get("sim", {}), "local_port": local_ports[k]}
        if indoor:
            veh.setdefault("sim", {})["indoor"] = True
    data["mocap"] = mocap
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def mocap_file(tmp_path: Path, extra: str = "") -> Path:
    p = tmp_path / "lab.yaml"
    p.write_text(
        "fileversion: 1\nmocap:\n  system: qualisys\n  host: 127.0.0.1\n"
        f"  bodies: {{alpha: cf1, bravo: cf2}}\n{extra}",
        encoding="utf-8",
    )
    return p


def test_simulated_server_shows_every_body_fresh(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(["mocap", str(mocap_file(tmp_path)), "--simulate", "--duration", "0.4"])
    out = capsys.readouterr().out
    assert status == EXIT_OK
    for word in ("cf1", "alpha", "cf2", "bravo", "fresh"):
        assert word in out


def test_simulated_motive_shows_every_body_fresh(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lab = tmp_path / "optitrack.yaml"
    lab.write_text(
        "fileversion: 1\nmocap:\n  system: optitrack\n  up_axis: y\n"
        "  bodies: {alpha: cf1, bravo: cf2}\n",
        encoding="utf-8",
    )
    status = main(["mocap", str(lab), "--simulate", "--duration", "0.6"])
    out = capsys.readouterr().out
    assert status == EXIT_OK
    assert "mocap optitrack 127.0.0.1:" in out  # read through the NatNet client
    for word in ("cf1", "alpha", "cf2", "bravo", "fresh"):
        assert word in out


def test_mission_with_mocap_section_uses_the_start_positions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = mission_copy(tmp_path, {"system": "qualisys", "bodies": BODIES3})
    status = main(["mocap", str(mission), "--simulate", "--duration", "0.4"])
    out = capsys.readouterr().out
    assert status == EXIT_OK
    from gcs.config.mission import load_mission

    rows = {line.split()[1]: line.split() for line in out.splitlines() if line.startswith("cf")}
    for name, vehicle in load_mission(mission).vehicles.items():
        north, east, down = (float(v) for v in rows[name][2:5])
        assert (north, east, down) == pytest.approx((*vehicle.start, 0.0), abs=2e-3)


def test_unreachable_server_is_exit_2_naming_host_and_port(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    port = closed_port()
    path = mocap_file(tmp_path, f"  port: {port}\n  connect_timeout_s: 1\n")
    assert main(["mocap", str(path), "--duration", "0.2"]) == EXIT_ERROR
    assert f"127.0.0.1:{port}" in capsys.readouterr().err


def test_forward_without_mission_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = mocap_file(tmp_path)
    assert main(["mocap", str(path), "--simulate", "--forward", "--duration", "0.2"]) == EXIT_ERROR
    assert "--forward needs a mission" in capsys.readouterr().err


def test_mission_body_for_unknown_vehicle_names_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = mission_copy(tmp_path, {"system": "qualisys", "bodies": {"delta": "cf4"}})
    assert main(["mocap", str(mission), "--duration", "0.2"]) == EXIT_ERROR
    assert "mocap.bodies.delta" in capsys.readouterr().err


def test_status_rows_tell_fresh_stale_frozen_and_missing() -> None:
    clock = ManualClock()
    cfg = MocapConfig(
        system="qualisys",
        bodies={"alpha": "a", "bravo": "b", "charlie": "c", "delta": "d"},
        stale_after_s=0.2,
        frozen_after_s=0.3,
    )

    def script(t: float) -> dict[str, ScriptPose]:
        poses: dict[str, ScriptPose] = {
            "alpha": (np.array([t, 0.0, -1.0]), None),
            "charlie": (np.array([0.0, 0.0, -1.0]), None),  # bit-identical every frame
        }
        if t < 0.5:
            poses["bravo"] = (np.array([0.0, t, -1.0]), None)
        return poses

    src = MockPoseSource(cfg.bodies.keys(), script, clock, rate_hz=50, frozen_after=0.3)
    for _ in range(50):
        clock.advance(0.02)
        src.tick()
    states = {r[1]: r[9] for r in status_rows(src, cfg, clock.now())}
    assert states == {"alpha": "fresh", "bravo": "STALE", "charlie": "FROZEN", "delta": "missing"}


def test_forward_feeds_the_simulated_indoor_vehicles(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gcs.config.mission import load_mission
    from gcs.mission.dry_run_fleet import mission_fleet
    from spacetime.clock import ScaledClock

    mocap = {"system": "qualisys", "bodies": BODIES3}
    path = mission_copy(tmp_path, mocap, ports=free_udp_ports(3), indoor=True)
    with mission_fleet(load_mission(path), clock=ScaledClock(1.0)) as fleet:
        for name in ("alpha", "bravo", "charlie"):
            fleet[name].set_param("EKF2_EV_CTRL", 11)
        status = main(["mocap", str(path), "--simulate", "--forward", "--duration", "0.6"])
        assert status == EXIT_OK
        # Each simulated autopilot fused external vision (its last EV time is set).
        assert all(math.isfinite(fleet[n].vehicle.ev_time) for n in ("alpha", "bravo", "charlie"))
    out = capsys.readouterr().out
    assert "forwarding" in out and "sent" in out
    assert "TIMESYNC round trip" in out  # each forwarding link's share of the delay, shown
