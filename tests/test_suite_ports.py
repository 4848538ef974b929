"""The suite runs with the SITL ports of a lab machine taken (``tests/sitl_ports.py``).

Together with every flight test passing in the same session, this is the proof that no test
binds or needs a port that PX4 or ArduPilot SITL uses.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.config.mission import load_mission
from gcs.mission.dry_run_fleet import mission_fleet
from sitl.transport import endpoint_for
from tests.flight_helpers import mission_variant
from tests.sitl_ports import TCP_PORTS, UDP_PORTS, enabled, port_is_taken

pytestmark = pytest.mark.skipif(not enabled(), reason="GCS_TEST_HOLD_SITL_PORTS=0")


def test_every_sitl_port_is_taken_while_the_suite_runs() -> None:
    free = [("udp", p) for p in UDP_PORTS if not port_is_taken("udp", p)]
    free += [("tcp", p) for p in TCP_PORTS if not port_is_taken("tcp", p)]
    assert free == [], f"not held: {free}"


@pytest.mark.parametrize(
    "base",
    ["indoor-px4.yaml", "indoor-ardupilot.yaml", "indoor-mocap.yaml", "indoor-optitrack.yaml"],
)
def test_a_test_mission_binds_no_sitl_port(tmp_path: Path, base: str) -> None:
    """The missions the flight tests fly open their simulated vehicles beside real SITL."""
    mission = load_mission(mission_variant(tmp_path, base))
    for i, v in enumerate(mission.vehicles.values()):
        ep = endpoint_for(v.link, i, v.sim.local_port)
        ports = {ep.local[1]} | ({ep.remote[1]} if ep.remote else set())
        assert not ports & {*UDP_PORTS, *TCP_PORTS}, (v.link, ep)
    with mission_fleet(mission):
        pass  # opens every simulated vehicle's socket: it would fail on a held port
