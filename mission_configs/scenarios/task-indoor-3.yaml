# The indoor task of issue 21: indoor-3 (the room, swarm and controller of missions/indoor-px4.yaml)
# with the safe-obstacle-distance failure of task-32.yaml, scaled to this swarm: 0.25 m (task-32's
# 0.5 m times the ratio of the two d0, 1 m / 2 m; ours). Template of the generated indoor layouts
# (gcs.rl.layouts with scale 0.2: rooms 4-5.6 m wide, openings 0.6-1.6 m) on which
# qtables/trained-layouts-indoor-3.yaml is trained. Provenance otherwise as indoor-3.yaml.
fileversion: 1
name: task-indoor-3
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
swarm: {}
states: {lookahead: 1.5, samples: 3, narrow_width: 1.6, field_radius: 0.8, wall_distance: 0.8}
rewards: {safe_wall_distance: 0.3, expansion_ratio: 0.6, safe_obstacle_distance: 0.25}
dt: 0.05
decision_period: 0.5
duration: 45.0
base_gain: 1.0
coverage_radius: 0.5
