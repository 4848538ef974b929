"""Simulator capacity: vehicles sustained in real time at 50 Hz telemetry, and x-speed for 3.

A vehicle "keeps up" when the ground station receives at least 95 % of the LOCAL_POSITION_NED
(and ATTITUDE) messages it should at 50 Hz of sim time, and the physics clock does not lag.
Telemetry is counted by a receiver in a separate process (as a real GCS would be), so the
figures are the simulator's alone. Prints its figures; no pass/fail.

    .venv/bin/python bench/bench_sitl.py [--quick]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import select
import socket
import sys
import time
from collections import Counter

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil

from sitl.config import SimSection, TelemetryRates, VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock, ScaledClock

M = mavutil.mavlink
RATE_HZ = 50.0
WATCH = (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ATTITUDE)


def _receiver(ports: list[int], seconds: float, ready: object, out: object) -> None:
    socks = []
    for p in ports:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", p))
        s.setblocking(False)
        socks.append(s)
    ready.set()  # type: ignore[attr-defined]
    counts: Counter[tuple[int, int]] = Counter()
    start = None
    end = time.monotonic() + seconds + 30.0
    while time.monotonic() < end:
        r, _, _ = select.select(socks, [], [], 0.1)
        for s in r:
            for _ in range(512):
                try:
                    data = s.recv(2048)
                except BlockingIOError:
                    break
                if start is None:
                    start = time.monotonic()
                    end = start + seconds
                # A datagram may carry several MAVLink 2 packets back to back.
                i = 0
                while i + 10 <= len(data) and data[i] == 0xFD:
                    msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
                    counts[(data[i + 5], msgid)] += 1
                    i += 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
    out.put(dict(counts))  # type: ignore[attr-defined]


def _sim() -> SimSection:
    rates = TelemetryRates(
        local_position_ned=RATE_HZ,
        attitude=RATE_HZ,
        attitude_quaternion=RATE_HZ,
        global_position_int=RATE_HZ,
    )
    return SimSection(rates=rates)


def _specs(n: int, ports: list[int]) -> list[VehicleSpec]:
    """``n`` vehicles (PX4 and ArduPilot alternating); ``ports``: n GCS ports then n sources."""
    return [
        VehicleSpec(
            f"v{i}",
            "px4" if i % 2 == 0 else "ardupilot",
            i + 1,
            f"udpin:127.0.0.1:{ports[i]}",
            (float(i % 8), float(i // 8)),
            VehicleSim(local_port=ports[n + i]),
        )
        for i in range(n)
    ]


def run(n: int, speed: float, seconds: float) -> tuple[float, float]:
    """(worst vehicle's share of expected messages, median physics lag in sim s)."""
    all_ports = free_udp_ports(2 * n)
    ports = all_ports[:n]
    ctx = mp.get_context("spawn")
    ready, out = ctx.Event(), ctx.Queue()
    proc = ctx.Process(target=_receiver, args=(ports, seconds, ready, out))
    proc.start()
    ready.wait(20)
    fleet = Fleet(_specs(n, all_ports), clock=ScaledClock(speed), sim=_sim())
    lags = []
    with fleet:
        t_end = time.monotonic() + seconds + 1.0
        while time.monotonic() < t_end:
            time.sleep(0.1)
            lags.append(fleet.clock.now() - fleet._t_phys)
    # The median: one scheduling hiccup on a loaded machine is not "falling behind".
    lag = sorted(lags)[len(lags) // 2]
    counts = out.get(timeout=60)
    proc.join(10)
    expected = RATE_HZ * speed * seconds
    worst = min(min(counts.get((i + 1, mid), 0) for mid in WATCH) / expected for i in range(n))
    return worst, lag


def cpu_capacity(n: int, sim_seconds: float) -> float:
    """Sim seconds per CPU second for ``n`` vehicles, lock-step (immune to other load)."""
    ports = free_udp_ports(2 * n)
    socks = []
    for p in ports[:n]:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", p))
        socks.append(s)
    fleet = Fleet(_specs(n, ports), clock=ManualClock(), sim=_sim())
    try:
        dt = 1.0 / fleet.sim.physics_hz
        steps = round(sim_seconds / dt)
        t0 = time.thread_time()
        for _ in range(steps):
            fleet.step(dt)
        cpu = time.thread_time() - t0
    finally:
        fleet.stop()
        for s in socks:
            s.close()
    return steps * dt / cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer, shorter runs")
    ap.add_argument("--only", choices=("realtime", "speed"), default=None)
    args = ap.parse_args()
    seconds = 2.0 if args.quick else 4.0
    print(
        f"simulator bench: telemetry {RATE_HZ:g} Hz (LOCAL_POSITION_NED, ATTITUDE, "
        f"ATTITUDE_QUATERNION, GLOBAL_POSITION_INT) + defaults; {os.cpu_count()} cores"
    )
    print("lock-step CPU capacity (sim seconds per CPU second of the simulator thread):")
    for n in (1, 3, 8, 16, 32, 48, 64):
        cap = cpu_capacity(n, 4.0 if args.quick else 10.0)
        print(f"  {n:3d} vehicles: x{cap:6.1f}", flush=True)
    print("wall-clock runs (a shared machine's load lowers these):")
    best_n = 0
    counts = () if args.only == "speed" else (8, 16, 24, 32, 40, 48, 64)
    for n in counts:
        share, lag = run(n, 1.0, seconds)
        ok = share >= 0.95 and lag < 0.1
        print(
            f"  real time, {n:3d} vehicles: worst vehicle got {share * 100:5.1f} % of its "
            f"messages, median physics lag {lag * 1000:5.1f} ms -> {'keeps up' if ok else 'FALLS BEHIND'}",
            flush=True,
        )
        if not ok:
            break
        best_n = n
    print(f"vehicles sustained in real time at {RATE_HZ:g} Hz: {best_n}")
    best_speed = 0.0
    speeds = () if args.only == "realtime" else (10, 20, 30, 40, 60, 80)
    for speed in speeds:
        share, lag = run(3, float(speed), seconds)
        ok = share >= 0.95 and lag < 0.1 * speed
        print(
            f"  3 vehicles at x{speed:<3d}: worst vehicle got {share * 100:5.1f} % of its "
            f"messages, median physics lag {lag:6.3f} sim s -> {'keeps up' if ok else 'FALLS BEHIND'}",
            flush=True,
        )
        if not ok:
            break
        best_speed = float(speed)
    print(f"speed-up sustained with 3 vehicles at {RATE_HZ:g} Hz: x{best_speed:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
