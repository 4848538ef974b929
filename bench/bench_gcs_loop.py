"""Ground-control loop: loop rate and pose-to-setpoint latency, GCS against a bare pymavlink loop.

Four runs in one process, each against simulated vehicles (``sitl.Fleet``, its own thread) on
127.0.0.1, real time, telemetry and control at 100 Hz (``sim.physics_hz`` raised to 100 so
LOCAL_POSITION_NED really arrives at 100 Hz):

- GCS, 3 and 32 vehicles: the real ``MissionRunner`` flies a mission (take off, form up, fly)
  until ``flight.mission_timeout_s`` = ``--seconds`` ends it and every vehicle lands. Figures are
  taken over the formation phase only (the controller runs and every vehicle gets setpoints);
  the runner's own whole-flight ``report.loop`` is printed too. Latency, as the runner defines
  it: wall time from the newest pose's arrival (pose-source callback) to the end of that tick's
  setpoint sends.
- bare, 3 and 32 vehicles: a minimal pymavlink loop on the same kind of fleet (same mission,
  same telemetry rates requested with SET_MESSAGE_INTERVAL): for every LOCAL_POSITION_NED
  decoded, one SET_POSITION_TARGET_LOCAL_NED velocity setpoint is sent to that vehicle at once.
  Latency: from the decoded message in hand to the end of its send (the same span the GCS
  figure covers: socket read and decode are outside both).

Prints one table, the GCS/bare ratios and the targets (3 vehicles at 100 Hz with p99 under 5 ms;
GCS latency under 2x the bare loop's), and where a GCS tick's time goes.

    .venv/bin/python bench/bench_gcs_loop.py [--seconds S]
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import multiprocessing as mp
import os
import pstats
import select
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
import yaml
from pymavlink import mavutil

from gcs.config.mission import load_mission
from gcs.link.setpoints import FRAME as SETPOINT_FRAME
from gcs.link.setpoints import VELOCITY_TYPE_MASK as VELOCITY_MASK
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.mission.loop_stats import LoopFigures, LoopStats
from gcs.mission.runner import TELEMETRY_RATES_HZ, MissionRunner, RunOptions
from sitl.testing import free_udp_ports
from spacetime import event_loop
from spacetime.clock import ScaledClock

M = mavutil.mavlink
ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
RATE_HZ = 100.0
WARMUP_S = 1.0  # bare loop: the first second (rate requests taking effect) is not measured
GRID_SPACING_M = 2.0


@dataclass
class Figures:
    """One row of the table."""

    loop: str
    vehicles: int
    rate_hz: float  # GCS: formation ticks per second; bare: setpoints per vehicle per second
    setpoint_hz_min: float  # slowest vehicle's setpoint rate
    median_ms: float
    p99_ms: float
    samples: int
    note: str = ""


# -- missions ------------------------------------------------------------------------------------
def _base() -> dict[str, Any]:
    text = (ROOT / "missions" / "indoor-px4.yaml").read_text()
    # through JSON so that YAML anchors (the shared sim section) become independent copies
    data: dict[str, Any] = json.loads(json.dumps(yaml.safe_load(text)))
    return data


def write_mission(folder: Path, n: int, seconds: float) -> Path:
    """A mission for ``n`` vehicles at 100 Hz on fresh loopback ports, bounded by ``seconds``."""
    data = _base()
    params = next(iter(data["vehicles"].values()))["sim"]["params"]
    ports = free_udp_ports(2 * n)
    if n == 3:
        vehicles = data["vehicles"]
        data["qtable"] = str(ROOT / "qtables" / "trained-indoor-3.yaml")
    else:
        # A bigger room, no obstacles, an 8-wide grid 2 m apart, sysids 1..n, one port each.
        cols = 8
        rows = -(-n // cols)
        width = (cols - 1) * GRID_SPACING_M
        data["world"] = {
            "arena": {"north": [-4.0, 40.0], "east": [-width / 2 - 4.0, width / 2 + 4.0]},
            "obstacles": [],
            "path": {"waypoints": [[rows * GRID_SPACING_M, 0.0], [36.0, 0.0]], "speed": 0.5},
        }
        data["world"]["arena"]["ceiling"] = 3.0
        vehicles = {
            f"v{i + 1:02d}": {
                "autopilot": "px4",
                "sysid": i + 1,
                "start": [(i // cols) * GRID_SPACING_M, (i % cols) * GRID_SPACING_M - width / 2],
            }
            for i in range(n)
        }
        data["vehicles"] = vehicles
        data["qtable"] = str(ROOT / "qtables" / "trained-paper-32.yaml")
    for i, v in enumerate(vehicles.values()):
        v["link"] = f"udpin:127.0.0.1:{ports[i]}"
        v["sim"] = {"params": dict(params), "local_port": ports[n + i]}
    data["name"] = f"bench-loop-{n}"
    data["flight"]["rate_hz"] = RATE_HZ
    data["flight"]["mission_timeout_s"] = seconds
    data.setdefault("sim", {})["physics_hz"] = RATE_HZ
    out = folder / f"bench-loop-{n}-{ports[0]}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


# -- the simulated fleet ------------------------------------------------------------------------
FLEET_MAX_S = 300.0  # a fleet process never outlives this, whatever happens to the bench


def _serve_fleet(path: str, ready: Any, stop: Any) -> None:
    with mission_fleet(load_mission(path), clock=ScaledClock(1.0)):
        ready.set()
        stop.wait(FLEET_MAX_S)


@contextlib.contextmanager
def fleet_for(path: Path, in_process: bool, clock: ScaledClock) -> Iterator[None]:
    """The mission's simulated vehicles: in a process of their own (as real vehicles are, no
    shared interpreter lock) or, as ``gcs dry-run`` runs them, in a thread of this one."""
    if in_process:
        with mission_fleet(load_mission(path), clock=clock):
            yield
        return
    ctx = mp.get_context("spawn")
    ready, stop = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=_serve_fleet, args=(str(path), ready, stop), daemon=True)
    proc.start()
    try:
        if not ready.wait(60.0):
            raise RuntimeError("the simulated fleet did not start within 60 s")
        yield
    finally:
        stop.set()
        proc.join(10.0)
        if proc.is_alive():
            proc.terminate()
            proc.join(5.0)


# -- the GCS -------------------------------------------------------------------------------------
class FormationStats(LoopStats):
    """The runner's loop figures, plus each tick's latency kept apart for the formation phase."""

    def __init__(self, phase: Callable[[], str]) -> None:
        super().__init__()
        self._phase = phase
        self.times: list[float] = []
        self.lat: list[float] = []

    def tick(
        self, t: float, latency_s: float | None, overrun: bool, wait_s: float | None = None
    ) -> None:
        super().tick(t, latency_s, overrun, wait_s)
        if self._phase() == "formation":
            self.times.append(t)
            if latency_s is not None:
                self.lat.append(latency_s)


@dataclass
class TickTimes:
    """Where a formation tick's latency goes (wall s): waiting to start, the tick, the step."""

    wait: list[float] = field(default_factory=list)
    tick: list[float] = field(default_factory=list)
    step: list[float] = field(default_factory=list)


