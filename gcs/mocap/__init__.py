"""Motion capture: backends (Qualisys, OptiTrack, Vicon, VRPN, mock), forwarding.

``backends`` (one module per system, each through its maintained client library), ``source``
(a ``gcs.pose.PoseSource`` fed by a backend), ``forward`` (each vehicle's pose to that vehicle
as VISION_POSITION_ESTIMATE or ODOMETRY). The ``mocap:`` section's model is
``gcs.config.mocap``; the frame conversions (mocap axes <-> NED) are ``spacetime.frames``.
"""
