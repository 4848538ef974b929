"""A recorded flight against the simulator: the tlog of real link traffic, signed, 3 vehicles.

The link layer taps every packet both ways into a flight folder's tlog while the GCS gives the
vehicles the signing key and streams setpoints. pymavlink must read the tlog with the expected
message types from every vehicle and from the GCS, and no file may hold the key.
"""

from __future__ import annotations

import asyncio
from collections import Counter
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs.config.signing import SigningConfig
from gcs.link import GCS_SYSID, LinkManager
from gcs.record.flight_folder import FlightFolder
from gcs.record.mavframe import parse_header
from gcs.record.tlog import read_tlog_raw
from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import free_udp_ports
from spacetime.clock import ScaledClock

pytestmark = pytest.mark.slow
ML = mavutil.mavlink
KEY = "3c1f0e0d4b5a69788796a5b4c3d2e1f00f1e2d3c4b5a69788796a5b4c3d2e1f0"
SETPOINT_HZ = 20.0
N_SETPOINTS = 30


def test_flight_tlog_from_the_link_layer(tmp_path: Path) -> None:
    gcs_port, *local = free_udp_ports(4)
    url = f"udpin:127.0.0.1:{gcs_port}"
    sim = [VehicleSim(local_port=p) for p in local]
    specs = [
        VehicleSpec("alpha", "px4", 1, url, (0.0, 0.0), sim[0]),
        VehicleSpec("bravo", "px4", 2, url, (0.0, 1.5), sim[1]),
        VehicleSpec("charlie", "ardupilot", 3, url, (1.5, 0.0), sim[2]),
    ]
    mission = tmp_path / "mission.yaml"
    vehicles = "".join(
        f"  {s.name}: {{autopilot: {s.autopilot}, link: '{url}', sysid: {s.sysid}}}\n"
        for s in specs
    )
    mission.write_text(
        f"fileversion: 1\nname: sitl-record\nvehicles:\n{vehicles}signing:\n  key: {KEY}\n  setup_vehicles: true\n"
    )
    clock = ScaledClock(8.0)
    folder = FlightFolder.start(
        mission, "sitl-record", [s.name for s in specs], root=tmp_path / "flights"
    )
    assert folder.tlog is not None

    async def fly() -> None:
        mgr = LinkManager(clock)
        for s in specs:
            mgr.add_vehicle(s.name, s.link, s.sysid, s.autopilot)
        assert folder.tlog is not None
        mgr.add_tap(folder.tlog.tap)
        async with mgr:
            await mgr.wait_connected(10)
            mgr.start_signing(SigningConfig(key=KEY, setup_vehicles=True, accept_unsigned=True))
            for _ in range(N_SETPOINTS):
                for v in mgr.vehicles.values():
                    v.send_velocity((0.0, 0.0, 0.0))
                await clock.sleep(1.0 / SETPOINT_HZ)

    with Fleet(specs, clock=clock):
        asyncio.run(asyncio.wait_for(fly(), timeout=30))
    summary = folder.finish({"outcome": "test"})

    conn = mavutil.mavlink_connection(str(folder.tlog_path))  # the way mavlogdump.py reads
    types: Counter[tuple[int, str]] = Counter()
    targets: Counter[int] = Counter()
    while (m := conn.recv_match(blocking=False)) is not None:
        if m.get_type() == "BAD_DATA":
            continue
        types[(m.get_srcSystem(), m.get_type())] += 1
        if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            targets[m.target_system] += 1
    conn.close()
    for sysid in (1, 2, 3):
        assert types[(sysid, "HEARTBEAT")] > 0, f"no HEARTBEAT from vehicle {sysid}"
        assert types[(sysid, "LOCAL_POSITION_NED")] + types[(sysid, "GLOBAL_POSITION_INT")] > 0
        assert targets[sysid] == N_SETPOINTS  # the tap sees every packet sent
    assert types[(GCS_SYSID, "HEARTBEAT")] > 0
    assert not any(name == "SETUP_SIGNING" for _, name in types)
    # The GCS's signed traffic is recorded as it went over the wire, signature included.
    signed = [r for r in read_tlog_raw(folder.tlog_path) if r.raw[2] & ML.MAVLINK_IFLAG_SIGNED]
    assert signed and all(r.msg.get_srcSystem() == GCS_SYSID for r in signed)
    assert all(parse_header(r.raw).length == len(r.raw) for r in signed)  # type: ignore[union-attr]
    assert summary["recording"]["tlog_dropped"] == 0 and "errors" not in summary["recording"]
    assert summary["recording"]["tlog_records"] == sum(types.values())
    for name in ("alpha", "bravo", "charlie"):
        # The loop sleeps 1/SETPOINT_HZ between setpoints, so it can only be slower than that.
        assert 0.3 * SETPOINT_HZ < summary["link"][name]["setpoint_rate_hz"] <= 1.05 * SETPOINT_HZ
    for p in folder.path.iterdir():
        data = p.read_bytes()
        assert KEY.encode() not in data and bytes.fromhex(KEY) not in data, p
