"""Shared builders for the recording tests (no tests here): MAVLink packets, tick records."""

from __future__ import annotations

from typing import Any

import numpy as np
from pymavlink import mavutil

from gcs.record.records import TickRecord

ML = mavutil.mavlink
Mav = Any  # a pymavlink MAVLink encoder; the dialect module is chosen at run time


def encoder(sysid: int, compid: int = 1) -> Mav:
    mav = ML.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.robust_parsing = True
    return mav


def heartbeat(mav: Mav, gcs: bool = False) -> bytes:
    if gcs:
        msg = mav.heartbeat_encode(ML.MAV_TYPE_GCS, ML.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    else:
        msg = mav.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_PX4, 0, 0, 0)
    return bytes(msg.pack(mav))


def local_position(mav: Mav, t_ms: int, pos: np.ndarray, vel: np.ndarray) -> bytes:
    msg = mav.local_position_ned_encode(t_ms, *map(float, pos), *map(float, vel))
    return bytes(msg.pack(mav))


def sys_status(mav: Mav, voltage_mv: int, remaining: int) -> bytes:
    msg = mav.sys_status_encode(0, 0, 0, 500, voltage_mv, -1, remaining, 0, 0, 0, 0, 0, 0)
    return bytes(msg.pack(mav))


def statustext(mav: Mav, severity: int, text: str) -> bytes:
    return bytes(mav.statustext_encode(severity, text.encode()).pack(mav))


def setpoint(mav: Mav, target: int, t_ms: int, vel: np.ndarray) -> bytes:
    mask = 0b0000_1111_1100_0111  # use velocity only
    msg = mav.set_position_target_local_ned_encode(
        t_ms, target, 1, ML.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, *map(float, vel), 0, 0, 0, 0, 0
    )
    return bytes(msg.pack(mav))


def setup_signing(mav: Mav, target: int, key: bytes) -> bytes:
    return bytes(mav.setup_signing_encode(target, 1, key, 0).pack(mav))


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
