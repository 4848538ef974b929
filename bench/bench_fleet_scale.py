"""The whole closed loop at scale: the real mission runner flies N simulated vehicles, start to end.

For each case the real ``MissionRunner`` (as ``gcs fly`` runs it, the parameter audit off)
flies N simulated PX4 vehicles (``sitl.fleet.Fleet`` in a process of its own, as real vehicles are:
no shared interpreter lock) on a 2 m grid in an empty room through connect, preflight, arm,
takeoff, the OFFBOARD switch, form-up, a 6 m path and the landing. The loop and
LOCAL_POSITION_NED run at ``--rate`` (``sim.physics_hz`` and the simulator's position stream at
the same rate). One line per case:

- loop Hz: control ticks per second over the formation phase;
- slowest vehicle's setpoint Hz: the fewest velocity setpoints one vehicle got per second
  over the formation phase (counted as the runner sends them);
- pose-to-setpoint p99: the runner's own latency figure (newest pose in hand to the end of
  that tick's sends), formation phase;
- oldest answered pose's wait p99: from the arrival of the oldest pose a tick answered to
  the end of its sends (vehicles out of phase: the pose that waited longest), formation phase;
- late ticks: ticks more than two periods after the previous one, formation phase;
- all landed: every vehicle on the ground and disarmed at the end;
- sim lag: the simulator's physics clock behind real time (median / max over the run), as its
  own process saw it;
- CPU: the GCS process's CPU seconds per wall second over the formation phase, and the
  simulator process's over its whole run (cores; load-independent as long as each process
  gets what it asks for, so the share of two cores each needs).

    .venv/bin/python bench/bench_fleet_scale.py                    # the sweep
    .venv/bin/python bench/bench_fleet_scale.py --vehicles 100 --rate 50
        [--seconds S] [--profile]      # --profile: the GCS in the formation phase only
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import multiprocessing as mp
import os
import pstats
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
import yaml

from gcs.config.mission import load_mission
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.mission.loop_stats import LoopStats
from gcs.mission.runner import MissionRunner, RunOptions
from sitl.testing import free_udp_ports
from spacetime import event_loop
from spacetime.clock import ScaledClock

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
SPACING_M = 2.0
PATH_M = 6.0
SIZES = (3, 32, 100, 250)
RATES = (20.0, 50.0, 100.0)
FLEET_MAX_S = 900.0


def grid(n: int) -> list[tuple[float, float]]:
    cols = max(1, int(np.ceil(np.sqrt(n))))
    w = (cols - 1) * SPACING_M
    return [((i // cols) * SPACING_M, (i % cols) * SPACING_M - w / 2) for i in range(n)]


def write_mission(folder: Path, n: int, rate_hz: float, seconds: float) -> Path:
    base = yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text())
    data: dict[str, Any] = json.loads(json.dumps(base))
    params = next(iter(data["vehicles"].values()))["sim"]["params"]
    starts = grid(n)
    depth = max(s[0] for s in starts)
    half = max(abs(s[1]) for s in starts)
    ports = free_udp_ports(2 * n)
    data["world"] = {
        "arena": {"north": [-4.0, depth + PATH_M + 8.0], "east": [-half - 6.0, half + 6.0]},
        "obstacles": [],
        "path": {"waypoints": [[depth / 2, 0.0], [depth / 2 + PATH_M, 0.0]], "speed": 0.5},
    }
    data["world"]["arena"]["ceiling"] = 3.0
    data["vehicles"] = {
        f"v{i + 1:03d}": {
            "autopilot": "px4",
            "sysid": i + 1,
            "start": list(starts[i]),
            "link": f"udpin:127.0.0.1:{ports[i]}",
            "sim": {"local_frame": "room", "params": dict(params), "local_port": ports[n + i]},
        }
        for i in range(n)
    }
    data["qtable"] = str(ROOT / "qtables" / "trained-paper-32.yaml")
    data["name"] = f"bench-scale-{n}-{rate_hz:g}"
    data["flight"]["rate_hz"] = rate_hz
    data["flight"]["mission_timeout_s"] = seconds
    sim = data.setdefault("sim", {})
    sim["physics_hz"] = rate_hz
    sim.setdefault("rates", {})["local_position_ned"] = rate_hz
    out = folder / f"bench-scale-{n}-{rate_hz:g}-{ports[0]}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


# -- the simulator, in its own process ----------------------------------------------------------
def _serve_fleet(path: str, ready: Any, stop: Any, out: Any) -> None:
    lags: list[float] = []
    with mission_fleet(load_mission(path), clock=ScaledClock(1.0)) as fleet:
        ready.set()
        cpu0, wall0 = time.process_time(), time.monotonic()
        t_end = time.monotonic() + FLEET_MAX_S
        while not stop.wait(0.1) and time.monotonic() < t_end:
            t_phys = getattr(fleet, "_t_phys", None)
            if t_phys is not None:
                lags.append(fleet.clock.now() - t_phys)
        cpu = (time.process_time() - cpu0) / max(time.monotonic() - wall0, 1e-9)
    arr = np.array(lags) if lags else np.array([np.nan])
    out.put((float(np.median(arr)), float(np.max(arr)), cpu))


# -- the GCS -------------------------------------------------------------------------------------
class FormationStats(LoopStats):
    """The runner's loop figures, kept apart for the formation phase."""

    def __init__(self, phase: Callable[[], str], prof: cProfile.Profile | None = None) -> None:
        super().__init__()
        self._phase = phase
        self._prof = prof  # on from the first formation tick to the first tick after it
        self._profiling = False
        self.times: list[float] = []
        self.lat: list[float] = []
        self.wait: list[float] = []
        self.late = 0
        self.cpu: list[tuple[float, float]] = []  # (wall, process CPU) at the first and last tick

    def tick(
        self, t: float, latency_s: float | None, overrun: bool, wait_s: float | None = None
    ) -> None:
        super().tick(t, latency_s, overrun, wait_s)
        formation = self._phase() == "formation"
        if self._prof is not None and formation != self._profiling:
            self._profiling = formation
            if formation:
                self._prof.enable()
            else:
                self._prof.disable()
        if formation:
            if wait_s is not None:
                self.wait.append(wait_s)
            mark = (time.monotonic(), time.process_time())
            if len(self.cpu) < 2:
                self.cpu.append(mark)
            else:
                self.cpu[1] = mark
            self.times.append(t)
            self.late += int(overrun)
            if latency_s is not None:
                self.lat.append(latency_s)


