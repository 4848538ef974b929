# The paper's real-robot experiment (Section 5) in simulation: three quadcopters, five obstacles.
# World, start points and altitude are those of missions/indoor-px4.yaml, so a table trained here
# is trained on the room that mission flies in.
# Provenance: from the paper (Section 5) three quadcopters, an indoor room, five obstacles, a
# virtual leader. Ours: the room's size, the obstacles' places and sizes, the path, start points,
# altitude, the controller's parameters (gcs.swarm.params defaults) and every threshold below.
fileversion: 1
name: indoor-3
description: three quadcopters in an 8 m x 6 m room with five columns (Section 5)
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
agents:
  count: 3
  altitude: 1.2
  radius: 0.15
  spawn:
    points: [[-3.2, -0.6], [-3.2, 0.6], [-2.4, 0.0]]
    jitter: 0.05
# The swarm controller's defaults are the indoor ones (gcs.swarm.params); nothing to override.
swarm: {}
states: {lookahead: 1.5, samples: 3, narrow_width: 1.6, field_radius: 0.8, wall_distance: 0.8}
rewards: {safe_wall_distance: 0.3, expansion_ratio: 0.6}
dt: 0.05
decision_period: 0.5
duration: 45.0
base_gain: 1.0
coverage_radius: 0.5