def _instrument(runner: MissionRunner, times: TickTimes, profile: cProfile.Profile | None) -> None:
    """Time (and optionally profile) the control loop's own tick and controller step as they run."""
    tick, step = runner.loop.tick, runner.controller.step

    def timed_tick(now: float) -> None:
        if runner.phase != "formation":
            tick(now)
            return
        t0 = time.perf_counter()
        # the newest pose this tick answers, as the runner stamped it
        times.wait.append(t0 - runner.loop._newest_pose_wall)
        if profile is not None:
            profile.enable()
        try:
            tick(now)
        finally:
            if profile is not None:
                profile.disable()
            times.tick.append(time.perf_counter() - t0)

    def timed_step(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return step(*args, **kwargs)
        finally:
            times.step.append(time.perf_counter() - t0)

    # instance attributes shadow the methods; the loop's code itself is unchanged
    runner.loop.tick = timed_tick  # type: ignore[method-assign]
    runner.controller.step = timed_step  # type: ignore[method-assign]


def gcs_run(
    path: Path, flights: Path, in_process: bool, profile: cProfile.Profile | None = None
) -> tuple[Figures, LoopFigures | None, TickTimes, str]:
    mission = load_mission(path)
    clock = ScaledClock(1.0)
    notes: list[str] = []
    times = TickTimes()
    holder: dict[str, Any] = {}

    async def fly() -> Any:
        opts = RunOptions(flight_root=flights, notify=notes.append, install_signals=False)
        runner = MissionRunner(mission, path, clock, opts)
        stats = FormationStats(lambda: runner.phase)
        runner.stats = stats
        holder["stats"] = stats
        _instrument(runner, times, profile)
        return await runner.run()

    with fleet_for(path, in_process, clock):
        report = event_loop.run(fly())
    stats = holder["stats"]
    n = len(mission.vehicles)
    lat = np.array(stats.lat) * 1e3
    span = stats.times[-1] - stats.times[0] if len(stats.times) > 1 else 0.0
    rate = (len(stats.times) - 1) / span if span > 0 else 0.0
    note = report.outcome
    expected_end = f"not flown within {mission.flight.mission_timeout_s}"
    if expected_end in report.error:
        note = "ended by mission_timeout_s, all landed" if report.all_landed else note
    elif report.error:
        note = f"{report.outcome}: {report.error}"
    fig = Figures(
        "GCS",
        n,
        rate,
        rate,
        float(np.median(lat)) if lat.size else float("nan"),
        float(np.percentile(lat, 99)) if lat.size else float("nan"),
        int(lat.size),
        note,
    )
    return fig, report.loop, times, "\n".join(notes[-8:])


# -- the bare loop -------------------------------------------------------------------------------
def _wait_heartbeats(conns: list[Any], timeout: float) -> None:
    heard: set[int] = set()
    deadline = time.monotonic() + timeout
    while len(heard) < len(conns) and time.monotonic() < deadline:
        for i, c in enumerate(conns):
            if i not in heard and c.recv_match(type="HEARTBEAT", blocking=False) is not None:
                heard.add(i)
        time.sleep(0.01)
    if len(heard) < len(conns):
        raise RuntimeError(f"bare loop: {len(conns) - len(heard)} vehicles sent no HEARTBEAT")


def _request_rates(conn: Any, sysid: int) -> None:
    rates = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: RATE_HZ, **TELEMETRY_RATES_HZ}
    for msg_id, hz in rates.items():
        conn.mav.command_long_send(
            sysid, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 1e6 / hz, 0, 0, 0, 0, 0
        )


