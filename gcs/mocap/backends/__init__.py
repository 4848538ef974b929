"""One module per motion-capture system, each wrapping its maintained client library.

``make_backend(config)`` picks the module for ``config.system``; every backend yields
``MocapFrame`` objects in the system's own axes (metres) and never blocks the event loop.
"""

from __future__ import annotations

from gcs.config.mocap import MocapConfig
from gcs.mocap.backends.base import (
    BodyFrame,
    FrameHandler,
    MocapBackend,
    MocapConnectError,
    MocapFrame,
)


def make_backend(config: MocapConfig) -> MocapBackend:
    """The backend for ``config.system`` (not connected yet)."""
    if config.system == "qualisys":
        from gcs.mocap.backends.qualisys import QualisysBackend

        return QualisysBackend(config.host, config.server_port, stream_hz=config.stream_hz)
    if config.system == "optitrack":
        from gcs.mocap.backends.natnet import NatNetBackend

        return NatNetBackend(config.host, config.server_port)
    if config.system in ("vicon", "vrpn"):
        from gcs.mocap.backends.libmotioncapture import LibMotionCaptureBackend

        return LibMotionCaptureBackend(config.system, config.host, config.server_port)
    raise ValueError(
        f"mocap.system: {config.system!r} has no network backend (use the mock source)"
    )


__all__ = [
    "BodyFrame",
    "FrameHandler",
    "MocapBackend",
    "MocapConnectError",
    "MocapFrame",
    "make_backend",
]
