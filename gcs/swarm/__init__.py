"""Pure swarm algorithms of RL-Boids: Boids (eqs 1-3), virtual leader (eqs 5-11), consensus
(eq 7), obstacle repulsion and the limited velocity command. Numpy in, numpy out, no I/O."""

from gcs.swarm.boids import Neighbourhood, boids_velocity, neighbour_indices, neighbourhood
from gcs.swarm.command import limit_velocity, velocity_command
from gcs.swarm.consensus import (
    adjacency_from_positions,
    consensus_step,
    distance_weights,
    max_stable_eps,
    metropolis_weights,
    run_consensus,
    uniform_weights,
)
from gcs.swarm.leader import LeaderState, centroid, direction_term, leader_start, leader_step
from gcs.swarm.obstacles import ObstacleSet, clearance, obstacle_velocity
from gcs.swarm.params import (
    BoidsParams,
    ControllerParams,
    LeaderParams,
    LimitParams,
    ObstacleParams,
)

__all__ = [
    "BoidsParams",
    "ControllerParams",
    "LeaderParams",
    "LeaderState",
    "LimitParams",
    "Neighbourhood",
    "ObstacleParams",
    "ObstacleSet",
    "adjacency_from_positions",
    "boids_velocity",
    "centroid",
    "clearance",
    "consensus_step",
    "direction_term",
    "distance_weights",
    "leader_start",
    "leader_step",
    "limit_velocity",
    "max_stable_eps",
    "metropolis_weights",
    "neighbour_indices",
    "neighbourhood",
    "obstacle_velocity",
    "run_consensus",
    "uniform_weights",
    "velocity_command",
]
