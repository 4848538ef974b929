# The paper's indoor experiment (Section 5): three quadcopters, five obstacles, a mocap room.
# Flown here with ArduPilot Copter vehicles served the way ArduPilot SITL instances are (TCP 5760+10i).
fileversion: 1
name: indoor-ardupilot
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
  alpha: {autopilot: ardupilot, link: "tcp:127.0.0.1:5760", sysid: 1, start: [-3.2, -0.6],
    sim: &sim {local_frame: room, params: {FENCE_ACTION: 2, BATT_FS_LOW_ACT: 1, BATT_FS_CRT_ACT: 1, BATT_LOW_VOLT: 14.4, BATT_CRT_VOLT: 14.0}}}
  bravo: {autopilot: ardupilot, link: "tcp:127.0.0.1:5770", sysid: 2, start: [-3.2, 0.6], sim: *sim}
  charlie: {autopilot: ardupilot, link: "tcp:127.0.0.1:5780", sysid: 3, start: [-2.4, 0.0], sim: *sim}
qtable: ../qtables/trained-indoor-3.yaml
flight:
  altitude: 1.2
  rate_hz: 50
