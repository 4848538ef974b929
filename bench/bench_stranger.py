"""A stranger's barrage at a vehicle's port: what dropping it costs the ground station.

Two parts, in one process:

- **Per datagram.** The udpin reader's decision for one datagram from an address no vehicle is
  pinned at (``Link._from_unpinned``: the frame-header walk, then a drop), for junk, a valid
  MAVLink packet of an unknown system and a spoofed HEARTBEAT of a flown system id (past the
  probe budget: dropped unread), against what decoding the same bytes costs (pymavlink's
  ``parse_buffer``, which the reader did for every datagram before pinning). Best of 5 batches.
- **In flight.** The indoor mission (3 PX4s, ``gcs dry-run``'s code path, real time, loop at
  50 Hz) while another process sends ``--frames`` datagrams (junk, valid MAVLink, spoofed
  HEARTBEATs of alpha, a third each) as fast as it can at alpha's GCS port, once the swarm flies
  its path. Counted over the barrage: late ticks (a gap over twice the loop period), failsafe
  holds, what the stranger received, what the link counted as dropped.

    .venv/bin/python bench/bench_stranger.py [--frames N]
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import json
import logging
import multiprocessing as mp
import os
import socket
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import yaml
from pymavlink import mavutil

from gcs.config.mission import load_mission
from gcs.link import Link
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.mission.runner import MissionRunner, RunOptions
from sitl.testing import Stranger, free_udp_ports
from spacetime.clock import ScaledClock

M = mavutil.mavlink
ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
RATE_HZ = 50.0
KINDS = ("junk", "valid", "spoof")
CONTROL_S = 3.0


# -- per datagram ---------------------------------------------------------------------------------
def _samples() -> dict[str, bytes]:
    s = Stranger(("127.0.0.1", 9), spoof_sysid=1)
    try:
        return {k: s.packet(k) for k in KINDS}
    finally:
        s.sock.close()


def per_datagram(n: int = 20_000) -> dict[str, tuple[float, float]]:
    """Kind -> (reader's drop, us; pymavlink decode, us), best of 5 batches of ``n``."""
    link = Link("udpin:127.0.0.1:9", clock=ScaledClock(1.0))
    link.attach(1, "alpha")
    assert link.peers is not None
    link.peers.offer(1, ("127.0.0.1", 14580), 0.0, signing=False, signed=False)
    link.peers.may_probe(0.0)
    link.peers._tokens = 0.0  # the probe budget spent: a flood is past it at once
    stranger = ("127.0.0.1", 40000)
    out = {}
    for kind, data in _samples().items():
        best_drop = best_parse = float("inf")
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(n):
                link._from_unpinned(stranger, data, 0.0)
            best_drop = min(best_drop, (time.perf_counter() - t0) / n)
            parser = M.MAVLink(None)
            parser.robust_parsing = True
            t0 = time.perf_counter()
            for _ in range(n):
                parser.parse_buffer(data)
            best_parse = min(best_parse, (time.perf_counter() - t0) / n)
        out[kind] = (best_drop * 1e6, best_parse * 1e6)
    return out


def per_datagram_read(n: int = 5000) -> dict[str, tuple[float, float]]:
    """Kind -> (the udpin reader on a real socket, us; the pymavlink way: recvfrom(65535) and
    parse_buffer, as the reader did for every datagram before pinning), best of 5 fills of
    ``n`` datagrams queued in the kernel (the syscall included)."""

    async def main() -> dict[str, tuple[float, float]]:
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=ScaledClock(1.0), heartbeat_hz=0)
        link.attach(1, "alpha")
        out = {}
        async with link:
            assert link.peers is not None and link._udp is not None and link._reader_fd is not None
            asyncio.get_running_loop().remove_reader(link._reader_fd)  # we drive the reader
            link.peers.offer(1, ("127.0.0.1", 14580), 0.0, signing=False, signed=False)
            link.peers._tokens, link.peers._tokens_t = 0.0, link.clock.now()
            tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock, target = link._udp, ("127.0.0.1", port)
            for kind, data in _samples().items():
                best_reader = best_plain = float("inf")
                for _ in range(5):
                    for way in ("reader", "plain"):
                        # alpha keeps talking from its pin, and the probe budget is spent
                        link.peers.heard(("127.0.0.1", 14580), link.clock.now())
                        link.peers._tokens, link.peers._tokens_t = 0.0, link.clock.now()
                        for _ in range(n):
                            tx.sendto(data, target)
                        parser = M.MAVLink(None)
                        parser.robust_parsing = True
                        got, t0 = 0, time.perf_counter()
                        if way == "reader":
                            before = link.peers.dropped
                            while True:
                                link._drain_udp()
                                if link.peers.dropped - before == got:
                                    break
                                got = link.peers.dropped - before
                        else:
                            while True:
                                try:
                                    parser.parse_buffer(sock.recvfrom(65535)[0])
                                    got += 1
                                except BlockingIOError:
                                    break
                        dt = (time.perf_counter() - t0) / max(got, 1)
                        if way == "reader":
                            best_reader = min(best_reader, dt)
                        else:
                            best_plain = min(best_plain, dt)
                out[kind] = (best_reader * 1e6, best_plain * 1e6)
            tx.close()
        return out

    return asyncio.run(main())


