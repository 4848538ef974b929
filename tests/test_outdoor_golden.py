"""Real-firmware recordings placed in the mission frame: the three vehicles at their true offsets.

The recordings (``<clone>/../shared/golden``, see its README) come from three PX4 v1.16 SIH and
three ArduCopter 4.7 SITL instances standing 0.00005 deg of longitude apart (3.8 m and 4.5 m):
each one's LOCAL_POSITION_NED starts near (0, 0) at its own EKF origin. Every packet of each
``connect-vehicle-N.tlog`` is sent over UDP into the GCS's link layer; the pose source places the
vehicle through the origin it reported, and the result must land within 0.3 m of where the
README says the vehicle stood.
"""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil

from gcs.config.mission import MissionConfig
from gcs.geo import Geodetic, geodetic_to_ned
from gcs.link import LinkManager
from gcs.link.vehicle_state import VehicleState
from gcs.pose.mavlink_source import MavlinkPoseSource
from gcs.pose.mission_frames import MissionFrames
from gcs.record.replay import ReplayParams, analyse, load_flight, mission_frame_site, placed_poses
from sitl.testing import free_udp_ports
from spacetime.clock import RealClock

GOLDEN = Path(__file__).resolve().parents[1].parent / "shared" / "golden"
TOLERANCE_M = 0.3
LON_STEP_DEG = 0.00005

# README: where instance i (MAV_SYS_ID i + 1) stood
FIRMWARES = {
    "px4": ("px4-1.16.0-sih", Geodetic(47.397742, 8.545594, 488.0)),
    "ardupilot": ("ardupilot-copter-4.7.0-dev-sitl", Geodetic(-35.363261, 149.165230, 584.0)),
}
NAMES = ("alpha", "bravo", "charlie")

pytestmark = pytest.mark.skipif(
    not GOLDEN.is_dir(),
    reason=f"the real-firmware recordings are not here ({GOLDEN}: the shared folder beside "
    "the clone)",
)


def true_home(firmware: str, index: int) -> Geodetic:
    h = FIRMWARES[firmware][1]
    return Geodetic(h.lat_deg, h.lon_deg + LON_STEP_DEG * index, h.alt_amsl_m)


def recording(firmware: str, name: str) -> Path:
    path = GOLDEN / FIRMWARES[firmware][0] / name
    if not path.is_file():
        pytest.skip(f"recording {path} is missing")
    return path


