"""Hostile MAVLink frames from a seeded generator, for the fuzz tests and the fuzz bench.

``HostileFrames(rng, side=...)`` yields ``Frame(kind, data)``: the raw bytes a ground station
(``side="gcs"``: vehicle telemetry) or a vehicle (``side="vehicle"``: GCS traffic) might find on
its link when the link is noisy, a neighbour misbehaves, or somebody forges packets. Every kind
in ``KINDS`` is drawn equally often:

- ``random``: random bytes, sometimes starting with a MAVLink magic byte;
- ``truncated``: a valid frame cut short;
- ``bitflip``: a valid frame with 1-3 bits flipped (the CRC catches these);
- ``bitflip_crc``: bits flipped in header or payload and the CRC recomputed, so the frame parses
  and reaches the handlers with a mangled system id, message id or field;
- ``nonfinite``: a valid message whose every float field is NaN, +-inf, huge or denormal;
- ``wrong_target``: a valid message addressed to system 0, 255, a stranger or a neighbour;
- ``burst``: dozens of frames in one buffer, with junk in between;
- ``oversized``: a frame whose length byte claims more payload than follows, then more frames;
- ``forged_command``: COMMAND_LONG/COMMAND_INT arm, disarm, mode, land, reboot, takeoff, from
  another system and addressed to another target (or component);
- ``forged_ack``: COMMAND_ACKs for requests nobody made, or addressed to another GCS;
- ``param_nan``: PARAM_VALUE / PARAM_SET with NaN or infinite values and mangled names;
- ``setpoint_nan``: SET_POSITION_TARGET_* with non-finite fields and random type masks.

The ``protected`` vehicles (those a test watches) are never the addressees of a well-formed
order, and with ``spoof=False`` never the believable senders of telemetry: a real autopilot
obeys any correctly addressed command, and a GCS believes any well-formed packet from a
vehicle's system id (that is what signing and address pinning are for). So the stream tests
what must be *ignored* or survived. The same seed gives the same frames.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pymavlink import mavutil

_M = mavutil.mavlink

Side = Literal["gcs", "vehicle"]

KINDS = (
    "random",
    "truncated",
    "bitflip",
    "bitflip_crc",
    "nonfinite",
    "wrong_target",
    "burst",
    "oversized",
    "forged_command",
    "forged_ack",
    "param_nan",
    "setpoint_nan",
)

HOSTILE_FLOATS = (
    math.nan,
    math.inf,
    -math.inf,
    3.4e38,
    -3.4e38,
    1e-45,
    -0.0,
    1e30,
)
"""Float32 values a handler must survive (all representable: struct packs them)."""

# What a GCS hears from vehicles, and what a vehicle hears from a GCS.
_TO_GCS = (
    "HEARTBEAT",
    "LOCAL_POSITION_NED",
    "ATTITUDE",
    "SYS_STATUS",
    "BATTERY_STATUS",
    "EXTENDED_SYS_STATE",
    "HOME_POSITION",
    "STATUSTEXT",
    "AUTOPILOT_VERSION",
    "PARAM_VALUE",
    "COMMAND_ACK",
    "GLOBAL_POSITION_INT",
    "TIMESYNC",
    "SETUP_SIGNING",
)
_TO_VEHICLE = (
    "HEARTBEAT",
    "COMMAND_LONG",
    "COMMAND_INT",
    "SET_MODE",
    "SET_POSITION_TARGET_LOCAL_NED",
    "SET_POSITION_TARGET_GLOBAL_INT",
    "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ",
    "PARAM_SET",
    "TIMESYNC",
    "VISION_POSITION_ESTIMATE",
    "ODOMETRY",
    "SETUP_SIGNING",
)
_FORGED_COMMANDS = (
    (_M.MAV_CMD_COMPONENT_ARM_DISARM, (0.0, 21196.0)),  # forced disarm
    (_M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 21196.0)),
    (_M.MAV_CMD_COMPONENT_ARM_DISARM, (0.0, 0.0)),
    (_M.MAV_CMD_DO_SET_MODE, (1.0, 4.0, 2.0)),  # PX4 AUTO.LOITER
    (_M.MAV_CMD_DO_SET_MODE, (1.0, 9.0)),  # ArduPilot LAND
    (_M.MAV_CMD_NAV_LAND, ()),
    (_M.MAV_CMD_NAV_RETURN_TO_LAUNCH, ()),
    (_M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, (1.0,)),
    (_M.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 50.0)),
    (_M.MAV_CMD_DO_SET_HOME, (0.0, 0.0, 0.0, 0.0, 10.0, 10.0, 100.0)),
    (_M.MAV_CMD_SET_MESSAGE_INTERVAL, (32.0, -1.0)),  # stop LOCAL_POSITION_NED
)
_INT_RANGES = {
    "int8_t": (-(1 << 7), (1 << 7) - 1),
    "uint8_t": (0, (1 << 8) - 1),
    "int16_t": (-(1 << 15), (1 << 15) - 1),
    "uint16_t": (0, (1 << 16) - 1),
    "int32_t": (-(1 << 31), (1 << 31) - 1),
    "uint32_t": (0, (1 << 32) - 1),
    "int64_t": (-(1 << 63), (1 << 63) - 1),
    "uint64_t": (0, (1 << 64) - 1),
}
_POOL = 512
"""Well-formed frames generated up front, the raw material of the mangled kinds."""
_V2_HEADER = 10
_V1_HEADER = 6


_STATE_CHANGING = frozenset(
    {
        "COMMAND_LONG",
        "COMMAND_INT",
        "SET_MODE",
        "SET_POSITION_TARGET_LOCAL_NED",
        "SET_POSITION_TARGET_GLOBAL_INT",
        "PARAM_SET",
        "SETUP_SIGNING",
    }
)
_NEVER_HARMFUL = frozenset({"random", "truncated", "bitflip", "forged_ack", "burst", "oversized"})
_SETPOINT_FLOATS = ("x", "y", "z", "vx", "vy", "vz", "afx", "afy", "afz")


def obeyable(msg: Any, sysid: int) -> bool:
    """Whether ``msg`` is an order that vehicle ``sysid`` may rightly carry out.

    State-changing messages addressed to it (or to every system) and to its autopilot (or every
    component); a local setpoint only if it carries a finite value: one made of NaN and
    infinities alone is malformed and must be dropped.
    """
    mtype = msg.get_type()
    if mtype not in _STATE_CHANGING:
        return False
    if getattr(msg, "target_system", 0) not in (0, sysid):
        return False
    if getattr(msg, "target_component", 0) not in (0, 1):
        return False
    if mtype == "SET_POSITION_TARGET_LOCAL_NED":
        return any(math.isfinite(getattr(msg, f)) for f in _SETPOINT_FLOATS)
    return True


def believable(msg: Any, protected: Sequence[int], gcs_sysid: int) -> bool:
    """Whether a GCS would rightly take ``msg`` as news from one of the ``protected`` vehicles.

    Anything from them that parses, except packets carrying a non-finite float (no autopilot
    sends those) and COMMAND_ACKs addressed to another GCS.
    """
    if msg.get_type() == "BAD_DATA" or msg.get_srcSystem() not in protected:
        return False
    if msg.get_type() == "COMMAND_ACK" and msg.target_system not in (0, gcs_sysid):
        return False
    for name, ftype in zip(msg.fieldnames, msg.fieldtypes, strict=True):
        if ftype in ("float", "double"):
            v = getattr(msg, name)
            if not all(math.isfinite(x) for x in (v if isinstance(v, list) else [v])):
                return False
    return True


@dataclass(frozen=True)
class Frame:
    """Bytes as they would arrive in one read, and which kind of hostility made them."""

    kind: str
    data: bytes
    count: int = 1
    """How many frames (or runs of junk) the bytes hold: more than one for bursts."""


def recompute_crc(buf: bytearray) -> bool:
    """Give the MAVLink frame at the start of ``buf`` the CRC its header and payload call for.

    False (``buf`` unchanged) when the header names an unknown message id or a length longer
    than ``buf``: no CRC can make those parse.
    """
    if not buf:
        return False
    if buf[0] == _M.PROTOCOL_MARKER_V2:
        if len(buf) < _V2_HEADER:
            return False
        plen = buf[1]
        msgid = buf[7] | buf[8] << 8 | buf[9] << 16
        end = _V2_HEADER + plen
    elif buf[0] == _M.PROTOCOL_MARKER_V1:
        if len(buf) < _V1_HEADER:
            return False
        plen = buf[1]
        msgid = buf[5]
        end = _V1_HEADER + plen
    else:
        return False
    cls = _M.mavlink_map.get(msgid)
    if cls is None or len(buf) < end + 2:
        return False
    crc = _M.x25crc(bytes(buf[1:end]))
    crc.accumulate(struct.pack("B", cls.crc_extra))
    buf[end : end + 2] = struct.pack("<H", crc.crc)
    return True


class HostileFrames:
    """An endless, reproducible stream of hostile frames for one side of a link.

    ``protected`` are the system ids of the vehicles under watch. ``side="vehicle"``: no
    well-formed order is ever addressed to them (or broadcast). ``side="gcs"``: their own
    telemetry is mangled and forged too, unless ``spoof=False``: then nothing from them parses
    as a believable packet (only non-finite values a GCS must drop, and ACKs for another GCS),
    which is what a flight that must go on needs. ``neighbours`` are other vehicles' system ids
    on the link (fair game), ``gcs_sysid`` the ground station's.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        side: Side,
        protected: int | Sequence[int] = 1,
        neighbours: Sequence[int] = (2, 3),
        gcs_sysid: int = 255,
        spoof: bool = True,
    ) -> None:
        self.rng = rng
        self.side = side
        self.protected = (protected,) if isinstance(protected, int) else tuple(protected)
        self.neighbours = tuple(n for n in neighbours if n not in self.protected)
        self.gcs_sysid = gcs_sysid
        self.spoof = spoof
        self._types = _TO_GCS if side == "gcs" else _TO_VEHICLE
        self._enc = _M.MAVLink(None, srcSystem=1, srcComponent=1)
        self._makers = {
            "random": self._random,
            "truncated": self._truncated,
            "bitflip": self._bitflip,
            "bitflip_crc": self._bitflip_crc,
            "nonfinite": self._nonfinite,
            "wrong_target": self._wrong_target,
            "burst": self._burst,
            "oversized": self._oversized,
            "forged_command": self._forged_command,
            "forged_ack": self._forged_ack,
            "param_nan": self._param_nan,
            "setpoint_nan": self._setpoint_nan,
        }
        self._count = 1
        self._pool: list[bytes] = []
        while len(self._pool) < _POOL:
            f = self._fresh_valid()
            if not self._harmful(f):
                self._pool.append(f)

    def __iter__(self) -> Iterator[Frame]:
        while True:
            yield self.frame()

    def frames(self, n: int) -> Iterator[Frame]:
        for _ in range(n):
            yield self.frame()

    def frame(self, kind: str | None = None) -> Frame:
        k = kind if kind is not None else KINDS[int(self.rng.integers(len(KINDS)))]
        while True:
            self._count = 1
            data = self._makers[k]()
            # a mangled frame can come out as a well-formed order to the watched vehicle
            # (a flipped target bit, a random custom mode): that one it would rightly obey
            if k in _NEVER_HARMFUL or not self._harmful(data):
                return Frame(k, data, self._count)

    def _harmful(self, data: bytes) -> bool:
        """Whether ``data`` holds a packet the receiving side may rightly act on."""
        if self.side == "gcs" and self.spoof:
            return False
        parser = _M.MAVLink(None)
        parser.robust_parsing = True
        try:
            msgs = parser.parse_buffer(data) or []
        except _M.MAVError:
            return False
        if self.side == "gcs":
            return any(believable(m, self.protected, self.gcs_sysid) for m in msgs)
        return any(obeyable(m, s) for m in msgs for s in self.protected)

    # -- building blocks -------------------------------------------------------------------------
    def _pick(self, seq: Sequence[Any]) -> Any:
        return seq[int(self.rng.integers(len(seq)))]

    def _sender(self) -> int:
        """A source system id: mostly strangers, sometimes the watched vehicle or the GCS."""
        r = self.rng.random()
        if self.side == "gcs" and r < 0.3:
            return int(self._pick(self.protected))
        if r < 0.5:
            return self._pick((0, self.gcs_sysid, *self.neighbours))
        return int(self.rng.integers(0, 256))

    def _target(self) -> int:
        """A target system id that is none of the watched vehicles."""
        others = [t for t in (0, 255, self.gcs_sysid, *self.neighbours) if t not in self.protected]
        if self.rng.random() < 0.5:
            return int(self._pick(others))
        t = int(self.rng.integers(0, 256))
        while t in self.protected:
            t = (t + 1) % 256
        return t

    def _float(self) -> float:
        if self.rng.random() < 0.7:
            return float(self._pick(HOSTILE_FLOATS))
        return float(np.float32(self.rng.normal(0.0, 1e3)))

    def _int(self, ftype: str) -> int:
        lo, hi = _INT_RANGES[ftype]
        r = self.rng.random()
        if r < 0.3:
            return int(self._pick((lo, hi, 0)))
        dtype = np.uint64 if hi >= 1 << 63 else np.int64
        return int(self.rng.integers(lo, hi, endpoint=True, dtype=dtype))

    def _chars(self, n: int) -> bytes:
        if self.rng.random() < 0.5:
            return self.rng.bytes(n)  # no terminator, any byte
        return bytes(self.rng.integers(32, 127, int(self.rng.integers(0, n + 1)), dtype=np.uint8))

    def _random_fields(self, cls: Any, floats: bool = True) -> list[Any]:
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        args: list[Any] = []
        for name, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
            n = lengths.get(name, 0)
            if ftype == "char":
                args.append(self._chars(max(n, 1)))
                continue
            if ftype in ("float", "double"):
                one: Any = self._float if floats else (lambda: float(self.rng.normal(0, 10)))
            else:
                one = lambda t=ftype: self._int(t)  # noqa: E731
            args.append([one() for _ in range(n)] if n else one())
        return args

    def _pack(self, msg: Any, sysid: int | None = None, compid: int | None = None) -> bytes:
        enc = self._enc
        enc.srcSystem = self._sender() if sysid is None else sysid
        enc.srcComponent = int(self.rng.integers(0, 256)) if compid is None else compid
        enc.seq = int(self.rng.integers(0, 256))
        return bytes(msg.pack(enc))

    def _message(self, mtype: str | None = None, floats: bool = True) -> Any:
        name = mtype or self._pick(self._types)
        cls = _M.mavlink_map[getattr(_M, f"MAVLINK_MSG_ID_{name}")]
        return cls(*self._random_fields(cls, floats))

    def _fresh_valid(self) -> bytes:
        return self._pack(self._message(floats=False))

    def _valid(self) -> bytes:
        """A well-formed frame of a plausible type (finite floats) from a plausible sender.

        Drawn from a pool built once: packing with pymavlink costs more than everything else.
        """
        return self._pool[int(self.rng.integers(len(self._pool)))]

    # -- the kinds -------------------------------------------------------------------------------
    def _random(self) -> bytes:
        data = bytearray(self.rng.bytes(int(self.rng.integers(1, 300))))
        if self.rng.random() < 0.5:
            data[0] = self._pick((_M.PROTOCOL_MARKER_V2, _M.PROTOCOL_MARKER_V1))
        return bytes(data)

    def _truncated(self) -> bytes:
        f = self._valid()
        return f[: int(self.rng.integers(1, len(f)))]

    def _bitflip(self) -> bytes:
        f = bytearray(self._valid())
        for _ in range(int(self.rng.integers(1, 4))):
            f[int(self.rng.integers(len(f)))] ^= 1 << int(self.rng.integers(8))
        return bytes(f)

    def _bitflip_crc(self) -> bytes:
        f = bytearray(self._valid())
        header = _V2_HEADER if f[0] == _M.PROTOCOL_MARKER_V2 else _V1_HEADER
        body = header + f[1]
        for _ in range(int(self.rng.integers(1, 4))):
            i = int(self.rng.integers(2, body))  # never the magic or the length byte
            f[i] ^= 1 << int(self.rng.integers(8))
        recompute_crc(f)
        return bytes(f)

    def _nonfinite(self) -> bytes:
        return self._pack(self._message())

    def _wrong_target(self) -> bytes:
        msg = self._message(floats=self.rng.random() < 0.5)
        for name in ("target_system", "target"):
            if name in msg.fieldnames:
                setattr(msg, name, self._target())
        return self._pack(msg)

    def _burst(self) -> bytes:
        parts = []
        for _ in range(int(self.rng.integers(20, 80))):
            parts.append(self._valid() if self.rng.random() < 0.7 else self._random())
        self._count = len(parts)
        return b"".join(parts)

    def _oversized(self) -> bytes:
        f = bytearray(self._valid())
        f[1] = 255  # a length no frame of these types has; what follows is eaten as payload
        rest = [self._valid() for _ in range(int(self.rng.integers(1, 6)))]
        self._count = 1 + len(rest)
        return bytes(f) + b"".join(rest)

    def _forged_command(self) -> bytes:
        command, params = self._pick(_FORGED_COMMANDS)
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        sysid, compid = self._target(), 1
        if self.rng.random() < 0.3:
            # the watched vehicle's system id, but a component it is not
            sysid, compid = int(self._pick(self.protected)), int(self.rng.integers(2, 256))
        if self.rng.random() < 0.5:
            msg = _M.MAVLink_command_long_message(sysid, compid, command, 0, *p)
        else:
            frame = self._pick((_M.MAV_FRAME_GLOBAL, _M.MAV_FRAME_LOCAL_NED, 255))
            msg = _M.MAVLink_command_int_message(
                sysid, compid, frame, command, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6]
            )
        return self._pack(msg)

    def _forged_ack(self) -> bytes:
        command, _ = self._pick(_FORGED_COMMANDS)
        result = int(self.rng.integers(0, 10))
        if self.rng.random() < 0.5:
            # from a system that is not the watched vehicle, to anybody
            sender = self._target()
            msg = _M.MAVLink_command_ack_message(command, result, 0, 0, self._target(), 190)
            return self._pack(msg, sysid=sender)
        # from the watched vehicle, but for another GCS
        tgt = self._pick([t for t in (1, 254, *self.neighbours) if t != self.gcs_sysid])
        msg = _M.MAVLink_command_ack_message(command, result, 0, 0, tgt, 190)
        return self._pack(msg, sysid=int(self._pick(self.protected)), compid=1)

    def _param_nan(self) -> bytes:
        value = self._pick((math.nan, math.inf, -math.inf, 3.4e38))
        ptype = int(self.rng.integers(0, 12))
        name = self._chars(16) if self.rng.random() < 0.5 else b"COM_OF_LOSS_T"
        if self.side == "gcs":
            count, index = self._int("uint16_t"), self._int("uint16_t")
            msg = _M.MAVLink_param_value_message(name, value, ptype, count, index)
            return self._pack(msg)
        msg = _M.MAVLink_param_set_message(self._target(), 1, name, value, ptype)
        return self._pack(msg)

    def _setpoint_nan(self) -> bytes:
        mask = self._int("uint16_t") if self.rng.random() < 0.5 else 0
        frame = self._pick((_M.MAV_FRAME_LOCAL_NED, _M.MAV_FRAME_BODY_NED, 7, 9, 0, 6, 255))
        if self.rng.random() < 0.5:
            # to the watched vehicle: nothing finite in it, so nothing it may act on
            f = [float(self._pick((math.nan, math.inf, -math.inf))) for _ in range(11)]
            msg = _M.MAVLink_set_position_target_local_ned_message(
                0, int(self._pick(self.protected)), 1, frame, mask, *f
            )
            return self._pack(msg, sysid=self._pick((self.gcs_sysid, 0, 7)))
        target = self._target()
        f = [self._float() for _ in range(11)]
        if self.rng.random() < 0.5:
            msg = _M.MAVLink_set_position_target_local_ned_message(0, target, 1, frame, mask, *f)
        else:
            lat, lon = self._int("int32_t"), self._int("int32_t")
            msg = _M.MAVLink_set_position_target_global_int_message(
                0, target, 1, frame, mask, lat, lon, *f[2:]
            )
        return self._pack(msg, sysid=self._pick((self.gcs_sysid, 0, 7)))
