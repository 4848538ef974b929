# Trained by: gcs train mission_configs/scenarios/table-a1-s1-open.yaml mission_configs/scenarios/table-a1-s2-narrow.yaml mission_configs/scenarios/table-a1-s3-field.yaml mission_configs/scenarios/table-a1-s4-wall.yaml mission_configs/scenarios/table-a1-s5-single.yaml --out mission_configs/qtables/reproduce-table-a1-per-state.yaml --sessions 100 --alpha 1 --gamma 0 --seed 0 --column-order 3b --failure-ends --name reproduce-table-a1-per-state
# Row k of the table was trained on the k-th scenario (S1..S5), the other rows dropped.
fileversion: 1
name: "reproduce-table-a1-per-state"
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
    - {"label": "A1", "rule": "k_coh = 50 k_rep", "k_coh": 2.0, "k_rep": 0.04}
    - {"label": "A2", "rule": "k_coh = 40 k_rep", "k_coh": 2.0, "k_rep": 0.05}
    - {"label": "A3", "rule": "k_coh = 30 k_rep", "k_coh": 2.0, "k_rep": 0.066666667}
    - {"label": "A4", "rule": "k_coh = 20 k_rep", "k_coh": 2.0, "k_rep": 0.1}
    - {"label": "A5", "rule": "k_coh = 10 k_rep", "k_coh": 2.0, "k_rep": 0.2}
    - {"label": "A6", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 10 k_coh", "k_coh": 0.2, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 20 k_coh", "k_coh": 0.1, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 30 k_coh", "k_coh": 0.066666667, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 40 k_coh", "k_coh": 0.05, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = 50 k_coh", "k_coh": 0.04, "k_rep": 2.0}
  S2:
    - {"label": "A1", "rule": "k_coh = 40 k_rep", "k_coh": 2.0, "k_rep": 0.05}
    - {"label": "A2", "rule": "k_coh = 32 k_rep", "k_coh": 2.0, "k_rep": 0.0625}
    - {"label": "A3", "rule": "k_coh = 24 k_rep", "k_coh": 2.0, "k_rep": 0.083333333}
    - {"label": "A4", "rule": "k_coh = 16 k_rep", "k_coh": 2.0, "k_rep": 0.125}
    - {"label": "A5", "rule": "k_coh = 8 k_rep", "k_coh": 2.0, "k_rep": 0.25}
    - {"label": "A6", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 8 k_coh", "k_coh": 0.25, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 16 k_coh", "k_coh": 0.125, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 24 k_coh", "k_coh": 0.083333333, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 32 k_coh", "k_coh": 0.0625, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = 40 k_coh", "k_coh": 0.05, "k_rep": 2.0}
  S3:
    - {"label": "A1", "rule": "k_coh = 30 k_rep", "k_coh": 2.0, "k_rep": 0.066666667}
    - {"label": "A2", "rule": "k_coh = 24 k_rep", "k_coh": 2.0, "k_rep": 0.083333333}
    - {"label": "A3", "rule": "k_coh = 18 k_rep", "k_coh": 2.0, "k_rep": 0.111111111}
    - {"label": "A4", "rule": "k_coh = 12 k_rep", "k_coh": 2.0, "k_rep": 0.166666667}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A6", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 12 k_coh", "k_coh": 0.166666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 18 k_coh", "k_coh": 0.111111111, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 24 k_coh", "k_coh": 0.083333333, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = 30 k_coh", "k_coh": 0.066666667, "k_rep": 2.0}
  S4:
    - {"label": "A1", "rule": "k_coh = 20 k_rep", "k_coh": 2.0, "k_rep": 0.1}
    - {"label": "A2", "rule": "k_coh = 16 k_rep", "k_coh": 2.0, "k_rep": 0.125}
    - {"label": "A3", "rule": "k_coh = 12 k_rep", "k_coh": 2.0, "k_rep": 0.166666667}
    - {"label": "A4", "rule": "k_coh = 8 k_rep", "k_coh": 2.0, "k_rep": 0.25}
    - {"label": "A5", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A6", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 8 k_coh", "k_coh": 0.25, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 12 k_coh", "k_coh": 0.166666667, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 16 k_coh", "k_coh": 0.125, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = 20 k_coh", "k_coh": 0.1, "k_rep": 2.0}
  S5:
    - {"label": "A1", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A2", "rule": "k_coh = 5 k_rep", "k_coh": 2.0, "k_rep": 0.4}
    - {"label": "A3", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A4", "rule": "k_coh = 3 k_rep", "k_coh": 2.0, "k_rep": 0.666666667}
    - {"label": "A5", "rule": "k_coh = 2 k_rep", "k_coh": 2.0, "k_rep": 1.0}
    - {"label": "A6", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 1.0, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.666666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 5 k_coh", "k_coh": 0.4, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
values:  # columns A1..A11
  S1: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 46.27259, 47.352443, 53.375569, 48.190085, 53.999041]
  S2: [-1.0, -1.0, -1.0, -1.0, -1.0, 34.077503, -1.0, -1.0, -1.0, -1.0, -1.0]
  S3: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]
  S4: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]
  S5: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0]
provenance: {"source": "trained by gcs train with five scenarios: row k of Algorithm 1 on scenario k", "scenario": "table-a1-s1-open table-a1-s2-narrow table-a1-s3-field table-a1-s4-wall table-a1-s5-single", "seed": 0, "sessions": 100, "alpha": 1.0, "gamma": 0.0, "column_order": "3b", "failure_ends": true, "date": "2026-12-15"}
