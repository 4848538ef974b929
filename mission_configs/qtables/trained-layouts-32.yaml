# Trained by: gcs train mission_configs/scenarios/task-32.yaml --layouts 200 --episodes 1000 --field last-resort --alpha 0.1 --gamma 0.9 --batch 8 --seed 0 --out mission_configs/qtables/trained-layouts-32.yaml --swarm-state --actions task
# Visits per row (S1, S2, S3, S4, S5, S1/crowded, S2/crowded, S3/crowded, S4/crowded, S5/crowded, S1/lagging, S2/lagging, S3/lagging, S4/lagging, S5/lagging, S1/contracted, S2/contracted, S3/contracted, S4/contracted, S5/contracted): [1867, 1173, 1812, 1783, 680, 4854, 9126, 11089, 7399, 3751, 3405, 1222, 3045, 1507, 1532, 121, 380, 513, 163, 96]; fewest tries of one action in a met row: 5
fileversion: 2
name: "trained-layouts-task-32"
base_gain: 2
classifier: {"lookahead": 8.0, "samples": 4, "narrow_width": 8.0, "field_radius": 4.0, "wall_distance": 4.0}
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
  S1: [242.841141, 231.62138, 244.932205, 239.324204, 227.230303, 258.935484, 304.873316, 260.815624, 268.802954, 260.115002, 239.911319]
  S2: [153.410783, 156.296737, 154.505542, 146.806038, 149.146376, 154.422719, 147.240119, 152.300193, 155.579034, 148.631182, 154.762769]
  S3: [181.957812, 181.476359, 181.285108, 175.389707, 183.018605, 179.830567, 201.941127, 176.305126, 157.433338, 174.160413, 178.370195]
  S4: [256.536734, 251.774929, 244.618804, 256.88304, 230.345658, 229.768571, 244.735981, 227.538302, 246.614172, 324.067964, 248.020757]
  S5: [200.633214, 181.805366, 178.133626, 175.555719, 185.295292, 192.876081, 182.19611, 192.537405, 191.814993, 182.951037, 164.185345]
  S1/crowded: [241.252007, 265.934673, 245.656342, 259.739961, 253.005353, 256.695184, 261.24962, 237.342165, 265.114181, 307.970857, 263.715565]
  S2/crowded: [151.543341, 145.824589, 154.792434, 149.73102, 151.114075, 152.100845, 144.934194, 146.759878, 155.476536, 150.976501, 148.590152]
  S3/crowded: [173.383758, 167.188781, 154.879283, 175.001734, 165.137753, 169.538939, 163.814578, 174.079498, 168.899815, 173.918295, 179.167463]
  S4/crowded: [236.543862, 259.48246, 255.261497, 218.252687, 253.854595, 215.1562, 224.864938, 229.517097, 326.059931, 235.479771, 251.68483]
  S5/crowded: [187.659566, 190.808688, 195.331147, 195.101597, 185.230656, 187.645199, 198.694208, 198.112131, 179.781393, 190.804213, 187.266088]
  S1/lagging: [258.461469, 252.192746, 256.534465, 263.448195, 249.735375, 293.903635, 288.795962, 304.284589, 341.198738, 282.023146, 273.408066]
  S2/lagging: [164.431254, 163.135215, 153.181075, 132.572243, 150.806707, 156.410729, 159.788184, 161.007993, 164.540134, 165.330122, 163.401955]
  S3/lagging: [166.129632, 172.354042, 169.06973, 167.9005, 164.317, 167.321307, 165.545826, 170.731213, 169.333318, 164.99845, 169.346124]
  S4/lagging: [235.560685, 222.542469, 237.771407, 231.76226, 241.869393, 236.251875, 248.155724, 187.963235, 247.123327, 284.094067, 225.947905]
  S5/lagging: [204.001895, 185.699616, 195.453786, 187.325814, 178.724327, 191.407983, 218.919302, 189.658802, 170.612742, 199.404906, 200.858715]
  S1/contracted: [88.811227, 86.738748, 87.259232, 92.71308, 68.10802, 305.703733, 121.133344, 116.512329, 102.462105, 104.22675, 70.692775]
  S2/contracted: [114.815176, 131.546997, 128.80953, 159.027014, 126.74778, 123.721165, 118.831775, 116.582397, 123.454453, 119.094294, 126.75626]
  S3/contracted: [194.627738, 149.611044, 151.461413, 150.217069, 139.43763, 150.33997, 139.287425, 158.683007, 144.53666, 139.291218, 135.589064]
  S4/contracted: [63.870663, 101.943142, 109.693667, 89.324587, 102.908423, 86.035958, 73.551043, 99.13071, 106.590206, 271.144302, 95.49697]
  S5/contracted: [64.930514, 65.075692, 206.537465, 79.18997, 65.826688, 62.208808, 56.424155, 81.842083, 66.865632, 51.643775, 62.500514]
provenance: {"source": "trained by gcs train --layouts (tabular Q-learning over generated layouts 0..199 at scale 1, field last-resort, least-tried exploration, batch 8; swarm-state rows; gcs.rl.task_training)", "scenario": "task-32", "seed": 0, "sessions": 1000, "alpha": 0.1, "gamma": 0.9, "action_set": "task", "date": "2026-12-15"}
