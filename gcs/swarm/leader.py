"""The migrating virtual leader and its direction term (paper Section 2.2, eqs 5-6, 8-11).

Reading of the paper:

- Eqs 5-6: the leader's reference position is the centroid of the agents (uniform weights
  unless weights are given): ``centroid``.
- The leader "migrates along a predetermined trajectory line" providing "forward pinning and
  restriction". Chosen reading: the leader starts at the swarm centroid (``leader_start``),
  moves along a waypoint path at ``LeaderParams.speed``, and *waits* (does not advance) while
  the swarm centroid is farther than ``max_lag`` from it (``leader_step``). The path is done
  when the leader has reached the last waypoint and the centroid is within
  ``arrive_tolerance`` of it.
- Eq 8: ``D_vl = (P_vl - P_d) / ||P_vl - P_d||``, softened: the divisor is
  ``max(||P_vl - P_d||, soft_radius)``, a unit vector outside ``soft_radius`` and shrinking
  linearly to zero at the leader, so that an agent at the leader gets no jitter.
- Eq 9: ``R_n = (P_d - P_n) / ||P_d - P_n||^2`` for each topological neighbour ``n`` (the same
  neighbourhood as eq 3), with the distance clamped at ``repulsion_floor``; coincident agents
  use the deterministic separation axis of ``boids``.
- Eq 10: ``R = sum_n R_n``; eq 11: ``D = w1 * D_vl + w2 * R``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gcs.swarm._arrays import FloatArray, non_negative, points, vector
from gcs.swarm.boids import Pairs, pairs
from gcs.swarm.params import BoidsParams, LeaderParams


def centroid(positions: ArrayLike, weights: ArrayLike | None = None) -> FloatArray:
    """Eqs 5-6: the (weighted) mean ``(3,)`` of ``positions`` ``(N, 3)``, N >= 1."""
    p = points("positions", positions)
    if p.shape[0] == 0:
        raise ValueError("positions must hold at least one agent, got shape (0, 3)")
    if weights is None:
        return p.mean(axis=0)
    w = vector("weights", weights, p.shape[0])
    if (w < 0).any() or not w.sum() > 0:
        raise ValueError("weights must be >= 0 with a positive sum")
    return (w @ p) / w.sum()


@dataclass(frozen=True, eq=False)
class LeaderState:
    """Where the virtual leader is on its path.

    Attributes:
        position: ``(3,)`` leader position, m (same frame as the waypoints, e.g. NED).
        segment: index of the waypoint the leader is heading to; equals the number of
            waypoints once the last one is reached.
        done: the last waypoint is reached and the swarm has arrived there.
    """

    position: FloatArray
    segment: int = 0
    done: bool = False

    def __post_init__(self) -> None:
        pos = np.array(vector("position", self.position, 3))
        pos.setflags(write=False)
        object.__setattr__(self, "position", pos)
        if self.segment < 0:
            raise ValueError(f"segment must be >= 0, got {self.segment}")


def _waypoints(waypoints: ArrayLike) -> FloatArray:
    wps = points("waypoints", waypoints)
    if wps.shape[0] == 0:
        raise ValueError("waypoints must hold at least one point, got shape (0, 3)")
    return wps


def leader_start(waypoints: ArrayLike, start: ArrayLike | None = None) -> LeaderState:
    """The leader before its first step: at ``start`` (normally the swarm centroid), else at
    the first waypoint, heading to the first waypoint."""
    wps = _waypoints(waypoints)
    pos = wps[0] if start is None else vector("start", start, 3)
    return LeaderState(position=pos, segment=0, done=False)


def leader_step(
    state: LeaderState,
    waypoints: ArrayLike,
    swarm_centroid: ArrayLike,
    dt: float,
    params: LeaderParams,
) -> LeaderState:
    """Advance the leader by ``dt`` seconds along ``waypoints`` ``(W, 3)``, m.

    The leader moves ``params.speed * dt`` along the polyline (passing through waypoints
    within one step if the step is long), unless ``swarm_centroid`` ``(3,)`` is farther than
    ``params.max_lag`` from it, in which case it waits where it is.
    """
    wps = _waypoints(waypoints)
    c = vector("swarm_centroid", swarm_centroid, 3)
    step = non_negative("dt", dt) * params.speed
    if state.done:
        return state
    n_wp = wps.shape[0]
    if state.segment > n_wp:
        raise ValueError(f"state.segment {state.segment} is beyond the {n_wp} waypoints")
    pos = np.array(state.position)
    segment = state.segment
    if float(np.linalg.norm(c - pos)) <= params.max_lag:
        while step > 0.0 and segment < n_wp:
            to = wps[segment] - pos
            dist = float(np.linalg.norm(to))
            if dist <= step:
                pos = wps[segment].copy()
                step -= dist
                segment += 1
            else:
                pos = pos + to * (step / dist)
                step = 0.0
    done = segment >= n_wp and float(np.linalg.norm(c - wps[-1])) <= params.arrive_tolerance
    return LeaderState(position=pos, segment=segment, done=done)


def _direction_from(
    p: FloatArray, pr: Pairs, leader_pos: FloatArray, params: LeaderParams
) -> FloatArray:
    to_leader = leader_pos - p
    dist = np.sqrt(np.einsum("nc,nc->n", to_leader, to_leader))
    d_vl = to_leader / np.maximum(dist, params.soft_radius)[:, None]
    # R_n = (P_d - P_n) / d^2 = -e_dn / d, with d clamped at repulsion_floor.
    r = pr.sum(-1.0 / np.maximum(pr.dist, params.repulsion_floor))
    return params.w1 * d_vl + params.w2 * r


def direction_term(
    positions: ArrayLike, leader_pos: ArrayLike, params: LeaderParams, boids: BoidsParams
) -> FloatArray:
    """Eq 11 ``D = w1 * D_vl + w2 * R`` for every agent, ``(N, 3)``, dimensionless.

    Args:
        positions: ``(N, 3)`` agent positions, m.
        leader_pos: ``(3,)`` virtual leader position, m.
        params: weights and softening of eqs 8-11.
        boids: the neighbourhood (eq 3's ``N_i``) over which ``R`` sums.
    """
    p = points("positions", positions)
    lp = vector("leader_pos", leader_pos, 3)
    return _direction_from(p, pairs(p, boids, boids.d0), lp, params)