# -- in flight ------------------------------------------------------------------------------------
def _barrage(target: tuple[str, int], frames: int, rate: float, go: Any, done: Any) -> None:
    """The stranger's process: ``frames`` datagrams at ``target`` once ``go`` is set, at
    ``rate`` a second (0: as fast as it can)."""
    samples = list(_samples().values())
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    received = 0
    if not go.wait(300.0):
        return
    t0 = time.perf_counter()
    sent = 0
    while sent < frames:
        if rate > 0:
            ahead = sent / rate - (time.perf_counter() - t0)
            if ahead > 0.001:
                time.sleep(ahead)
        try:
            sock.sendto(samples[sent % 3], target)
            sent += 1
        except BlockingIOError:
            time.sleep(0)
        try:
            while True:
                received += len(sock.recv(65536))
        except OSError:
            pass
    t1 = time.perf_counter()
    time.sleep(0.5)
    try:
        while True:
            received += len(sock.recv(65536))
    except OSError:
        pass
    done.put(
        {"sent": sent, "seconds": t1 - t0, "received_bytes": received, "port": sock.getsockname()}
    )


def write_mission(folder: Path) -> Path:
    data: dict[str, Any] = json.loads(
        json.dumps(yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text()))
    )
    ports = free_udp_ports(6)
    for i, v in enumerate(data["vehicles"].values()):
        v["link"] = f"udpin:127.0.0.1:{ports[i]}"
        v["sim"]["local_port"] = ports[3 + i]
    data["qtable"] = str(ROOT / "qtables" / "trained-indoor-3.yaml")
    data["flight"]["rate_hz"] = RATE_HZ
    out = folder / "bench-stranger.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def _window(runner: MissionRunner, notes: list[str], t0: float, t1: float) -> dict[str, Any]:
    """Ticks, late ticks, the longest gap and holds within [t0, t1] (clock seconds)."""
    period = 1.0 / RATE_HZ
    times = [t for t in runner.stats.tick_times if t0 <= t <= t1]
    gaps = [b - a for a, b in itertools.pairwise(times)]
    holds = [n for n in notes if "HOLD" in n and t0 <= float(n[1:8]) <= t1]
    return {
        "ticks": len(times),
        "late_ticks": sum(g > 2.0 * period for g in gaps),
        "max_gap_ms": 1e3 * max(gaps) if gaps else float("nan"),
        "holds": holds,
    }


