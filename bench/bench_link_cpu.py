"""CPU per message on the GCS's receive and send paths, in-process (no sockets read, no load).

What one real PX4's traffic costs the link layer: the frames PX4 instance 1 sent during a
recorded one-vehicle flight (``../shared/golden/px4-1.16.0-sih/flight-one-vehicle.tlog``),
grouped 1-6 to a datagram as PX4 batches them, fed through ``Link.receive`` of a pinned udpin
link with the flight's tlog tap attached (a real ``TlogWriter``); then velocity setpoints sent
through ``Vehicle.send_velocity`` to a pinned address (real ``sendto`` on 127.0.0.1, the tlog
tap again). Thread CPU time, so the figures hold on a loaded machine; the best of five runs.

``--decode-all`` adds a ``"*"`` subscriber (every frame decoded, as before routing by id).
``--pose-source outdoor|indoor`` also attaches the mission runner's pose source
(``MavlinkPoseSource`` over ``MissionFrames`` of ``mission_configs/missions/field-px4.yaml`` or
``indoor-px4.yaml``; outdoors the frame is learnt from the recording's first HOME_POSITION, as
the runner learns it before flight), so the figure covers the flight's whole receive path.
Run it against another checkout's code with ``PYTHONPATH=that/checkout`` to compare
versions in one sitting.

    .venv/bin/python bench/bench_link_cpu.py [--decode-all] [--pose-source outdoor|indoor] [--profile]
"""

from __future__ import annotations

import argparse
import asyncio
import cProfile
import io
import os
import pstats
import socket
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
from pymavlink import mavutil

import gcs
from gcs.config.mission import load_mission
from gcs.link import LinkManager
from gcs.link.frame_routing import whole_v2_frames
from gcs.pose.mavlink_source import MavlinkPoseSource
from gcs.pose.mission_frames import MissionFrames
from gcs.record.tlog import TlogWriter
from spacetime.clock import ManualClock

M = mavutil.mavlink
RECORDING = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "golden"
    / "px4-1.16.0-sih"
    / "flight-one-vehicle.tlog"
)
MISSIONS = Path(__file__).resolve().parents[1] / "mission_configs" / "missions"
SITES = {"outdoor": MISSIONS / "field-px4.yaml", "indoor": MISSIONS / "indoor-px4.yaml"}


def first_frame(dgrams: list[bytes], msgid: int) -> bytes:
    """The first frame of id ``msgid`` in the (MAVLink 2) datagrams."""
    for d in dgrams:
        for off, size, mid in whole_v2_frames(d) or ():
            if mid == msgid:
                return d[off : off + size]
    raise LookupError(f"{RECORDING}: no frame of message id {msgid}")


def px4_datagrams() -> tuple[list[bytes], int]:
    conn = mavutil.mavlink_connection(str(RECORDING), robust_parsing=True)
    frames = []
    while (m := conn.recv_match(blocking=False)) is not None:
        if m.get_type() != "BAD_DATA" and m.get_srcSystem() == 1:
            frames.append(bytes(m.get_msgbuf()))
    conn.close()
    rng = np.random.default_rng(1)
    out, i = [], 0
    while i < len(frames):
        k = int(rng.integers(1, 7))
        out.append(b"".join(frames[i : i + k]))
        i += k
    return out, len(frames)


async def measure(
    decode_all: bool, sends: int, site: str | None, prof: cProfile.Profile | None = None
) -> tuple[float, float]:
    dgrams, nframes = px4_datagrams()
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.setblocking(False)
    addr = peer.getsockname()
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    with tempfile.TemporaryDirectory() as tmp:
        tlog = TlogWriter(Path(tmp) / "flight.tlog")
        mgr = LinkManager(ManualClock(), heartbeat_hz=0)
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1, "px4")
        mgr.add_tap(tlog.tap)
        await mgr.open()
        link = veh.link
        try:
            if decode_all:
                link.subscribe("*", lambda s, m: None)
            hb = M.MAVLink(None, srcSystem=1, srcComponent=1)
            link.receive(
                bytes(M.MAVLink_heartbeat_message(2, 12, 145, 6 << 16, 4, 3).pack(hb)), addr
            )
            poses = None
            if site is not None:
                frames = MissionFrames(load_mission(SITES[site]))
                if frames.outdoor:
                    link.receive(first_frame(dgrams, M.MAVLINK_MSG_ID_HOME_POSITION), addr)
                    if frames.learn("alpha", veh.state) is None:
                        raise RuntimeError("the recording's HOME_POSITION placed no frame")
                poses = MavlinkPoseSource(mgr, mgr.clock, frames=frames)
                await poses.start()
            if prof is not None:
                prof.enable()
            t0 = time.thread_time()
            for d in dgrams:
                link.receive(d, addr)
            rx = (time.thread_time() - t0) / nframes
            if prof is not None:
                prof.disable()
            if poses is not None:
                got = poses.buffer.stats("alpha").samples
                if got == 0:
                    raise RuntimeError("the pose source published no pose")
                await poses.stop()
            v = np.array([0.5, -0.25, 0.1])
            t0 = time.thread_time()
            for _ in range(sends):
                veh.send_velocity(v)
            tx = (time.thread_time() - t0) / sends
        finally:
            await mgr.close()
            tlog._out.close()
            peer.close()
    return rx, tx


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decode-all", action="store_true")
    ap.add_argument("--pose-source", choices=sorted(SITES), default=None)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="cProfile one more receive pass")
    args = ap.parse_args()
    best_rx, best_tx = float("inf"), float("inf")
    for _ in range(args.runs):
        rx, tx = asyncio.run(measure(args.decode_all, 5000, args.pose_source))
        best_rx, best_tx = min(best_rx, rx), min(best_tx, tx)
    if args.profile:
        prof = cProfile.Profile()
        asyncio.run(measure(args.decode_all, 1, args.pose_source, prof))
        text = io.StringIO()
        pstats.Stats(prof, stream=text).sort_stats("tottime").print_stats(25)
        print(text.getvalue())
    where = Path(gcs.__file__).resolve().parents[1]
    print(
        f"{where}{' (decode all)' if args.decode_all else ''}"
        f"{f' (pose source, {args.pose_source})' if args.pose_source else ''}: receive {best_rx * 1e6:.1f} us "
        f"CPU per PX4 frame, send {best_tx * 1e6:.1f} us CPU per setpoint (best of {args.runs}; "
        f"load average {os.getloadavg()[0]:.1f})",
        file=sys.stdout,
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
