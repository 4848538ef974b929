"""The GCS's decoding of real firmware: recordings replayed through the link layer.

Every packet a vehicle sent in ``../shared/golden`` (PX4 v1.16 SIH, ArduCopter 4.7-dev SITL) is
fed, at its recorded time on a manual clock, into ``Link.receive`` from the vehicle's address:
the path a datagram from the socket takes (pinning, routing by system id, the state's handlers,
the subscribers). What the GCS then believes is held against facts read from the recording
itself, not against numbers typed here: the mode the GCS asked for in its DO_SET_MODE and the
firmware accepted, the arm/disarm commands and their ACKs, the landed states in the MAVLink
order of a flight, the SYS_STATUS battery against BATTERY_STATUS, the homes the README gives,
and the firmware version the recordings' folders are named after.
"""

from __future__ import annotations

import asyncio
import re
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil

from gcs.geo import Geodetic, geodetic_to_ned
from gcs.link.autopilot import Px4Strategy, attach_strategy
from gcs.link.connection import Link
from gcs.link.vehicle_state import VehicleState
from gcs.record.tlog import read_tlog_raw
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock
from tests.golden_data import FOLDERS, needs_golden, recording

pytestmark = needs_golden
_mav = mavutil.mavlink

VEHICLE_AT = ("127.0.0.1", 14580)
GCS_SYSID = 255
# README: where instance i (MAV_SYS_ID i + 1) stood
HOMES = {
    "px4": Geodetic(47.397742, 8.545594, 488.0),
    "ardupilot": Geodetic(-35.363261, 149.165230, 584.0),
}
LON_STEP_DEG = 0.00005

