"""CPU of one control tick for N vehicles, in-process: where a tick's time goes as the fleet grows.

A ``ControlLoop`` (the real one: pose snapshot, failsafe checks, ``Controller.step``, the
controller log, the sends) over N stand-in vehicles on a 2 m grid in an empty room, with the
controller driving. The stand-ins only count their setpoints (no encode, no socket: the link's
send costs are ``bench/bench_link_cpu.py``'s), are heard with every pose and have no
HEARTBEAT, so the takeover check finds nothing to look at. Each size is ticked ``--ticks`` times at the mission rate on a manual
clock; thread CPU time per tick, the best of three rounds, and a cProfile of one round.

    .venv/bin/python bench/bench_tick_cpu.py [--vehicles 3 32 100 250] [--ticks 200] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
import yaml

from gcs.config.mission import load_mission
from gcs.link.vehicle_state import VehicleState
from gcs.mission.control_loop import ControlLoop
from gcs.mission.controller import Controller, load_mission_qtable
from gcs.mission.failsafe import FailsafeMonitor
from gcs.mission.takeover import TakeoverWatch
from gcs.pose.mission_frames import MissionFrames
from gcs.pose.mock import MockPoseSource
from gcs.record.controller_log import ControllerLogWriter

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


class ManualClock:
    def __init__(self) -> None:
        self.t = 0.0

    speed = 1.0

    def now(self) -> float:
        return self.t

    def wall(self) -> float:
        return 1.7e9 + self.t

    async def sleep(self, dt: float) -> None:
        self.t += dt


class StandIn:
    def __init__(self, name: str, sysid: int, clock: ManualClock) -> None:
        self.state = VehicleState(name, sysid)
        self.strategy: Any = None
        self.sent = 0

    def send_velocity(self, velocity_ned: np.ndarray) -> None:
        self.sent += 1


def mission_for(folder: Path, n: int) -> Path:
    base = yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text())
    data: dict[str, Any] = json.loads(json.dumps(base))
    cols = max(1, int(np.ceil(np.sqrt(n))))
    w = (cols - 1) * 2.0
    starts = [((i // cols) * 2.0, (i % cols) * 2.0 - w / 2) for i in range(n)]
    depth = max(s[0] for s in starts)
    data["world"] = {
        "arena": {"north": [-4.0, depth + 20.0], "east": [-w / 2 - 6, w / 2 + 6], "ceiling": 3.0},
        "obstacles": [],
        "path": {"waypoints": [[depth / 2, 0.0], [depth / 2 + 10.0, 0.0]], "speed": 0.5},
    }
    data["vehicles"] = {
        f"v{i + 1:03d}": {"autopilot": "px4", "sysid": i + 1, "link": f"udpin:127.0.0.1:{20000 + i}",
                          "start": list(starts[i])}
        for i in range(n)
    }  # fmt: skip
    data["qtable"] = str(ROOT / "qtables" / "trained-paper-32.yaml")
    out = folder / f"tick-{n}.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def run(n: int, ticks: int, profile: bool) -> tuple[float, str]:
    with tempfile.TemporaryDirectory(prefix="bench-tick-") as tmp:
        path = mission_for(Path(tmp), n)
        mission = load_mission(path)
        names = list(mission.vehicles)
        clock = ManualClock()
        stand = {nm: StandIn(nm, v.sysid, clock) for nm, v in mission.vehicles.items()}
        starts = {nm: np.array([*mission.start_ne(nm), -1.2]) for nm in names}
        poses = MockPoseSource(names, lambda t: {k: (p, None) for k, p in starts.items()}, clock)
        log = ControllerLogWriter(Path(tmp) / "controller.jsonl", names)
        loop = ControlLoop(
            names,
            mission.flight.rate_hz,
            mission.safety.stale_pose_hold_s,
            clock,  # type: ignore[arg-type]
            stand.__getitem__,
            MissionFrames(mission),
            FailsafeMonitor(names, mission.safety),
            TakeoverWatch(),
            Controller(mission, load_mission_qtable(mission, path)),
        )
        loop.attach(poses, log)
        loop.hover(names)
        loop.start()
        period = 1.0 / mission.flight.rate_hz
        best = float("inf")
        text = ""
        for r in range(3):
            prof = cProfile.Profile() if profile and r == 2 else None
            cpu = 0.0
            for _ in range(ticks):
                clock.t += period
                for v in stand.values():  # heard with every pose, as telemetry comes
                    v.state.stats.last_heard = clock.t
                poses.tick()  # the poses' arrival (the pose callbacks) counts, the mock's not
                t0 = time.thread_time()
                if prof is not None:
                    prof.enable()
                loop.tick(clock.t)
                if prof is not None:
                    prof.disable()
                cpu += time.thread_time() - t0
            if prof is not None:
                s = io.StringIO()
                pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(15)
                text = s.getvalue().split("\n   ncalls", 1)[-1]
            else:
                best = min(best, cpu / ticks)
        log.close()
        sent = sorted(v.sent for v in stand.values())
        assert sent[0] >= 3 * ticks * 0.9, (
            f"every vehicle streamed: {sent[:3]}, {loop.monitor.status}"
        )
    return best, text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, nargs="+", default=[3, 32, 100, 250])
    ap.add_argument("--ticks", type=int, default=200)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    print(f"control tick CPU, load average {os.getloadavg()[0]:.1f}")
    for n in args.vehicles:
        cpu, text = run(n, args.ticks, args.profile)
        print(
            f"  {n:4d} vehicles: {cpu * 1e3:.2f} ms CPU per tick ({cpu * 1e6 / n:.0f} us a vehicle)"
        )
        if text:
            print(text.rstrip()[:5000])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
