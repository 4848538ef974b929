"""Deep Q-learning (Mnih et al. 2015, the paper's reference [32]) over continuous state features.

The paper compares its table with Deep Q-learning (Section 4) without saying how. Here the DQN
chooses among the *same* eleven actions A1..A11 of the state the classifier names (so an action
still means the same gain ratio as in the table), but it sees continuous features instead of
only the state label: the observation (``observation``) is

- the state one-hot (5),
- the classifier's features: free width / lookahead, obstacles near the window / 4, wall
  distance / lookahead (each clipped to [0, 2]),
- the swarm: mean nearest-neighbour distance / d0, centroid distance from the leader / lookahead.

Network: a multilayer perceptron (ReLU hidden layers), written over numpy (forward, backprop and
Adam, about 60 lines) rather than a deep-learning framework: the net has about 1,500 weights, a
framework would add hundreds of megabytes to install for no speed gain. Training is standard
DQN: experience replay, a target network copied every ``target_every`` updates, Huber loss on
the TD error, epsilon from eq 24 per session like the table, terminal transitions (the end of a
session, or a failure with ``failure_ends``) not bootstrapped.

Everything takes an injected ``np.random.Generator``; a seed fixes the network.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gcs.rl.actions import N_ACTIONS, ORDER_3A, ColumnOrder
from gcs.rl.actions import gains as action_gains
from gcs.rl.qlearning import epsilon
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
    """A ReLU multilayer perceptron with a linear output layer, trained by Adam."""

    def __init__(self, sizes: list[int], rng: np.random.Generator):
        self.sizes = list(sizes)
        self.w = [rng.normal(0.0, np.sqrt(2.0 / a), (a, b)) for a, b in itertools.pairwise(sizes)]
        self.b = [np.zeros(b) for b in sizes[1:]]
        self._m = [np.zeros_like(p) for p in (*self.w, *self.b)]
        self._v = [np.zeros_like(p) for p in (*self.w, *self.b)]
        self._t = 0

    def forward(self, x: np.ndarray) -> np.ndarray:
        h = np.atleast_2d(x)
        for i, (w, b) in enumerate(zip(self.w, self.b, strict=True)):
            h = h @ w + b
            if i < len(self.w) - 1:
                h = np.maximum(h, 0.0)
        return h

    def copy_from(self, other: MLP) -> None:
        self.w = [w.copy() for w in other.w]
        self.b = [b.copy() for b in other.b]

    def train_step(
        self, x: np.ndarray, grad_out_fn: Callable[[np.ndarray], np.ndarray], lr: float
    ) -> None:
        """One Adam step; ``grad_out_fn(outputs)`` gives d(loss)/d(outputs)."""
        acts = [np.atleast_2d(x)]
        for i, (w, b) in enumerate(zip(self.w, self.b, strict=True)):
            z = acts[-1] @ w + b
            acts.append(np.maximum(z, 0.0) if i < len(self.w) - 1 else z)
        g = grad_out_fn(acts[-1])
        gw: list[np.ndarray] = []
        gb: list[np.ndarray] = []
        for i in range(len(self.w) - 1, -1, -1):
            gw.insert(0, acts[i].T @ g)
            gb.insert(0, g.sum(axis=0))
            if i > 0:
                g = (g @ self.w[i].T) * (acts[i] > 0)
        self._t += 1
        b1, b2, eps = 0.9, 0.999, 1e-8
        params = [*self.w, *self.b]
        for k, (p, dp) in enumerate(zip(params, [*gw, *gb], strict=True)):
            self._m[k] = b1 * self._m[k] + (1 - b1) * dp
            self._v[k] = b2 * self._v[k] + (1 - b2) * dp * dp
            mh = self._m[k] / (1 - b1**self._t)
            vh = self._v[k] / (1 - b2**self._t)
            p -= lr * mh / (np.sqrt(vh) + eps)

    def to_dict(self) -> dict[str, list]:
        return {
            "sizes": self.sizes,
            "w": [w.tolist() for w in self.w],
            "b": [b.tolist() for b in self.b],
        }

    @classmethod
    def from_dict(cls, d: dict[str, list]) -> MLP:
        net = cls([int(s) for s in d["sizes"]], np.random.default_rng(0))
        net.w = [np.asarray(w, dtype=float) for w in d["w"]]
        net.b = [np.asarray(b, dtype=float) for b in d["b"]]
        for w, (a, c) in zip(net.w, itertools.pairwise(net.sizes), strict=True):
            if w.shape != (a, c):
                raise ValueError(f"weights: expected shape {(a, c)}, got {w.shape}")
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


@dataclass
class DQNResult:
    net: MLP
    returns: list[float] = field(default_factory=list)
    decisions: int = 0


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


def train_dqn(
    env: object,
    params: DQNParams,
    rng: np.random.Generator,
    on_session: Callable[[int, float], None] | None = None,
    observe: Callable[[], np.ndarray] | None = None,
) -> DQNResult:
    """DQN on a ``SwarmEnv`` (or any env with ``observe``); epsilon per session from eq 24."""
    look = observe or ObservingEnv(env).observe
    sizes = [N_FEATURES, *params.hidden, N_ACTIONS]
    net, target = MLP(sizes, rng), MLP(sizes, rng)
    target.copy_from(net)
    cap = params.replay
    X = np.zeros((cap, N_FEATURES))
    X2 = np.zeros((cap, N_FEATURES))
    A = np.zeros(cap, dtype=int)
    R = np.zeros(cap)
    D = np.zeros(cap)
    n = updates = 0
    result = DQNResult(net)
    for num in range(params.sessions):
        eps = epsilon(num)
        env.reset(rng)  # type: ignore[attr-defined]
        x = look()
        total = 0.0
        for _ in range(params.max_decisions):
            if rng.random() < eps:
                a = int(rng.integers(N_ACTIONS))
            else:
                a = int(np.argmax(net.forward(x)[0]))
            r, _, over = env.step(a)  # type: ignore[attr-defined]
            failed = params.failure_ends and r == params.failure_reward
            done = over or failed
            x2 = look()
            i = n % cap
            X[i], A[i], R[i], X2[i], D[i] = x, a, r / params.reward_scale, x2, float(done)
            n += 1
            total += r
            result.decisions += 1
            if n >= params.batch:
                idx = rng.integers(min(n, cap), size=params.batch)
                y = R[idx] + params.gamma * (1 - D[idx]) * target.forward(X2[idx]).max(axis=1)
                a_idx = A[idx]

                def grad(
                    out: np.ndarray, y: np.ndarray = y, a_idx: np.ndarray = a_idx
                ) -> np.ndarray:
                    g = np.zeros_like(out)
                    err = out[np.arange(len(out)), a_idx] - y
                    g[np.arange(len(out)), a_idx] = np.clip(err, -1.0, 1.0) / len(out)
                    return g

                net.train_step(X[idx], grad, params.lr)
                updates += 1
                if updates % params.target_every == 0:
                    target.copy_from(net)
            x = x2
            if done:
                break
        result.returns.append(total)
        if on_session is not None:
            on_session(num, total)
    return result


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
