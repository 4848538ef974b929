# The five-scenario reading of Appendix A: one training scenario per state. This one keeps
# the virtual leader in S2 for (nearly) its whole path; row S2 of
# qtables/reproduce-table-a1-per-state.yaml is trained on it. Everything but `name`,
# `description` and `world` equals paper-32-table-a1.yaml (a test checks it); the worlds are
# ours, built from paper-32's pieces (arena, column sizes, doorway width).
fileversion: 1
name: table-a1-s2-narrow
description: "narrow passage (S2): a corridor 6 m wide (paper-32's doorway) between two rows of touching columns from north 16 to 85"
world:
  arena: {north: [0.0, 92.0], east: [-12.0, 12.0], ceiling: 20.0}
  obstacles:
    - {kind: cylinder, center: [16.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [16.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [19.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [19.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [22.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [22.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [25.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [25.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [28.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [28.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [31.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [31.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [34.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [34.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [37.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [37.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [40.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [40.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [43.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [43.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [46.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [46.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [49.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [49.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [52.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [52.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [55.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [55.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [58.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [58.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [61.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [61.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [64.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [64.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [67.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [67.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [70.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [70.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [73.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [73.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [76.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [76.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [79.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [79.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [82.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [82.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [85.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [85.0, -4.5], radius: 1.5}
  path:
    waypoints: [[8.0, 0.0], [88.0, 0.0]]
    speed: 2.0
agents:
  count: 32
  altitude: 5.0
  radius: 0.3
  spawn: {center: [8.0, 0.0], spacing: 2.0, jitter: 0.3}
swarm:
  boids: {d0: 2.0, d_com: 8.0, neighbours: 7}
  obstacles: {influence: 2.0, wall_influence: 1.5, gain: 0.3, min_distance: 0.1}
  leader: {max_lag: 5.0, arrive_tolerance: 2.5, soft_radius: 3.0, w1: 1.0, w2: 0.2}
  limits: {max_speed: 3.5, max_vertical_speed: 1.0, max_accel: 5.0}
  leader_gain: 2.0
  leader_max_speed: 2.5
states: {lookahead: 8.0, samples: 4, narrow_width: 8.0, field_radius: 4.0, wall_distance: 4.0}
rewards: {safe_wall_distance: 1.5, expansion_ratio: 0.6, lag_failure: 5.0}
dt: 0.1
decision_period: 1.0
duration: 120.0
base_gain: 2.0
coverage_radius: 1.5
