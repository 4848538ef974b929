# The five-scenario reading of Appendix A: one training scenario per state. This one keeps
# the virtual leader in S4 for (nearly) its whole path; row S4 of
# qtables/reproduce-table-a1-per-state.yaml is trained on it. Everything but `name`,
# `description` and `world` equals paper-32-table-a1.yaml (a test checks it); the worlds are
# ours, built from paper-32's pieces (arena, column sizes, doorway width).
fileversion: 1
name: table-a1-s4-wall
description: "near a wall (S4): after a 10 m approach the path runs 3 m from the east wall, with no obstacle"
world:
  arena: {north: [0.0, 92.0], east: [-12.0, 12.0], ceiling: 20.0}
  obstacles: []
  path:
    waypoints: [[8.0, 0.0], [18.0, 9.0], [88.0, 9.0]]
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