def bare_run(path: Path, seconds: float, in_process: bool) -> Figures:
    mission = load_mission(path)
    clock = ScaledClock(1.0)
    names = list(mission.vehicles)
    n = len(names)
    sysids = [mission.vehicles[nm].sysid for nm in names]
    with fleet_for(path, in_process, clock):
        conns = [
            mavutil.mavlink_connection(
                mission.vehicles[nm].link, source_system=255, source_component=190
            )
            for nm in names
        ]
        try:
            _wait_heartbeats(conns, 10.0)
            for c, sid in zip(conns, sysids, strict=True):
                _request_rates(c, sid)
            by_fd = {c.fd: (i, c) for i, c in enumerate(conns)}
            sent = [0] * n
            lat: list[float] = []
            t_measure = time.perf_counter() + WARMUP_S
            t_end = t_measure + seconds
            while (now := time.perf_counter()) < t_end:
                ready, _, _ = select.select(list(by_fd), [], [], min(0.1, t_end - now))
                for fd in ready:
                    i, c = by_fd[fd]
                    for _ in range(64):  # bounded drain per wake-up
                        data = c.recv(4096)
                        if not data:
                            break
                        for msg in c.mav.parse_buffer(data) or ():
                            if msg.get_msgId() != M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                                continue
                            t0 = time.perf_counter()
                            c.mav.set_position_target_local_ned_send(
                                msg.time_boot_ms,
                                sysids[i],
                                1,
                                SETPOINT_FRAME,
                                VELOCITY_MASK,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                                0.0,
                            )
                            t1 = time.perf_counter()
                            if t0 >= t_measure:
                                sent[i] += 1
                                lat.append(t1 - t0)
        finally:
            for c in conns:
                c.close()
    per_vehicle = np.array(sent) / seconds
    arr = np.array(lat) * 1e3
    return Figures(
        "bare",
        n,
        float(np.median(per_vehicle)),
        float(per_vehicle.min()),
        float(np.median(arr)) if arr.size else float("nan"),
        float(np.percentile(arr, 99)) if arr.size else float("nan"),
        int(arr.size),
    )


