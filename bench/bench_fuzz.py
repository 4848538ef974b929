"""Hostile traffic over loopback: 10^6 fuzz frames at a flying simulated vehicle and at the GCS.

A simulated PX4 vehicle (real time) is flown by the GCS link layer (``gcs.link``): armed, up to
1.5 m, OFFBOARD on a 20 Hz zero-velocity stream. Then a separate process sends ``sitl.fuzz``
frames as UDP datagrams from its own ports to the vehicle's port and to the GCS's port on
127.0.0.1 (free ports), half each, at a steady rate (``--rate``), until 10^6 frames are out.
Frames come from a pool of seeded records, cycled; a burst datagram counts all its frames.
Nothing in them is a well-formed order to the vehicle or believable news from it (spoofing is
for signing and address pinning to stop; see ``sitl.fuzz``), so a vehicle that stops flying
lost to sheer volume: its receiver fell behind, and our setpoints, queued behind the junk,
arrived too late for PX4's offboard-loss timer (figures in docs/performance.md). Prints frames per second sent, what each receiver did
with what reached it (the kernel drops what a receiver cannot take in time), and whether the
vehicle kept flying. The GCS's udpin link pins the vehicle's address, so the GCS half, coming
from the sender's own port, is dropped unread (the in-process fuzz tests feed junk from the
vehicle's address); a simulated PX4, like the real one, parses datagrams from anyone.
No pass/fail.

    .venv/bin/python bench/bench_fuzz.py [--frames N] [--rate FRAMES_PER_S] [--quick]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import math
import multiprocessing as mp
import os
import socket
import time
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import numpy as np

from gcs.link.connection import Link
from gcs.link.vehicle import Vehicle
from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.fuzz import HostileFrames
from sitl.testing import free_udp_ports
from spacetime.clock import ScaledClock

SEED = 20231103
POOL_RECORDS = 5_000
RATE = 10_000.0
"""Default send rate (frames/s, both sides): about what the two receivers here keep up with."""
ALT_M = 1.5
SYSID = 1


def _sender(targets: dict[str, int], frames: int, rate: float, go: Any, out: Any) -> None:
    """Send ``frames`` hostile frames, half to each target port, at ``rate`` frames/s in all."""
    pools = {
        "vehicle": list(
            HostileFrames(np.random.default_rng([SEED, 1]), "vehicle", SYSID).frames(POOL_RECORDS)
        ),
        "gcs": list(
            HostileFrames(np.random.default_rng([SEED, 2]), "gcs", SYSID, spoof=False).frames(
                POOL_RECORDS
            )
        ),
    }
    socks = {}
    for side in targets:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        socks[side] = s
    sent = dict.fromkeys(targets, 0)
    records = dict.fromkeys(targets, 0)
    errors = 0
    out.put("ready")
    go.wait()
    t0 = time.perf_counter()
    i = total = 0
    while total < frames:
        behind = rate * (time.perf_counter() - t0) - total
        if behind <= 0:
            time.sleep(0.001)
            continue
        for side, port in targets.items():
            f = pools[side][i % POOL_RECORDS]
            try:
                socks[side].sendto(f.data, ("127.0.0.1", port))
                sent[side] += f.count
                records[side] += 1
                total += f.count
            except OSError:  # a full socket buffer: the receiver is behind
                errors += 1
        i += 1
    out.put({"sent": sent, "records": records, "errors": errors, "s": time.perf_counter() - t0})


async def _run(frames: int, rate: float) -> dict[str, Any]:
    gcs_port, veh_port = free_udp_ports(2)
    clock = ScaledClock(1.0)
    url = f"udpin:127.0.0.1:{gcs_port}"
    spec = VehicleSpec("alpha", "px4", SYSID, url, (0.0, 0.0), VehicleSim(local_port=veh_port))
    fleet = Fleet([spec], clock=clock).start()
    link = Link(url, clock=clock)
    await link.open()
    veh = Vehicle("alpha", link, SYSID, "px4")
    flying = True
    worst: dict[str, Any] = {"min_alt_m": math.inf, "max_offset_m": 0.0, "left_offboard": 0}

    async def stream() -> None:
        while flying:
            veh.send_velocity((0.0, 0.0, 0.0))
            await clock.sleep(0.05)

    task = asyncio.create_task(stream())
    try:
        await veh.wait_heartbeat(10)
        await veh.wait_until(lambda s: s.position is not None and s.home is not None, 10)
        await veh.arm()
        await veh.takeoff(ALT_M)
        await veh.wait_until(lambda s: s.position is not None and -s.position.position[2] > 1.3, 20)
        await veh.start_offboard()
        q: Any = mp.Queue()
        go = mp.Event()
        ports = {"vehicle": veh_port, "gcs": gcs_port}
        proc = mp.Process(target=_sender, args=(ports, frames, rate, go, q), daemon=True)
        proc.start()
        while q.empty():  # the sender builds its pools first
            await asyncio.sleep(0.1)
        q.get()
        before = dict(fleet.wire_counts)
        gcs_before = (link.reads, link.bad_packets, veh.state.stats.rejected, link.dropped)
        t0 = time.perf_counter()
        go.set()
        while proc.is_alive():
            await asyncio.sleep(0.05)
            st = fleet["alpha"].state()
            worst["min_alt_m"] = min(worst["min_alt_m"], -st.position[2])
            worst["max_offset_m"] = max(worst["max_offset_m"], math.hypot(*st.position[:2]))
            worst["left_offboard"] += st.mode != "OFFBOARD" or not st.armed
        wall = time.perf_counter() - t0
        sender = q.get(timeout=10)
        proc.join(5)
        await asyncio.sleep(0.5)  # let the receivers drain what is queued
        st = fleet["alpha"].state()
        result = {
            "wall_s": wall,
            "sender": sender,
            "vehicle_wire": {k: fleet.wire_counts[k] - before.get(k, 0) for k in fleet.wire_counts},
            "gcs_reads": link.reads - gcs_before[0],
            "gcs_bad": link.bad_packets - gcs_before[1],
            "gcs_rejected": veh.state.stats.rejected - gcs_before[2],
            "gcs_dropped_unread": link.dropped - gcs_before[3],
            "gcs_unknown_systems": len(link.unknown_systems),
            "gcs_unknown_packets": sum(link.unknown_systems.values()),
            "gcs_link_error": link.error,
            "sim_errors": [e for e in fleet.events if e.kind == "error"],
            "sim_failsafes": [e for e in fleet.events if e.kind == "failsafe"],
            "still_flying": st.armed and st.mode == "OFFBOARD",
            "final": st,
            "worst": worst,
        }
        with contextlib.suppress(Exception):  # the flood may have left the GCS's view odd
            await veh.land()
            await veh.wait_until(lambda s: s.landed, 30)
        return result
    finally:
        flying = False
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await link.close()
        fleet.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--rate", type=float, default=RATE, help="frames/s, both sides together")
    ap.add_argument("--quick", action="store_true", help="10^5 frames")
    args = ap.parse_args()
    frames = 100_000 if args.quick else args.frames
    # the link's drop alarms (one a second while the flood lasts) are counted below instead
    logging.getLogger("gcs.link").setLevel(logging.ERROR)
    r = asyncio.run(_run(frames, args.rate))
    s = r["sender"]
    total = sum(s["sent"].values())
    print(f"hostile frames sent: {total} in {s['s']:.1f} s = {total / s['s']:,.0f} frames/s")
    for side in ("vehicle", "gcs"):
        print(f"  to the {side}: {s['sent'][side]} frames in {s['records'][side]} datagrams")
    print(f"  send errors (socket buffer full): {s['errors']}")
    w = r["vehicle_wire"]
    reached = w.get("reads", 0)
    print(
        f"vehicle side: {reached} datagrams read ({reached / max(1, s['records']['vehicle']):.0%}"
        f" of the hostile ones sent; the GCS's own count too); dropped as bad (CRC, length, prefix)"
        f" {w.get('bad', 0)}, parsed and addressed elsewhere {w.get('not_ours', 0)}, parsed and"
        f" handled {w.get('routed', 0)}; crashes {len(r['sim_errors'])}"
    )
    print(
        f"gcs side: {r['gcs_reads']} datagrams read"
        f" ({r['gcs_reads'] / max(1, s['records']['gcs']):.0%} of the hostile ones sent; the"
        f" vehicle's own count too); dropped unread from an unpinned address"
        f" {r['gcs_dropped_unread']}, dropped as bad {r['gcs_bad']}, from"
        f" {r['gcs_unknown_systems']} foreign system ids"
        f" {r['gcs_unknown_packets']}, rejected as non-finite {r['gcs_rejected']};"
        f" crashes {0 if r['gcs_link_error'] is None else 1} ({r['gcs_link_error']!r})"
    )
    st, worst = r["final"], r["worst"]
    print(
        f"vehicle kept flying: {r['still_flying']} (mode {st.mode}, armed {st.armed});"
        f" lowest {worst['min_alt_m']:.2f} m (hover {ALT_M} m), furthest"
        f" {worst['max_offset_m']:.2f} m from the hover point; samples out of OFFBOARD"
        f" {worst['left_offboard']}"
    )
    for e in r["sim_failsafes"]:
        print(f"  simulator failsafe at {e.time:.1f} s: {e.text}")
    print(
        f"read rates: vehicle {reached / s['s']:,.0f} datagrams/s, gcs"
        f" {r['gcs_reads'] / s['s']:,.0f} datagrams/s; flood lasted {r['wall_s']:.1f} s"
    )


if __name__ == "__main__":
    main()