@dataclass
class Case:
    vehicles: int
    rate_hz: float
    loop_hz: float
    slowest_setpoint_hz: float
    p99_ms: float
    late: int
    ticks: int
    all_landed: bool
    sim_lag_ms: tuple[float, float]
    outcome: str
    load: float
    wall_s: float
    gcs_cpu: float = float("nan")
    sim_cpu: float = float("nan")
    wait_p99_ms: float = float("nan")


def _count_setpoints(runner: MissionRunner, counts: dict[str, int]) -> None:
    """Count each vehicle's velocity setpoints during formation (instance attribute: the
    runner's code is unchanged)."""
    assert runner.manager is not None
    for name, veh in runner.manager.vehicles.items():
        send = veh.send_velocity

        def counted(*a: Any, _send: Any = send, _name: str = name, **kw: Any) -> None:
            _send(*a, **kw)
            if runner.phase == "formation":
                counts[_name] += 1

        veh.send_velocity = counted  # type: ignore[method-assign]


def run_case(n: int, rate: float, seconds: float, profile: bool) -> tuple[Case, str]:
    t_wall = time.monotonic()
    load = os.getloadavg()[0]
    ctx = mp.get_context("spawn")
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        path = write_mission(Path(tmp), n, rate, seconds)
        mission = load_mission(path)
        ready, stop, sim_out = ctx.Event(), ctx.Event(), ctx.Queue()
        proc = ctx.Process(target=_serve_fleet, args=(str(path), ready, stop, sim_out))
        proc.start()
        if not ready.wait(120):
            raise RuntimeError("the simulated fleet did not start within 120 s")
        counts = {nm: 0 for nm in mission.vehicles}
        holder: dict[str, Any] = {}
        prof = cProfile.Profile() if profile else None

        async def fly() -> Any:
            opts = RunOptions(
                flight_root=Path(tmp), notify=lambda s: None, install_signals=False, audit="off"
            )
            runner = MissionRunner(mission, path, ScaledClock(1.0), opts)
            stats = FormationStats(lambda: runner.phase, prof)
            runner.stats = stats
            if hasattr(runner, "loop"):  # the ControlLoop keeps the figures it ticks
                runner.loop.stats = stats
            holder["stats"] = stats
            opened = runner.opts.on_start

            def on_start(r: MissionRunner) -> None:
                _count_setpoints(r, counts)
                if opened is not None:
                    opened(r)

            runner.opts.on_start = on_start
            return await runner.run()

        try:
            report = event_loop.run(fly())
        finally:
            stop.set()
            lag = sim_out.get(timeout=60)
            proc.join(20)
            if proc.is_alive():
                proc.terminate()
    stats: FormationStats = holder["stats"]
    span = stats.times[-1] - stats.times[0] if len(stats.times) > 1 else 0.0
    loop_hz = (len(stats.times) - 1) / span if span > 0 else 0.0
    slowest = min(counts.values()) / span if span > 0 else 0.0
    lat = np.array(stats.lat) * 1e3
    gcs_cpu = float("nan")
    if len(stats.cpu) == 2 and stats.cpu[1][0] > stats.cpu[0][0]:
        (w0, c0), (w1, c1) = stats.cpu
        gcs_cpu = (c1 - c0) / (w1 - w0)
    case = Case(
        n,
        rate,
        loop_hz,
        slowest,
        float(np.percentile(lat, 99)) if lat.size else float("nan"),
        stats.late,
        len(stats.times),
        report.all_landed,
        (lag[0] * 1e3, lag[1] * 1e3),
        report.outcome + (f": {report.error}" if report.error else ""),
        load,
        time.monotonic() - t_wall,
        gcs_cpu,
        lag[2],
        float(np.percentile(np.array(stats.wait) * 1e3, 99)) if stats.wait else float("nan"),
    )
    text = ""
    if prof is not None:
        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(30)
        text = s.getvalue().split("\n   ncalls", 1)[-1]
    return case, text


