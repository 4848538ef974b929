"""Fuzzing the wire: 10^5 hostile MAVLink frames at the GCS link layer and at a simulated vehicle.

The frames come from ``sitl.fuzz.HostileFrames`` with a fixed seed, fed in-process (no
sockets carry them: ``Link.receive`` and ``Fleet.receive_bytes`` are the paths a datagram
takes). Each test asserts behaviour, not just survival: nothing raises, the GCS believes no
non-finite pose and routes every packet to the vehicle that sent it, forged ACKs answer no
request, and a flying vehicle stays armed, in its offboard mode, on its hover point and
finite. Frames that once broke something are pinned below as regression cases.
"""

from __future__ import annotations

import asyncio
import math
from collections import Counter
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil

from gcs.link.commands import CommandPolicy, send_command
from gcs.link.connection import Link
from gcs.link.vehicle_state import VehicleState
from sitl.fleet import Fleet, VehicleSpec
from sitl.fuzz import KINDS, HostileFrames, recompute_crc
from sitl.personality_ardupilot import COPTER_MODE_GUIDED
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock, ScaledClock

M = mavutil.mavlink
FRAMES = 100_000
SEED = 20231101
GCS = M.MAVLink(None, srcSystem=255, srcComponent=190)


def packed(msg: Any, sysid: int = 1, compid: int = 1) -> bytes:
    enc = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return bytes(msg.pack(enc))


def _finite_state(s: VehicleState) -> bool:
    ok = True
    if s.position is not None:
        ok &= bool(np.all(np.isfinite(s.position.position)))
        ok &= bool(np.all(np.isfinite(s.position.velocity)))
    if s.attitude is not None:
        ok &= all(math.isfinite(v) for v in (s.attitude.roll, s.attitude.pitch, s.attitude.yaw))
    if s.home is not None:
        ok &= bool(np.all(np.isfinite(s.home.local)))
    return ok


# -- the GCS side ---------------------------------------------------------------------------------
def with_link(body: Callable[[Link], Awaitable[None]]) -> None:
    """Run ``body(link)`` on an open link (a free loopback port nobody sends to)."""

    async def main() -> None:
        (port,) = free_udp_ports(1)
        lk = Link(f"udpin:127.0.0.1:{port}", clock=ScaledClock(1.0), heartbeat_hz=0)
        await lk.open()
        try:
            await body(lk)
        finally:
            await lk.close()

    asyncio.run(main())


# udpin links pin each vehicle's address: the junk comes from the vehicles' own addresses (noise
# on their links, a broken companion behind them), which the pinning cannot sort out, and from
# a stranger's, which it drops unread.
ALPHA_AT, BRAVO_AT, STRANGER_AT = ("127.0.0.1", 41001), ("127.0.0.1", 41002), ("127.0.0.1", 41999)
HEARTBEAT = M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)


def pin(link: Link, sysid: int, addr: tuple[str, int]) -> VehicleState:
    state = link.attach(sysid, {1: "alpha", 2: "bravo"}.get(sysid, f"v{sysid}"))
    link.receive(packed(HEARTBEAT, sysid), addr)
    assert link.peers is not None and link.peers.address.get(sysid) == addr
    return state


# Frames found by this fuzzer that once got through; each must now be dropped.
NAN_POSE = packed(M.MAVLink_local_position_ned_message(1, math.nan, 0.0, -1.0, 0.0, 0.0, 0.0))
INF_POSE = packed(M.MAVLink_local_position_ned_message(1, 0.0, math.inf, -1.0, 0.0, 0.0, 0.0))
NAN_ATTITUDE = packed(M.MAVLink_attitude_message(1, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0))
NAN_REAL_PARAM = packed(
    M.MAVLink_param_value_message(b"COM_OF_LOSS_T", math.nan, M.MAV_PARAM_TYPE_REAL32, 1, 0)
)


@pytest.mark.parametrize(
    "frame",
    [NAN_POSE, INF_POSE, NAN_ATTITUDE],
    ids=["nan-pose", "inf-pose", "nan-attitude"],
)
def test_pinned_non_finite_telemetry_is_dropped(frame: bytes) -> None:
    with_link(lambda link: _non_finite_dropped(link, frame))


async def _non_finite_dropped(link: Link, frame: bytes) -> None:
    alpha = pin(link, 1, ALPHA_AT)
    seen: list[Any] = []
    link.subscribe("*", lambda s, m: seen.append(m))
    good = M.MAVLink_local_position_ned_message(2, 1.0, 2.0, -1.0, 0.0, 0.0, 0.0)
    link.receive(packed(good), ALPHA_AT)
    link.receive(frame, ALPHA_AT)
    assert alpha.position is not None and alpha.position.position.tolist() == [1.0, 2.0, -1.0]
    assert alpha.attitude is None
    assert [m.get_type() for m in seen] == ["LOCAL_POSITION_NED"]  # no subscriber saw it
    assert alpha.stats.rejected == 1


