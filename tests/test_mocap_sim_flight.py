"""Dry-run chain: simulator truth -> simulated QTM -> qtm-rt -> GCS -> links -> indoor autopilots.

Indoor simulated vehicles have a valid position only while they receive external vision;
this checks that every one of them gets its own mocap pose through the real link layer,
and loses its position (so its own failsafe would act) during a mocap dropout.
"""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

from gcs.config.mission import load_mission
from gcs.link.manager import LinkManager
from gcs.mission.dry_run_fleet import mission_fleet
from gcs.mission.dry_run_mocap import serve_mission_mocap
from gcs.mocap.mission_source import ForwardingPoseSource, mocap_pose_source
from sitl.testing import free_udp_ports
from spacetime.clock import ScaledClock
from tests.test_mocap_command import mission_copy


def test_each_indoor_vehicle_gets_its_position_from_mocap(tmp_path: Path) -> None:
    bodies = {"alpha": "cf1", "bravo": "cf2", "charlie": "cf3"}
    path = mission_copy(
        tmp_path, {"system": "qualisys", "bodies": bodies}, ports=free_udp_ports(3), indoor=True
    )
    mission = load_mission(path)
    assert mission.mocap is not None
    clock = ScaledClock(2.0)
    names = list(mission.vehicles)

    with mission_fleet(mission, clock=clock) as fleet:
        for n in names:
            fleet[n].set_param("EKF2_EV_CTRL", 11)

        def valid(n: str) -> bool:
            return fleet[n].state().position_valid

        async def run() -> None:
            assert mission.mocap is not None
            server, cfg = await serve_mission_mocap(
                mission.mocap, fleet.true_poses, clock, visible=fleet.mocap_visible
            )
            make_source = mocap_pose_source(cfg, mission, forward=True)  # the runner's hook
            try:
                async with LinkManager.from_mission(mission, clock) as links:
                    await links.wait_connected(10.0)
                    assert not any(valid(n) for n in names)  # no vision yet
                    source = make_source(links, clock)
                    assert isinstance(source, ForwardingPoseSource)
                    await source.start()
                    fwd = source.forwarder
                    assert fwd is not None
                    await until(lambda: all(valid(n) for n in names))
                    fleet["bravo"].mocap_dropout = True
                    await until(lambda: not valid("bravo"))
                    assert valid("alpha") and valid("charlie")
                    assert source.stale_vehicles(clock.now(), cfg.stale_after_s) == ["bravo"]
                    fleet["bravo"].mocap_dropout = False
                    await until(lambda: valid("bravo"))
                    assert fwd.counts("bravo")[2] == 1  # reset counter after the gap
                    await source.stop()
            finally:
                await server.stop()

        asyncio.run(asyncio.wait_for(run(), 30))


async def until(cond: object, timeout: float = 8.0) -> None:
    assert callable(cond)
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.02)
