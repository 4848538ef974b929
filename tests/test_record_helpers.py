"""Shared builders for the recording tests (no tests here): MAVLink packets, tick records."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from gcs.record.records import TickRecord

ML = mavutil.mavlink
Mav = Any  # a pymavlink MAVLink encoder; the dialect module is chosen at run time


def _pack(mav: Mav, msg: Any) -> bytes:
    """Pack as ``MAVLink.send`` does: the sequence number advances once per packet."""
    raw = bytes(msg.pack(mav))
    mav.seq = (mav.seq + 1) % 256
    return raw


def encoder(sysid: int, compid: int = 1) -> Mav:
    mav = ML.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.robust_parsing = True
    return mav


def heartbeat(mav: Mav, gcs: bool = False) -> bytes:
    if gcs:
        msg = mav.heartbeat_encode(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    else:
        msg = mav.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_PX4, 0, 0, 0)
    return _pack(mav, msg)


def local_position(mav: Mav, t_ms: int, pos: np.ndarray, vel: np.ndarray) -> bytes:
    msg = mav.local_position_ned_encode(t_ms, *map(float, pos), *map(float, vel))
    return _pack(mav, msg)


def sys_status(mav: Mav, voltage_mv: int, remaining: int) -> bytes:
    msg = mav.sys_status_encode(0, 0, 0, 500, voltage_mv, -1, remaining, 0, 0, 0, 0, 0, 0)
    return _pack(mav, msg)


def statustext(mav: Mav, severity: int, text: str) -> bytes:
    return _pack(mav, mav.statustext_encode(severity, text.encode()))


def setpoint(mav: Mav, target: int, t_ms: int, vel: np.ndarray) -> bytes:
    ignore = ("X", "Y", "Z", "AX", "AY", "AZ", "YAW", "YAW_RATE")  # velocity only
    mask = 0
    for name in ignore:
        mask |= getattr(ML, f"POSITION_TARGET_TYPEMASK_{name}_IGNORE")
    msg = mav.set_position_target_local_ned_encode(
        t_ms, target, 1, ML.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, *map(float, vel), 0, 0, 0, 0, 0
    )
    return _pack(mav, msg)


def setup_signing(mav: Mav, target: int, key: bytes) -> bytes:
    return _pack(mav, mav.setup_signing_encode(target, 1, key, 0))


def random_tick(
    rng: np.random.Generator, t: float, n: int, events: tuple[str, ...] = ()
) -> TickRecord:
    return TickRecord(
        t=t,
        positions=rng.normal(size=(n, 3)),
        velocities=rng.normal(size=(n, 3)),
        active=rng.random(n) < 0.8,
        leader=rng.normal(size=3),
        state=int(rng.integers(0, 5)),
        action=int(rng.integers(0, 11)),
        k_coh=float(rng.random()),
        k_rep=float(rng.random() * 50),
        commanded=rng.normal(size=(n, 3)),
        sent=rng.normal(size=(n, 3)),
        events=events,
    )


FLIGHT_T0 = 100.0  # flight clock at the synthetic flight's first tick


def synthetic_flight(
    folder: Path,
    mission: Path,
    names: tuple[str, ...] = ("alpha", "bravo", "charlie"),
    sysids: tuple[int, ...] = (1, 2, 3),
    duration: float = 20.0,
    rate_hz: float = 10.0,
    t_wall0: float = 1_765_000_000.0,
    record_offset: bool = True,
) -> list[TickRecord]:
    """A flight folder with a plausible formation flight: tlog, controller log, mission copy.

    Vehicles circle a leader that flies the mission's first path leg; returns the ticks written.
    The flight clock reads ``FLIGHT_T0`` at the first tick, when the tlog's wall clock reads
    ``t_wall0``; ``record_offset=False`` leaves that out of the controller log's header (as
    logs written before it was recorded), so only events.log ties the two together.
    """
    from gcs.record.controller_log import ControllerLogWriter
    from gcs.record.flight_folder import FlightFolder
    from gcs.record.tlog import TlogWriter

    rng = np.random.default_rng(3)
    ff = FlightFolder(folder)
    ff.copy_mission(mission)
    tlog = TlogWriter(folder / "mavlink.tlog")
    ctl = ControllerLogWriter(
        folder / "controller.log",
        names,
        clock_offset_s=t_wall0 - FLIGHT_T0 if record_offset else None,
    )
    vehicles = [encoder(s) for s in sysids]
    gcs = encoder(255, 190)
    n = len(names)
    ticks = []
    steps = int(duration * rate_hz)
    for k in range(steps):
        t = k / rate_hz
        tw = t_wall0 + t
        pct = max(0, int(100 - 2 * t))
        leader = np.array([-3.0 + 0.3 * t, 0.0, -1.2])
        ang = 0.2 * t + 2 * np.pi * np.arange(n) / n
        radius = 0.7 + 0.2 * np.sin(0.3 * t)
        pos = leader + np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros(n)])
        pos += rng.normal(scale=0.01, size=pos.shape)
        vel = np.column_stack(
            [0.3 - 0.2 * radius * np.sin(ang), 0.2 * radius * np.cos(ang), np.zeros(n)]
        )
        cmd = vel + rng.normal(scale=0.05, size=vel.shape)
        sent = np.clip(cmd, -0.5, 0.5)
        state = 0 if t < duration / 2 else 2
        events = ("geofence breach: alpha stopped",) if k == steps // 3 else ()
        rec = TickRecord(
            t=FLIGHT_T0 + t,
            positions=pos,
            velocities=vel,
            active=np.ones(n, bool),
            leader=leader,
            state=state,
            action=8 if state == 0 else 9,
            k_coh=0.1,
            k_rep=0.9 if state == 0 else 1.0,
            commanded=cmd,
            sent=sent,
            events=events,
        )
        ctl.write_tick(rec)
        ticks.append(rec)
        for i, mav in enumerate(vehicles):
            if k % int(rate_hz) == 0:
                tlog.write(heartbeat(mav), tw)
                tlog.write(sys_status(mav, max(0, int(16800 - 40 * t - 100 * i)), pct), tw)
            tlog.write(local_position(mav, int(1000 * t), pos[i], vel[i]), tw + 0.004)
            tlog.write(setpoint(gcs, sysids[i], int(1000 * t), sent[i]), tw + 0.001)
        if k == steps // 3:
            tlog.write(statustext(vehicles[0], ML.MAV_SEVERITY_WARNING, "Geofence margin"), tw)
            ff.events.write("alpha", "STATUSTEXT WARNING: Geofence margin", tw)
            ff.events.write(
                "gcs", "geofence breach: alpha stopped", tw + 0.0005
            )  # the runner's note
    tlog.close()
    ctl.close()
    ff.close()
    return ticks


def replay_cli(argv: list[str]) -> int:
    """``gcs replay ...`` through its own parser only (other subcommands are not imported)."""
    import argparse

    from gcs.commands import replay

    parser = argparse.ArgumentParser(prog="gcs")
    replay.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    status: int = args.func(args)
    return status