def test_a_non_finite_real_parameter_is_what_the_vehicle_holds() -> None:
    """PX4 v1.16 stores and echoes a NaN sent by PARAM_SET (golden README): the state keeps
    the NaN, so the audit sees it and fails it, instead of a parameter gone missing."""

    async def body(link: Link) -> None:
        alpha = pin(link, 1, ALPHA_AT)
        link.receive(NAN_REAL_PARAM, ALPHA_AT)
        assert math.isnan(alpha.params["COM_OF_LOSS_T"].value)
        assert alpha.stats.rejected == 0

    with_link(body)


# A frame cut off at the end of a datagram, or a corrupt length byte (0xff): pymavlink took the
# next datagram's bytes as the rest of it and threw them all away with the bad CRC.
CUT_OFF = packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))[:7]
LONG_LENGTH = b"\xfd\xff" + packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))[2:]


@pytest.mark.parametrize("junk", [CUT_OFF, LONG_LENGTH], ids=["cut-off", "length-255"])
def test_pinned_bad_datagram_costs_no_following_datagram(junk: bytes) -> None:
    async def body(link: Link) -> None:
        alpha = pin(link, 1, ALPHA_AT)
        link.receive(junk, ALPHA_AT)
        pose = M.MAVLink_local_position_ned_message(2, 1.0, 2.0, -1.0, 0.0, 0.0, 0.0)
        seen: list[str] = []
        link.subscribe("*", lambda s, m: seen.append(m.get_type()))
        # the next datagram, as PX4 packs a tick
        link.receive(packed(pose) + packed(HEARTBEAT), ALPHA_AT)
        assert seen == ["LOCAL_POSITION_NED", "HEARTBEAT"] and alpha.position is not None
        assert link.bad_packets == 1

    with_link(body)


def test_gcs_link_survives_hostile_frames() -> None:
    with_link(_survives)


async def _survives(link: Link) -> None:
    alpha, bravo = pin(link, 1, ALPHA_AT), pin(link, 2, BRAVO_AT)
    states = (alpha, bravo)
    senders = [ALPHA_AT] * 8 + [BRAVO_AT, STRANGER_AT]
    routed: list[tuple[VehicleState, Any]] = []
    link.subscribe("*", lambda s, m: routed.append((s, m)))
    gen = HostileFrames(np.random.default_rng(SEED), side="gcs", protected=1, neighbours=(2, 3))
    kinds: Counter[str] = Counter()
    total = 0
    while total < FRAMES:
        f = gen.frame()
        kinds[f.kind] += 1
        total += f.count
        before = [(s.heartbeat, s.landed_state) for s in states]
        routed.clear()
        try:
            link.receive(f.data, senders[sum(kinds.values()) % len(senders)])
        except Exception as e:  # pragma: no cover - the message is the point
            pytest.fail(f"{f.kind} frame {f.data.hex()} raised {e!r}")
        for s, m in routed:
            assert m.get_srcSystem() == s.sysid, f"{f.kind} {f.data.hex()} misrouted"
        for s, (hb, landed) in zip(states, before, strict=True):
            heard = {m.get_type() for st, m in routed if st is s}
            # a vehicle's armed state, mode and landed state change only by its own packets
            assert s.heartbeat is hb or "HEARTBEAT" in heard, f.data.hex()
            assert s.landed_state == landed or "EXTENDED_SYS_STATE" in heard, f.data.hex()
            assert _finite_state(s), f"{f.kind} frame {f.data.hex()} left a non-finite state"
    assert set(kinds) == set(KINDS)
    assert link.error is None  # the reader would still be running
    # every outcome happened: CRC drops, foreign systems, rejected values, handled packets
    assert link.bad_packets > FRAMES // 10
    assert len(link.unknown_systems) > 100
    assert link.dropped > 0  # the stranger's datagrams, unread
    assert alpha.stats.rejected > 0 and alpha.stats.received > alpha.stats.rejected


def test_forged_acks_answer_no_request() -> None:
    with_link(_forged_acks)