def in_flight(frames: int, rate: float, elsewhere: bool = False) -> dict[str, Any]:
    """One flight with the barrage at alpha's GCS port (``elsewhere``: at a port nobody holds,
    so the sender's own cost on this machine is in the figures but none of the reader's)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = write_mission(Path(tmp))
        mission = load_mission(path)
        port = int(mission.vehicles["alpha"].link.rsplit(":", 1)[1])
        if elsewhere:
            (port,) = free_udp_ports(1)
        clock = ScaledClock(1.0)
        ctx = mp.get_context("spawn")
        go, done = ctx.Event(), ctx.Queue()
        proc = ctx.Process(target=_barrage, args=(("127.0.0.1", port), frames, rate, go, done))
        proc.start()
        notes: list[str] = []
        runner = MissionRunner(
            mission,
            path,
            clock,
            RunOptions(
                flight_root=Path(tmp) / "flights", notify=notes.append, install_signals=False
            ),
        )
        window: dict[str, float] = {}

        def start_when_flying() -> None:
            while runner.phase != "formation":
                if runner.phase == "done":
                    return
                time.sleep(0.05)
            time.sleep(CONTROL_S + 1.0)
            window["t0"] = clock.now()
            go.set()

        fleet = mission_fleet(mission, clock=clock)
        with fleet:
            threading.Thread(target=start_when_flying, daemon=True).start()
            report = asyncio.run(runner.run())
        try:
            stranger = done.get(timeout=60.0)
        finally:
            proc.join(10.0)
            if proc.is_alive():
                proc.terminate()
        t0 = window.get("t0", float("nan"))
        t1 = t0 + stranger["seconds"] + 1.0  # the barrage, plus a second to drain what it left
        src = f"{stranger['port'][0]}:{stranger['port'][1]}"
        rows = [r for r in report.link_drops if r["source"] == src]
        return {
            "outcome": report.outcome,
            "sent": stranger["sent"],
            "send_s": stranger["seconds"],
            "received_bytes": stranger["received_bytes"],
            "counted": rows[0]["datagrams"] if rows else 0,
            "spoofs": rows[0]["spoofs"] if rows else 0,
            "barrage": _window(runner, notes, t0, t1),
            # the same flight just before the barrage: what this machine's load alone does
            "control": _window(runner, notes, t0 - CONTROL_S, t0),
        }


def _print_flight(f: dict[str, Any], rate: float, elsewhere: bool) -> None:
    pace = "as fast as it can" if rate <= 0 else f"paced at {rate:,.0f}/s"
    got = f["sent"] / f["send_s"] if f["send_s"] > 0 else float("nan")
    where = "a port nobody holds (control)" if elsewhere else "alpha's port"
    print(
        f"in flight, stranger {pace}: {f['sent']} datagrams at {where} in "
        f"{f['send_s']:.2f} s ({got:,.0f}/s); flight {f['outcome']}"
    )
    print(
        f"  link counted {f['counted']} dropped ({f['spoofs']} spoofs decoded within the probe "
        f"budget; the rest lost in the kernel's full buffer); the stranger received "
        f"{f['received_bytes']} bytes"
    )
    for name in ("control", "barrage"):
        w = f[name]
        span = f"{CONTROL_S:.0f} s before" if name == "control" else "barrage + 1 s"
        print(
            f"  {span:>14}: {w['ticks']:4d} ticks, {w['late_ticks']:3d} late "
            f"(gap > {2e3 / RATE_HZ:.0f} ms), longest gap {w['max_gap_ms']:6.1f} ms, "
            f"{len(w['holds'])} holds"
        )
        for h in w["holds"]:
            print(f"      {h}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100_000)
    ap.add_argument(
        "--rates",
        default="0,20000",
        help="comma-separated send rates of the stranger, datagrams/s (0: as fast as it can)",
    )
    args = ap.parse_args()
    logging.getLogger("gcs.link").setLevel(logging.ERROR)  # the events are counted, not shown
    print("per datagram from an unpinned address, the decision only (best of 5 batches of 20000):")
    print(f"  {'kind':6} {'reader drops it':>16} {'pymavlink decode':>17} {'ratio':>6}")
    for kind, (drop, parse) in per_datagram().items():
        print(f"  {kind:6} {drop:13.2f} us {parse:14.2f} us {parse / drop:6.1f}")
    print("per datagram read from a socket (best of 5 fills of 5000, the syscall included):")
    print(f"  {'kind':6} {'udpin reader':>16} {'recvfrom+decode':>17} {'ratio':>6}")
    for kind, (ours, plain) in per_datagram_read().items():
        print(f"  {kind:6} {ours:13.2f} us {plain:14.2f} us {plain / ours:6.1f}")
    print(f"indoor mission, 3 PX4 in this process's simulator, real time, loop {RATE_HZ:.0f} Hz")
    for rate in (float(r) for r in args.rates.split(",")):
        for elsewhere in (False, True):
            _print_flight(in_flight(args.frames, rate, elsewhere), rate, elsewhere)


if __name__ == "__main__":
    main()
