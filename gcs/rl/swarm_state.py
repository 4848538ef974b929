"""The swarm's own configuration as part of the RL state (issue 21): an optional extension of S1..S5.

S1..S5 (``gcs.rl.states``) see only the geometry ahead of the leader. The paper's Section 3 also
lists the agents' positions and distances, and the evidence of the layout task says it matters:
a table that has just contracted through a doorway meets "near a wall" with a swarm it cannot
see is contracted, and expands too little. This module adds a *swarm class* beside the geometric
state, a pure function of the agents' positions and the leader's position:

- ``nearest_m``: the smallest centre-to-centre distance between two agents;
- ``spread_m``: the mean nearest-neighbour distance (the expansion criterion of the rewards);
- ``lag_m``: the horizontal distance from the swarm's centroid to the virtual leader.

Classes, first match wins (docs/rl-boids.md has the same table):

==========  ==============================================
crowded     ``nearest_m < crowded_distance_m`` (two agents close to touching)
lagging     ``lag_m > lag_m`` (the swarm is held back behind the leader)
contracted  ``spread_m < contracted_spacing_m`` (the expansion criterion fails)
(none)      otherwise: the row is the plain S1..S5 row
==========  ==============================================

A table row is ``state + N_STATES * class``, labelled ``S4`` (class none) or ``S4/contracted``:
a table without the extension has exactly the five rows it always had, and flies unchanged.
The gains of a row are those of its geometric state's actions, and its reward that of its
geometric state; only the row the learner keeps values in is finer.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from gcs.rl.states import N_STATES, STATE_LABELS

SWARM_CLASSES = ("crowded", "lagging", "contracted")
N_CLASSES = 1 + len(SWARM_CLASSES)  # class 0: none of them


@dataclass(frozen=True)
class SwarmStateParams:
    """Thresholds of the swarm classes, in metres (each > 0)."""

    crowded_distance_m: float
    lag_m: float
    contracted_spacing_m: float

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def for_swarm(
        cls, d0: float, radius: float, max_lag: float, expansion_ratio: float
    ) -> SwarmStateParams:
        """Defaults from a scenario's swarm (ours, not the paper's).

        Crowded: two bodies less than one radius apart (centres closer than ``3 radius``);
        lagging: the centroid farther behind than the lag at which the leader waits; contracted:
        the rewards' expansion criterion ``expansion_ratio * d0`` fails. (On task-32 flown by the
        paper-action table the nearest distance has median 1.0 m and 5th percentile 0.48 m, the
        lag 3.0-5.2 m, the mean spacing median 1.22 m: a lower lag threshold would mark every
        decision lagging.)
        """
        return cls(
            crowded_distance_m=3.0 * radius,
            lag_m=max_lag,
            contracted_spacing_m=expansion_ratio * d0,
        )


@dataclass(frozen=True)
class SwarmFeatures:
    """What the classes look at; kept for the timeline and tests."""

    nearest_m: float
    spread_m: float
    lag_m: float


def swarm_features(positions: ArrayLike, leader_pos: ArrayLike) -> SwarmFeatures:
    """Features of ``(N, 2|3)`` agent positions and the leader's position (horizontal plane).

    A lone agent has no neighbour: ``nearest_m`` and ``spread_m`` are ``inf``.
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"positions: expected finite (N, 2) or (N, 3) with N >= 1, got {p.shape}")
    lead = np.asarray(leader_pos, dtype=float).reshape(-1)
    if lead.shape[0] < 2 or not np.all(np.isfinite(lead)):
        raise ValueError(f"leader_pos: expected a finite 2- or 3-vector, got {lead.tolist()}")
    lag = float(np.hypot(*(p[:, :2].mean(axis=0) - lead[:2])))
    if len(p) < 2:
        return SwarmFeatures(float("inf"), float("inf"), lag)
    diff = p[:, None, :] - p[None, :, :]
    d = np.sqrt(np.sum(diff * diff, axis=-1))
    np.fill_diagonal(d, np.inf)
    nn = d.min(axis=1)
    return SwarmFeatures(float(nn.min()), float(nn.mean()), lag)


def swarm_class(f: SwarmFeatures, params: SwarmStateParams) -> int:
    """``0`` (none), ``1`` crowded, ``2`` lagging, ``3`` contracted; first match wins."""
    if f.nearest_m < params.crowded_distance_m:
        return 1
    if f.lag_m > params.lag_m:
        return 2
    if f.spread_m < params.contracted_spacing_m:
        return 3
    return 0


def row_index(state: int, cls: int) -> int:
    """The table row of geometric ``state`` (0..4) with swarm class ``cls`` (0..3)."""
    if not (0 <= state < N_STATES and 0 <= cls < N_CLASSES):
        raise ValueError(f"row_index: state 0..{N_STATES - 1}, class 0..{N_CLASSES - 1}")
    return int(state + N_STATES * cls)


def row_labels(extended: bool) -> tuple[str, ...]:
    """Row labels: ``S1..S5``, then (extended) ``S1/crowded .. S5/contracted``."""
    labels = list(STATE_LABELS)
    if extended:
        labels += [f"{s}/{c}" for c in SWARM_CLASSES for s in STATE_LABELS]
    return tuple(labels)


def geometric_state(row: int) -> int:
    """The S1..S5 index (0..4) of a table row."""
    return int(row) % N_STATES