async def _forged_acks(link: Link) -> None:
    alpha = pin(link, 1, ALPHA_AT)
    policy = CommandPolicy(timeout=30.0, attempts=1)
    arm = M.MAV_CMD_COMPONENT_ARM_DISARM
    request = asyncio.create_task(send_command(link, alpha, arm, (1.0,), policy=policy))
    await asyncio.sleep(0)  # the request is now waiting for its ACK
    gen = HostileFrames(np.random.default_rng(SEED + 1), side="gcs", protected=1)
    forged = [gen.frame("forged_ack").data for _ in range(2000)]
    forged += [
        # the same command, from another vehicle
        packed(M.MAVLink_command_ack_message(arm, M.MAV_RESULT_DENIED, 0, 0, 255, 190), 2),
        # from our vehicle, for another command
        packed(M.MAVLink_command_ack_message(176, M.MAV_RESULT_DENIED, 0, 0, 255, 190)),
        # from our vehicle, for another GCS or another component of ours
        packed(M.MAVLink_command_ack_message(arm, M.MAV_RESULT_DENIED, 0, 0, 254, 190)),
        packed(M.MAVLink_command_ack_message(arm, M.MAV_RESULT_DENIED, 0, 0, 255, 1)),
    ]
    for data in forged:
        link.receive(data, ALPHA_AT)
    await asyncio.sleep(0)
    assert not request.done(), "a forged ACK answered the request"
    real = M.MAVLink_command_ack_message(arm, M.MAV_RESULT_ACCEPTED, 0, 77, 255, 190)
    link.receive(packed(real), ALPHA_AT)
    ack = await asyncio.wait_for(request, 5.0)
    assert ack.result == M.MAV_RESULT_ACCEPTED and ack.result_param2 == 77


# -- the vehicle side -----------------------------------------------------------------------------
URL = "udpin:127.0.0.1:1"  # never opened: a lock-step fleet has no sockets
HOVER_DOWN_M = -1.5


class LockstepGcs:
    """Flies vehicle 1 of a lock-step fleet of three that share one link, as a GCS would."""

    def __init__(self, autopilot: str) -> None:
        specs = [
            VehicleSpec(n, autopilot, i + 1, URL, start_ne=(0.0, 2.0 * i))
            for i, n in enumerate(("alpha", "bravo", "charlie"))
        ]
        self.autopilot = autopilot
        self.fleet = Fleet(specs, clock=ManualClock(), network=False)

    def send(self, msg: Any) -> None:
        self.fleet.receive_bytes("alpha", bytes(msg.pack(GCS)), ("127.0.0.1", 14550))

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(M.MAVLink_command_long_message(1, 1, cmd, 0, *p))

    def hover(self) -> None:
        """One tick of the GCS: heartbeat, zero-velocity setpoint, 20 ms of sim time."""
        self.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3))
        self.send(
            M.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0x0DC7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
            )
        )
        self.fleet.step(0.02)
        for name in self.fleet.names:
            self.fleet.take_sent(name)

    def take_off(self) -> None:
        for _ in range(150):  # boot
            self.fleet.step(0.02)
        custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        arm, takeoff, set_mode = 400, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_DO_SET_MODE
        if self.autopilot == "px4":
            self.command(arm, 1)
            self.command(
                takeoff, math.nan, 0, 0, math.nan, math.nan, math.nan, 488.0 - HOVER_DOWN_M
            )
        else:
            self.command(set_mode, custom, COPTER_MODE_GUIDED)
            self.command(arm, 1)
            self.command(takeoff, 0, 0, 0, 0, 0, 0, -HOVER_DOWN_M)
        for _ in range(250):
            self.hover()
        if self.autopilot == "px4":
            self.command(set_mode, custom, PX4_CUSTOM_MAIN_MODE_OFFBOARD)
        for _ in range(25):
            self.hover()

    @property
    def flying_mode(self) -> str:
        return "OFFBOARD" if self.autopilot == "px4" else "GUIDED"


def assert_flying(gcs: LockstepGcs, why: str) -> None:
    st = gcs.fleet["alpha"].state()
    assert st.armed and st.mode == gcs.flying_mode, f"{why}: {st}"
    assert all(math.isfinite(v) for v in (*st.position, *st.velocity)), f"{why}: {st}"
    assert abs(st.position[2] - HOVER_DOWN_M) < 0.3 and math.hypot(*st.position[:2]) < 0.3, why