# What the firmware's own headers call the modes the GCS commands by number:
# PX4 src/modules/commander/px4_custom_mode.h (main modes; AUTO's sub modes) ...
PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
PX4_AUTO_SUB = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}
# ... and ArduCopter/mode.h (enum class Mode::Number)
COPTER = {0: "STABILIZE", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND"}


def firmware_mode_name(firmware: str, main: int, sub: int) -> str:
    if firmware == "ardupilot":
        return COPTER[main]
    return f"AUTO.{PX4_AUTO_SUB[sub]}" if main == 4 else PX4_MAIN[main]


@dataclass
class Replay:
    """What the GCS believed after each vehicle packet, and what the GCS itself sent."""

    firmware: str
    state: VehicleState
    link: Link
    beliefs: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    sent: list[tuple[float, Any]] = field(default_factory=list)
    received: list[tuple[float, Any]] = field(default_factory=list)

    def at_heartbeats(self) -> list[tuple[float, dict[str, Any]]]:
        return [(t, b) for t, kind, b in self.beliefs if kind == "HEARTBEAT"]


def _belief(s: VehicleState) -> dict[str, Any]:
    return {
        "mode": s.mode,
        "armed": s.armed,
        "landed_state": s.landed_state,
        "landed": s.landed,
        "custom_mode": None if s.heartbeat is None else s.heartbeat.custom_mode,
    }


async def _replay(firmware: str, name: str, sysid: int) -> Replay:
    (port,) = free_udp_ports(1)
    clock = ManualClock()
    link = Link(f"udpin:127.0.0.1:{port}", clock=clock, heartbeat_hz=0)
    await link.open()
    try:
        state = link.attach(sysid, "alpha")
        rep = Replay(firmware, state, link)

        def on_any(s: VehicleState, msg: Any) -> None:
            if s.heartbeat is not None and s.strategy.name == "unidentified":
                attach_strategy(s)  # what validation does once the autopilot is heard
            rep.beliefs.append((clock.now(), msg.get_type(), _belief(s)))

        link.subscribe("*", on_any, sysid)
        # every frame, also those of message ids pymavlink's dialect lacks (msg None here)
        records = list(read_tlog_raw(recording(firmware, name)))
        # A live GCS asks for the origin and home only after it heard the vehicle (which pins
        # its address); a recording may start between a HEARTBEAT and those answers: its first
        # HEARTBEAT goes first, so the link hears the vehicle as the live GCS had.
        beat = next(
            r
            for r in records
            if r.msg is not None
            and r.msg.get_type() == "HEARTBEAT"
            and r.msg.get_srcSystem() == sysid
        )
        clock.set(records[0].t)
        link.receive(beat.raw, VEHICLE_AT)
        for rec in records:
            clock.set(rec.t)
            source = rec.raw[5]  # MAVLink 2 header: the sender's system id
            if source == GCS_SYSID:
                rep.sent.append((rec.t, rec.msg))
                continue
            if source == sysid:
                rep.received.append((rec.t, rec.msg))
            link.receive(rec.raw, VEHICLE_AT)
        return rep
    finally:
        await link.close()


@cache
def replay(firmware: str, name: str, sysid: int = 1) -> Replay:
    return asyncio.run(_replay(firmware, name, sysid))


def _acks(rep: Replay, command: int) -> list[tuple[float, Any]]:
    return [(t, m) for t, m in rep.received if _is(m, "COMMAND_ACK") and m.command == command]


def _commands(rep: Replay, command: int) -> list[tuple[float, Any]]:
    return [(t, m) for t, m in rep.sent if _is(m, "COMMAND_LONG") and m.command == command]


def _is(msg: Any, mtype: str) -> bool:
    return msg is not None and msg.get_type() == mtype


def _answered(rep: Replay, t_sent: float, command: int) -> tuple[float, Any]:
    """The first ACK of ``command`` after ``t_sent`` (the recording's answer to it)."""
    return next((t, m) for t, m in _acks(rep, command) if t >= t_sent)


def _belief_after(rep: Replay, t: float, *, heartbeats: int = 1) -> dict[str, Any]:
    """What the GCS believed after the ``heartbeats``-th HEARTBEAT following time ``t``."""
    later = [b for tb, b in rep.at_heartbeats() if tb > t]
    assert len(later) >= heartbeats, f"no HEARTBEAT {heartbeats} after t={t}"
    return later[heartbeats - 1]


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_modes_are_what_the_accepted_commands_asked_for(firmware: str) -> None:
    rep = replay(firmware, "flight-one-vehicle.tlog")
    cmds = _commands(rep, _mav.MAV_CMD_DO_SET_MODE)
    assert len(cmds) >= 2, "the flight changed mode at least twice (offboard/guided, land)"
    for t_sent, cmd in cmds:
        t_ack, ack = _answered(rep, t_sent, _mav.MAV_CMD_DO_SET_MODE)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        want = firmware_mode_name(firmware, int(cmd.param2), int(cmd.param3))
        # a HEARTBEAT may already be on its way when the ACK leaves: the second one must say it
        seen = [_belief_after(rep, t_ack, heartbeats=k)["mode"] for k in (1, 2)]
        assert want in seen, (cmd, seen)
    # the modes the GCS decoded over the whole flight, in order, are each a mode the firmware
    # names (no "custom 12345"/"main 7 sub 3" left undecoded)
    modes = [b["mode"] for _, b in rep.at_heartbeats()]
    names = (
        set(COPTER.values())
        if firmware == "ardupilot"
        else set(PX4_MAIN.values()) | {f"AUTO.{s}" for s in PX4_AUTO_SUB.values()}
    )
    assert set(modes) <= names, set(modes) - names


def test_px4_takeoff_passes_through_auto_takeoff_and_holds() -> None:
    """An accepted NAV_TAKEOFF puts PX4 in AUTO.TAKEOFF, which ends in AUTO.LOITER (Hold)."""
    rep = replay("px4", "flight-one-vehicle.tlog")
    ((t_sent, _),) = _commands(rep, _mav.MAV_CMD_NAV_TAKEOFF)
    t_ack, ack = _answered(rep, t_sent, _mav.MAV_CMD_NAV_TAKEOFF)
    assert ack.result == _mav.MAV_RESULT_ACCEPTED
    after = [b["mode"] for t, b in rep.at_heartbeats() if t > t_ack]
    first_offboard = after.index("OFFBOARD")
    climb = [m for i, m in enumerate(after[:first_offboard]) if i == 0 or m != after[i - 1]]
    assert climb == ["AUTO.TAKEOFF", "AUTO.LOITER"]
    # the custom_mode bytes behind those names are px4_custom_mode.h's, byte 2 main, byte 3 sub
    hb = [
        b["custom_mode"]
        for t, b in rep.at_heartbeats()
        if t > t_ack and b["mode"] == "AUTO.TAKEOFF"
    ]
    assert Px4Strategy.unpack(hb[0]) == (4, 2)


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_armed_follows_the_accepted_arm_and_disarm(firmware: str) -> None:
    rep = replay(firmware, "flight-one-vehicle.tlog")
    cmds = _commands(rep, _mav.MAV_CMD_COMPONENT_ARM_DISARM)
    assert [int(c.param1) for _, c in cmds] == [1, 0]
    armed = [b["armed"] for _, b in rep.at_heartbeats()]
    changes = [
        (t, b["armed"])
        for i, (t, b) in enumerate(rep.at_heartbeats())
        if i and armed[i] != armed[i - 1]
    ]
    assert [a for _, a in changes] == [True, False]
    for (t_sent, cmd), (t_change, now_armed) in zip(cmds, changes, strict=True):
        t_ack, ack = _answered(rep, t_sent, _mav.MAV_CMD_COMPONENT_ARM_DISARM)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        assert now_armed == bool(cmd.param1)
        assert t_ack <= t_change < t_ack + 2.5  # the next heartbeat or two (1 Hz)
    assert not armed[0] and not armed[-1]


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_landed_state_through_a_flight(firmware: str) -> None:
    """EXTENDED_SYS_STATE as decoded: on the ground at arming and disarming, the MAVLink
    landed states of one flight in their order in between."""
    rep = replay(firmware, "flight-one-vehicle.tlog")
    seq = [b["landed_state"] for _, kind, b in rep.beliefs if kind == "EXTENDED_SYS_STATE"]
    compact = [s for i, s in enumerate(seq) if i == 0 or s != seq[i - 1]]
    assert compact == [
        _mav.MAV_LANDED_STATE_ON_GROUND,
        _mav.MAV_LANDED_STATE_TAKEOFF,
        _mav.MAV_LANDED_STATE_IN_AIR,
        _mav.MAV_LANDED_STATE_LANDING,
        _mav.MAV_LANDED_STATE_ON_GROUND,
    ]
    for t_sent, _ in _commands(rep, _mav.MAV_CMD_COMPONENT_ARM_DISARM):
        before = [b for t, _, b in rep.beliefs if t <= t_sent]
        assert before[-1]["landed"], "the GCS armed or disarmed a vehicle it did not see landed"


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_battery_home_origin_version(firmware: str, n: int) -> None:
    rep = replay(firmware, f"connect-vehicle-{n}.tlog", n)
    s = rep.state
    last_sys = [m for _, m in rep.received if _is(m, "SYS_STATUS")][-1]
    # BATTERY_STATUS is what the state keeps; SYS_STATUS says the same pack independently
    assert s.battery is not None and s.battery.source == "BATTERY_STATUS"
    assert s.battery.voltage_v == pytest.approx(last_sys.voltage_battery / 1000.0, abs=0.05)
    assert s.battery.remaining_pct == last_sys.battery_remaining
    # a current is a pack's draw, never a negative sentinel (PX4 SIH reports -1 A: "unknown")
    assert s.battery.current_a is None or s.battery.current_a >= 0
    stood = Geodetic(
        HOMES[firmware].lat_deg,
        HOMES[firmware].lon_deg + LON_STEP_DEG * (n - 1),
        HOMES[firmware].alt_amsl_m,
    )
    for where in (s.home, s.origin):
        assert where is not None
        ned = geodetic_to_ned(
            Geodetic(where.latitude_deg, where.longitude_deg, where.altitude_amsl_m), stood
        )
        assert np.hypot(ned[0], ned[1]) < 1.0, (where, stood)
        assert abs(ned[2]) < 3.0
    # the version the firmware encodes (major, minor, patch bytes; release type in the low byte)
    v = s.version
    assert v is not None
    named = re.search(r"\d+\.\d+\.\d+(-dev)?", FOLDERS[firmware])
    assert named is not None
    want = named.group(0)  # px4-1.16.0-sih: "1.16.0"; ...-4.7.0-dev-sitl: "4.7.0-dev"
    assert v.firmware == want
    assert s.param_encoding == ("bytewise" if firmware == "px4" else "c_cast")


def _sequence_gaps(firmware: str, name: str, sysid: int) -> int:
    """Frames missing from the recording, from the raw headers' sequence bytes per component."""
    last: dict[int, int] = {}
    gaps = 0
    for rec in read_tlog_raw(recording(firmware, name)):
        if rec.raw[5] != sysid:
            continue
        comp, seq = rec.raw[6], rec.raw[4]
        if comp in last:
            gap = (seq - last[comp] - 1) % 256
            gaps += gap if gap < 128 else 0
        last[comp] = seq
    return gaps


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_every_recorded_packet_reached_the_state(firmware: str) -> None:
    """Every frame the firmware sent is the vehicle's: none dropped as insane or as a
    stranger's, frames of message ids the dialect lacks (PX4 v1.16 sends EVENT, CURRENT_MODE...)
    counted under their real sender, and the loss the link reports is the recording's own."""
    rep = replay(firmware, "flight-one-vehicle.tlog")
    assert rep.state.stats.rejected == 0
    assert rep.link.early_drops == 0
    assert rep.link.unknown_systems == {}
    # every frame of the vehicle, and the HEARTBEAT the replay sent first
    assert rep.state.stats.received == len(rep.received) + 1
    assert rep.state.stats.lost == _sequence_gaps(firmware, "flight-one-vehicle.tlog", 1)
