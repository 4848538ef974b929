"""The velocity command sent to each vehicle: Boids + leader + obstacles, then limits.

The paper does not say how eq 11 combines with eq 3. Chosen reading: a velocity setpoint

    u_i = boids_i (eq 3) + leader_gain * D_i (eq 11) + obstacle_i

where the pull part of ``leader_gain * D_i``, ``leader_gain * w1 * D_vl``, is saturated at
``leader_max_speed`` (it already saturates at ``leader_gain * w1`` beyond ``soft_radius``);
the neighbour part ``leader_gain * w2 * R`` is not (it is bounded through
``repulsion_floor``, and limiting a push apart would not make flying safer). It is summed
over the neighbourhood together with the Boids term, in one pass. Then ``limit_velocity``:
the change from the previous command is limited to ``max_accel * dt`` (3-D norm), and the
result is projected onto the speed box (horizontal speed scaled down to ``max_speed``,
vertical speed clipped to ``max_vertical_speed``). With ``params.formation`` on (Section 5's circle, ``gcs.swarm.formation``), the leader pull is
replaced by the pull towards each agent's slot on the circle. Eq 4's ``p(k+1) = p(k) + u(k)`` becomes,
on a real vehicle, ``p(k+1) = p(k) + T * u(k)`` with ``u`` a velocity setpoint held for one
period ``T``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gcs.swarm._arrays import FloatArray, points, positive, vector
from gcs.swarm.boids import _gains, pairs
from gcs.swarm.formation import formation_radius, leader_free_space, slot_pull
from gcs.swarm.obstacles import ObstacleSet, _obstacle_velocity
from gcs.swarm.params import ControllerParams, LimitParams

_TINY = 1e-12


def _limit_speed(v: FloatArray, limits: LimitParams) -> FloatArray:
    """Euclidean projection onto the speed box (disc of ``max_speed`` x vertical interval)."""
    h = np.hypot(v[:, 0], v[:, 1])
    out = v * (limits.max_speed / np.maximum(h, limits.max_speed))[:, None]
    vz = limits.max_vertical_speed
    out[:, 2] = np.minimum(np.maximum(v[:, 2], -vz), vz)
    return out


def _limit(
    v: FloatArray, prev: FloatArray | None, limits: LimitParams, dt: float | None
) -> FloatArray:
    if prev is not None and dt is not None:
        dv = v - prev
        n = np.sqrt(np.einsum("nc,nc->n", dv, dv))
        max_dv = limits.max_accel * dt
        v = prev + dv * (max_dv / np.maximum(n, max_dv))[:, None]
    # Projection onto a convex set is non-expansive and leaves ``prev`` fixed when ``prev`` is
    # feasible, so projecting last keeps the acceleration bound; if ``prev`` was not
    # feasible, speed takes priority.
    return _limit_speed(v, limits)


def limit_velocity(
    velocity: ArrayLike,
    previous_velocity: ArrayLike | None,
    limits: LimitParams,
    dt: float | None = None,
) -> FloatArray:
    """Limit ``velocity`` ``(N, 3)`` (NED, m/s) to the vehicle's speed and acceleration.

    The horizontal (north, east) speed is scaled to at most ``max_speed`` keeping its
    direction; the down component is clipped to ``max_vertical_speed``. With
    ``previous_velocity`` ``(N, 3)`` and ``dt`` (s), the change is limited to
    ``max_accel * dt``. The speed limits always hold; the acceleration limit holds whenever
    ``previous_velocity`` itself is within the speed limits.
    """
    v = points("velocity", velocity)
    if previous_velocity is None:
        return _limit_speed(v, limits)
    prev = points("previous_velocity", previous_velocity, count=v.shape[0])
    if dt is None:
        raise ValueError("dt is required with previous_velocity")
    return _limit(v, prev, limits, positive("dt", dt))


def _leader_pull(p: FloatArray, leader_pos: FloatArray, params: ControllerParams) -> FloatArray:
    """``sat(leader_gain * w1 * D_vl, leader_max_speed)`` (eq 8, softened), ``(N, 3)``."""
    to_leader = leader_pos - p
    dist = np.sqrt(np.einsum("nc,nc->n", to_leader, to_leader))
    gain = params.leader_gain * params.leader.w1
    scale = np.minimum(
        gain / np.maximum(dist, params.leader.soft_radius),
        params.leader_max_speed / np.maximum(dist, _TINY),
    )
    return to_leader * scale[:, None]


def velocity_command(
    positions: ArrayLike,
    previous_velocity: ArrayLike,
    leader_pos: ArrayLike,
    obstacles: ObstacleSet,
    k_coh: float,
    k_rep: float,
    params: ControllerParams,
    dt: float,
) -> FloatArray:
    """The limited velocity setpoint ``(N, 3)`` in m/s for every agent (see the module).

    Args:
        positions: ``(N, 3)`` agent positions, local NED, m.
        previous_velocity: ``(N, 3)`` the previous command, m/s (zeros at the start).
        leader_pos: ``(3,)`` virtual leader position, NED, m.
        obstacles: obstacle and wall geometry (``ObstacleSet.empty()`` for none).
        k_coh: cohesion gain of eq 1, 1/s.
        k_rep: repulsion gain of eq 2, 1/s.
        params: controller parameters.
        dt: control period ``T``, s.
    """
    p = points("positions", positions)
    n = p.shape[0]
    prev = points("previous_velocity", previous_velocity, count=n)
    lp = vector("leader_pos", leader_pos, 3)
    kc, kr = _gains(k_coh, k_rep)
    period = positive("dt", dt)
    if n == 0:
        return np.zeros((0, 3))
    boids, leader = params.boids, params.leader
    d0 = boids.d0
    free = leader_free_space(lp, obstacles, params.formation) if params.formation.enabled else 0.0
    if params.formation.enabled and n > 1:
        # The circle's desired inter-agent distance is the Boids balance distance, so Boids
        # and the slot pull agree on the spacing instead of fighting over it.
        d0 = 2 * formation_radius(kc, kr, params.formation, free) * float(np.sin(np.pi / n))
    pr = pairs(p, boids, d0)
    d = pr.dist
    # Eqs 1-2 (gain along e_ij) plus eq 9's R_n = -e_ij / d, weighted as in eq 11.
    f = np.where(d > d0, kc * (d - d0), -kr * (d0 - d))
    f -= (params.leader_gain * leader.w2) / np.maximum(d, leader.repulsion_floor)
    u = pr.sum(f)
    if params.formation.enabled:  # Section 5: hold a slot on the circle around the leader
        u += slot_pull(p, lp, kc, kr, params.formation, params.leader_max_speed, free)
    else:
        u += _leader_pull(p, lp, params)
    u += _obstacle_velocity(p, obstacles, params.obstacles)
    return _limit(u, prev, params.limits, period)