# Frames found by this fuzzer that once broke the simulator, and the vehicle they were for.
# DO_SET_MODE to PX4 AUTO_TAKEOFF (main 4, sub 2): an assertion failed in every tick after.
TAKEOFF_MODE = packed(
    M.MAVLink_command_long_message(2, 1, M.MAV_CMD_DO_SET_MODE, 0, 1, 4, 2, 0, 0, 0, 0), 255
)
TAKEOFF_SET_MODE = packed(M.MAVLink_set_mode_message(2, 1, 0x02040000), 255)
# vx = +inf: the physics turned the vehicle's state into NaN, then telemetry raised.
INF_VELOCITY = packed(
    M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0x0DC7, 0, 0, 0, math.inf, 0, 0, 0, 0, 0, 0, 0
    ),
    255,
)
INF_BODY_POSITION = packed(
    M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, M.MAV_FRAME_BODY_OFFSET_NED, 0x0DF8, -math.inf, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    ),
    255,
)


# Setpoints for another component of vehicle 1, or for every system but another component:
# the simulator flew them (PX4 and ArduPilot take only component 0 or their own).
OTHER_COMPONENT = packed(
    M.MAVLink_set_position_target_local_ned_message(
        0, 1, 7, M.MAV_FRAME_LOCAL_NED, 0x0DC7, 0, 0, 0, 5.0, 0, 0, 0, 0, 0, 0, 0
    ),
    255,
)
BROADCAST_OTHER_COMPONENT = packed(
    M.MAVLink_set_position_target_global_int_message(
        0, 0, 7, M.MAV_FRAME_GLOBAL, 29505, 0, 0, 0, -15.0, -1.7, 7.4, 0, 0, 0, 0, 0
    ),
    255,
)


@pytest.mark.parametrize(
    ("autopilot", "frame"),
    [
        ("px4", INF_VELOCITY),
        ("px4", INF_BODY_POSITION),
        ("px4", OTHER_COMPONENT),
        ("ardupilot", BROADCAST_OTHER_COMPONENT),
    ],
    ids=["inf-velocity", "inf-body-position", "other-component", "broadcast-other-component"],
)
def test_pinned_frames_leave_the_fleet_flying(autopilot: str, frame: bytes) -> None:
    gcs = LockstepGcs(autopilot)
    gcs.take_off()
    for _ in range(100):  # an attacker's stream, interleaved with ours
        gcs.fleet.receive_bytes("alpha", frame, ("127.0.0.1", 40000))
        gcs.fleet.step(0.02)  # no hover setpoint in between: the frame's effect stays
        gcs.hover()
    assert_flying(gcs, frame.hex())
    assert not [e for e in gcs.fleet.events if e.kind == "error"]
    for name in gcs.fleet.names:
        assert all(math.isfinite(v) for v in gcs.fleet[name].state().position), name


@pytest.mark.parametrize("frame", [TAKEOFF_MODE, TAKEOFF_SET_MODE], ids=["do-set-mode", "set-mode"])
def test_pinned_takeoff_mode_climbs_to_mis_takeoff_alt(frame: bytes) -> None:
    gcs = LockstepGcs("px4")
    gcs.take_off()
    gcs.fleet.receive_bytes("bravo", frame, ("127.0.0.1", 40000))
    for _ in range(300):
        gcs.fleet.step(0.02)
    bravo = gcs.fleet["bravo"]
    st = bravo.state()  # never armed: it waits in AUTO_TAKEOFF on the ground
    assert not st.armed and st.mode == "AUTO_TAKEOFF" and st.position[2] == 0.0
    arm = M.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    gcs.fleet.deliver("bravo", M.MAVLink(None).parse_char(bytes(arm.pack(GCS))))
    for _ in range(400):
        gcs.fleet.step(0.02)
    st = bravo.state()
    assert st.armed and st.mode == "AUTO_LOITER"  # PX4 loiters once the takeoff is done
    assert st.position[2] == pytest.approx(-bravo.param("MIS_TAKEOFF_ALT"), abs=0.15)
    assert not [e for e in gcs.fleet.events if e.kind == "error"]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_flying_vehicle_survives_hostile_frames(autopilot: str) -> None:
    gcs = LockstepGcs(autopilot)
    gcs.take_off()
    assert_flying(gcs, "before the fuzz")
    gen = HostileFrames(np.random.default_rng([SEED, 2]), side="vehicle", protected=1)
    fleet = gcs.fleet
    total = records = 0
    while total < FRAMES:
        f = gen.frame()
        total += f.count
        records += 1
        # the sender's port varies: the simulator keeps one parser per peer
        fleet.receive_bytes("alpha", f.data, ("127.0.0.1", 40000 + records % 7))
        if records % 20 == 0:
            # physics first, with whatever the junk left as the last setpoint, then our own
            fleet.step(0.02)
            gcs.hover()
            assert_flying(gcs, f"after {f.kind} frame {f.data.hex()}")
    errors = [e for e in fleet.events if e.kind == "error"]
    assert not errors, errors[:3]
    assert not [e for e in fleet.events if e.vehicle == "alpha" and e.kind == "failsafe"]
    for name in fleet.names:  # the neighbours took the forged orders, and stayed finite
        st = fleet[name].state()
        assert all(math.isfinite(v) for v in (*st.position, *st.velocity)), st
    orders = ("mode", "armed", "disarmed", "reboot", "takeoff")
    assert any(e.vehicle != "alpha" and e.kind in orders for e in fleet.events)
    wire = fleet.wire_counts  # every outcome happened: CRC drops, strangers' and ours
    assert wire["bad"] > 0 and wire["not_ours"] > 0 and wire["routed"] > 0


