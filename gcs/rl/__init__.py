"""RL-Boids learning half (paper Sections 3-4): the scenario file, states, actions, rewards,
Q-learning, the Q-table file, the scenario simulator used for training and ``gcs simulate``,
metrics, baselines and figures. It imports ``gcs.swarm`` and ``spacetime``, nothing above them.

Indices are 0-based in code: state ``s`` in ``0..4`` is ``S{s+1}``, action ``a`` in ``0..10`` is
``A{a+1}``. Labels (``S1``, ``A11``) appear only in files, docs and printed output.
"""
