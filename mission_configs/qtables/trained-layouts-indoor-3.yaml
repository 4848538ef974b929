# Trained by: gcs train mission_configs/scenarios/task-indoor-3.yaml --layouts 200 --episodes 1000 --field last-resort --alpha 0.1 --gamma 0.9 --batch 8 --seed 0 --out mission_configs/qtables/trained-layouts-indoor-3.yaml --layout-scale 0.2 --swarm-state --actions task
# Visits per row (S1, S2, S3, S4, S5, S1/crowded, S2/crowded, S3/crowded, S4/crowded, S5/crowded, S1/lagging, S2/lagging, S3/lagging, S4/lagging, S5/lagging, S1/contracted, S2/contracted, S3/contracted, S4/contracted, S5/contracted): [18964, 19433, 37309, 10891, 12977, 19, 2, 23, 3, 10, 7183, 13652, 24858, 2914, 2494, 8, 20, 34, 0, 5]; fewest tries of one action in a met row: 0
fileversion: 2
name: "trained-layouts-task-indoor-3"
base_gain: 1
classifier: {"lookahead": 1.5, "samples": 3, "narrow_width": 1.6, "field_radius": 0.8, "wall_distance": 0.8}
swarm_state: {"classes": ["crowded", "lagging", "contracted"], "crowded_distance_m": 0.44999999999999996, "lag_m": 1.5, "contracted_spacing_m": 0.6}
states:
  - {"label": "S1", "name": "open space", "definition": "open space: no obstacle within field_radius of the look-ahead window, walls farther than wall_distance, free width at least narrow_width"}
  - {"label": "S2", "name": "narrow passage", "definition": "narrow passage: free width across the heading somewhere in the look-ahead window is below narrow_width (between obstacles, an obstacle and a wall, or two walls)"}
  - {"label": "S3", "name": "obstacle field", "definition": "obstacle field: two or more obstacles within field_radius of the look-ahead window, and no narrow passage"}
  - {"label": "S4", "name": "near a wall", "definition": "near a wall: a wall closer than wall_distance to the look-ahead window, fewer than two obstacles near it and no narrow passage"}
  - {"label": "S5", "name": "single obstacle", "definition": "single obstacle: exactly one obstacle within field_radius of the look-ahead window, walls farther than wall_distance and no narrow passage"}
