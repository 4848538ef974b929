"""Round trip seen by the vehicle: pose out, answering setpoint in, GCS against pymavlink and MAVSDK.

A probe process (``bench/px4_probe.py``) plays N PX4 vehicles in OFFBOARD with the full message
mix of a real PX4 v1.16 (``../shared/golden/``), each on its own UDP port, and stamps every
LOCAL_POSITION_NED it sends; a pose's round trip ends when the first new setpoint to that
vehicle arrives after it. Against the same probe, one after the other in one run, each in a
process of its own and with the same control law (``Controller.step`` of the same mission):

- ``gcs``: the real ``MissionRunner`` (links with pinning, the tlog, the controller log, the pose
  source, failsafes, takeover watch, the control loop), with only the steps a real autopilot
  is needed for left out (preflight, takeoff, the OFFBOARD switch, landing): the probe's
  vehicles are in the air and in OFFBOARD already. Figures over the formation phase.
- ``pymavlink``: a plain script, one ``mavlink_connection`` per vehicle, epoll, every datagram
  decoded, the same telemetry rates requested as the GCS requests; after each wake-up, one ``controller.step`` with the newest poses and one
  SET_POSITION_TARGET_LOCAL_NED to every vehicle whose pose was new.
- ``mavsdk``: MAVSDK-Python (libmavsdk in-process), one ``udpin`` connection per vehicle,
  ``Telemetry.subscribe_position_velocity_ned`` at the loop rate (``set_rate_...``); after each wake-up one ``controller.step`` and
  ``Offboard.set_velocity_ned`` for every vehicle whose pose was new (MAVSDK sends it at once,
  and re-sends the last one at 20 Hz by itself; the probe counts no repeat as an answer).

Prints, per fleet size: median, p99 and max round trip (to the first setpoint with a new
velocity), the same to the first setpoint of any velocity, the whole-fleet stalls (quarter
seconds in which the fleet's median exceeded 50 ms: a process kept off the cores), the poses
answered, the slowest vehicle's rate of answers, the client's CPU, and the ratios gcs/pymavlink
and gcs/mavsdk; with ``--repeat R`` each case runs R times, the clients taking turns, and the
table holds the medians. The GCS client's note adds its loop's own figures and the garbage
collections inside the measured window. ``BENCH_SAMPLES=folder`` saves every sample (pose
time, round trip, vehicle) of each case; ``BENCH_HOOK=script.py`` runs a diagnostic script in
the GCS client before it starts (its ``dump()``, if any, after the flight).

    .venv/bin/python bench/bench_roundtrip.py [--vehicles 3 32 100] [--rate 50] [--seconds 15]
        [--only gcs pymavlink mavsdk] [--repeat R] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import json
import multiprocessing as mp
import os
import pstats
import queue
import select
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
import yaml
from px4_probe import run_probe
from pymavlink import mavutil

from gcs.config.mission import load_mission
from gcs.mission.controller import Controller, load_mission_qtable
from gcs.mission.runner import TELEMETRY_RATES_HZ, MissionRunner, RunOptions
from sitl.testing import free_udp_ports
from spacetime import event_loop
from spacetime.clock import ScaledClock

M = mavutil.mavlink
ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
SPACING_M = 2.0
WARMUP_S = (
    3.0  # the first seconds of each loop (pinning, rate requests, a backlog) are not measured
)
VELOCITY_MASK = 3527
CLIENTS = ("gcs", "pymavlink", "mavsdk")
CLIENT_SLACK_S = 150.0  # what a client may take beyond its measured seconds (connecting)


# -- the mission ---------------------------------------------------------------------------------
def grid(n: int) -> list[tuple[float, float]]:
    cols = max(1, int(np.ceil(np.sqrt(n))))
    w = (cols - 1) * SPACING_M
    return [((i // cols) * SPACING_M, (i % cols) * SPACING_M - w / 2) for i in range(n)]


def write_mission(folder: Path, n: int, rate_hz: float, seconds: float, ports: list[int]) -> Path:
    """``n`` PX4 vehicles on a 2 m grid in an empty room, one udpin port each, at ``rate_hz``."""
    base = yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text())
    data: dict[str, Any] = json.loads(json.dumps(base))
    starts = grid(n)
    depth = max(s[0] for s in starts)
    half = max(abs(s[1]) for s in starts)
    data["world"] = {
        "arena": {
            "north": [-4.0, depth + 60.0],
            "east": [-half - 6.0, half + 6.0],
            "ceiling": 3.0,
        },
        "obstacles": [],
        "path": {"waypoints": [[depth / 2, 0.0], [depth + 50.0, 0.0]], "speed": 0.5},
    }
    data["vehicles"] = {
        f"v{i + 1:03d}": {
            "autopilot": "px4",
            "sysid": i + 1,
            "link": f"udpin:127.0.0.1:{ports[i]}",
            "start": list(starts[i]),
        }
        for i in range(n)
    }
    data["qtable"] = str(ROOT / "qtables" / "trained-paper-32.yaml")
    data["name"] = f"bench-roundtrip-{n}"
    data["flight"]["rate_hz"] = rate_hz
    data["flight"]["mission_timeout_s"] = seconds + WARMUP_S
    out = folder / f"bench-roundtrip-{n}-{ports[0]}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


# -- (a) the GCS ---------------------------------------------------------------------------------
class ProbeRunner(MissionRunner):
    """The real runner; what needs a real autopilot is left out (the probe flies already)."""

    window: tuple[float, float] = (0.0, 0.0)

    async def _preflight(self) -> None:
        return None

    async def _takeoff_all(self) -> None:
        return None

    async def _offboard_all(self) -> None:
        self.phase = "offboard"
        loop = getattr(self, "loop", None)  # the ControlLoop, where the stream has its owner
        if loop is not None:
            loop.hover(self.monitor.flying())
        else:
            self.streaming = set(self.monitor.flying())

    async def _formation_flight(self) -> None:
        t0 = time.monotonic()
        try:
            await super()._formation_flight()
        finally:
            self.window = (t0 + WARMUP_S, time.monotonic())

    async def _land_all(self) -> None:
        self.phase = "landing"
        self.formation = False
        loop = getattr(self, "loop", None)
        if loop is not None:
            await loop.stop(0.0)


def _gc_pauses() -> list[tuple[float, float]]:
    """(monotonic start, wall s) of every garbage collection from now on (appended to the list)."""
    pauses: list[tuple[float, float]] = []
    started = [0.0]

    def on_gc(phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            started[0] = time.monotonic()
        else:
            pauses.append((started[0], time.monotonic() - started[0]))

    gc.callbacks.append(on_gc)
    return pauses


def gcs_client(path: str, seconds: float, profile: bool, out: Any) -> None:
    hook: dict[str, Any] = {}
    if os.environ.get("BENCH_HOOK"):  # a diagnostic script run in the client first
        exec(Path(os.environ["BENCH_HOOK"]).read_text(), hook)
    mission = load_mission(path)
    notes: list[str] = []
    prof = cProfile.Profile() if profile else None
    with tempfile.TemporaryDirectory(prefix="bench-roundtrip-") as tmp:
        verbose = bool(os.environ.get("BENCH_VERBOSE"))
        opts = RunOptions(
            flight_root=Path(tmp),
            notify=print if verbose else notes.append,
            install_signals=False,
            audit="off",
        )
        runner = ProbeRunner(mission, path, ScaledClock(1.0), opts)
        pauses = _gc_pauses()
        cpu0 = time.process_time()
        if prof is not None:
            prof.enable()
        report = event_loop.run(runner.run())
        if prof is not None:
            prof.disable()
        cpu = time.process_time() - cpu0
    text = ""
    if prof is not None:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(25)
        text = s.getvalue()
    if "dump" in hook:
        hook["dump"]()
    failsafes = [e for e in report.failsafes if "formed up" not in e]
    lp = report.loop
    nan = float("nan")  # an older checkout (PYTHONPATH) has no wait figure
    loop = (
        f"loop p99 {lp.latency_p99_ms:.1f} ms (median {lp.latency_median_ms:.2f}), oldest "
        f"answered pose's wait p99 {getattr(lp, 'wait_p99_ms', nan):.1f} ms (median "
        f"{getattr(lp, 'wait_median_ms', nan):.2f})"
        if lp is not None
        else "no loop"
    )
    t0, t1 = runner.window
    inside = [d for t, d in pauses if t0 <= t <= t1]
    gcs_ = (
        f"gc in the window {len(inside)}x, max {1e3 * max(inside, default=0.0):.1f} ms, "
        f"total {1e3 * sum(inside):.0f} ms (whole run max "
        f"{1e3 * max((d for _, d in pauses), default=0.0):.1f} ms)"
    )
    out.put(
        {
            "window": runner.window,
            "cpu_s": cpu,
            "note": f"{report.outcome}; {loop}; {gcs_}; failsafes: {failsafes[:3] or 'none'}",
            "profile": text,
        }
    )


# -- (b) a plain pymavlink script ---------------------------------------------------------------
def pymavlink_client(path: str, seconds: float, profile: bool, out: Any) -> None:
    mission = load_mission(path)
    controller = Controller(mission, load_mission_qtable(mission, path))
    names = list(mission.vehicles)
    n = len(names)
    conns = [
        mavutil.mavlink_connection(
            mission.vehicles[nm].link, source_system=255, source_component=190
        )
        for nm in names
    ]
    sysids = [mission.vehicles[nm].sysid for nm in names]
    by_fd = {c.fd: (i, c) for i, c in enumerate(conns)}
    poller = select.epoll()
    for fd in by_fd:
        poller.register(fd, select.EPOLLIN)
    pos = np.full((n, 3), np.nan)
    vel = np.zeros((n, 3))
    fresh = np.zeros(n, dtype=bool)
    heard = np.zeros(n, dtype=bool)
    period = 1.0 / mission.flight.rate_hz
    prof = cProfile.Profile() if profile else None
    t_connect = time.monotonic() + 20.0
    window = (0.0, 0.0)
    next_hb = 0.0
    cpu0 = time.process_time()
    t_end = float("inf")
    while (now := time.monotonic()) < t_end:
        if now >= next_hb:
            next_hb = now + 1.0
            for c in conns:
                c.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        if t_end == float("inf") and heard.all():
            # the telemetry rates the GCS asks for, so that both read the same traffic
            rates = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0 / period, **TELEMETRY_RATES_HZ}
            for c, sid in zip(conns, sysids, strict=True):
                for msg_id, hz in rates.items():
                    c.mav.command_long_send(
                        sid, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 1e6 / hz, 0, 0, 0, 0, 0
                    )
            window = (now + WARMUP_S, now + WARMUP_S + seconds)
            t_end = window[1]
            if prof is not None:
                prof.enable()
        if not heard.all() and now > t_connect:
            raise SystemExit("pymavlink: not every vehicle was heard within 20 s")
        for fd, _ in poller.poll(period):
            i, c = by_fd[fd]
            for _ in range(64):
                data = c.recv()
                if not data:
                    break
                for msg in c.mav.parse_buffer(data) or ():
                    if msg.get_msgId() == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                        pos[i] = (msg.x, msg.y, msg.z)
                        vel[i] = (msg.vx, msg.vy, msg.vz)
                        fresh[i] = True
                    elif msg.get_msgId() == M.MAVLINK_MSG_ID_HEARTBEAT:
                        heard[i] = True
        if fresh.any() and heard.all():
            rec = controller.step(time.monotonic(), pos, vel, np.isfinite(pos).all(axis=1))
            for i in np.flatnonzero(fresh):
                vn, ve, vd = (float(x) for x in rec.sent[i])
                conns[i].mav.set_position_target_local_ned_send(
                    0, sysids[i], 1, M.MAV_FRAME_LOCAL_NED, VELOCITY_MASK,
                    0.0, 0.0, 0.0, vn, ve, vd, 0.0, 0.0, 0.0, 0.0, 0.0,
                )  # fmt: skip
            fresh[:] = False
    cpu = time.process_time() - cpu0
    text = ""
    if prof is not None:
        prof.disable()
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(15)
        text = s.getvalue()
    for c in conns:
        c.close()
    out.put({"window": window, "cpu_s": cpu, "note": "", "profile": text})


# -- (c) MAVSDK-Python ---------------------------------------------------------------------------
def mavsdk_client(path: str, seconds: float, profile: bool, out: Any) -> None:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.logging import LogLevel, log_subscribe
    from mavsdk.plugins.offboard import Offboard, VelocityNedYaw
    from mavsdk.plugins.telemetry import Telemetry

    # its discovery chatter off the bench's output; warnings and errors stay
    log_subscribe(lambda level, *_: level < LogLevel.WARN)
    mission = load_mission(path)
    controller = Controller(mission, load_mission_qtable(mission, path))
    names = list(mission.vehicles)
    n = len(names)
    index = {mission.vehicles[nm].sysid: i for i, nm in enumerate(names)}
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    for nm in names:
        port = mission.vehicles[nm].link.rsplit(":", 1)[1]
        sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    t_wait = time.monotonic() + 30.0
    while sdk.system_count() < n and time.monotonic() < t_wait:
        time.sleep(0.05)
    systems = sdk.get_systems()
    if len(systems) < n:
        sdk.destroy()
        raise SystemExit(f"mavsdk: {len(systems)} of {n} vehicles discovered in 30 s")
    lock = threading.Lock()
    wake = threading.Event()
    pos = np.full((n, 3), np.nan)
    vel = np.zeros((n, 3))
    fresh = np.zeros(n, dtype=bool)

    def on_pv(pv: Any, i: int) -> None:
        with lock:
            p, v = pv.position, pv.velocity
            pos[i] = (p.north_m, p.east_m, p.down_m)
            vel[i] = (v.north_m_s, v.east_m_s, v.down_m_s)
            fresh[i] = True
        wake.set()

    offboard: list[Any] = [None] * n
    keep = []
    for s in systems:
        i = index[s.get_system_id()]
        tel = Telemetry(s)
        tel.set_rate_position_velocity_ned(mission.flight.rate_hz)
        tel.subscribe_position_velocity_ned(on_pv, i)
        keep.append(tel)
        offboard[i] = Offboard(s)
    period = 1.0 / mission.flight.rate_hz
    prof = cProfile.Profile() if profile else None
    now = time.monotonic()
    window = (now + WARMUP_S, now + WARMUP_S + seconds)
    cpu0 = time.process_time()
    if prof is not None:
        prof.enable()
    while time.monotonic() < window[1]:
        wake.wait(period)
        wake.clear()
        with lock:
            if not fresh.any():
                continue
            p, v, f = pos.copy(), vel.copy(), fresh.copy()
            fresh[:] = False
        rec = controller.step(time.monotonic(), p, v, np.isfinite(p).all(axis=1))
        for i in np.flatnonzero(f):
            vn, ve, vd = (float(x) for x in rec.sent[i])
            offboard[i].set_velocity_ned(VelocityNedYaw(vn, ve, vd, 0.0))
    cpu = time.process_time() - cpu0
    text = ""
    if prof is not None:
        prof.disable()
        s_ = io.StringIO()
        pstats.Stats(prof, stream=s_).sort_stats("tottime").print_stats(15)
        text = s_.getvalue()
    sdk.destroy()
    out.put({"window": window, "cpu_s": cpu, "note": "", "profile": text})


# -- one case ------------------------------------------------------------------------------------
@dataclass
class Row:
    client: str
    vehicles: int
    median_ms: float
    p99_ms: float
    max_ms: float
    answered: int
    sent: int
    slowest_hz: float
    cpu_pct: float
    probe_late: int
    note: str
    median_any_ms: float = float("nan")
    p99_any_ms: float = float("nan")
    stalls: int = 0


STALL_BIN_S = 0.25
STALL_MS = 50.0


def stalls(samples: np.ndarray) -> int:
    """Quarter seconds in which the whole fleet's median round trip exceeded ``STALL_MS``: a
    process (the client or the probe) kept off the cores, not one slow vehicle."""
    if samples.shape[0] == 0:
        return 0
    bins = np.floor((samples[:, 0] - samples[0, 0]) / STALL_BIN_S).astype(int)
    count = 0
    for b in np.unique(bins):
        if np.median(samples[bins == b, 1]) * 1e3 > STALL_MS:
            count += 1
    return count


def run_case(client: str, n: int, rate: float, seconds: float, profile: bool) -> tuple[Row, str]:
    ctx = mp.get_context("spawn")
    with tempfile.TemporaryDirectory(prefix="bench-roundtrip-m-") as tmp:
        both = free_udp_ports(2 * n)  # the station's n, then the probe's n: all distinct
        ports, probe_ports = both[:n], both[n:]
        path = write_mission(Path(tmp), n, rate, seconds, ports)
        starts = [(s[0], s[1], -load_mission(path).flight.altitude) for s in grid(n)]
        ready, stop, probe_out = ctx.Event(), ctx.Event(), ctx.Queue()
        targets = [("127.0.0.1", p) for p in ports]
        probe = ctx.Process(
            target=run_probe,
            args=(targets, starts, rate, probe_ports, ready, stop, probe_out),
            daemon=True,
        )
        probe.start()
        if not ready.wait(60):
            raise RuntimeError("the probe did not start")
        fn = {"gcs": gcs_client, "pymavlink": pymavlink_client, "mavsdk": mavsdk_client}[client]
        cl_out = ctx.Queue()
        proc = ctx.Process(target=fn, args=(str(path), seconds, profile, cl_out), daemon=True)
        proc.start()
        limit = seconds + CLIENT_SLACK_S
        try:
            res = cl_out.get(timeout=limit)
        except queue.Empty:
            # swamped (the connect phase's rate requests queue behind the backlog): a row
            # that says so, and the next case
            res = {"window": (0.0, 0.0), "cpu_s": 0.0, "profile": "",
                   "note": f"NO RESULT: the client did not finish within {limit:.0f} s"}  # fmt: skip
        finally:
            proc.join(5 if proc.is_alive() and cl_out.empty() else 30)
            if proc.is_alive():
                proc.terminate()
                proc.join(10)
            stop.set()
        pr = probe_out.get(timeout=60)
        probe.join(10)
    t0, t1 = res["window"]
    s = pr["samples"]
    inside = s[(s[:, 0] >= t0) & (s[:, 0] <= t1)] if s.size else s
    dump = os.environ.get("BENCH_SAMPLES")  # a folder: every sample (t, s, vehicle) of the case
    if dump:
        np.save(Path(dump) / f"{client}-{n}.npy", inside)
    lat = inside[:, 1] * 1e3 if inside.size else np.array([np.nan])
    sa = pr["samples_any"]
    any_in = sa[(sa[:, 0] >= t0) & (sa[:, 0] <= t1)] if sa.size else sa
    lat_any = any_in[:, 1] * 1e3 if any_in.size else np.array([np.nan])
    span = max(t1 - t0, 1e-9)
    per_vehicle = np.bincount(inside[:, 2].astype(int), minlength=n) / span if inside.size else [0]
    # poses the probe sent inside the window (for the answered share)
    expected = n * rate * span
    row = Row(
        client,
        n,
        float(np.median(lat)),
        float(np.percentile(lat, 99)),
        float(np.max(lat)),
        int(inside.shape[0]),
        round(expected),
        float(np.min(per_vehicle)),
        100.0 * res["cpu_s"] / max(pr["wall_s"], 1e-9),
        int(pr["late_ticks"]),
        res["note"],
        float(np.median(lat_any)),
        float(np.percentile(lat_any, 99)),
        stalls(inside),
    )
    return row, res["profile"]


def _median_row(rows: list[Row]) -> Row:
    """The median of each figure over repeated runs of one case (``--repeat``)."""
    if len(rows) == 1:
        return rows[0]

    def med(f: str) -> float:
        return float(np.median([getattr(r, f) for r in rows]))

    r0 = rows[0]
    return Row(
        r0.client, r0.vehicles, med("median_ms"), med("p99_ms"), med("max_ms"),
        int(med("answered")), int(med("sent")), med("slowest_hz"), med("cpu_pct"),
        int(med("probe_late")), f"median of {len(rows)} runs", med("median_any_ms"),
        med("p99_any_ms"), int(med("stalls")),
    )  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, nargs="+", default=[3, 32, 100])
    ap.add_argument("--rate", type=float, default=50.0, help="loop rate and pose rate, Hz")
    ap.add_argument("--seconds", type=float, default=15.0, help="measured time per case, s")
    ap.add_argument("--only", nargs="+", choices=CLIENTS, default=list(CLIENTS))
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs of each case, the clients taking turns"
    )
    ap.add_argument("--profile", action="store_true", help="cProfile each client (top functions)")
    args = ap.parse_args()
    print(
        f"round-trip bench: PX4 message mix of {Path('../shared/golden/px4-1.16.0-sih')}, "
        f"pose and loop at {args.rate:g} Hz, {args.seconds:g} s per case, "
        f"{os.cpu_count()} cores, load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        flush=True,
    )
    runs: dict[tuple[str, int], list[Row]] = {}
    for n in args.vehicles:
        for rep in range(args.repeat):
            for client in args.only:
                t0 = time.monotonic()
                row, prof = run_case(client, n, args.rate, args.seconds, args.profile)
                runs.setdefault((client, n), []).append(row)
                print(
                    f"  {client:9s} {n:3d} vehicles (run {rep + 1}): median {row.median_ms:.2f} "
                    f"p99 {row.p99_ms:.2f} max {row.max_ms:.1f} ms (any setpoint: median "
                    f"{row.median_any_ms:.2f} p99 {row.p99_any_ms:.2f}), stalls {row.stalls}, "
                    f"{row.answered}/{row.sent} poses answered, slowest {row.slowest_hz:.1f}/s, "
                    f"client CPU {row.cpu_pct:.0f}%, probe late ticks {row.probe_late}; "
                    f"{time.monotonic() - t0:.0f} s; load {os.getloadavg()[0]:.1f} {row.note}",
                    flush=True,
                )
                if prof:
                    print(prof.split("\n   ncalls", 1)[-1].rstrip()[:6000])
    rows = {k: _median_row(v) for k, v in runs.items()}
    print()
    if args.repeat > 1:
        print(f"(each figure the median of {args.repeat} runs)")
    print(
        "| client | vehicles | median ms | p99 ms | max ms | any setpoint: median / p99 ms | "
        f"stalls (fleet median > {STALL_MS:g} ms for {STALL_BIN_S:g} s) | poses answered | "
        "slowest vehicle answers/s | client CPU % |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for (_, _), r in sorted(rows.items(), key=lambda kv: (kv[0][1], CLIENTS.index(kv[0][0]))):
        print(
            f"| {r.client} | {r.vehicles} | {r.median_ms:.2f} | {r.p99_ms:.2f} | {r.max_ms:.1f} "
            f"| {r.median_any_ms:.2f} / {r.p99_any_ms:.2f} | {r.stalls} "
            f"| {r.answered}/{r.sent} | {r.slowest_hz:.1f} | {r.cpu_pct:.0f} |"
        )
    print()
    for n in args.vehicles:
        g = rows.get(("gcs", n))
        for other in ("pymavlink", "mavsdk"):
            o = rows.get((other, n))
            if g is None or o is None:
                continue
            extra = (
                f"; any setpoint: median {g.median_any_ms / o.median_any_ms:.2f}x, "
                f"p99 {g.p99_any_ms / o.p99_any_ms:.2f}x"
                if other == "pymavlink"  # MAVSDK's own re-sends would count as answers
                else ""
            )
            print(
                f"{n:3d} vehicles: gcs/{other} median {g.median_ms / o.median_ms:.2f}x, "
                f"p99 {g.p99_ms / o.p99_ms:.2f}x, max {g.max_ms / o.max_ms:.2f}x{extra}"
            )
    print("load average at the end: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