def _short(outcome: str) -> str:
    """The outcome's first line, and how many more lines it has (a preflight refusal names
    every vehicle)."""
    lines = outcome.splitlines() or [""]
    more = f" (+{len(lines) - 1} lines: {lines[1].strip()} ...)" if len(lines) > 1 else ""
    return lines[0] + more


def _line(c: Case) -> str:
    return (
        f"| {c.vehicles} | {c.rate_hz:g} | {c.loop_hz:.1f} | {c.slowest_setpoint_hz:.1f} | "
        f"{c.p99_ms:.1f} | {c.wait_p99_ms:.1f} | {c.late} of {c.ticks} | {'yes' if c.all_landed else 'NO'} | "
        f"{c.sim_lag_ms[0]:.0f} / {c.sim_lag_ms[1]:.0f} | {c.gcs_cpu:.2f} | {c.sim_cpu:.2f} | "
        f"{c.load:.1f} | {_short(c.outcome)} |"
    )


HEADER = (
    "| N | rate Hz | loop Hz | slowest vehicle setpoint Hz | pose-to-setpoint p99 ms | "
    "oldest answered pose's wait p99 ms | late "
    "ticks | all landed | sim lag median / max ms | GCS CPU, cores (formation) | simulator "
    "CPU, cores | load | outcome |\n"
    "|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---|"
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=None, help="one case: this many vehicles")
    ap.add_argument("--rate", type=float, default=None, help="one case: this loop rate, Hz")
    ap.add_argument(
        "--seconds", type=float, default=60.0, help="flight.mission_timeout_s of each case"
    )
    ap.add_argument(
        "--profile", action="store_true", help="cProfile the GCS process in the formation phase"
    )
    args = ap.parse_args()
    sizes = [args.vehicles] if args.vehicles else list(SIZES)
    rates = [args.rate] if args.rate else list(RATES)
    print(
        f"fleet-scale bench: {os.cpu_count()} cores, load average "
        + ", ".join(f"{x:.2f}" for x in os.getloadavg()),
        flush=True,
    )
    print(HEADER, flush=True)
    for rate in rates:
        for n in sizes:
            case, prof = run_case(n, rate, args.seconds, args.profile)
            print(_line(case) + f" ({case.wall_s:.0f} s)", flush=True)
            if prof:
                print(prof.rstrip()[:8000], flush=True)
    print("load average at the end: " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
