"""Section 5's circular formation: slots at desired distances and angles around the virtual leader.

The paper's indoor experiment has the drones "follow [the virtual leader's] movements while
maintaining the desired distance and angles" in a circle that expands and contracts. Here agent
``i`` of ``N`` has a slot at angle ``phase + 360 i / N`` (north = 0 degrees, east = 90) and
distance ``R`` from the leader; ``R`` follows the learned gains (``FormationParams``), so the
Q-table's contraction and expansion actions shrink and widen the circle. With the formation on,
``velocity_command`` replaces the pull towards the leader with the pull towards the slot (the
slot moves with the leader); the Boids and obstacle terms stay, so the circle bends around
obstacles and agents still keep apart. With ``fit_clearance_m`` the radius is also capped by the
free space around the leader (``free_m``, its clearance from obstacles and walls), so the circle
contracts through a passage narrower than itself and widens again after it.
"""

from __future__ import annotations

import math

import numpy as np

from gcs.swarm._arrays import FloatArray
from gcs.swarm.obstacles import ObstacleSet, clearance
from gcs.swarm.params import FormationParams

_TINY = 1e-12


def formation_radius(
    k_coh: float, k_rep: float, params: FormationParams, free_m: float = math.inf
) -> float:
    """The desired distance ``R`` from the leader for the gains ``k_coh``, ``k_rep``, m.

    ``free_m`` is the leader's clearance from obstacles and walls (``leader_free_space``); with
    ``params.fit_clearance_m`` it caps ``R`` at ``free_m - fit_clearance_m``, never below
    ``min_scale * radius_m``.
    """
    x = math.log(max(k_rep, _TINY) / max(k_coh, _TINY)) / math.log(params.ratio_span)
    x = min(1.0, max(-1.0, x))
    scale = 1 + x * (params.max_scale - 1) if x > 0 else 1 + x * (1 - params.min_scale)
    r = params.radius_m * scale
    if params.fit_clearance_m > 0:
        fit = free_m - params.fit_clearance_m
        r = max(params.min_scale * params.radius_m, min(r, fit))
    return r


def leader_free_space(
    leader_pos: FloatArray, obstacles: ObstacleSet, params: FormationParams
) -> float:
    """The leader's clearance from the nearest obstacle surface or wall, m (``inf``: none, or
    the fit is off, so nothing is computed)."""
    if params.fit_clearance_m <= 0:
        return math.inf
    return float(clearance(np.asarray(leader_pos, dtype=float)[None, :], obstacles)[0])


def slot_angles_rad(n: int, params: FormationParams) -> FloatArray:
    """``(n,)`` desired angles around the leader, radians from north towards east."""
    step = -2 * np.pi if params.westward else 2 * np.pi
    return np.radians(params.phase_deg) + step * np.arange(n) / max(n, 1)


def circle_slots(
    leader_pos: FloatArray, n: int, radius: float, params: FormationParams
) -> FloatArray:
    """``(n, 3)`` slot positions (NED) on the circle of ``radius`` around the leader."""
    a = slot_angles_rad(n, params)
    out = np.repeat(np.asarray(leader_pos, dtype=float)[None, :], n, axis=0)
    out[:, 0] += radius * np.cos(a)
    out[:, 1] += radius * np.sin(a)
    return out


def slot_pull(
    p: FloatArray,
    leader_pos: FloatArray,
    k_coh: float,
    k_rep: float,
    params: FormationParams,
    max_speed: float,
    free_m: float = math.inf,
) -> FloatArray:
    """``(N, 3)`` velocity towards each agent's slot, ``gain_per_s`` per metre, at most ``max_speed``."""
    radius = formation_radius(k_coh, k_rep, params, free_m)
    slots = circle_slots(leader_pos, len(p), radius, params)
    v = params.gain_per_s * (slots - p)
    n = np.sqrt(np.einsum("nc,nc->n", v, v))
    return np.asarray(v * (max_speed / np.maximum(n, max_speed))[:, None])
