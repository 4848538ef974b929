"""The velocity command sent to each vehicle: Boids + leader + obstacles, then limits.

The paper does not say how eq 11 combines with eq 3. Chosen reading: a velocity setpoint

    u_i = boids_i (eq 3) + sat(leader_gain * D_i (eq 11), leader_max_speed) + obstacle_i

followed by ``limit_velocity``: the horizontal speed is scaled down to ``max_speed``, the
vertical speed clipped to ``max_vertical_speed``, and the change from the previous command
limited to ``max_accel * dt`` (3-D norm). Eq 4's ``p(k+1) = p(k) + u(k)`` becomes, on a real
vehicle, ``p(k+1) = p(k) + T * u(k)`` with ``u`` a velocity setpoint held for one period ``T``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gcs.swarm._arrays import FloatArray, points, positive, vector
from gcs.swarm.boids import _boids_from, _gains, _neighbourhood
from gcs.swarm.leader import _direction_from
from gcs.swarm.obstacles import ObstacleSet, _obstacle_velocity
from gcs.swarm.params import ControllerParams, LimitParams


def _limit_speed(v: FloatArray, limits: LimitParams) -> FloatArray:
    h = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])
    scale = limits.max_speed / np.maximum(h, limits.max_speed)
    out = np.empty_like(v)
    out[:, :2] = v[:, :2] * scale[:, None]
    out[:, 2] = np.clip(v[:, 2], -limits.max_vertical_speed, limits.max_vertical_speed)
    return out


def _limit(
    v: FloatArray, prev: FloatArray | None, limits: LimitParams, dt: float | None
) -> FloatArray:
    out = _limit_speed(v, limits)
    if prev is None or dt is None:
        return out
    dv = out - prev
    n = np.sqrt(np.einsum("nc,nc->n", dv, dv))
    max_dv = limits.max_accel * dt
    out = prev + dv * (max_dv / np.maximum(n, max_dv))[:, None]
    # The speed box is convex, so this second pass only acts when ``prev`` was outside it:
    # speed then takes priority over acceleration.
    return _limit_speed(out, limits)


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


def _saturate(v: FloatArray, max_norm: float) -> FloatArray:
    n = np.sqrt(np.einsum("nc,nc->n", v, v))
    return v * (max_norm / np.maximum(n, max_norm))[:, None]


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
    nb = _neighbourhood(p, params.boids)
    u = _boids_from(nb, params.boids.d0, kc, kr)
    u += _saturate(
        params.leader_gain * _direction_from(p, nb, lp, params.leader), params.leader_max_speed
    )
    u += _obstacle_velocity(p, obstacles, params.obstacles)
    return _limit(u, prev, params.limits, period)
