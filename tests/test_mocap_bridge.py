"""Simulator -> simulated Motive or QTM -> GCS pose source, by vehicle name, on a sped-up clock."""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest

from gcs.config.mocap import MocapConfig
from gcs.mission.dry_run_mocap import serve_mission_mocap
from gcs.mocap.source import make_pose_source
from spacetime.clock import ScaledClock


@pytest.mark.parametrize(
    ("system", "served"),
    [("optitrack", "optitrack"), ("qualisys", "qualisys"), ("vicon", "qualisys")],
)
def test_dry_run_path_with_sim_clock_and_dropout(system: str, served: str) -> None:
    clock = ScaledClock(4.0)
    hidden: set[str] = set()

    def true_poses() -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
        t = clock.now()
        return {
            "alpha": (np.array([0.1 * t, 0.0, -1.2]), np.array([1.0, 0.0, 0.0, 0.0]), t),
            "bravo": (np.array([0.0, 0.1 * t, -1.2]), np.array([1.0, 0.0, 0.0, 0.0]), t),
        }

    async def run() -> None:
        mission_mocap = MocapConfig(
            system=system,  # OptiTrack gets a simulated Motive; anything else a simulated QTM
            bodies={"alpha": "cf1", "bravo": "cf2"},
            up_axis="y",
        )
        server, cfg = await serve_mission_mocap(
            mission_mocap, true_poses, clock, visible=lambda v: v not in hidden
        )
        assert (cfg.system, cfg.host, cfg.port) == (served, "127.0.0.1", server.port)
        # Sped up 4x: 30 simulation-Hz (PX4's fusion floor), 120 frames per wall second.
        assert server.rate_hz == 30.0
        source = make_pose_source(cfg, clock)
        try:
            async with source:
                await clock.sleep(0.4)
                now = clock.now()
                assert source.stale_vehicles(now, cfg.stale_after_s) == []
                s = source.latest("alpha")
                assert s is not None
                assert math.isclose(s.position_ned[0], 0.1 * s.t_capture, abs_tol=0.01)
                np.testing.assert_allclose(s.position_ned[1:], [0.0, -1.2], atol=1e-3)
                hidden.add("bravo")
                await clock.sleep(0.5)
                assert source.stale_vehicles(clock.now(), cfg.stale_after_s) == ["bravo"]
        finally:
            await server.stop()

    asyncio.run(asyncio.wait_for(run(), 20))
