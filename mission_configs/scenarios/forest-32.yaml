# Held out: never used for training. 32 agents, the paper-32 swarm in a different layout: a forest
# of columns beside the path, a 7 m doorway between two hanging spheres, a lone column, then a run
# along the east wall.
# Provenance: entirely ours (the paper has no held-out scenario); swarm parameters as paper-32.
fileversion: 1
name: forest-32
description: held-out layout for gcs evaluate (forest, sphere doorway, lone column, wall run)
world:
  arena: {north: [0.0, 84.0], east: [-14.0, 14.0], ceiling: 20.0}
  obstacles:
    - {kind: cylinder, center: [14.0, -1.5], radius: 1.0}
    - {kind: cylinder, center: [16.0, 5.0], radius: 1.0}
    - {kind: cylinder, center: [17.0, -10.5], radius: 1.0}
    - {kind: cylinder, center: [20.0, -2.0], radius: 1.0}
    - {kind: cylinder, center: [23.0, -11.0], radius: 1.0}
    - {kind: cylinder, center: [24.0, 3.0], radius: 1.0}
    - {kind: cylinder, center: [26.0, -1.0], radius: 1.0}
    - {kind: cylinder, center: [29.0, -9.5], radius: 1.0}
    - {kind: sphere, center: [48.0, 12.5, 5.0], radius: 5.0}
    - {kind: sphere, center: [48.0, -4.5, 5.0], radius: 5.0}
    - {kind: cylinder, center: [48.0, -12.5], radius: 2.5}
    - {kind: cylinder, center: [57.0, 8.0], radius: 1.5}
  path:
    waypoints: [[8.0, -6.0], [30.0, -6.0], [40.0, 4.0], [62.0, 4.0], [70.0, 10.5], [80.0, 10.5]]
    speed: 2.0
agents:
  count: 32
  altitude: 5.0
  radius: 0.3
  spawn: {center: [8.0, -6.0], spacing: 2.0, jitter: 0.3}
swarm:
  boids: {d0: 2.0, d_com: 8.0, neighbours: 7}
  obstacles: {influence: 2.0, wall_influence: 1.5, gain: 0.3, min_distance: 0.1}
  leader: {max_lag: 5.0, arrive_tolerance: 2.5, soft_radius: 3.0, w1: 1.0, w2: 0.2}
  limits: {max_speed: 3.5, max_vertical_speed: 1.0, max_accel: 5.0}
  leader_gain: 2.0
  leader_max_speed: 2.5
states: {lookahead: 8.0, samples: 4, narrow_width: 8.0, field_radius: 4.0, wall_distance: 4.0}
rewards: {safe_wall_distance: 0.6, expansion_ratio: 0.6}
dt: 0.1
decision_period: 1.0
duration: 120.0
base_gain: 2.0
coverage_radius: 1.5
