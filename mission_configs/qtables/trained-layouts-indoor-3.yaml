# Trained by: gcs train mission_configs/scenarios/task-indoor-3.yaml --layouts 200 --episodes 1000 --field last-resort --alpha 0.1 --gamma 0.5 --batch 8 --seed 0 --out mission_configs/qtables/trained-layouts-indoor-3.yaml --layout-scale 0.2
# Visits per state (S1..S5): [28996, 27989, 59099, 14686, 17381]; fewest tries of one action in a met state: 1057
fileversion: 1
name: "trained-layouts-task-indoor-3"
base_gain: 1
classifier: {"lookahead": 1.5, "samples": 3, "narrow_width": 1.6, "field_radius": 0.8, "wall_distance": 0.8}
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
    - {"label": "A1", "rule": "k_coh = 8 k_rep", "k_coh": 1.0, "k_rep": 0.125}
    - {"label": "A2", "rule": "k_coh = 16 k_rep", "k_coh": 1.0, "k_rep": 0.0625}
    - {"label": "A3", "rule": "k_coh = 24 k_rep", "k_coh": 1.0, "k_rep": 0.041666667}
    - {"label": "A4", "rule": "k_coh = 32 k_rep", "k_coh": 1.0, "k_rep": 0.03125}
    - {"label": "A5", "rule": "k_coh = 40 k_rep", "k_coh": 1.0, "k_rep": 0.025}
    - {"label": "A6", "rule": "k_rep = 8 k_coh", "k_coh": 0.125, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 16 k_coh", "k_coh": 0.0625, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 24 k_coh", "k_coh": 0.041666667, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 32 k_coh", "k_coh": 0.03125, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 40 k_coh", "k_coh": 0.025, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S3:
    - {"label": "A1", "rule": "k_coh = 6 k_rep", "k_coh": 1.0, "k_rep": 0.166666667}
    - {"label": "A2", "rule": "k_coh = 12 k_rep", "k_coh": 1.0, "k_rep": 0.083333333}
    - {"label": "A3", "rule": "k_coh = 18 k_rep", "k_coh": 1.0, "k_rep": 0.055555556}
    - {"label": "A4", "rule": "k_coh = 24 k_rep", "k_coh": 1.0, "k_rep": 0.041666667}
    - {"label": "A5", "rule": "k_coh = 30 k_rep", "k_coh": 1.0, "k_rep": 0.033333333}
    - {"label": "A6", "rule": "k_rep = 6 k_coh", "k_coh": 0.166666667, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 12 k_coh", "k_coh": 0.083333333, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 18 k_coh", "k_coh": 0.055555556, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 24 k_coh", "k_coh": 0.041666667, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 30 k_coh", "k_coh": 0.033333333, "k_rep": 1.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 1.0, "k_rep": 1.0}
  S4:
    - {"label": "A1", "rule": "k_coh = 4 k_rep", "k_coh": 1.0, "k_rep": 0.25}
    - {"label": "A2", "rule": "k_coh = 8 k_rep", "k_coh": 1.0, "k_rep": 0.125}
    - {"label": "A3", "rule": "k_coh = 12 k_rep", "k_coh": 1.0, "k_rep": 0.083333333}
    - {"label": "A4", "rule": "k_coh = 16 k_rep", "k_coh": 1.0, "k_rep": 0.0625}
    - {"label": "A5", "rule": "k_coh = 20 k_rep", "k_coh": 1.0, "k_rep": 0.05}
    - {"label": "A6", "rule": "k_rep = 4 k_coh", "k_coh": 0.25, "k_rep": 1.0}
    - {"label": "A7", "rule": "k_rep = 8 k_coh", "k_coh": 0.125, "k_rep": 1.0}
    - {"label": "A8", "rule": "k_rep = 12 k_coh", "k_coh": 0.083333333, "k_rep": 1.0}
    - {"label": "A9", "rule": "k_rep = 16 k_coh", "k_coh": 0.0625, "k_rep": 1.0}
    - {"label": "A10", "rule": "k_rep = 20 k_coh", "k_coh": 0.05, "k_rep": 1.0}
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
  S1: [8.124133, 4.91816, 8.044365, 5.749594, 4.770912, 5.407583, 5.343469, 5.452264, 6.745948, 5.412952, 5.467512]
  S2: [-0.351311, 0.575281, 0.298104, 0.164277, -0.176336, 0.488034, -0.554356, -0.414024, 2.947046, 0.153824, 0.18643]
  S3: [-0.031538, 0.095909, 0.089087, -0.054116, -0.656028, -0.158842, -0.157696, 0.327519, 1.779736, -0.3054, -0.240247]
  S4: [5.057623, 4.801266, 4.90012, 5.005586, 4.961941, 5.016267, 5.222401, 4.766205, 5.033435, 4.877158, 5.180833]
  S5: [0.74225, 0.232884, 1.538795, 1.079673, 1.37859, -0.12245, 1.023989, 0.450805, 0.735258, 0.137207, 0.298152]
provenance: {"source": "trained by gcs train --layouts (tabular Q-learning over generated layouts 0..199 at scale 0.2, field last-resort, least-tried exploration, batch 8; gcs.rl.task_training)", "scenario": "task-indoor-3", "seed": 0, "sessions": 1000, "alpha": 0.1, "gamma": 0.5, "date": "2026-12-15"}
