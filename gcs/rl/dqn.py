"""Deep Q-learning (Mnih et al. 2015, the paper's reference [32]) over continuous state features.

The paper compares its table with Deep Q-learning (Section 4) without saying how. Here the DQN
chooses among the *same* eleven actions A1..A11 of the state the classifier names (so an action
still means the same gain ratio as in the table), but it sees continuous features instead of
only the state label: the observation (``observation``) is

- the state one-hot (5),
- the classifier's features: free width / lookahead, obstacles near the window / 4, wall
  distance / lookahead (each clipped to [0, 2]),
- the swarm: mean nearest-neighbour distance / d0, centroid distance from the leader / lookahead.

Network: a multilayer perceptron (ReLU hidden layers) with one Q-value per action. Training is
in ``gcs.rl.dqn_torch`` on PyTorch (the optional ``[dqn]`` extra): experience replay, a target
network copied every ``target_every`` updates, Huber loss on the TD error, Adam, epsilon from eq
24 per session like the table, terminal transitions (the end of a session, or a failure with
``failure_ends``) not bootstrapped. This module is what flying needs and nothing more: the
observation, the numpy forward pass of the exported weights (the policy file is JSON), the file
format and the greedy policy, so ``gcs fly`` and ``gcs dry-run`` never import PyTorch.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gcs.rl.actions import N_ACTIONS, ORDER_3A, ColumnOrder
from gcs.rl.actions import gains as action_gains
from gcs.rl.rewards import nearest_neighbour_distances
from gcs.rl.states import N_STATES, StateFeatures, StateParams

N_FEATURES = N_STATES + 5


def observation(
    state: int,
    f: StateFeatures,
    positions: np.ndarray,
    leader_position: np.ndarray,
    d0: float,
    params: StateParams,
) -> np.ndarray:
    """The ``(N_FEATURES,)`` continuous observation of one decision (see the module docstring)."""
    x = np.zeros(N_FEATURES)
    x[state] = 1.0
    look = params.lookahead
    nn = nearest_neighbour_distances(positions)
    nn = nn[np.isfinite(nn)]
    lag = float(np.linalg.norm(np.mean(positions, axis=0)[:2] - np.asarray(leader_position)[:2]))
    extra = [
        f.width / look,
        f.obstacles / 4.0,
        f.wall / look,
        (float(nn.mean()) / d0) if len(nn) else 1.0,
        lag / look,
    ]
    x[N_STATES:] = np.clip(np.nan_to_num(extra, nan=2.0, posinf=2.0), 0.0, 2.0)
    return x


class MLP:
    """The flight's forward pass: a ReLU multilayer perceptron with a linear output, over numpy.

    ``w[i]`` is ``(inputs, outputs)`` and ``b[i]`` ``(outputs,)``: the exported weights of a
    network ``gcs.rl.dqn_torch`` trained, so flying a DQN never imports PyTorch.
    """

    def __init__(self, w: list[np.ndarray], b: list[np.ndarray]):
        self.w = [np.asarray(x, dtype=float) for x in w]
        self.b = [np.asarray(x, dtype=float) for x in b]
        self.sizes = [self.w[0].shape[0], *(x.shape[1] for x in self.w)] if self.w else []

    def forward(self, x: np.ndarray) -> np.ndarray:
        h = np.atleast_2d(np.asarray(x, dtype=float))
        for i, (w, b) in enumerate(zip(self.w, self.b, strict=True)):
            h = h @ w + b
            if i < len(self.w) - 1:
                h = np.maximum(h, 0.0)
        return h

    def to_dict(self) -> dict[str, list]:
        return {
            "sizes": self.sizes,
            "w": [w.tolist() for w in self.w],
            "b": [b.tolist() for b in self.b],
        }

    @classmethod
    def from_dict(cls, d: dict[str, list]) -> MLP:
        sizes = [int(s) for s in d["sizes"]]
        if len(sizes) < 2 or len(d["w"]) != len(sizes) - 1 or len(d["b"]) != len(sizes) - 1:
            raise ValueError(f"sizes {sizes}: expected one weight matrix and bias per layer")
        net = cls([np.asarray(w, dtype=float) for w in d["w"]], [np.asarray(b) for b in d["b"]])
        for w, b, (a, c) in zip(net.w, net.b, itertools.pairwise(sizes), strict=True):
            if w.shape != (a, c) or b.shape != (c,):
                raise ValueError(f"weights: expected shape {(a, c)} and {(c,)}, got {w.shape}")
        if sizes[0] != N_FEATURES or sizes[-1] != N_ACTIONS:
            raise ValueError(f"sizes {sizes}: expected {N_FEATURES} inputs, {N_ACTIONS} outputs")
        net.sizes = sizes
        return net


@dataclass(frozen=True)
class DQNParams:
    """gamma: discount; sessions: as the table's 100; lr: Adam step; batch, replay: sizes;
    target_every: updates between target-network copies; hidden: hidden layer widths;
    reward_scale: rewards are divided by it for the regression (sums of distances reach ~100).
    """

    gamma: float = 0.5
    sessions: int = 100
    lr: float = 1e-3
    batch: int = 32
    replay: int = 5000
    target_every: int = 100
    hidden: tuple[int, ...] = (32, 32)
    reward_scale: float = 50.0
    failure_ends: bool = False
    failure_reward: float = -1.0
    max_decisions: int = 10_000

    def __post_init__(self) -> None:
        if not 0 <= self.gamma < 1:
            raise ValueError(f"gamma: must be in [0, 1), got {self.gamma!r}")
        if self.sessions < 1 or self.batch < 1 or self.replay < self.batch:
            raise ValueError("sessions and batch must be >= 1, replay >= batch")
        if not (self.lr > 0 and self.reward_scale > 0 and self.target_every >= 1):
            raise ValueError("lr and reward_scale must be > 0, target_every >= 1")


class ObservingEnv:
    """What DQN training needs: ``SwarmEnv``'s reset/step and the observation of its decision."""

    def __init__(self, env: object):
        self.env = env

    def observe(self) -> np.ndarray:
        e = self.env
        return observation(
            e.state,  # type: ignore[attr-defined]
            e.features,  # type: ignore[attr-defined]
            e.positions,  # type: ignore[attr-defined]
            e.leader.position,  # type: ignore[attr-defined]
            e.params.boids.d0,  # type: ignore[attr-defined]
            e.state_params,  # type: ignore[attr-defined]
        )


