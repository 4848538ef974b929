"""``gcs mocap FILE.yaml [--forward] [--duration S] [--simulate]``: the pre-flight mocap check.

Connects to the motion-capture system named in the mission's ``mocap:`` section (or in a
standalone mocap file), shows every tracked body live (vehicle, NED position, yaw, rate,
latency, fresh/stale) and, with ``--forward``, sends each vehicle its pose over the mission's
links. ``--simulate`` serves the vehicles' start poses from a simulated QTM on 127.0.0.1, to
try the tool without a mocap room. Exits after ``--duration`` seconds or on Ctrl+C; the exit
status is 0 when every body is fresh at the end, 3 when some are stale, 2 on a
configuration or connection error.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from rich import box
from rich.console import Console
from rich.live import Live
from rich.table import Table

from gcs.commands._args import positive_float
from gcs.config.mocap import MocapConfig, load_mocap_file
from gcs.mocap.backends import MocapConnectError
from gcs.mocap.forward import PoseForwarder, check_forwarding_links
from gcs.mocap.source import make_pose_source
from gcs.pose.source import BufferedPoseSource
from spacetime import event_loop
from spacetime.clock import Clock, RealClock
from spacetime.frames import quat_to_euler_rpy
from spacetime.loader import ConfigError, read_yaml

EXIT_OK, EXIT_ERROR, EXIT_STALE = 0, 2, 3
REFRESH_HZ = 4.0
COLUMNS = ("body", "vehicle", "N m", "E m", "D m", "yaw°", "Hz", "lat ms", "age s", "state", "sent")


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "mocap", help="connect to the motion-capture system, show live bodies, forward poses"
    )
    p.add_argument("config", help="mission YAML with a mocap: section, or a mocap YAML")
    p.add_argument(
        "--forward", action="store_true", help="send each vehicle its pose (needs a mission)"
    )
    p.add_argument("--duration", type=positive_float, default=None, help="stop after S seconds")
    p.add_argument(
        "--simulate",
        action="store_true",
        help="serve the vehicles' start poses from a simulated QTM on 127.0.0.1",
    )
    p.set_defaults(func=run)


def load(path: str) -> tuple[MocapConfig, Any]:
    """(mocap config, mission or None) from a mission file or a standalone mocap file."""
    data = read_yaml(Path(path))
    if "vehicles" not in data:
        return load_mocap_file(path), None
    from gcs.config.mission import load_mission

    mission = load_mission(path)
    if mission.mocap is None:
        raise ConfigError(f"{path}: mocap: the mission has no mocap section")
    mission.mocap.check_vehicles(mission.vehicles)
    return mission.mocap, mission


def status_rows(
    source: BufferedPoseSource,
    config: MocapConfig,
    now: float,
    forwarder: PoseForwarder | None = None,
) -> list[list[str]]:
    """One row per tracked vehicle: body, vehicle, N, E, D, yaw, Hz, latency, age, state
    (and messages sent, when forwarding)."""
    rows = []
    for vehicle, body in config.bodies.items():
        s = source.latest(vehicle)
        stats = source.stats(vehicle)
        age = source.pose_age(vehicle, now)
        if s is None:
            state, pos, yaw = "missing", ["-"] * 3, "-"
        else:
            state = "fresh" if age <= config.stale_after_s else "STALE"
            if state == "STALE" and now - s.t_received <= config.stale_after_s:
                state = "FROZEN"
            pos = [f"{v:+.3f}" for v in s.position_ned]
            yaw = (
                "-"
                if s.quaternion_wxyz is None
                else f"{math.degrees(quat_to_euler_rpy(s.quaternion_wxyz)[2]):+6.1f}"
            )
        latency = (
            "-" if math.isnan(stats.latency_median_s) else f"{stats.latency_median_s * 1e3:.1f}"
        )
        rows.append(
            [
                body,
                vehicle,
                *pos,
                yaw,
                f"{stats.rate_hz:.0f}",
                latency,
                "inf" if math.isinf(age) else f"{age:.2f}",
                state,
            ]
        )
        if forwarder is not None:
            rows[-1].append(str(forwarder.counts(vehicle)[0]))
    return rows


def build_table(rows: list[list[str]], title: str) -> Table:
    table = Table(
        title=title, box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False, collapse_padding=True
    )
    for col in COLUMNS[: len(rows[0])] if rows else COLUMNS:
        table.add_column(
            col, no_wrap=True, justify="left" if col in ("body", "vehicle") else "right"
        )
    for r in rows:
        style = "green" if r[COLUMNS.index("state")] == "fresh" else "red"
        table.add_row(*r, style=style)
    return table


def _start_poses(config: MocapConfig, mission: Any) -> dict[str, tuple[Any, Any, float]]:
    poses = {}
    for k, (vehicle, body) in enumerate(config.bodies.items()):
        ne = mission.start_ne(vehicle) if mission is not None else (0.0, float(k))
        poses[body] = (np.array([ne[0], ne[1], 0.0]), np.array([1.0, 0.0, 0.0, 0.0]), 0.0)
    return poses


async def show_timesync(links: Any, names: list[str], clock: Clock, console: Console) -> None:
    """Each forwarding link's round trip and clock offset (the link's share of the delay)."""
    from gcs.link.timesync import measure

    for name in names:
        v = links.vehicle(name)
        r = await measure(v.link, v.state, clock)
        links.clock_measured(name, r)  # its poses are stamped in its own clock from now on
        text = r.describe() if r is not None else "no TIMESYNC answer"
        console.print(f"{name}: TIMESYNC {text}", markup=False)


async def monitor(
    config: MocapConfig,
    mission: Any,
    *,
    forward: bool,
    duration: float | None,
    simulate: bool,
    console: Console,
    clock: Clock | None = None,
) -> int:
    clock = clock or RealClock()
    server = None
    if simulate:
        # CLI glue: with gcs.mission.dry_run*, the only GCS code allowed to import sitl.
        from sitl.mocap_server import QtmServer
        from sitl.natnet_server import NatNetServer

        poses = _start_poses(config, mission)
        # OptiTrack gets a simulated Motive, every other system a simulated QTM
        kind = NatNetServer if config.system == "optitrack" else QtmServer
        server = kind(
            lambda: poses,
            list(config.bodies.values()),
            up_axis=config.up_axis,
            forward_axis=config.forward_axis,
            host="127.0.0.1",
            port=0,
            clock=clock,
        )
        await server.start()
        system = "optitrack" if kind is NatNetServer else "qualisys"
        config = config.model_copy(
            update={"system": system, "host": "127.0.0.1", "port": server.port}
        )
    source = make_pose_source(config, clock)
    assert isinstance(source, BufferedPoseSource)
    links: Any = None
    forwarder = None
    try:
        await source.start()
        if forward:
            if mission is None:
                raise ConfigError("--forward needs a mission file (it holds each vehicle's link)")
            check_forwarding_links(
                config.bodies,
                {n: v.link for n, v in mission.vehicles.items()},
                {n: v.sysid for n, v in mission.vehicles.items()},
            )
            from gcs.link.manager import LinkManager

            links = LinkManager.from_mission(mission, clock)
            await links.open()
            await links.wait_connected(config.connect_timeout_s, names=list(config.bodies))
            await show_timesync(links, list(config.bodies), clock, console)

            def send(name: str, msg: Any) -> None:
                links.vehicle(name).send(msg)

            sysids = {n: v.sysid for n, v in mission.vehicles.items()}

            def stamp(name: str, t_capture: float) -> int:
                return links.clock_of(name).stamp_usec(t_capture, clock)

            forwarder = PoseForwarder.from_config(
                config, source, send, clock, sysids=sysids, stamp=stamp
            )
            forwarder.start()
        where = "" if config.system == "mock" else f" {config.host}:{config.server_port}"
        title = f"mocap {config.system}{where}" + (" (forwarding)" if forward else "")
        t_end = math.inf if duration is None else clock.now() + duration
        with Live(console=console, refresh_per_second=REFRESH_HZ) as live:
            while True:
                live.update(build_table(status_rows(source, config, clock.now(), forwarder), title))
                if clock.now() >= t_end:
                    break
                await clock.sleep(min(1.0 / REFRESH_HZ, max(0.0, t_end - clock.now())))
        console.print()
        stale = source.stale_vehicles(clock.now(), config.stale_after_s)
        if stale:
            console.print(f"stale: {', '.join(stale)}")
            return EXIT_STALE
        return EXIT_OK
    finally:
        if forwarder is not None:
            forwarder.stop()
        await source.stop()
        if links is not None:
            await links.close()
        if server is not None:
            await server.stop()


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        config, mission = load(args.config)
        return event_loop.run(
            monitor(
                config,
                mission,
                forward=args.forward,
                duration=args.duration,
                simulate=args.simulate,
                console=console,
            )
        )
    except (ConfigError, MocapConnectError, ValueError) as exc:
        print(f"gcs mocap: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        console.print("stopped")
        return EXIT_OK
