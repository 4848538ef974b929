"""Mocap frame -> forwarded message latency at 100 Hz with 3 bodies (target: p99 < 5 ms).

Path measured: the simulated QTM server packs a 6D frame (t0) -> TCP on 127.0.0.1 -> qtm-rt
client parses it -> MocapPoseSource converts to NED and publishes -> PoseForwarder builds an
ODOMETRY message -> the send end point packs it as MAVLink 2 and sends it over UDP to
127.0.0.1 (t1). Printed: median, p99 and max of t1 - t0 per forwarded message, plus the
frame -> PoseSource part alone. Usage: ``python bench/bench_mocap.py [--seconds S]``.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import socket

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from gcs.config.mocap import MocapConfig
from gcs.mocap.forward import PoseForwarder
from gcs.mocap.source import MocapPoseSource
from gcs.pose.source import PoseSample
from sitl.mocap_server import QtmServer
from spacetime.clock import RealClock

BODIES = {"alpha": "cf1", "bravo": "cf2", "charlie": "cf3"}
MOCAP_HZ = 100.0


async def measure(seconds: float) -> tuple[list[float], list[float], int]:
    clock = RealClock()
    sent_at: dict[int, float] = {}
    to_source: list[float] = []
    to_forward: list[float] = []

    def truth() -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        t = clock.now()
        return {
            body: (
                np.array([math.cos(t + k), math.sin(t + k), -1.0 - 0.1 * k]),
                np.array([math.cos(t / 2), 0.0, 0.0, math.sin(t / 2)]),
                t,
            )
            for k, body in enumerate(BODIES.values())
        }

    server = QtmServer(
        truth,
        list(BODIES.values()),
        rate_hz=MOCAP_HZ,
        clock=clock,
        on_frame_sent=lambda n, t: sent_at.__setitem__(n, t),
    )
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    encoder = mavlink.MAVLink(None, srcSystem=255, srcComponent=mavlink.MAV_COMP_ID_MISSIONPLANNER)
    async with server:
        cfg = MocapConfig(system="qualisys", port=server.port, bodies=BODIES, rate_hz=50)
        async with MocapPoseSource(cfg, clock) as source:

            def on_pose(_vehicle: str, sample: PoseSample) -> None:
                t0 = sent_at.get(sample.frame_number)
                if t0 is not None:
                    to_source.append(clock.now() - t0)

            def send(vehicle: str, msg: mavlink.MAVLink_message) -> None:
                out.sendto(msg.pack(encoder), sink.getsockname())
                latest = source.latest(vehicle)
                assert latest is not None
                t0 = sent_at.get(latest.frame_number)
                if t0 is not None:
                    to_forward.append(clock.now() - t0)

            source.on_pose(on_pose)
            fwd = PoseForwarder.from_config(cfg, source, send, clock)
            fwd.start()
            await asyncio.sleep(seconds)
            fwd.stop()
            frames = source.frames_received
    sink.close()
    out.close()
    return to_source, to_forward, frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    to_source, to_forward, frames = asyncio.run(measure(args.seconds))
    print(f"mocap {MOCAP_HZ:.0f} Hz x {len(BODIES)} bodies for {args.seconds:g} s: {frames} frames")
    for name, xs in (("frame -> PoseSource", to_source), ("frame -> forwarded msg", to_forward)):
        a = np.array(xs) * 1e3
        print(
            f"{name:24s} n={a.size:5d}  median {np.median(a):.3f} ms  "
            f"p99 {np.percentile(a, 99):.3f} ms  max {a.max():.3f} ms"
        )
    p99 = float(np.percentile(np.array(to_forward) * 1e3, 99))
    print(f"target p99 < 5 ms: {'met' if p99 < 5.0 else 'NOT met'} ({p99:.3f} ms)")


if __name__ == "__main__":
    main()