@dataclass(frozen=True)
class DQNFile:
    """A trained network on disk (JSON): what the policy needs and where it came from."""

    name: str
    base_gain: float
    column_order: str
    state_params: dict[str, Any]
    net: dict[str, list]
    provenance: dict[str, object]
    fileversion: int = 1

    def save(self, path: str | Path) -> Path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(asdict(self)), encoding="utf-8")
        return p


def load_dqn(path: str | Path) -> DQNFile:
    """Load a DQN file; ``ValueError`` names the file and the problem."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
        if d.get("fileversion") != 1:
            raise ValueError(f"fileversion: expected 1, got {d.get('fileversion')!r}")
        f = DQNFile(**d)
        MLP.from_dict(f.net)
        StateParams(**f.state_params)
    except (OSError, json.JSONDecodeError, TypeError, KeyError, ValueError) as exc:
        raise ValueError(f"{p}: not a DQN file ({exc})") from exc
    return f


class DQNPolicy:
    """Greedy in the network's Q-values: an action A1..A11 of the classified state."""

    def __init__(self, f: DQNFile, base_gain: float, name: str = "Deep Q-learning"):
        self.file = f
        self.net = MLP.from_dict(f.net)
        self.base_gain = base_gain
        self.order: ColumnOrder = ORDER_3A if f.column_order == ORDER_3A else "3b"
        self.state_params = StateParams(**f.state_params)
        self.name = name

    def choose_observed(self, state: int, x: np.ndarray) -> tuple[int, float, float]:
        a = int(np.argmax(self.net.forward(x)[0]))
        return (a, *action_gains(state, a, self.base_gain, self.order))
