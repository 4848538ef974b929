"""A scripted MAVLink 2 peer on 127.0.0.1 standing in for one to three vehicles.

Every vehicle of a peer shares its UDP socket (several vehicles behind one port). Each speaks
through its own pymavlink encoder (its own system id and sequence), answers commands from a
script (``ack_script``), keeps a mode and an arming state that its heartbeat reports, and serves
parameters (PX4 bytewise or ArduPilot cast encoding), optionally dropping some indices of a list.
The tests at the bottom check the peer itself, so the link tests rest on a peer known to work.
"""

from __future__ import annotations

import asyncio
import itertools
import socket
import struct
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager, suppress
from dataclasses import dataclass, field
from typing import Any

from pymavlink import mavutil

from gcs.link.param_codec import encode_param

_mav = mavutil.mavlink
LOCALHOST = "127.0.0.1"


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((LOCALHOST, 0))
        return int(s.getsockname()[1])


class _Sink:
    """File-like target for a pymavlink encoder: we send the packed bytes ourselves."""

    def write(self, buf: bytes) -> None:
        pass


@dataclass
class PeerVehicle:
    sysid: int
    autopilot: int = _mav.MAV_AUTOPILOT_PX4
    compid: int = _mav.MAV_COMP_ID_AUTOPILOT1
    custom_mode: int = 0
    armed: bool = False
    params: dict[str, tuple[float, int]] = field(default_factory=dict)
    """name -> (value, MAV_PARAM_TYPE)"""
    drop_first_list: set[int] = field(default_factory=set)
    """Param indices left out of the first PARAM_REQUEST_LIST answer."""
    ack_script: dict[int, list[int | None]] = field(default_factory=dict)
    """command -> results to answer with, one per received copy (None: stay silent); after the
    script runs out: MAV_RESULT_ACCEPTED. An IN_PROGRESS entry is followed at once by the next."""
    mav: Any = None
    received: list[Any] = field(default_factory=list)
    list_requests: int = 0

    def __post_init__(self) -> None:
        self.mav = _mav.MAVLink(_Sink(), srcSystem=self.sysid, srcComponent=self.compid)
        self.mav.robust_parsing = True

    @property
    def encoding(self) -> str:
        return "bytewise" if self.autopilot == _mav.MAV_AUTOPILOT_PX4 else "c_cast"

    def received_of(self, msg_type: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == msg_type]

    def param_names(self) -> list[str]:
        return list(self.params)


class ScriptedPeer(asyncio.DatagramProtocol):
    """Vehicles behind one UDP socket, talking to a GCS at ``gcs_addr`` (or whoever writes)."""

    def __init__(self, vehicles: list[PeerVehicle], heartbeat_hz: float = 20.0) -> None:
        self.vehicles = {v.sysid: v for v in vehicles}
        self.heartbeat_hz = heartbeat_hz
        self.transport: asyncio.DatagramTransport | None = None
        self.gcs_addr: tuple[str, int] | None = None
        self.parser = _mav.MAVLink(_Sink(), srcSystem=0, srcComponent=0)
        self.parser.robust_parsing = True
        self.raw_in: list[bytes] = []
        self._task: asyncio.Task[None] | None = None

    # -- asyncio protocol --------------------------------------------------------------------
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        self.gcs_addr = addr
        self.raw_in.append(bytes(data))
        for m in self.parser.parse_buffer(data) or ():
            if m.get_type() == "BAD_DATA":
                continue
            self._route(m)

    # -- sending -----------------------------------------------------------------------------
    def send(self, v: PeerVehicle, msg: Any) -> None:
        buf = msg.pack(v.mav)
        v.mav.seq = (v.mav.seq + 1) % 256
        if self.transport is not None and self.gcs_addr is not None:
            self.transport.sendto(buf, self.gcs_addr)

    def heartbeat(self, v: PeerVehicle) -> None:
        base = _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if v.armed:
            base |= _mav.MAV_MODE_FLAG_SAFETY_ARMED
        self.send(
            v,
            v.mav.heartbeat_encode(
                _mav.MAV_TYPE_QUADROTOR, v.autopilot, base, v.custom_mode, _mav.MAV_STATE_STANDBY
            ),
        )

    async def _heartbeats(self) -> None:
        while True:
            for v in self.vehicles.values():
                self.heartbeat(v)
            await asyncio.sleep(1.0 / self.heartbeat_hz)

    def start(self) -> None:
        self._task = asyncio.create_task(self._heartbeats())

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with suppress(asyncio.CancelledError):
                await self._task
        if self.transport is not None:
            self.transport.close()

    # -- behaviour ---------------------------------------------------------------------------
    def _route(self, m: Any) -> None:
        target = getattr(m, "target_system", None)
        for v in self.vehicles.values():
            if target in (None, 0, v.sysid):
                v.received.append(m)
                if target == v.sysid:
                    self._answer(v, m)

    def _answer(self, v: PeerVehicle, m: Any) -> None:
        t = m.get_type()
        if t in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(v, m)
        elif t == "PARAM_REQUEST_READ":
            names = v.param_names()
            pid = _pid(m)
            if m.param_index >= 0 and not pid:
                if m.param_index < len(names):
                    self._param_value(v, names[m.param_index])
            elif pid in v.params:
                self._param_value(v, pid)
        elif t == "PARAM_REQUEST_LIST":
            v.list_requests += 1
            for i, name in enumerate(v.param_names()):
                if v.list_requests == 1 and i in v.drop_first_list:
                    continue
                self._param_value(v, name)
        elif t == "PARAM_SET":
            pid = _pid(m)
            if pid in v.params:
                _, ptype = v.params[pid]
                v.params[pid] = (_decode(m.param_value, ptype, v.encoding), ptype)
                self._param_value(v, pid)

    def _param_value(self, v: PeerVehicle, name: str) -> None:
        value, ptype = v.params[name]
        names = v.param_names()
        self.send(
            v,
            v.mav.param_value_encode(
                name.encode(),
                encode_param(value, ptype, v.encoding),  # type: ignore[arg-type]
                ptype,
                len(names),
                names.index(name),
            ),
        )

    def _command(self, v: PeerVehicle, m: Any) -> None:
        script = v.ack_script.get(m.command)
        result: int | None = _mav.MAV_RESULT_ACCEPTED
        if script:
            result = script.pop(0)
        if result is None:
            return
        results = [result]
        while result == _mav.MAV_RESULT_IN_PROGRESS:
            result = script.pop(0) if script else _mav.MAV_RESULT_ACCEPTED
            if result is None:
                break
            results.append(result)
        if results[-1] == _mav.MAV_RESULT_ACCEPTED:
            self._apply(v, m)
        for r in results:
            self.send(
                v,
                v.mav.command_ack_encode(
                    m.command, r, 0, 0, m.get_srcSystem(), m.get_srcComponent()
                ),
            )
        if results[-1] == _mav.MAV_RESULT_ACCEPTED:
            self.heartbeat(v)

    def _apply(self, v: PeerVehicle, m: Any) -> None:
        if m.command == _mav.MAV_CMD_COMPONENT_ARM_DISARM:
            v.armed = m.param1 == 1.0
        elif m.command == _mav.MAV_CMD_DO_SET_MODE:
            if v.autopilot == _mav.MAV_AUTOPILOT_PX4:
                v.custom_mode = (int(m.param2) << 16) | (int(m.param3) << 24)
            else:
                v.custom_mode = int(m.param2)