# -- report --------------------------------------------------------------------------------------
def _mp(a: np.ndarray) -> str:
    return f"{np.median(a):.2f}/{np.percentile(a, 99):.2f}" if a.size else "-"


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="measured time per run, s")
    ap.add_argument("--only", type=int, choices=(3, 32), default=None, help="one fleet size only")
    ap.add_argument(
        "--profile", action="store_true", help="cProfile the GCS formation ticks (top functions)"
    )
    ap.add_argument(
        "--in-process",
        action="store_true",
        help="run the simulator in a thread of this process, as gcs dry-run does "
        "(default: a process of its own)",
    )
    args = ap.parse_args()
    sizes = [args.only] if args.only else [3, 32]
    print(
        f"ground-control loop bench: {RATE_HZ:g} Hz loop and LOCAL_POSITION_NED, real time, "
        f"{args.seconds:g} s per run, simulator "
        f"{'in this process' if args.in_process else 'in its own process'}, "
        f"{os.cpu_count()} cores, load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    rows: dict[tuple[str, int], Figures] = {}
    extra: list[str] = []
    t_all = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bench-gcs-loop-") as tmp:
        folder = Path(tmp)
        for n in sizes:
            t0 = time.monotonic()
            prof = cProfile.Profile() if args.profile else None
            fig, whole, times, tail = gcs_run(
                write_mission(folder, n, args.seconds), folder, args.in_process, prof
            )
            rows[("GCS", n)] = fig
            wait = np.array(times.wait) * 1e3
            tick = np.array(times.tick) * 1e3
            step = np.array(times.step) * 1e3
            if whole is not None:
                extra.append(
                    f"GCS {n:2d}: whole flight (report.loop): {whole.ticks} ticks, "
                    f"{whole.rate_hz:.1f} Hz, median {whole.latency_median_ms:.2f} ms, "
                    f"p99 {whole.latency_p99_ms:.2f} ms, {whole.overruns} overruns; "
                    f"{time.monotonic() - t0:.0f} s wall"
                )
            if tick.size and step.size:
                rest = tick - step if step.size == tick.size else tick
                extra.append(
                    f"GCS {n:2d}: formation latency = pose -> tick start {_mp(wait)}"
                    f" + tick {_mp(tick)}; in the tick: controller.step {_mp(step)},"
                    f" poses/failsafes/log/sends {_mp(rest)} (median/p99 ms)"
                )
            if prof is not None:
                out = io.StringIO()
                pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(15)
                extra.append(f"GCS {n:2d}: cProfile of the formation ticks (by own time):")
                extra.append(out.getvalue().split("\n   ncalls", 1)[-1].rstrip())
            if not fig.note.startswith("ended by"):
                extra.append(f"GCS {n:2d}: last events:\n{tail}")
            rows[("bare", n)] = bare_run(
                write_mission(folder, n, args.seconds), args.seconds, args.in_process
            )

    print()
    print(
        "| loop | vehicles | loop/setpoint rate Hz | slowest vehicle Hz | latency median ms "
        "| latency p99 ms | samples |"
    )
    print(
        "|------|---------:|----------------------:|-------------------:|------------------:"
        "|---------------:|--------:|"
    )
    for (_, _), f in sorted(rows.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        print(
            f"| {f.loop} | {f.vehicles} | {f.rate_hz:.1f} | {f.setpoint_hz_min:.1f} | "
            f"{f.median_ms:.3f} | {f.p99_ms:.3f} | {f.samples} |"
        )
    print()
    for n in sizes:
        g, b = rows[("GCS", n)], rows[("bare", n)]
        print(
            f"{n:2d} vehicles: GCS/bare latency ratio median {g.median_ms / b.median_ms:.1f}x, "
            f"p99 {g.p99_ms / b.p99_ms:.1f}x ({g.note})"
        )
    for line in extra:
        print(line)
    print()
    print("targets:")
    if 3 in sizes:
        g3 = rows[("GCS", 3)]
        print(
            f"  3 vehicles at 100 Hz, p99 < 5 ms: rate {g3.rate_hz:.1f} Hz, p99 {g3.p99_ms:.2f} ms"
            f" -> {_verdict(g3.rate_hz >= 0.98 * RATE_HZ and g3.p99_ms < 5.0)}"
        )
    for n in sizes:
        g, b = rows[("GCS", n)], rows[("bare", n)]
        ok = g.median_ms < 2 * b.median_ms and g.p99_ms < 2 * b.p99_ms
        print(f"  overhead < 2x bare ({n} vehicles, median and p99) -> {_verdict(ok)}")
    print(f"total wall time {time.monotonic() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
