"""``gcs sitl``: run simulated vehicles that a ground station reaches like real SITL instances.

``gcs sitl --vehicles 3 --autopilot px4`` serves PX4-like vehicles on the PX4 SITL ports
(the GCS listens on udpin:127.0.0.1:14540+i); ``--autopilot ardupilot`` serves TCP on
5760+10i like ArduPilot SITL. ``gcs sitl MISSION.yaml`` simulates a mission's vehicles on
the links the mission names. Ctrl+C stops cleanly.
"""

from __future__ import annotations

import argparse
import sys
import time

from gcs.commands._args import port_number, positive_float, positive_int
from gcs.config.mission import load_mission
from spacetime.clock import ScaledClock
from spacetime.loader import ConfigError

_PX4_GCS_PORT = 14540
_ARDUPILOT_TCP_PORT = 5760
_POLL_S = 0.2


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("sitl", help="run simulated PX4/ArduPilot vehicles on loopback")
    p.add_argument("mission", nargs="?", help="mission YAML (its vehicles, links, world)")
    p.add_argument(
        "--vehicles", type=positive_int, default=None, help="how many vehicles (no mission)"
    )
    p.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    p.add_argument(
        "--speed", type=positive_float, default=1.0, help="simulated seconds per wall second"
    )
    p.add_argument(
        "--port",
        type=port_number,
        default=None,
        help="first vehicle's port (default 14540 for px4, 5760 for ardupilot)",
    )
    p.add_argument(
        "--local-port",
        type=port_number,
        default=None,
        help="px4: first vehicle's source UDP port (default 14580, PX4 SITL's)",
    )
    p.add_argument(
        "--duration", type=positive_float, default=None, help="stop after this many wall s"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # CLI glue: with gcs.mission.dry_run*, the only GCS code allowed to import sitl.
    from gcs.mission.dry_run_fleet import mission_fleet
    from sitl.config import VehicleSim
    from sitl.fleet import Fleet, VehicleSpec

    if not args.speed > 0:
        print(f"gcs sitl: --speed must be > 0, got {args.speed}", file=sys.stderr)
        return 2
    clock = ScaledClock(args.speed)
    try:
        if args.mission is not None:
            if args.vehicles is not None:
                print("gcs sitl: give a mission or --vehicles, not both", file=sys.stderr)
                return 2
            fleet = mission_fleet(load_mission(args.mission), clock=clock)
        else:
            n = 1 if args.vehicles is None else args.vehicles
            if not 1 <= n <= 254:
                print(f"gcs sitl: --vehicles must be 1..254, got {n}", file=sys.stderr)
                return 2
            specs = []
            for i in range(n):
                if args.autopilot == "px4":
                    link = f"udpin:127.0.0.1:{(args.port or _PX4_GCS_PORT) + i}"
                else:
                    link = f"tcp:127.0.0.1:{(args.port or _ARDUPILOT_TCP_PORT) + 10 * i}"
                sim = VehicleSim(
                    local_port=None if args.local_port is None else args.local_port + i
                )
                specs.append(
                    VehicleSpec(f"v{i + 1}", args.autopilot, i + 1, link, (0.0, 1.0 * i), sim)
                )
            fleet = Fleet(specs, clock=clock)
    except (ConfigError, ValueError) as exc:
        print(f"gcs sitl: {exc}", file=sys.stderr)
        return 2
    for name in fleet.names:
        st = fleet[name].state()
        print(
            f"{name}: {st.autopilot} sysid {st.sysid}: {fleet.endpoint(name).describe()}",
            flush=True,
        )
    seen = 0
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        fleet.start()
        print(f"simulating at x{args.speed:g}; Ctrl+C stops", flush=True)
        while deadline is None or time.monotonic() < deadline:
            time.sleep(_POLL_S)
            events = fleet.events
            for e in events[seen:]:
                print(f"[{e.time:9.2f}] {e.vehicle}: {e.text}", flush=True)
            seen = len(events)
    except KeyboardInterrupt:
        print("stopping", file=sys.stderr)
    finally:
        fleet.stop()
    return 0
