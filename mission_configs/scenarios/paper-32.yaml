# Our stand-in for the paper's simulation (Section 4, Figure 4): 32 agents led through a corridor.
# Provenance: from the paper only the agent count (32), the Boids form (eqs 1-4), the virtual
# leader (eqs 5-11), the kinds of situation (obstacles, narrow passages, walls, open space) and
# the reward components. Ours, because the paper gives no numbers for them: the arena and every
# obstacle, the path, speeds and limits, d0, d_com, the neighbour count, the obstacle and leader
# gains, the classifier thresholds, the reward thresholds, dt, decision_period, base_gain.
# North runs along the corridor. In order along the path: an open area where the swarm forms up,
# a field of scattered columns, a 6 m doorway in a double row of columns (narrow passage), a second
# open area, a stretch hugging the east wall, and a single large column before the goal.
fileversion: 1
name: paper-32
description: 32 agents, corridor with an obstacle field, a narrow doorway, open areas, a wall run
world:
  arena: {north: [0.0, 92.0], east: [-12.0, 12.0], ceiling: 20.0}
  obstacles:
    # obstacle field
    - {kind: cylinder, center: [20.0, -4.5], radius: 1.2}
    - {kind: cylinder, center: [23.0, 4.0], radius: 1.2}
    - {kind: cylinder, center: [26.5, -7.5], radius: 1.2}
    - {kind: cylinder, center: [28.0, 7.5], radius: 1.2}
    - {kind: cylinder, center: [30.5, -3.8], radius: 1.2}
    - {kind: cylinder, center: [33.0, 3.8], radius: 1.0}
    # narrow passage: two rows of columns leaving a 6 m doorway around east = 0
    - {kind: cylinder, center: [41.0, 4.5], radius: 1.5}
    - {kind: cylinder, center: [41.0, 7.5], radius: 1.5}
    - {kind: cylinder, center: [41.0, 10.5], radius: 1.5}
    - {kind: cylinder, center: [41.0, -4.5], radius: 1.5}
    - {kind: cylinder, center: [41.0, -7.5], radius: 1.5}
    - {kind: cylinder, center: [41.0, -10.5], radius: 1.5}
    - {kind: cylinder, center: [43.5, 4.5], radius: 1.5}
    - {kind: cylinder, center: [43.5, -4.5], radius: 1.5}
    # a single large column before the goal
    - {kind: cylinder, center: [82.0, 3.5], radius: 2.0}
  path:
    waypoints: [[8.0, 0.0], [60.0, 0.0], [65.0, 8.0], [73.0, 8.0], [78.0, 0.0], [88.0, -2.0]]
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
rewards: {safe_wall_distance: 0.6, expansion_ratio: 0.6}
dt: 0.1
decision_period: 1.0
duration: 120.0
base_gain: 2.0
coverage_radius: 1.5
