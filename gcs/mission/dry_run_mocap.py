"""Feed a simulated mocap server from the simulator, for dry runs with a mocap mission.

The GCS side of the glue: it reads the mission's ``MocapConfig`` and drives the
simulator's ``sitl.mocap_server.QtmServer`` or ``sitl.natnet_server.NatNetServer`` (sitl
knows nothing of the mission).

``serve_mission_mocap(config, fleet.true_poses, clock, visible=fleet.mocap_visible)``
starts a server on 127.0.0.1 (OS-assigned ports) publishing each vehicle's true pose under
its rigid-body name from ``config.bodies``, in the configured mocap axes, and returns it
with a copy of the config pointing at it. ``system: optitrack`` gets a NatNet server
(``sitl.natnet_server``: the GCS runs the real ``natnet`` client against it); every other
system a Qualisys QTM server (the config then says ``system: qualisys``: there is no
simulated Vicon or VRPN). A vehicle for which ``visible(name)`` is False (a simulated mocap
dropout) is sent as untracked.

The server produces frames at ``rate_hz`` on the *simulation* clock: with a sped-up clock the
wall rate is ``rate_hz * speed``; by default the rate is chosen so that a sped-up dry run
does not flood two cores with frames.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from gcs.config.mocap import MocapConfig
from sitl.mocap_server import PoseFeed, PoseTriple, QtmServer
from sitl.natnet_server import NatNetServer
from spacetime.clock import Clock

WALL_RATE_HZ = 100.0
MIN_SIM_RATE_HZ = 30.0

VehiclePoses = Callable[[], Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64], float]]]


def fleet_feed(
    true_poses: VehiclePoses,
    bodies: Mapping[str, str],
    visible: Callable[[str], bool] | None = None,
) -> PoseFeed:
    """A server feed keyed by body name from a simulator keyed by vehicle name."""

    def feed() -> dict[str, PoseTriple]:
        poses = true_poses()
        out: dict[str, PoseTriple] = {}
        for vehicle, body in bodies.items():
            pose = poses.get(vehicle)
            if pose is None or (visible is not None and not visible(vehicle)):
                continue
            out[body] = pose
        return out

    return feed


async def serve_mission_mocap(
    config: MocapConfig,
    true_poses: VehiclePoses,
    clock: Clock,
    *,
    visible: Callable[[str], bool] | None = None,
    rate_hz: float | None = None,
    latency_ms: float = 0.0,
) -> tuple[QtmServer | NatNetServer, MocapConfig]:
    """Start a loopback QTM server for ``config``'s bodies; returns it and the GCS config.

    ``rate_hz`` (simulation Hz) defaults to 100 wall-Hz worth of frames, and never fewer
    than 30 simulation-Hz (the slowest rate PX4 fuses): a sped-up dry run is not flooded.
    ``latency_ms`` is the NatNet server's own processing latency (its frame stamps say it).
    """
    if rate_hz is None:
        speed = clock.speed if math.isfinite(clock.speed) else 1.0
        rate_hz = max(MIN_SIM_RATE_HZ, WALL_RATE_HZ / speed)
    feed = fleet_feed(true_poses, config.bodies, visible)
    server: QtmServer | NatNetServer
    if config.system == "optitrack":
        server = NatNetServer(
            feed,
            list(config.bodies.values()),
            up_axis=config.up_axis,
            forward_axis=config.forward_axis,
            rate_hz=rate_hz,
            host="127.0.0.1",
            port=0,
            latency_ms=latency_ms,
            clock=clock,
        )
    else:
        server = QtmServer(
            feed,
            list(config.bodies.values()),
            up_axis=config.up_axis,
            forward_axis=config.forward_axis,
            rate_hz=rate_hz,
            host="127.0.0.1",
            port=0,
            clock=clock,
        )
    await server.start()
    system = "optitrack" if isinstance(server, NatNetServer) else "qualisys"
    gcs_config = config.model_copy(
        update={"system": system, "host": "127.0.0.1", "port": server.port}
    )
    return server, gcs_config
