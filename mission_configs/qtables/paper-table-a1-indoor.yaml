# The authors' trained Q-table (Appendix A, Table A1), values as printed, for the indoor room:
# the same values as paper-table-a1.yaml, with the classifier thresholds of scenarios/indoor-3.yaml
# (an 8 m x 6 m room, three vehicles about a metre apart) and its base gain. Use this one, or
# trained-indoor-3.yaml, with missions/indoor-*.yaml: the 32-agent thresholds of paper-table-a1.yaml
# would call the whole room a narrow passage.
fileversion: 1
name: "paper-table-a1-indoor"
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
  S1: [81.0, 97.0, 113.0, 124.0, 133.0, 265.0, 173.0, 256.0, 867.0, 647.0, 345.0]
  S2: [159.0, 130.0, 106.0, 88.0, 84.0, 217.0, 1014.0, -1.0, -1.0, -1.0, -1.0]
  S3: [32.0, 58.0, 65.0, 72.0, 102.0, 124.0, 156.0, 221.0, 268.0, 391.0, 215.0]
  S4: [85.0, 100.0, 127.0, 164.0, 245.0, 630.0, -1.0, -1.0, -1.0, -1.0, -1.0]
  S5: [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 79.0, 397.0, -1.0]
provenance: {"source": "Dong, Wu, Chen, Drones 2023, 7, 673, Appendix A, Table A1 (values as printed)", "date": "2023-11-13"}
