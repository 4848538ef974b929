"""The web view's cost to the control loop: the same dry run without and with a page watching.

Two runs of the indoor mission (three simulated PX4s, control at 50 Hz, real time) on fresh
loopback ports, one after the other in this process: without ``--web``, then with the web view
on 127.0.0.1 and a WebSocket client reading every update (as a browser page does). Prints the
runner's loop figures for both, their ratios, how many snapshots were published, and the time
the control loop spent in the view's hook per tick (the only work the view adds to it).

    .venv/bin/python bench/bench_web_view.py [--speed S]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import aiohttp
import yaml

from gcs.config.mission import load_mission
from gcs.mission.dry_run import dry_run
from gcs.mission.loop_stats import LoopFigures
from gcs.mission.runner import MissionRunner, RunOptions
from gcs.web.address import WebAddress
from gcs.web.hook import LiveWeb
from sitl.testing import free_udp_ports

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
RATE_HZ = 50.0


def write_mission(folder: Path) -> Path:
    data: dict[str, Any] = json.loads(
        json.dumps(yaml.safe_load((ROOT / "missions" / "indoor-px4.yaml").read_text()))
    )
    folder.mkdir(parents=True, exist_ok=True)
    ports = free_udp_ports(6)
    for i, v in enumerate(data["vehicles"].values()):
        v["link"] = f"udpin:127.0.0.1:{ports[i]}"
        v["sim"]["local_port"] = ports[3 + i]
    data["qtable"] = str(ROOT / "qtables" / "trained-indoor-3.yaml")
    data["flight"]["rate_hz"] = RATE_HZ
    out = folder / "bench-web.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def fly(folder: Path, speed: float, web: bool) -> tuple[LoopFigures, dict[str, float]]:
    path = write_mission(folder)
    opts = RunOptions(flight_root=folder / "flights", notify=lambda s: None, install_signals=False)
    extra: dict[str, float] = {}
    view = None
    stop = threading.Event()
    reader = None
    if web:
        view = LiveWeb(load_mission(path), WebAddress("127.0.0.1", 0), notify=lambda s: None)
        url = view.start()
        spent = [0.0, 0]

        def hook(runner: MissionRunner, now: float) -> None:
            t0 = time.perf_counter()
            view.on_tick(runner, now)
            spent[0] += time.perf_counter() - t0
            spent[1] += 1

        opts.on_tick = hook
        opts.on_start = view.on_start
        got = [0, 0]  # messages, bytes

        async def read() -> None:
            async with aiohttp.ClientSession() as s, s.ws_connect(url + "ws") as ws:
                while not stop.is_set():
                    try:
                        msg = await asyncio.wait_for(ws.receive(), 0.5)
                    except TimeoutError:
                        continue
                    if msg.type != aiohttp.WSMsgType.TEXT:
                        return
                    got[0] += 1
                    got[1] += len(msg.data)

        reader = threading.Thread(target=lambda: asyncio.run(read()))
        reader.start()
    t_wall = time.monotonic()
    result = dry_run(path, speed=speed, options=opts)
    t_wall = time.monotonic() - t_wall
    if view is not None and reader is not None:
        stop.set()
        view.finish(result.report, linger_s=0.0)
        reader.join(10)
        extra = {
            "published": view.publisher.published,
            "published_hz": view.publisher.published / t_wall,
            "hook_us_per_tick": 1e6 * spent[0] / max(1, spent[1]),
            "messages": got[0],
            "kbytes_per_s": got[1] / 1e3 / t_wall,
        }
    assert result.report.loop is not None, result.report.error
    return result.report.loop, extra


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=1.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        plain, _ = fly(Path(tmp) / "plain", args.speed, web=False)
        watched, extra = fly(Path(tmp) / "web", args.speed, web=True)
    print(f"indoor-px4, 3 vehicles, control at {RATE_HZ:g} Hz, speed {args.speed:g}")
    print(f"{'run':<10}{'ticks':>7}{'rate Hz':>9}{'lat med ms':>12}{'lat p99 ms':>12}{'late':>6}")
    for name, f in (("no web", plain), ("web+page", watched)):
        print(
            f"{name:<10}{f.ticks:>7}{f.rate_hz:>9.1f}{f.latency_median_ms:>12.2f}"
            f"{f.latency_p99_ms:>12.2f}{f.overruns:>6}"
        )
    print(
        f"ratios web/no web: rate {watched.rate_hz / plain.rate_hz:.3f}, latency median "
        f"{watched.latency_median_ms / plain.latency_median_ms:.2f}, p99 "
        f"{watched.latency_p99_ms / plain.latency_p99_ms:.2f}"
    )
    print(
        f"web view: {extra['published']:.0f} snapshots ({extra['published_hz']:.1f}/s wall), "
        f"{extra['messages']:.0f} messages to the page ({extra['kbytes_per_s']:.1f} kB/s), "
        f"hook {extra['hook_us_per_tick']:.1f} us per control tick"
    )


if __name__ == "__main__":
    main()
