# The paper's indoor experiment (Section 5) with its circular formation: three quadcopters hold
# slots at the desired distance and angles (-120, 120, 0 degrees: where alpha, bravo, charlie
# start relative to the leader, so nobody crosses to reach its slot) around the virtual leader.
# The learned gains set the circle's size (the indoor table chooses expansions), and the circle
# fits the free space around the leader (swarm.formation.fit_clearance_m): the path runs through
# a gate of two columns 1.2 m apart (surface to surface), narrower than the 1.2 m circle, so the
# circle contracts through it and widens again after it, among five obstacles in all.
# Otherwise indoor-px4.yaml (PX4 vehicles reached the way PX4 SITL instances are, UDP 14540+i).
# Provenance: the circle, the three drones and the obstacles' count are the paper's; the radius,
# scale limits, gains, the gate and the obstacles' places are ours (docs/swarm.md, "Circular
# formation").
fileversion: 1
name: indoor-circle-px4
# A motion-capture room: every vehicle's local frame is the room's (see docs/operator-guide.md).
site: {kind: indoor}
world:
  arena: {north: [-4.0, 4.0], east: [-3.0, 3.0], ceiling: 3.0}
  obstacles:
    - {kind: cylinder, center: [-1.6, 1.3], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [0.2, 0.85], radius: 0.25, height: 2.5}   # the gate's east column
    - {kind: cylinder, center: [0.2, -0.85], radius: 0.25, height: 2.5}  # the gate's west column
    - {kind: cylinder, center: [1.7, -1.4], radius: 0.25, height: 2.5}
    - {kind: cylinder, center: [2.3, 1.5], radius: 0.2, height: 2.5}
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
qtable: ../qtables/trained-indoor-3.yaml
flight:
  altitude: 1.2
  rate_hz: 50
swarm:
  formation: {radius_m: 0.55, gain_per_s: 3.0, phase_deg: -120.0, westward: true, min_scale: 0.7,
    max_scale: 1.4, fit_clearance_m: 0.2}