def test_recompute_crc_makes_a_flipped_frame_parse() -> None:
    frame = bytearray(packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)))
    frame[5] ^= 0x04  # the system id: 1 -> 5
    parser = M.MAVLink(None)
    parser.robust_parsing = True
    assert parser.parse_buffer(bytes(frame))[0].get_type() == "BAD_DATA"
    assert recompute_crc(frame)
    msg = M.MAVLink(None).parse_buffer(bytes(frame))[0]
    assert msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 5


def test_the_generator_is_reproducible_and_keeps_its_promises() -> None:
    a = HostileFrames(np.random.default_rng(7), side="vehicle", protected=(1, 2, 3))
    b = HostileFrames(np.random.default_rng(7), side="vehicle", protected=(1, 2, 3))
    fa, fb = list(a.frames(300)), list(b.frames(300))
    assert fa == fb
    parser = M.MAVLink(None)
    parser.robust_parsing = True
    for f in fa:  # no well-formed order to a protected vehicle, nor to all of them
        for m in parser.parse_buffer(f.data) or []:
            if m.get_type() in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET"):
                assert m.target_system not in (0, 1, 2, 3) or m.target_component not in (0, 1)


def test_pinned_rearm_in_takeoff_mode_takes_off_again() -> None:
    """Disarmed mid-climb in AUTO_TAKEOFF, then armed again: an assertion failed every tick."""
    gcs = LockstepGcs("px4")
    gcs.take_off()
    fleet = gcs.fleet

    def order(*params: float) -> None:
        cmd = M.MAVLink_command_long_message(2, 1, *params)
        fleet.receive_bytes("bravo", bytes(cmd.pack(GCS)), ("127.0.0.1", 40001))

    order(M.MAV_CMD_DO_SET_MODE, 0, 1, 4, 2, 0, 0, 0, 0)  # AUTO_TAKEOFF
    order(400, 0, 1, 0, 0, 0, 0, 0, 0)
    for _ in range(25):
        fleet.step(0.02)
    order(400, 0, 0, 21196, 0, 0, 0, 0, 0)  # forced disarm in the air: it drops
    for _ in range(100):
        fleet.step(0.02)
    assert not fleet["bravo"].state().armed
    order(400, 0, 1, 0, 0, 0, 0, 0, 0)
    for _ in range(400):
        fleet.step(0.02)
    st = fleet["bravo"].state()
    assert st.armed and st.mode == "AUTO_LOITER"
    assert st.position[2] == pytest.approx(-fleet["bravo"].param("MIS_TAKEOFF_ALT"), abs=0.15)
    assert not [e for e in fleet.events if e.kind == "error"]


def test_pinned_broadcast_forced_disarm_is_not_a_px4_order() -> None:
    """COMMAND_LONG to system 0: PX4 takes only its own system id (a forced disarm dropped it)."""
    gcs = LockstepGcs("px4")
    gcs.take_off()
    disarm = M.MAVLink_command_long_message(0, 0, 400, 0, 0, 21196, 0, 0, 0, 0, 0)
    gcs.fleet.receive_bytes("alpha", packed(disarm, 7, 1), ("127.0.0.1", 40000))
    assert not [m for m in gcs.fleet.take_sent("alpha") if m.get_type() == "COMMAND_ACK"]
    for _ in range(50):
        gcs.hover()
    assert_flying(gcs, "after a broadcast forced disarm")
    # what PX4 does take from a broadcast: the capabilities request, answered
    caps = M.MAVLink_command_long_message(0, 0, 520, 0, 1, 0, 0, 0, 0, 0, 0)
    gcs.fleet.receive_bytes("alpha", packed(caps, 7, 1), ("127.0.0.1", 40000))
    sent = [m.get_type() for m in gcs.fleet.take_sent("alpha")]
    assert "AUTOPILOT_VERSION" in sent and "COMMAND_ACK" in sent