def packets(path: Path) -> list[tuple[str, bytes, Any]]:
    """(type, raw MAVLink 2 packet, decoded message) of every record of a .tlog."""
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while (msg := conn.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            out.append((msg.get_type(), bytes(msg.get_msgbuf()), msg))
    conn.close()
    return out


def mission(firmware: str, ports: list[int]) -> MissionConfig:
    site = FIRMWARES[firmware][1]
    data = {
        "fileversion": 1,
        "name": f"golden-{firmware}",
        "site": {
            "kind": "outdoor",
            "lat_deg": site.lat_deg,
            "lon_deg": site.lon_deg,
            "alt_amsl_m": site.alt_amsl_m,
        },
        "world": {
            "arena": {"north": [-20, 20], "east": [-20, 20], "ceiling": 10},
            "path": {"waypoints": [[0, 0], [10, 0]], "speed": 1.0},
        },
        "vehicles": {
            n: {
                "autopilot": firmware,
                "link": f"udpin:127.0.0.1:{ports[i]}",
                "sysid": i + 1,
                "start": [0.0, 0.0],
            }
            for i, n in enumerate(NAMES)
        },
    }
    return MissionConfig.model_validate(data)


async def _replay(firmware: str) -> dict[str, np.ndarray]:
    """Every recording through the link layer and the pose source: the median pose of each."""
    ports = free_udp_ports(3)
    m = mission(firmware, ports)
    clock = RealClock()
    manager = LinkManager.from_mission(m, clock, heartbeat_hz=0)
    frames = MissionFrames(m)
    poses: dict[str, list[np.ndarray]] = {n: [] for n in NAMES}
    await manager.open()
    try:
        source = MavlinkPoseSource(manager, clock, frames=frames)
        await source.start()
        source.on_pose(lambda name, s: poses[name].append(s.position_ned))
        sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for i, name in enumerate(NAMES):
                state = manager.vehicle(name).state
                recs = packets(recording(firmware, f"connect-vehicle-{i + 1}.tlog"))
                # The GCS hears a vehicle's HEARTBEAT before it asks for the origin (the link
                # pins the vehicle's address on it): the recording's first one goes first.
                recs = [next(r for r in recs if r[0] == "HEARTBEAT"), *recs]
                for k, (_, raw, _) in enumerate(recs):
                    sender.sendto(raw, ("127.0.0.1", ports[i]))
                    if k % 20 == 0:
                        await asyncio.sleep(0.001)  # let the link read
                        if frames.frame(name) is None and state.origin is not None:
                            frames.learn(name, state)  # what the runner does at connect time
                await asyncio.sleep(0.05)
        finally:
            sender.close()
        await source.stop()
    finally:
        await manager.close()
    out = {}
    for n in NAMES:
        assert len(poses[n]) > 50, f"{n}: only {len(poses[n])} poses came through the link layer"
        out[n] = np.median(np.array(poses[n]), axis=0)
    return out


@pytest.mark.parametrize("firmware", sorted(FIRMWARES))
def test_recorded_vehicles_land_at_their_true_offsets(firmware: str) -> None:
    got = asyncio.run(_replay(firmware))
    site = FIRMWARES[firmware][1]
    truth = {n: geodetic_to_ned(true_home(firmware, i), site) for i, n in enumerate(NAMES)}
    errors = {n: float(np.linalg.norm(got[n][:2] - truth[n][:2])) for n in NAMES}
    print(f"{firmware}: horizontal error vs the README's homes, m: {errors}")
    for n in NAMES:
        assert errors[n] <= TOLERANCE_M, (n, got[n], truth[n])
    # and the offsets between vehicles (what separation and formation see)
    for a, b in (("alpha", "bravo"), ("bravo", "charlie"), ("alpha", "charlie")):
        d_true = truth[b][:2] - truth[a][:2]
        d_got = got[b][:2] - got[a][:2]
        err = float(np.linalg.norm(d_got - d_true))
        print(
            f"{firmware}: {a}->{b} offset {d_got.round(3)} m, true {d_true.round(3)}, error {err:.3f} m"
        )
        assert err <= TOLERANCE_M, (a, b, d_got, d_true)
    # the local frames really do all start near (0, 0): without the origins they would coincide
    assert np.linalg.norm(truth["charlie"][:2] - truth["alpha"][:2]) > 7.0


@pytest.mark.parametrize("firmware", sorted(FIRMWARES))
def test_a_recorded_flight_never_looks_like_an_origin_change(firmware: str) -> None:
    """PX4 sets a new home at arming and again after takeoff: the frame it implies is the same,
    so the watch must stay quiet through a whole real flight (and then catch a real move)."""
    path = recording(firmware, "flight-one-vehicle.tlog")
    m = mission(firmware, [14540, 14541, 14542])
    frames = MissionFrames(m)
    st = VehicleState(name="alpha", sysid=1)
    homes = set()
    learnt_at = None
    for t, (mtype, _, msg) in enumerate(packets(path)):
        if msg.get_srcSystem() != 1:
            continue
        st.handle(msg, float(t))
        if mtype == "HOME_POSITION":
            homes.add((msg.latitude, msg.longitude, msg.altitude))
        if frames.frame("alpha") is None:
            if frames.learn("alpha", st) is not None:
                learnt_at = t
            continue
        assert frames.watch("alpha", st, float(t)) is None, (t, mtype, frames.moved("alpha"))
    assert learnt_at is not None
    if firmware == "px4":
        assert len(homes) >= 2, "the recording should hold PX4's new home at arming"
    # the same vehicle, its origin then moved 5 m north by someone else: caught
    frame = frames.frame("alpha")
    assert frame is not None and frame.origin is not None
    o = frame.origin
    fake = mavutil.mavlink.MAVLink_gps_global_origin_message(
        round((o.lat_deg + 5.0 / 111_000) * 1e7),
        round(o.lon_deg * 1e7),
        round(o.alt_amsl_m * 1e3),
        0,
    )
    st.handle(fake, 1e9)
    move = frames.watch("alpha", st, 1e9)
    assert move is not None and "moved" in move.reason


@pytest.mark.parametrize("firmware", sorted(FIRMWARES))
def test_replay_of_a_recorded_swarm_keeps_its_layout(firmware: str) -> None:
    """``gcs replay`` of a bare real three-vehicle .tlog: each vehicle placed through the origin
    it told, so they stand 0.00005 deg of longitude apart, not on top of each other."""
    flight = load_flight(recording(firmware, "flight-three-vehicles.tlog"))
    rp = analyse(flight, ReplayParams())
    assert rp.tlog is not None
    site = mission_frame_site(flight, rp.tlog)
    assert site is not None
    first = {}
    for sysid, tr in rp.tlog.vehicles.items():
        t, pos, _ = placed_poses(tr, site)
        if len(t):
            first[sysid] = pos[0]
    assert sorted(first) == [1, 2, 3]
    spacing = geodetic_to_ned(true_home(firmware, 1), true_home(firmware, 0))[1]
    for a, b in ((1, 2), (2, 3)):
        gap = first[b][:2] - first[a][:2]
        assert abs(gap[1] - spacing) < TOLERANCE_M + 0.2 and abs(gap[0]) < TOLERANCE_M, (a, b, gap)