def _pid(m: Any) -> str:
    pid = m.param_id
    return (pid if isinstance(pid, str) else bytes(pid).decode()).rstrip("\x00")


def _decode(wire: float, ptype: int, encoding: str) -> float:
    if ptype in (_mav.MAV_PARAM_TYPE_REAL32, _mav.MAV_PARAM_TYPE_REAL64):
        return wire
    if encoding == "bytewise":
        return float(struct.unpack("<i", struct.pack("<f", wire))[0])
    return float(round(wire))


@asynccontextmanager
async def running_peer(
    vehicles: list[PeerVehicle],
    *,
    connect_to: int | None = None,
    bind_port: int = 0,
    heartbeat_hz: float = 20.0,
) -> AsyncIterator[ScriptedPeer]:
    """A started peer; ``connect_to`` = the GCS's udpin port (the peer speaks first)."""
    loop = asyncio.get_running_loop()
    _transport, peer = await loop.create_datagram_endpoint(
        lambda: ScriptedPeer(vehicles, heartbeat_hz), local_addr=(LOCALHOST, bind_port)
    )
    if connect_to is not None:
        peer.gcs_addr = (LOCALHOST, connect_to)
    peer.start()
    try:
        yield peer
    finally:
        await peer.stop()


def peer_port(peer: ScriptedPeer) -> int:
    assert peer.transport is not None
    return int(peer.transport.get_extra_info("sockname")[1])


# -- the peer itself ---------------------------------------------------------------------------
async def _collect(port: int, seconds: float) -> list[Any]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((LOCALHOST, port))
    sock.setblocking(False)
    parser = _mav.MAVLink(_Sink())
    out: list[Any] = []
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    try:
        while loop.time() < end:
            try:
                data = sock.recv(4096)
            except BlockingIOError:
                await asyncio.sleep(0.005)
                continue
            out.extend(parser.parse_buffer(data) or ())
    finally:
        sock.close()
    return out


def test_peer_sends_mavlink2_heartbeats_from_each_vehicle() -> None:
    async def main() -> list[Any]:
        port = free_udp_port()
        vehicles = [PeerVehicle(3), PeerVehicle(4, autopilot=_mav.MAV_AUTOPILOT_ARDUPILOTMEGA)]
        async with running_peer(vehicles, connect_to=port, heartbeat_hz=50):
            return await _collect(port, 0.3)

    msgs = asyncio.run(main())
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert {m.get_srcSystem() for m in beats} == {3, 4}
    assert all(bytes(m.get_msgbuf())[0] == 0xFD for m in beats)  # MAVLink 2 magic
    by_sys = {m.get_srcSystem(): m.autopilot for m in beats}
    assert by_sys == {3: _mav.MAV_AUTOPILOT_PX4, 4: _mav.MAV_AUTOPILOT_ARDUPILOTMEGA}
    # each vehicle keeps its own sequence: consecutive per system id
    seqs = [m.get_seq() for m in beats if m.get_srcSystem() == 3]
    assert all((b - a) % 256 == 1 for a, b in itertools.pairwise(seqs))
