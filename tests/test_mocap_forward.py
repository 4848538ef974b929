"""Forwarding: each vehicle's pose to that vehicle only, bounded rate, right fields, real UDP."""

from __future__ import annotations

import asyncio
import math
import socket
import time
from collections.abc import Mapping

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from gcs.config.mocap import MocapConfig, Origin
from gcs.mocap.forward import PoseForwarder, covariance_21
from gcs.mocap.source import MocapPoseSource
from gcs.pose.mock import MockPoseSource, ScriptPose
from sitl.mocap_server import QtmServer
from spacetime.clock import ManualClock, RealClock
from spacetime.frames import quat_to_euler_rpy

HOST = "127.0.0.1"
VEHICLES = ["alpha", "bravo", "charlie"]
SYSIDS = {"alpha": 1, "bravo": 2, "charlie": 3}
WALL_ORIGIN = 1_700_000_000.0


def quat_of(vehicle: str) -> np.ndarray:
    q = pose_of(vehicle, 0.0)[1]
    assert q is not None
    return q


def pose_of(vehicle: str, t: float) -> ScriptPose:
    k = VEHICLES.index(vehicle)
    yaw = 0.3 * k - 0.4
    return (
        np.array([k + 0.1 * t, -k, -1.0 - 0.01 * k]),
        np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]),
    )


class Capture:
    def __init__(self) -> None:
        self.sent: list[tuple[str, mavlink.MAVLink_message]] = []

    def __call__(self, vehicle: str, msg: mavlink.MAVLink_message) -> None:
        self.sent.append((vehicle, msg))

    def of(self, vehicle: str, kind: str) -> list[mavlink.MAVLink_message]:
        return [m for v, m in self.sent if v == vehicle and m.get_type() == kind]


def mock_fleet(
    clock: ManualClock, present: Mapping[str, bool] | None = None
) -> tuple[MockPoseSource, dict[str, bool]]:
    alive = dict.fromkeys(VEHICLES, True) if present is None else dict(present)

    def script(t: float) -> dict[str, ScriptPose]:
        return {v: pose_of(v, t) for v in VEHICLES if alive[v]}

    return MockPoseSource(VEHICLES, script, clock, rate_hz=100), alive


def drive(src: MockPoseSource, clock: ManualClock, seconds: float, hz: float = 100.0) -> None:
    for _ in range(round(seconds * hz)):
        clock.advance(1.0 / hz)
        src.tick()


def test_each_vehicle_gets_only_its_own_pose_at_the_configured_rate() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()
    fwd = PoseForwarder(src, cap, clock, rate_hz=50)
    fwd.start()
    drive(src, clock, 2.0)
    for v in VEHICLES:
        msgs = cap.of(v, "ODOMETRY")
        assert 95 <= len(msgs) <= 101  # 50 Hz from a 100 Hz stream, for 2 s
        for m in msgs:
            t = m.time_usec * 1e-6 - WALL_ORIGIN
            np.testing.assert_allclose([m.x, m.y, m.z], pose_of(v, t)[0], atol=1e-4)
    fwd.stop()
    n = len(cap.sent)
    drive(src, clock, 0.5)
    assert len(cap.sent) == n


def test_odometry_fields_follow_px4_external_vision() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()
    PoseForwarder(src, cap, clock, position_std_m=0.01, attitude_std_rad=0.05).start()
    drive(src, clock, 0.1)
    m = cap.of("bravo", "ODOMETRY")[-1]
    assert m.frame_id == mavlink.MAV_FRAME_LOCAL_FRD
    assert m.child_frame_id == mavlink.MAV_FRAME_BODY_FRD
    assert m.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_MOCAP
    np.testing.assert_allclose(m.q, quat_of("bravo"), atol=1e-6)
    assert m.pose_covariance[0] == pytest.approx(1e-4)
    assert m.pose_covariance[20] == pytest.approx(0.0025)
    assert math.isnan(m.vx) and math.isnan(m.velocity_covariance[0])
    # usec is the capture instant in UNIX microseconds on the GCS clock: one of the 100 Hz
    # ticks, not the time of sending.
    usec_rel = m.time_usec - round(WALL_ORIGIN * 1e6)
    assert abs(usec_rel - round(usec_rel, -4)) <= 1  # float rounding of the UNIX time
    assert 0 < usec_rel <= round(clock.now() * 1e6)


def test_vision_position_estimate_carries_euler_angles() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()
    PoseForwarder(src, cap, clock, kind="vision_position_estimate").start()
    drive(src, clock, 0.1)
    m = cap.of("charlie", "VISION_POSITION_ESTIMATE")[-1]
    roll, pitch, yaw = quat_to_euler_rpy(quat_of("charlie"))
    assert (m.roll, m.pitch, m.yaw) == pytest.approx((roll, pitch, yaw), abs=1e-6)
    assert m.covariance[0] == pytest.approx(covariance_21(0.005, 0.02)[0])


def test_stale_pose_is_not_forwarded_and_return_bumps_reset_counter() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, alive = mock_fleet(clock)
    cap = Capture()
    fwd = PoseForwarder(src, cap, clock, stale_after_s=0.2)
    fwd.start()
    drive(src, clock, 0.5)
    before = len(cap.of("alpha", "ODOMETRY"))
    alive["alpha"] = False
    drive(src, clock, 0.5)
    assert len(cap.of("alpha", "ODOMETRY")) == before
    assert len(cap.of("bravo", "ODOMETRY")) > before  # the others carry on
    alive["alpha"] = True
    drive(src, clock, 0.2)
    after = cap.of("alpha", "ODOMETRY")
    assert len(after) > before
    assert after[-1].reset_counter == after[before - 1].reset_counter + 1
    assert fwd.counts("alpha")[2] == 1
    assert fwd.counts("bravo")[2] == 0


