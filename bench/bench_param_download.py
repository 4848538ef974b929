"""Parameter download over loopback: the GCS's ``param_list`` against one simulated PX4 and one
simulated ArduPilot vehicle (real clock, UDP on 127.0.0.1), wall seconds per download.

    .venv/bin/python bench/bench_param_download.py [--runs 3]

Prints, per autopilot, the parameter count and the median/max wall time of ``--runs``
downloads (each one a fresh PARAM_REQUEST_LIST on a connected vehicle).
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import time

from gcs.link import LinkManager
from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import free_udp_ports
from spacetime.clock import RealClock


async def _run(runs: int) -> None:
    clock = RealClock()
    gcs_a, gcs_b, loc_a, loc_b = free_udp_ports(4)
    specs = [
        VehicleSpec(
            "px4", "px4", 1, f"udpin:127.0.0.1:{gcs_a}", (0.0, 0.0), VehicleSim(local_port=loc_a)
        ),
        VehicleSpec(
            "ardupilot",
            "ardupilot",
            2,
            f"udpin:127.0.0.1:{gcs_b}",
            (0.0, 2.0),
            VehicleSim(local_port=loc_b),
        ),
    ]
    mgr = LinkManager(clock)
    for s in specs:
        mgr.add_vehicle(s.name, s.link, s.sysid, s.autopilot)
    with Fleet(specs, clock=clock):
        async with mgr:
            await mgr.wait_connected(10)
            for name in ("px4", "ardupilot"):
                veh = mgr.vehicle(name)
                times = []
                count = 0
                for _ in range(runs):
                    t0 = time.perf_counter()
                    params = await veh.param_list()
                    times.append(time.perf_counter() - t0)
                    count = len(params)
                print(
                    f"{name:10s} {count:5d} parameters: median {statistics.median(times):.3f} s, "
                    f"max {max(times):.3f} s over {runs} downloads"
                )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    asyncio.run(_run(ap.parse_args().runs))


if __name__ == "__main__":
    main()
