# Classifier thresholds (task-32.yaml states:) tuned by: python bench/tune_states.py --swarm-state --actions task --gamma 0.9 --narrow-width 6 10 --wall-distance 3 5 --field-radius 3 5 --train-seeds 0 1 2 --score-seeds 3 --passes 1 --out T.yaml (training seed 1 of 0-2 chosen on validation layouts 5000-5005; docs/rl-boids.md)
# Trained by: gcs train mission_configs/scenarios/task-32.yaml --layouts 200 --episodes 1000 --field last-resort --alpha 0.1 --gamma 0.9 --batch 8 --seed 1 --out mission_configs/qtables/trained-layouts-32.yaml --swarm-state --actions task
# Visits per row (S1, S2, S3, S4, S5, S1/crowded, S2/crowded, S3/crowded, S4/crowded, S5/crowded, S1/lagging, S2/lagging, S3/lagging, S4/lagging, S5/lagging, S1/contracted, S2/contracted, S3/contracted, S4/contracted, S5/contracted): [742, 575, 3529, 1836, 885, 1852, 3959, 18093, 7132, 2506, 1612, 480, 5322, 2453, 908, 44, 196, 1012, 141, 80]; fewest tries of one action in a met row: 2
fileversion: 2
name: "trained-layouts-task-32"
base_gain: 2
classifier: {"lookahead": 8.0, "samples": 4, "narrow_width": 6.0, "field_radius": 5.0, "wall_distance": 5.0}
swarm_state: {"classes": ["crowded", "lagging", "contracted"], "crowded_distance_m": 0.8999999999999999, "lag_m": 5.0, "contracted_spacing_m": 1.2}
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
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 2.0, "k_rep": 1.333333333}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 2.0, "k_rep": 1.0}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 2.0, "k_rep": 0.666666667}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 1.333333333, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 1.0, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.666666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S3:
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 2.0, "k_rep": 1.333333333}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 2.0, "k_rep": 1.0}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 2.0, "k_rep": 0.666666667}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 1.333333333, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 1.0, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.666666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
    - {"label": "A11", "rule": "k_rep = k_coh", "k_coh": 2.0, "k_rep": 2.0}
  S4:
    - {"label": "A1", "rule": "k_coh = 1.5 k_rep", "k_coh": 2.0, "k_rep": 1.333333333}
    - {"label": "A2", "rule": "k_coh = 2 k_rep", "k_coh": 2.0, "k_rep": 1.0}
    - {"label": "A3", "rule": "k_coh = 3 k_rep", "k_coh": 2.0, "k_rep": 0.666666667}
    - {"label": "A4", "rule": "k_coh = 4 k_rep", "k_coh": 2.0, "k_rep": 0.5}
    - {"label": "A5", "rule": "k_coh = 6 k_rep", "k_coh": 2.0, "k_rep": 0.333333333}
    - {"label": "A6", "rule": "k_rep = 1.5 k_coh", "k_coh": 1.333333333, "k_rep": 2.0}
    - {"label": "A7", "rule": "k_rep = 2 k_coh", "k_coh": 1.0, "k_rep": 2.0}
    - {"label": "A8", "rule": "k_rep = 3 k_coh", "k_coh": 0.666666667, "k_rep": 2.0}
    - {"label": "A9", "rule": "k_rep = 4 k_coh", "k_coh": 0.5, "k_rep": 2.0}
    - {"label": "A10", "rule": "k_rep = 6 k_coh", "k_coh": 0.333333333, "k_rep": 2.0}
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
  S1: [200.642255, 224.109199, 193.201508, 201.019403, 202.361519, 255.179517, 252.309685, 256.976472, 262.525669, 293.249283, 195.584055]
  S2: [128.817079, 131.338597, 176.669594, 135.96427, 134.895371, 143.21001, 133.048157, 137.845519, 137.419875, 136.902774, 132.971207]
  S3: [167.997039, 178.931606, 177.296248, 172.438068, 162.478862, 171.451183, 172.43244, 169.49845, 173.752222, 168.700734, 173.684913]
  S4: [272.300909, 272.952341, 266.097748, 269.909734, 286.271895, 281.163275, 286.125908, 293.544822, 337.497228, 280.108659, 281.88362]
  S5: [198.151859, 193.153626, 195.88262, 191.536276, 200.874772, 212.991223, 219.097244, 226.485963, 238.069596, 224.056545, 180.655543]
  S1/crowded: [282.367421, 260.979373, 288.624443, 281.655998, 284.080106, 308.060631, 289.743627, 291.541346, 301.17818, 337.079513, 259.799975]
  S2/crowded: [146.072909, 153.204131, 149.55268, 153.406754, 149.862993, 156.154642, 146.181811, 151.639988, 176.140229, 151.887081, 134.097742]
  S3/crowded: [160.746904, 167.601756, 184.440885, 181.450334, 167.888764, 157.710534, 165.744978, 172.379603, 166.83855, 164.675709, 165.437828]
  S4/crowded: [278.876682, 287.239656, 273.439482, 287.979589, 284.130326, 283.49122, 262.544488, 265.643237, 270.734632, 333.563002, 265.362189]
  S5/crowded: [204.589458, 192.916895, 208.575403, 194.936674, 246.12777, 205.403942, 201.917781, 189.932024, 190.481528, 203.378898, 211.329238]
  S1/lagging: [292.018682, 291.493773, 290.505662, 300.172788, 288.212808, 339.084561, 343.918876, 334.174261, 338.85399, 340.925419, 301.544386]
  S2/lagging: [126.468116, 127.572969, 191.38953, 137.790466, 135.22438, 133.907248, 128.593398, 126.161538, 141.985897, 131.939461, 136.331296]
  S3/lagging: [167.733772, 172.146235, 164.478944, 168.131301, 164.53795, 171.84091, 194.893867, 171.551428, 160.89028, 160.985603, 161.423773]
  S4/lagging: [275.068206, 287.132108, 270.131218, 275.596611, 284.131478, 277.428721, 292.83163, 325.854277, 280.485422, 287.560274, 268.416141]
  S5/lagging: [214.334547, 179.419494, 193.054355, 197.831151, 197.971054, 176.940469, 188.270376, 196.506422, 197.543748, 199.15612, 177.136066]
  S1/contracted: [27.685461, 39.403697, 37.550658, 56.831035, 26.734486, 34.566463, 29.268027, 48.250926, 35.231327, 253.139748, 51.371185]
  S2/contracted: [72.275381, 89.397895, 85.923721, 160.225091, 89.548012, 87.446038, 79.57054, 90.400248, 79.102581, 74.929583, 84.539414]
  S3/contracted: [170.381041, 171.222119, 164.309367, 167.112323, 162.906161, 163.117653, 166.347175, 159.522693, 156.499751, 169.330842, 158.402717]
  S4/contracted: [87.085612, 102.166564, 104.344571, 102.552147, 110.844619, 84.899532, 70.255093, 107.00419, 299.510695, 129.703808, 70.342487]
  S5/contracted: [46.624727, 55.130735, 58.022318, 78.471349, 41.285648, 54.813137, 36.488266, 45.258909, 72.67795, 71.154082, 194.022606]
provenance: {"source": "trained by gcs train --layouts (tabular Q-learning over generated layouts 0..199 at scale 1, field last-resort, least-tried exploration, batch 8; swarm-state rows; gcs.rl.task_training)", "scenario": "task-32", "seed": 1, "sessions": 1000, "alpha": 0.1, "gamma": 0.9, "action_set": "task", "date": "2026-12-15"}