actions:
  S1:
    - {"label": "A1", "rule": "k_coh = 10 k_rep", "k_coh": 1.0, "k_rep": 0.1}
    - {"label": "A2", "rule": "k_coh = 20 k_rep", "k_coh": 1.0, "k_rep": 0.05}
    - {"label": "A3", "rule": "k_coh = 30 k_rep", "k_coh": 1.0, "k_rep": 0.033333333}
    - {"label": "A4", "rule": "k_coh = 40 k_rep", "k_coh": 1.0, "k_rep": 0.025}
    - {"label": "A5", "rule": "k_coh = 50 k_rep", "k_coh": 1.0, "k_rep": 0.02}
    - {"label": "A6", "rule": "k_rep = 10 k_coh", "k_coh": 0.1, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 20 k_coh", "k_coh": 0.05, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 30 k_coh", "k_coh": 0.033333333, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 40 k_coh", "k_coh": 0.025, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 50 k_coh", "k_coh": 0.02, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S2:
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 1.0, "k_rep": 0.666666667}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 1.0, "k_rep": 0.5}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 1.0, "k_rep": 0.333333333}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 1.0, "k_rep": 0.25}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 1.0, "k_rep": 0.166666667}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 0.666666667, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 0.5, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.333333333, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.25, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.166666667, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S3:
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 1.0, "k_rep": 0.666666667}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 1.0, "k_rep": 0.5}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 1.0, "k_rep": 0.333333333}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 1.0, "k_rep": 0.25}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 1.0, "k_rep": 0.166666667}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 0.666666667, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 0.5, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.333333333, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.25, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.166666667, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S4:
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 1.0, "k_rep": 0.666666667}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 1.0, "k_rep": 0.5}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 1.0, "k_rep": 0.333333333}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 1.0, "k_rep": 0.25}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 1.0, "k_rep": 0.166666667}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 0.666666667, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 0.5, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.333333333, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.25, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.166666667, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S5:
    - {"label": "A1", "rule": "k_coh = 2 k_rep", "k_coh": 1.0, "k_rep": 0.5}
    - {"label": "A2", "rule": "k_coh = 3 k_rep", "k_coh": 1.0, "k_rep": 0.333333333}
    - {"label": "A3", "rule": "k_coh = 4 k_rep", "k_coh": 1.0, "k_rep": 0.25}
    - {"label": "A4", "rule": "k_coh = 5 k_rep", "k_coh": 1.0, "k_rep": 0.2}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 1.0, "k_rep": 0.166666667}
    - {"label": "A6", "rule": "k_rep = 2 k_coh", "k_coh": 0.5, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 3 k_coh", "k_coh": 0.333333333, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 4 k_coh", "k_coh": 0.25, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 5 k_coh", "k_coh": 0.2, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.166666667, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
values:  # columns A1..A11
  S1: [24.442535, 24.500531, 23.848691, 23.861784, 23.826416, 24.435421, 24.45954, 23.362323, 24.767327, 23.739331, 24.288527]
  S2: [13.997922, 11.644626, 9.814334, 11.626117, 12.305788, 9.053128, 11.122824, 11.547167, 10.190563, 11.924834, 10.971064]
  S3: [9.425864, 12.286685, 10.980465, 11.367144, 10.456078, 10.464746, 11.071604, 13.491467, 10.76299, 11.748614, 10.758289]
  S4: [22.281514, 20.006877, 21.241188, 21.625986, 21.284586, 21.675625, 20.879657, 22.354649, 23.084693, 21.343917, 21.335216]
  S5: [14.575135, 14.887107, 14.964771, 14.88665, 14.756316, 14.673244, 14.821089, 13.681504, 14.826447, 14.990473, 15.431582]
  S1/crowded: [0.07355, 0.116073, 0.182716, -0.1, 0.395102, 2.507907, 14.162691, 2.261401, 1.351941, 2.299006, 2.478507]
  S2/crowded: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.970947, 0.0, 0.0, 0.0]
  S3/crowded: [0.078914, 1.218163, 4.656149, 1.701081, -0.026361, 0.818214, 1.050587, 0.658852, 1.050587, 1.973441, 1.914837]
  S4/crowded: [0.0, 4.459672, 0.0, 0.0, 0.0, 0.0, 0.0, 2.355131, 0.0, 0.0, 0.0]
  S5/crowded: [0.030903, 0.0, 0.0, 0.0, -0.1, 0.0, 1.325122, 1.233414, 5.843574, 0.0, 0.0]
  S1/lagging: [38.083449, 37.002036, 37.634297, 37.141495, 37.369716, 37.582927, 38.006808, 33.330822, 34.190437, 34.007626, 37.664192]
  S2/lagging: [-5.502982, -5.90512, -5.860147, -5.921054, -5.906948, -8.078316, -5.905499, -5.916516, -6.024343, -5.583413, -5.943735]
  S3/lagging: [-6.421996, -6.926433, -6.093348, -6.446475, -6.407952, -7.014981, -6.769743, -6.440389, -6.484013, -6.966743, -7.000228]
  S4/lagging: [34.912266, 32.833999, 34.031048, 35.11555, 33.615574, 28.523973, 31.834511, 33.966953, 34.369762, 28.670579, 32.803692]
  S5/lagging: [-1.408339, -0.879911, -1.381327, -0.853448, 0.062334, 4.337539, -1.51228, -0.5692, -1.47822, -1.363825, -1.4079]
  S1/contracted: [2.400812, 0.0, 0.116073, 0.0, 0.0, 0.0, 1.475202, 8.579706, 2.500186, 0.0, 0.0]
  S2/contracted: [0.355146, 0.994109, -0.031164, 0.0, 0.078914, 1.050656, 1.027116, 6.986877, 0.355146, 0.955957, 0.30792]
  S3/contracted: [0.481091, 0.627551, 0.110689, 0.050867, 1.108973, 1.896151, 9.250235, 0.929126, 1.911108, 1.728913, 1.599755]
  S4/contracted: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  S5/contracted: [1.159964, 0.0, 0.0, 0.0, 0.160166, 0.0, 0.0, 3.456583, 0.0, 0.0, 0.0]
provenance: {"source": "trained by gcs train --layouts (tabular Q-learning over generated layouts 0..199 at scale 0.2, field last-resort, least-tried exploration, batch 8; swarm-state rows; gcs.rl.task_training)", "scenario": "task-indoor-3", "seed": 0, "sessions": 1000, "alpha": 0.1, "gamma": 0.9, "action_set": "task", "date": "2026-12-15"}
fallback: {"S4/contracted": "A9"}  # states training never met
