# The paper's indoor experiment (Section 5) in an OptiTrack room: three quadcopters, five
# obstacles, poses from Motive over NatNet (unicast, Y up), forwarded to each PX4 as ODOMETRY.
# docs/mocap.md "OptiTrack walk-through" says how to set Motive up for it. `gcs dry-run` serves
# the simulated vehicles' poses from a simulated Motive (sitl/natnet_server.py) and reads them
# with the same NatNet client a real flight uses.
fileversion: 1
name: indoor-optitrack
# A motion-capture room: every vehicle's local frame is the room's (see docs/operator-guide.md).
site: {kind: indoor}
world:
  arena: {north: [-4.0, 4.0], east: [-3.0, 3.0], ceiling: 3.0}
  obstacles:
    - {kind: cylinder, center: [-1.5, 0.9], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [-0.4, -1.1], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [0.6, 1.0], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [1.6, -0.6], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [2.2, 1.6], radius: 0.2, height: 2.5}
  path:
    waypoints: [[-3.0, 0.0], [3.0, 0.0]]
    speed: 0.3
# The simulated vehicles are configured as docs/operator-guide.md says real ones must be
# (`gcs check` audits exactly these parameters before every flight).
vehicles:
  alpha: {autopilot: px4, link: "udpin:127.0.0.1:14550", sysid: 1, start: [-3.2, -0.6],
    sim: &sim {indoor: true, params: {COM_OBL_RC_ACT: 4, COM_RC_IN_MODE: 4, COM_RCL_EXCEPT: 4, COM_LOW_BAT_ACT: 2, EKF2_EV_CTRL: 11, EKF2_HGT_REF: 3, EKF2_GPS_CTRL: 0}}}
  bravo: {autopilot: px4, link: "udpin:127.0.0.1:14551", sysid: 2, start: [-3.2, 0.6], sim: *sim}
  charlie: {autopilot: px4, link: "udpin:127.0.0.1:14552", sysid: 3, start: [-2.4, 0.0], sim: *sim}
qtable: ../qtables/trained-indoor-3.yaml
flight:
  altitude: 1.2
  rate_hz: 50
mocap:
  system: optitrack
  # the Motive PC's address on the network the GCS is on (Motive's "Local Interface")
  host: 127.0.0.1
  port: 1510  # Motive's command port; frames come from its data port, 1511
  # rigid-body names in Motive's Assets pane (each with its own Streaming ID)
  bodies: {alpha: drone1, bravo: drone2, charlie: drone3}
  # Motive streams Y up; the calibration square's short arm (+X) points to the arena's north,
  # so its long arm (+Z) points east
  up_axis: y
  forward_axis: x
  forward: odometry
  rate_hz: 50
