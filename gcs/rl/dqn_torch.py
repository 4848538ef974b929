"""Deep Q-learning training on PyTorch (CPU): the ``[dqn]`` extra, needed to train, never to fly.

Standard DQN (Mnih et al. 2015) over ``gcs.rl.dqn.observation``: experience replay, a target
network copied every ``target_every`` updates, Huber loss on the TD error of the taken action,
Adam, epsilon per session from eq 24 like the table, terminal transitions (the end of a session,
or a -1 with ``failure_ends``) not bootstrapped. The trained network is exported as plain weight
lists (``gcs.rl.dqn.MLP``), which the flight's numpy forward pass reads.

Reproducible from the injected ``np.random.Generator``: it draws the initial weights (He
normal, as ``nn.Linear``'s ReLU init intends), the exploration and the replay batches; PyTorch's
own generator is never used. Training runs in float32 on one thread (the net is ~1,800 weights;
more threads only add overhead on a shared two-core machine).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gcs.rl.actions import N_ACTIONS
from gcs.rl.dqn import MLP, N_FEATURES, DQNParams, ObservingEnv
from gcs.rl.qlearning import epsilon

INSTALL_HINT = (
    "Deep Q-learning training needs PyTorch: pip install -e '.[dqn]' "
    "(or make install, which installs PyTorch's CPU build)"
)


def require_torch() -> Any:
    """PyTorch, or an ``ImportError`` that says how to install it."""
    try:
        import torch
    except ImportError as exc:
        raise ImportError(f"{INSTALL_HINT} ({exc})") from None
    return torch


def build_net(sizes: list[int], rng: np.random.Generator) -> Any:
    """A ``torch.nn.Sequential`` of Linear/ReLU layers, He-normal weights drawn from ``rng``."""
    torch = require_torch()
    layers: list[Any] = []
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        lin = torch.nn.Linear(a, b)
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(rng.normal(0.0, np.sqrt(2.0 / a), (b, a))))
            lin.bias.zero_()
        layers.append(lin)
        if i < len(sizes) - 2:
            layers.append(torch.nn.ReLU())
    return torch.nn.Sequential(*layers)


def export(net: Any) -> MLP:
    """The numpy forward pass of a trained ``torch.nn.Sequential`` (weights as ``(in, out)``)."""
    torch = require_torch()
    lins = [m for m in net if isinstance(m, torch.nn.Linear)]
    return MLP(
        [m.weight.detach().double().numpy().T.copy() for m in lins],
        [m.bias.detach().double().numpy().copy() for m in lins],
    )


@dataclass
class DQNResult:
    net: MLP
    returns: list[float] = field(default_factory=list)
    decisions: int = 0
    updates: int = 0


def train_dqn(
    env: object,
    params: DQNParams,
    rng: np.random.Generator,
    on_session: Callable[[int, float], None] | None = None,
    observe: Callable[[], np.ndarray] | None = None,
) -> DQNResult:
    """DQN on a ``SwarmEnv`` (or any env with ``observe``); epsilon per session from eq 24."""
    torch = require_torch()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _train(torch, env, params, rng, on_session, observe)
    finally:
        torch.set_num_threads(threads)


def _train(
    torch: Any,
    env: Any,
    params: DQNParams,
    rng: np.random.Generator,
    on_session: Callable[[int, float], None] | None,
    observe: Callable[[], np.ndarray] | None,
) -> DQNResult:
    look = observe or ObservingEnv(env).observe
    sizes = [N_FEATURES, *params.hidden, N_ACTIONS]
    net = build_net(sizes, rng)
    target = build_net(sizes, rng)
    target.load_state_dict(net.state_dict())
    opt = torch.optim.Adam(net.parameters(), lr=params.lr)
    huber = torch.nn.HuberLoss(delta=1.0)
    cap = params.replay
    X = np.zeros((cap, N_FEATURES), dtype=np.float32)
    X2 = np.zeros((cap, N_FEATURES), dtype=np.float32)
    A = np.zeros(cap, dtype=np.int64)
    R = np.zeros(cap, dtype=np.float32)
    D = np.zeros(cap, dtype=np.float32)
    n = 0
    result = DQNResult(MLP([], []))
    for num in range(params.sessions):
        eps = epsilon(num)
        env.reset(rng)
        x = look()
        total = 0.0
        for _ in range(params.max_decisions):
            if rng.random() < eps:
                a = int(rng.integers(N_ACTIONS))
            else:
                with torch.no_grad():
                    q = net(torch.from_numpy(np.asarray(x, dtype=np.float32)[None, :]))
                a = int(torch.argmax(q[0]).item())
            r, _, over = env.step(a)
            done = over or (params.failure_ends and r == params.failure_reward)
            x2 = look()
            i = n % cap
            X[i], A[i], R[i], X2[i], D[i] = x, a, r / params.reward_scale, x2, float(done)
            n += 1
            total += r
            result.decisions += 1
            if n >= params.batch:
                idx = rng.integers(min(n, cap), size=params.batch)
                with torch.no_grad():
                    best_next = target(torch.from_numpy(X2[idx])).max(dim=1).values
                    y = (
                        torch.from_numpy(R[idx])
                        + params.gamma * (1 - torch.from_numpy(D[idx])) * best_next
                    )
                q_taken = net(torch.from_numpy(X[idx])).gather(
                    1, torch.from_numpy(A[idx])[:, None]
                )[:, 0]
                loss = huber(q_taken, y)
                opt.zero_grad()
                loss.backward()
                opt.step()
                result.updates += 1
                if result.updates % params.target_every == 0:
                    target.load_state_dict(net.state_dict())
            x = x2
            if done:
                break
        result.returns.append(total)
        if on_session is not None:
            on_session(num, total)
    result.net = export(net)
    return result
