"""Build the simulator's reference tables from the real-firmware recordings.

    python -m sitl.reference.build ../shared/golden [--out sitl/reference] [--check]

Reads each firmware's folder of ``.tlog`` recordings (``golden/README.md``) and writes one
gzip-compressed JSON table per firmware (``px4.json.gz``, ``ardupilot.json.gz``) with its
provenance (folder, files and their SHA-256, firmware name and version):

- ``params``: every parameter of ``connect-vehicle-1.tlog`` with its factory value and MAVLink
  type (PX4 integers decoded from their byte-wise form), the names whose value differs
  between the three connected vehicles (the system id) and how fast the list came;
- ``telemetry``: each message type the vehicle sent unasked and its mean rate over the
  connect recording;
- ``autopilot_version``: the AUTOPILOT_VERSION fields, the version decoded and the capability
  flags named;
- ``heartbeats``: each distinct HEARTBEAT (type, autopilot, base_mode, custom_mode,
  system_status) of the one-vehicle flight, in the order they first appeared;
- ``sys_status``: each distinct set of SYS_STATUS sensor masks (present, enabled, health) of
  that flight, in order (the first one: on the ground, disarmed);
- ``sequence``: the commands the ground station sent in that flight and every COMMAND_ACK and
  STATUSTEXT of the vehicle, in order (arm, takeoff, mode changes, land, disarm).

``--check`` writes nothing and exits 1 if the committed tables differ from what the recordings
give. The simulator reads only the committed tables (``sitl.reference``), never the recordings.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import math
import os
import struct
import sys
from collections import Counter
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

_M = mavutil.mavlink
GCS_SYSID = 255

# firmware key -> the recording folder's name prefix
FIRMWARES = {"px4": "px4-", "ardupilot": "ardupilot-copter-"}
_REAL32 = _M.MAV_PARAM_TYPE_REAL32
# What a GCS sends and what the vehicle answers, the messages of the command sequence.
_GCS_ORDERS = ("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET")
_VEHICLE_ANSWERS = ("COMMAND_ACK", "STATUSTEXT")
# Answers to the connect requests, not part of the default stream.
_NOT_STREAMED = frozenset(
    {"PARAM_VALUE", "COMMAND_ACK", "AUTOPILOT_VERSION", "STATUSTEXT", "GPS_GLOBAL_ORIGIN"}
)


class BuildError(Exception):
    """A recording folder that cannot give a table (named in the message)."""


def _json_number(x: float) -> float | str:
    """JSON has no NaN or infinity: those are written as the strings "nan", "inf", "-inf"."""
    return x if math.isfinite(x) else repr(float(x))


def _messages(path: Path) -> list[Any]:
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega", robust_parsing=True)
    out = []
    try:
        while True:
            msg = conn.recv_match()
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                continue
            out.append(msg)
    finally:
        conn.close()
    return out


def _from_vehicle(msg: Any, sysid: int) -> bool:
    return bool(msg.get_srcSystem() == sysid and msg.get_srcComponent() == 1)


def _decode_param(msg: Any, bytewise: bool) -> float:
    if msg.param_type == _REAL32:
        return float(struct.unpack("<f", struct.pack("<f", msg.param_value))[0])
    if bytewise:
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return float(round(msg.param_value))


def _params(msgs: list[Any], sysid: int, bytewise: bool) -> dict[str, tuple[float, int]]:
    out: dict[str, tuple[float, int]] = {}
    counts = set()
    for m in msgs:
        # index 65535 is no parameter: PX4's _HASH_CHECK after the list (a cache key for QGC)
        if m.get_type() == "PARAM_VALUE" and _from_vehicle(m, sysid) and m.param_index != 65535:
            out.setdefault(m.param_id, (_decode_param(m, bytewise), int(m.param_type)))
            counts.add(int(m.param_count))
    if len(counts) != 1 or len(out) != counts.pop():
        raise BuildError(f"{len(out)} parameters received, PARAM_VALUE.param_count disagrees")
    return out


def _list_rate(msgs: list[Any], sysid: int) -> float:
    """PARAM_VALUEs per second while the vehicle answered PARAM_REQUEST_LIST."""
    times = [
        m._timestamp
        for m in msgs
        if m.get_type() == "PARAM_VALUE" and _from_vehicle(m, sysid) and m.param_index != 65535
    ]
    return round((len(times) - 1) / (times[-1] - times[0]), -1)


def _version(msgs: list[Any], sysid: int) -> dict[str, Any]:
    found = [m for m in msgs if m.get_type() == "AUTOPILOT_VERSION" and _from_vehicle(m, sysid)]
    if not found:
        raise BuildError("no AUTOPILOT_VERSION")
    m = found[0]
    fields = {k: v for k, v in m.to_dict().items() if k != "mavpackettype"}
    sw = int(m.flight_sw_version)
    vtype = sw & 0xFF
    flags = [
        name
        for value, entry in sorted(_M.enums["MAV_PROTOCOL_CAPABILITY"].items())
        if value & int(m.capabilities) and not (name := entry.name).endswith("_ENUM_END")
    ]
    vtypes = {v: e.name for v, e in _M.enums["FIRMWARE_VERSION_TYPE"].items()}
    return {
        "fields": fields,
        "version": f"{sw >> 24 & 0xFF}.{sw >> 16 & 0xFF}.{sw >> 8 & 0xFF}",
        "version_type": vtypes.get(vtype, str(vtype)),
        "capability_flags": flags,
    }


def _telemetry(msgs: list[Any], sysid: int) -> dict[str, Any]:
    mine = [m for m in msgs if _from_vehicle(m, sysid)]
    if len(mine) < 2:
        raise BuildError("too few messages from the vehicle")
    t0, t1 = mine[0]._timestamp, mine[-1]._timestamp
    duration = t1 - t0
    counts = Counter(m.get_type() for m in mine if m.get_type() not in _NOT_STREAMED)
    rates = {t: round(n / duration, 1) for t, n in sorted(counts.items())}
    return {"duration_s": round(duration, 1), "rates_hz": rates}


def _heartbeats(msgs: list[Any], sysid: int) -> list[dict[str, Any]]:
    states: list[dict[str, Any]] = []
    seen: set[tuple[int, ...]] = set()
    t0 = msgs[0]._timestamp
    for m in msgs:
        if m.get_type() != "HEARTBEAT" or not _from_vehicle(m, sysid):
            continue
        key = (m.type, m.autopilot, m.base_mode, m.custom_mode, m.system_status, m.mavlink_version)
        if key in seen:
            continue
        seen.add(key)
        states.append(
            {
                "t_s": round(m._timestamp - t0, 2),
                "type": m.type,
                "autopilot": m.autopilot,
                "base_mode": m.base_mode,
                "custom_mode": m.custom_mode,
                "system_status": m.system_status,
                "mavlink_version": m.mavlink_version,
                "armed": bool(m.base_mode & _M.MAV_MODE_FLAG_SAFETY_ARMED),
            }
        )
    return states


def _sys_status(msgs: list[Any], sysid: int) -> list[dict[str, Any]]:
    """Each distinct (present, enabled, health) of SYS_STATUS's sensor masks, in order."""
    out: list[dict[str, Any]] = []
    for m in msgs:
        if m.get_type() != "SYS_STATUS" or not _from_vehicle(m, sysid):
            continue
        masks = {
            "present": m.onboard_control_sensors_present,
            "enabled": m.onboard_control_sensors_enabled,
            "health": m.onboard_control_sensors_health,
        }
        if masks not in out:
            out.append(masks)
    return out


