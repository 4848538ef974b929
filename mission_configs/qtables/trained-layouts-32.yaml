# Trained by: gcs train mission_configs/scenarios/task-32.yaml --layouts 200 --episodes 1000 --field last-resort --alpha 0.1 --gamma 0.5 --batch 8 --seed 0 --out mission_configs/qtables/trained-layouts-32.yaml
# Visits per state (S1..S5): [10561, 12122, 16935, 11744, 6303]; fewest tries of one action in a met state: 496
fileversion: 1
name: "trained-layouts-task-32"
base_gain: 2
classifier: {"lookahead": 8.0, "samples": 4, "narrow_width": 8.0, "field_radius": 4.0, "wall_distance": 4.0}
states:
  - {"label": "S1", "name": "open space", "definition": "open space: no obstacle within field_radius of the look-ahead window, walls farther than wall_distance, free width at least narrow_width"}
  - {"label": "S2", "name": "narrow passage", "definition": "narrow passage: free width across the heading somewhere in the look-ahead window is below narrow_width (between obstacles, an obstacle and a wall, or two walls)"}
  - {"label": "S3", "name": "obstacle field", "definition": "obstacle field: two or more obstacles within field_radius of the look-ahead window, and no narrow passage"}
  - {"label": "S4", "name": "near a wall", "definition": "near a wall: a wall closer than wall_distance to the look-ahead window, fewer than two obstacles near it and no narrow passage"}
  - {"label": "S5", "name": "single obstacle", "definition": "single obstacle: exactly one obstacle within field_radius of the look-ahead window, walls farther than wall_distance and no narrow passage"}
actions:
  S1:
    - {"label": "A1", "rule": "k_coh = 10 k_rep", "k_coh": 2.0, "k_rep": 0.2}
    - {"label": "A2", "rule": "k_coh = 20 k_rep", "k_coh": 2.0, "k_rep": 0.1}
    - {"label": "A3", "rule": "k_coh = 30 k_rep", "k_coh": 2.0, "k_rep": 0.066666667}
    - {"label": "A4", "rule": "k_coh = 40 k_rep", "k_coh": 2.0, "k_rep": 0.05}
    - {"label": "A5", "rule": "k_coh = 50 k_rep", "k_coh": 2.0, "k_rep": 0.04}
    - {"label": "A6", "rule": "k_rep = 10 k_coh", "k_coh": 0.2, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 20 k_coh", "k_coh": 0.1, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 30 k_coh", "k_coh": 0.066666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 40 k_coh", "k_coh": 0.05, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 50 k_coh", "k_coh": 0.04, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S2:
    - {"label": "A1", "rule": "k_coh = 8 k_rep", "k_coh": 2.0, "k_rep": 0.25}
    - {"label": "A2", "rule": "k_coh = 16 k_rep", "k_coh": 2.0, "k_rep": 0.125}
    - {"label": "A3", "rule": "k_coh = 24 k_rep", "k_coh": 2.0, "k_rep": 0.083333333}
    - {"label": "A4", "rule": "k_coh = 32 k_rep", "k_coh": 2.0, "k_rep": 0.0625}
    - {"label": "A5", "rule": "k_coh = 40 k_rep", "k_coh": 2.0, "k_rep": 0.05}
    - {"label": "A6", "rule": "k_rep = 8 k_coh", "k_coh": 0.25, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 16 k_coh", "k_coh": 0.125, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 24 k_coh", "k_coh": 0.083333333, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 32 k_coh", "k_coh": 0.0625, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 40 k_coh", "k_coh": 0.05, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S3:
    - {"label": "A1", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A2", "rule": "k_coh = 12 k_rep", "k_coh": 2.0, "k_rep": 0.166666667}
    - {"label": "A3", "rule": "k_coh = 18 k_rep", "k_coh": 2.0, "k_rep": 0.111111111}
    - {"label": "A4", "rule": "k_coh = 24 k_rep", "k_coh": 2.0, "k_rep": 0.083333333}
    - {"label": "A5", "rule": "k_coh = 30 k_rep", "k_coh": 2.0, "k_rep": 0.066666667}
    - {"label": "A6", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 12 k_coh", "k_coh": 0.166666667, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 18 k_coh", "k_coh": 0.111111111, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 24 k_coh", "k_coh": 0.083333333, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 30 k_coh", "k_coh": 0.066666667, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S4:
    - {"label": "A1", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A2", "rule": "k_coh = 8 k_rep", "k_coh": 2.0, "k_rep": 0.25}
    - {"label": "A3", "rule": "k_coh = 12 k_rep", "k_coh": 2.0, "k_rep": 0.166666667}
    - {"label": "A4", "rule": "k_coh = 16 k_rep", "k_coh": 2.0, "k_rep": 0.125}
    - {"label": "A5", "rule": "k_coh = 20 k_rep", "k_coh": 2.0, "k_rep": 0.1}
    - {"label": "A6", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 8 k_coh", "k_coh": 0.25, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 12 k_coh", "k_coh": 0.166666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 16 k_coh", "k_coh": 0.125, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 20 k_coh", "k_coh": 0.1, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S5:
    - {"label": "A1", "rule": "k_coh = 2 k_rep", "k_coh": 2.0, "k_rep": 1.0}
    - {"label": "A2", "rule": "k_coh = 3 k_rep", "k_coh": 2.0, "k_rep": 0.666666667}
    - {"label": "A3", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A4", "rule": "k_coh = 5 k_rep", "k_coh": 2.0, "k_rep": 0.4}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A6", "rule": "k_rep = 2 k_coh", "k_coh": 1.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 3 k_coh", "k_coh": 0.666666667, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 5 k_coh", "k_coh": 0.4, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
values:  # columns A1..A11
  S1: [34.114635, 38.161609, 38.037953, 38.207055, 40.050981, 59.673166, 71.171265, 59.102416, 54.218627, 70.604705, 49.864362]
  S2: [10.461712, 9.018405, 6.172166, 7.610343, 6.953929, 8.029598, 8.757869, 8.530867, 7.643555, 10.28893, 10.140311]
  S3: [21.736655, 11.313894, 12.007, 14.552351, 18.578461, 9.405217, 13.668569, 13.768216, 10.868604, 12.22258, 11.531826]
  S4: [35.269337, 42.849782, 34.419097, 34.11982, 40.261464, 80.425536, 58.611311, 55.546178, 58.106309, 59.973597, 37.876164]
  S5: [22.378663, 21.307342, 24.119141, 20.130567, 15.966618, 22.464818, 21.552923, 15.836799, 26.249451, 23.589381, 22.768377]
provenance: {"source": "trained by gcs train --layouts (tabular Q-learning over generated layouts 0..199, field last-resort, least-tried exploration, batch 8; gcs.rl.task_training)", "scenario": "task-32", "seed": 0, "sessions": 1000, "alpha": 0.1, "gamma": 0.5, "date": "2026-12-15"}
