"""rl-boids-gcs: a MAVLink ground-control station that flies quadcopter swarms with RL-Boids.

The package is split by responsibility: ``gcs.swarm`` (pure flocking algorithms), ``gcs.rl``
(states, actions, Q-learning), ``gcs.config`` (validated YAML models), ``gcs.link`` (MAVLink),
``gcs.mission`` (the control loop), ``gcs.commands`` (the CLI's subcommands). What it shares
with the simulator (clock, loader, world, mocap frames) is the package ``spacetime``; see
docs/architecture.md for the layers.
"""

import os

# pymavlink picks its dialect's protocol version at import time; everything here speaks MAVLink 2.
os.environ.setdefault("MAVLINK20", "1")

__version__ = "0.1.0"
