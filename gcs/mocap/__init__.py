"""Motion capture: backends (Qualisys, OptiTrack, Vicon, VRPN, mock), frames, forwarding.

``config`` (the ``mocap:`` section), ``frames`` (mocap axes <-> NED), ``backends`` (one
module per system, each through its maintained client library), ``source`` (a
``gcs.pose.PoseSource`` fed by a backend), ``forward`` (each vehicle's pose to that vehicle
as VISION_POSITION_ESTIMATE or ODOMETRY).
"""
