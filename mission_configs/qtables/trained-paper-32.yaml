# Trained by: gcs train mission_configs/scenarios/paper-32.yaml --out mission_configs/qtables/trained-paper-32.yaml --sessions 100 --alpha 0.1 --gamma 0.5 --seed 0
fileversion: 1
name: "trained-paper-32"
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
  S1: [42.898611, 42.884983, 44.465712, 42.752668, 42.946105, 88.241869, 97.204093, 84.091545, 83.292779, 86.759327, 41.166861]
  S2: [53.15656, 43.721576, 51.199337, 46.760428, 44.914078, 72.65352, 72.433668, 85.219039, 63.056314, 74.606225, 58.18663]
  S3: [50.431916, 54.988939, 49.147963, 49.681196, 51.030417, 75.699019, 79.227489, 74.765639, 95.336338, 81.78252, 69.304063]
  S4: [38.261012, 41.419765, 39.861514, 38.82322, 37.750543, 69.545334, 75.853185, 84.22061, 74.378486, 90.841265, 37.997027]
  S5: [69.37385, 66.109931, 60.317108, 64.390524, 65.017776, 79.801228, 75.136646, 77.058634, 78.138985, 90.688405, 75.081943]
provenance: {"source": "trained by gcs train (tabular Q-learning, Algorithm 1, eq 24)", "scenario": "paper-32", "seed": 0, "sessions": 100, "alpha": 0.1, "gamma": 0.5, "date": "2026-12-13"}