def test_origin_goes_once_to_each_vehicle_addressed_by_sysid() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()
    origin = Origin(lat=47.3977419, lon=8.5455938, alt=488.0)
    PoseForwarder(src, cap, clock, origin=origin, sysids=SYSIDS).start()
    drive(src, clock, 0.5)
    for v in VEHICLES:
        (m,) = cap.of(v, "SET_GPS_GLOBAL_ORIGIN")
        assert m.target_system == SYSIDS[v]
        assert (m.latitude, m.longitude, m.altitude) == (473977419, 85455938, 488000)
    with pytest.raises(ValueError, match="sysids"):
        PoseForwarder(src, cap, clock, origin=origin)


def test_a_failing_link_does_not_starve_the_others() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()

    def send(vehicle: str, msg: mavlink.MAVLink_message) -> None:
        if vehicle == "alpha":
            raise OSError("link down")
        cap(vehicle, msg)

    fwd = PoseForwarder(src, send, clock)
    fwd.start()
    drive(src, clock, 0.2)
    assert fwd.counts("alpha")[:2] == (0, 10)
    assert len(cap.of("bravo", "ODOMETRY")) == 10


def test_messages_survive_a_mavlink2_round_trip() -> None:
    clock = ManualClock(wall_origin=WALL_ORIGIN)
    src, _ = mock_fleet(clock)
    cap = Capture()
    PoseForwarder(src, cap, clock).start()
    drive(src, clock, 0.05)
    encoder = mavlink.MAVLink(
        None, srcSystem=255, srcComponent=mavlink.MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
    )
    decoder = mavlink.MAVLink(None)
    for _, m in cap.sent:
        (back,) = decoder.parse_buffer(m.pack(encoder)) or [None]
        assert back is not None and back.get_type() == m.get_type()
        assert back.x == pytest.approx(m.x)


def free_udp_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind((HOST, 0))
    ports = [int(s.getsockname()[1]) for s in socks]
    for s in socks:
        s.close()
    return ports


def test_qtm_to_autopilots_over_real_udp_each_gets_its_own() -> None:
    """Simulated QTM -> qtm-rt -> source -> forwarder -> pymavlink UDP -> one peer per vehicle."""
    truth = {f"cf{k + 1}": pose_of(v, 0.0) for k, v in enumerate(VEHICLES)}
    bodies = {v: f"cf{k + 1}" for k, v in enumerate(VEHICLES)}
    ports = free_udp_ports(len(VEHICLES))
    peers = {
        v: mavutil.mavlink_connection(f"udpin:{HOST}:{p}", source_system=SYSIDS[v])
        for v, p in zip(VEHICLES, ports, strict=True)
    }
    outs = {
        v: mavutil.mavlink_connection(f"udpout:{HOST}:{p}", source_system=255)
        for v, p in zip(VEHICLES, ports, strict=True)
    }

    def send(vehicle: str, msg: mavlink.MAVLink_message) -> None:
        outs[vehicle].mav.send(msg)

    async def body() -> None:
        clock = RealClock()
        server = QtmServer(lambda: {n: (p, q, 0.0) for n, (p, q) in truth.items()}, list(truth))
        async with server:
            cfg = MocapConfig(
                system="qualisys",
                host=HOST,
                port=server.port,
                bodies=bodies,
                origin=Origin(lat=1.0, lon=2.0, alt=3.0),
            )
            async with MocapPoseSource(cfg, clock) as src:
                fwd = PoseForwarder.from_config(cfg, src, send, clock, sysids=SYSIDS)
                fwd.start()
                await asyncio.sleep(0.4)
                fwd.stop()

    try:
        asyncio.run(body())
        for v, peer in peers.items():
            got: list[mavlink.MAVLink_message] = []
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                m = peer.recv_match(blocking=True, timeout=0.1)
                if m is None:
                    break
                got.append(m)
            odo = [m for m in got if m.get_type() == "ODOMETRY"]
            origin = [m for m in got if m.get_type() == "SET_GPS_GLOBAL_ORIGIN"]
            assert len(odo) >= 10
            assert all(m.get_srcSystem() == 255 for m in got)
            expected = truth[bodies[v]][0]
            for m in odo:
                np.testing.assert_allclose([m.x, m.y, m.z], expected, atol=1e-3)
            assert [m.target_system for m in origin] == [SYSIDS[v]]
    finally:
        for c in [*peers.values(), *outs.values()]:
            c.close()


def test_shared_link_is_refused_naming_vehicles_and_url() -> None:
    from gcs.mocap.forward import check_forwarding_links

    links = {"alpha": "udpin:127.0.0.1:14550", "bravo": "udpin:127.0.0.1:14550", "charlie": "x"}
    with pytest.raises(ValueError, match=r"alpha, bravo share link udpin:127\.0\.0\.1:14550"):
        check_forwarding_links({"alpha": "a", "bravo": "b"}, links, SYSIDS)
    check_forwarding_links({"alpha": "a", "charlie": "c"}, links, SYSIDS)
    with pytest.raises(ValueError, match=r"mocap\.bodies\.delta"):
        check_forwarding_links({"delta": "d"}, links, SYSIDS)
