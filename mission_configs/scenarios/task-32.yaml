# The task of issue 21 (docs/rl-boids.md, "A task where the trade-off is real"): paper-32's
# corridor and swarm, with one reward condition added from Section 4's text: the obstacle reward
# "encourag[es] agents to maintain a safe distance from obstacles", so in S2, S3 and S5 an agent
# whose body comes within safe_obstacle_distance (0.5 m, ours) of an obstacle during a decision
# period fails it (-1). Everything else, and what is the paper's and what is ours, as in
# paper-32.yaml. It is also the template of the layout generator (gcs layout, gcs.rl.layouts):
# generated layouts take their swarm, gains, thresholds and rewards from this file. Fly it with
# the potential field weakened (gcs.rl.task, field mode last-resort) for the gains to matter.
fileversion: 1
name: task-32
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
# Tuned on validation layouts by bench/tune_states.py (docs/rl-boids.md, "Tuned classifier
# thresholds"); paper-32's were narrow_width 8, field_radius 4, wall_distance 4.
states: {lookahead: 8.0, samples: 4, narrow_width: 6.0, field_radius: 5.0, wall_distance: 5.0}
rewards: {safe_wall_distance: 0.6, expansion_ratio: 0.6, safe_obstacle_distance: 0.5}
dt: 0.1
decision_period: 1.0
duration: 120.0
base_gain: 2.0
coverage_radius: 1.5
