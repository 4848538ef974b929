# The paper's indoor experiment (Section 5): three quadcopters, five obstacles, a mocap room.
# Flown here with PX4 vehicles reached the way PX4 SITL instances are (UDP 14540+i).
fileversion: 1
name: indoor-px4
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
# (`gcs check` audits exactly these parameters before every flight). `local_frame: room`: the
# room's motion capture reaches each EKF from outside the GCS (a companion computer), so the
# vehicles' local frames are the room's.
vehicles:
  alpha: {autopilot: px4, link: "udpin:127.0.0.1:14540", sysid: 1, start: [-3.2, -0.6],
    sim: &sim {local_frame: room, params: {COM_OBL_RC_ACT: 4, COM_RC_IN_MODE: 4, COM_RCL_EXCEPT: 4, COM_LOW_BAT_ACT: 2}}}
  bravo: {autopilot: px4, link: "udpin:127.0.0.1:14541", sysid: 2, start: [-3.2, 0.6], sim: *sim}
  charlie: {autopilot: px4, link: "udpin:127.0.0.1:14542", sysid: 3, start: [-2.4, 0.0], sim: *sim}
qtable: ../qtables/trained-layouts-indoor-3.yaml
flight:
  altitude: 1.2
  rate_hz: 50