def _sequence(msgs: list[Any], sysid: int) -> list[dict[str, Any]]:
    """Orders from the GCS to the vehicle and the vehicle's ACKs and STATUSTEXTs, in order."""
    out: list[dict[str, Any]] = []
    t0 = msgs[0]._timestamp
    for m in msgs:
        kind = m.get_type()
        entry: dict[str, Any] = {"t_s": round(m._timestamp - t0, 3), "msg": kind}
        if m.get_srcSystem() == GCS_SYSID and kind in _GCS_ORDERS:
            if getattr(m, "target_system", sysid) not in (0, sysid):
                continue
            entry["from"] = "gcs"
            if kind in ("COMMAND_LONG", "COMMAND_INT"):
                entry["command"] = m.command
                names = ("param1", "param2", "param3", "param4", "param5", "param6", "param7")
                if kind == "COMMAND_INT":
                    names = ("param1", "param2", "param3", "param4", "x", "y", "z")
                entry["params"] = [_json_number(float(getattr(m, n))) for n in names]
            elif kind == "SET_MODE":
                entry["base_mode"], entry["custom_mode"] = m.base_mode, m.custom_mode
            else:
                entry["param_id"] = m.param_id
                entry["param_value"] = _json_number(float(m.param_value))
        elif _from_vehicle(m, sysid) and kind in _VEHICLE_ANSWERS:
            entry["from"] = "vehicle"
            if kind == "COMMAND_ACK":
                entry["command"], entry["result"] = m.command, m.result
            else:
                entry["severity"], entry["text"] = m.severity, m.text
        else:
            continue
        out.append(entry)
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def build_table(folder: Path, firmware: str) -> dict[str, Any]:
    """The reference table of one firmware's recording folder."""
    bytewise = firmware == "px4"
    files = sorted(folder.glob("*.tlog"))
    connect = [folder / f"connect-vehicle-{i}.tlog" for i in (1, 2, 3)]
    flight = folder / "flight-one-vehicle.tlog"
    for path in [*connect, flight]:
        if not path.is_file():
            raise BuildError(f"{path}: missing")
    first = _messages(connect[0])
    params = _params(first, 1, bytewise)
    others = [_params(_messages(p), i, bytewise) for i, p in enumerate(connect[1:], start=2)]
    varying = sorted(
        n for n, (v, _) in params.items() if any(o.get(n, (v, 0))[0] != v for o in others)
    )
    version = _version(first, 1)
    flight_msgs = _messages(flight)
    return {
        "provenance": {
            "firmware": firmware,
            "folder": folder.name,
            "version": version["version"],
            "files": {p.name: _sha256(p) for p in files},
            "built_by": "sitl/reference/build.py",
        },
        "params": {
            "source": connect[0].name,
            "count": len(params),
            "encoding": "bytewise" if bytewise else "c_cast",
            "list_rate_per_s": _list_rate(first, 1),
            "vary_by_vehicle": varying,
            "table": [[n, _json_number(v), t] for n, (v, t) in sorted(params.items())],
        },
        "telemetry": {"source": connect[0].name, **_telemetry(first, 1)},
        "autopilot_version": {"source": connect[0].name, **version},
        "heartbeats": {"source": flight.name, "states": _heartbeats(flight_msgs, 1)},
        "sys_status": {"source": flight.name, "sensors": _sys_status(flight_msgs, 1)},
        "sequence": {"source": flight.name, "events": _sequence(flight_msgs, 1)},
    }


