"""Where vehicle poses come from: one interface (``source``) and its implementations.

``gcs.pose.source`` defines ``PoseSample`` and the ``PoseSource`` protocol the control loop
uses; ``PoseBuffer`` holds the newest sample per vehicle and decides freshness. Backends:
``gcs.pose.mock`` (static or scripted poses), ``gcs.mocap.source`` (motion capture) and the
MAVLink telemetry source.
"""

from gcs.pose.source import (
    BufferedPoseSource,
    PoseBuffer,
    PoseCallback,
    PoseSample,
    PoseSource,
    TrackStats,
)

__all__ = [
    "BufferedPoseSource",
    "PoseBuffer",
    "PoseCallback",
    "PoseSample",
    "PoseSource",
    "TrackStats",
]
