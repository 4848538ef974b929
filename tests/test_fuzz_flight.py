"""A dry-run flight completes while hostile frames are injected into both ends of every link.

The real runner flies three simulated PX4 vehicles (free ports on 127.0.0.1); all along, a
thread feeds ``sitl.fuzz`` frames to the vehicles (``Fleet.receive_bytes``) and a task feeds
others to the GCS links (``Link.receive``). None is an order to a flying vehicle or believable
news from one (those would be obeyed or believed, rightly: see ``sitl.fuzz``), so the flight
must go as without them: completed, every vehicle landed and disarmed, no failsafe and
nothing amiss in the simulator. On the frames a GCS link gets: from the vehicle's own pinned
address (noise on its link; pinning cannot sort that out), one in five from a stranger's.
The flight runs on the suite's elastic clock, slowed by the machine's load.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.mission.runner import RunOptions
from sitl.fleet import Fleet
from sitl.fuzz import HostileFrames
from tests.flight_helpers import dry_run_on_a_busy_machine as dry_run
from tests.flight_helpers import mission_variant

pytestmark = pytest.mark.slow
SPEED = 3.0
SEED = 20231102
SYSIDS = (1, 2, 3)
RECORDS_PER_BATCH = 5
BATCH_PERIOD_S = 0.02  # wall: ~250 hostile reads a second at the vehicles, and per GCS link
STRANGER_AT = ("127.0.0.1", 41999)


def test_dry_run_completes_under_hostile_traffic(tmp_path: Path) -> None:
    mission = mission_variant(tmp_path, "indoor-px4.yaml")
    sent: Counter[str] = Counter()
    stop = threading.Event()
    threads: list[threading.Thread] = []

    def at_vehicles(fleet: Fleet) -> None:
        gen = HostileFrames(
            np.random.default_rng([SEED, 1]), side="vehicle", protected=SYSIDS, neighbours=(4, 5)
        )
        names = fleet.names

        def run() -> None:
            i = 0
            while not stop.wait(BATCH_PERIOD_S):
                for _ in range(RECORDS_PER_BATCH):
                    f = gen.frame()
                    i += 1
                    fleet.receive_bytes(names[i % len(names)], f.data, ("127.0.0.1", 40000 + i % 5))
                    sent["vehicle"] += f.count

        t = threading.Thread(target=run, name="fuzz vehicles", daemon=True)
        threads.append(t)
        t.start()

    async def at_gcs(runner: Any) -> None:
        gen = HostileFrames(
            np.random.default_rng([SEED, 2]),
            side="gcs",
            protected=SYSIDS,
            neighbours=(4, 5),
            spoof=False,
        )
        while True:
            await asyncio.sleep(BATCH_PERIOD_S)
            links = (
                [lk for lk in runner.manager.links.values() if lk.is_open] if runner.manager else []
            )
            for link in links:
                # from the vehicle's own (pinned) address, where pinning cannot sort junk out,
                # and now and then from a stranger's, which it drops unread
                pinned = list(link.peers.address.values()) if link.peers is not None else []
                if not pinned:
                    continue
                for i in range(RECORDS_PER_BATCH):
                    f = gen.frame()
                    link.receive(f.data, pinned[0] if i else STRANGER_AT)
                    sent["gcs"] += f.count

    opts = RunOptions(
        flight_root=tmp_path / "flights", notify=lambda s: None, install_signals=False
    )
    opts.status = at_gcs
    started = time.monotonic()
    try:
        result = dry_run(mission, SPEED, opts, fleet_hook=at_vehicles)
    finally:
        stop.set()
        for t in threads:
            t.join(5.0)
    report = result.report
    assert report.outcome == "completed", (report.error, report.events[-10:])
    assert report.failsafes == [], report.failsafes
    assert result.ok and result.collisions == []
    for name, v in report.vehicles.items():
        assert v["landed"] and not v["armed"], f"{name}: {v}"
    sim_trouble = [e for e in result.sim_events if e.kind in ("error", "failsafe")]
    assert sim_trouble == []
    # the junk really flowed, at both ends, for the whole flight
    wall = time.monotonic() - started
    assert sent["vehicle"] > 5000 and sent["gcs"] > 5000, (sent, wall)