def find_folder(golden: Path, firmware: str) -> Path:
    prefix = FIRMWARES[firmware]
    found = sorted(p for p in golden.iterdir() if p.is_dir() and p.name.startswith(prefix))
    if len(found) != 1:
        raise BuildError(f"{golden}: expected one folder {prefix}*, found {len(found)}")
    return found[0]


def build_all(golden: Path) -> dict[str, dict[str, Any]]:
    """Every firmware's table from the recordings under ``golden``."""
    if not golden.is_dir():
        raise BuildError(f"{golden}: no such folder")
    return {fw: build_table(find_folder(golden, fw), fw) for fw in FIRMWARES}


def encode(table: dict[str, Any]) -> bytes:
    """The committed form: compact JSON, gzip with no timestamp (the same bytes every build)."""
    text = json.dumps(table, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("golden", type=Path, help="the recordings folder (../shared/golden)")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent, help="where tables go")
    ap.add_argument("--check", action="store_true", help="compare with the committed tables")
    args = ap.parse_args(argv)
    try:
        tables = build_all(args.golden)
    except (BuildError, OSError) as e:
        print(f"reference build: {e}", file=sys.stderr)
        return 2
    stale = []
    for fw, table in tables.items():
        path = args.out / f"{fw}.json.gz"
        data = encode(table)
        if args.check:
            if not path.is_file() or path.read_bytes() != data:
                stale.append(str(path))
            continue
        path.write_bytes(data)
        n = table["params"]["count"]
        print(f"{path}: {n} parameters, {table['provenance']['version']}, {len(data)} bytes")
    if stale:
        print("reference tables differ from the recordings: " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
