# Trained by: gcs train mission_configs/scenarios/indoor-3.yaml --out mission_configs/qtables/trained-indoor-3.yaml --sessions 100 --alpha 0.1 --gamma 0.5 --seed 0
fileversion: 1
name: "trained-indoor-3"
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
  S1: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  S2: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  S3: [4.927516, 4.961851, 4.906354, 4.920699, 4.857941, 5.261302, 5.203593, 5.216947, 5.176388, 5.220874, 5.207565]
  S4: [5.121218, 5.038675, 5.081744, 5.068561, 5.08825, 5.433676, 5.46658, 5.481323, 5.457152, 5.474465, 5.237856]
  S5: [5.467154, 5.447943, 5.399103, 5.4158, 5.361709, 5.505611, 5.522431, 5.492348, 5.512262, 5.491623, 5.511653]
provenance: {"source": "trained by gcs train (tabular Q-learning, Algorithm 1, eq 24)", "scenario": "indoor-3", "seed": 0, "sessions": 100, "alpha": 0.1, "gamma": 0.5, "date": "2026-12-13"}
