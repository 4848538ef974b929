"""Deep Q-learning: the numpy network learns, the agent finds a bandit's best action, files round-trip,
and the same episode loop flies it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from gcs.rl.dqn import MLP, N_FEATURES, DQNParams, DQNPolicy, load_dqn, observation, train_dqn
from gcs.rl.policies import run_episode
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.states import StateFeatures, StateParams
from gcs.rl.training import train_dqn_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


def test_the_network_fits_a_linear_map_by_adam() -> None:
    rng = np.random.default_rng(0)
    net = MLP([3, 16, 2], rng)
    x = rng.normal(size=(256, 3))
    y = x @ np.array([[1.0, -2.0], [0.5, 0.0], [0.0, 1.0]])

    def loss() -> float:
        return float(np.mean((net.forward(x) - y) ** 2))

    before = loss()
    for _ in range(400):
        net.train_step(x, lambda out: 2 * (out - y) / len(out), 1e-2)
    assert loss() < 0.05 * before


def test_backprop_matches_a_finite_difference() -> None:
    rng = np.random.default_rng(1)
    net = MLP([4, 5, 3], rng)
    x = rng.normal(size=(7, 4))
    w0 = [w.copy() for w in net.w]
    # A plain gradient step of size lr on loss = sum(out) changes the loss by about -lr |g|^2.
    f0 = float(net.forward(x).sum())
    eps = 1e-6
    num = np.zeros_like(w0[0])
    for i in range(4):
        for j in range(5):
            net.w[0][i, j] += eps
            num[i, j] = (float(net.forward(x).sum()) - f0) / eps
            net.w[0][i, j] = w0[0][i, j]
    acts = np.maximum(x @ net.w[0] + net.b[0], 0)
    g_out = np.ones((7, 3))
    g_hidden = (g_out @ net.w[1].T) * (acts > 0)
    np.testing.assert_allclose(x.T @ g_hidden, num, atol=1e-4)


class Bandit:
    """One state; action 3 pays 1, every other action 0; a session is 5 decisions."""

    n_states, n_actions = 1, 11

    def reset(self, rng: np.random.Generator) -> int:
        self.t = 0
        return 0

    def step(self, action: int) -> tuple[float, int, bool]:
        self.t += 1
        return float(action == 3), 0, self.t >= 5


def test_dqn_finds_the_best_action_of_a_bandit_reproducibly() -> None:
    obs = np.zeros(N_FEATURES)
    obs[0] = 1.0
    params = DQNParams(gamma=0.0, sessions=100, batch=16, reward_scale=1.0, lr=5e-3)
    a = train_dqn(Bandit(), params, np.random.default_rng(0), observe=lambda: obs)
    b = train_dqn(Bandit(), params, np.random.default_rng(0), observe=lambda: obs)
    assert int(np.argmax(a.net.forward(obs)[0])) == 3
    np.testing.assert_array_equal(a.net.w[0], b.net.w[0])
    assert np.mean(a.returns[-10:]) > np.mean(a.returns[:10])


def test_observation_is_bounded_and_one_hot() -> None:
    sp = StateParams()
    pos = np.array([[0.0, 0.0, 5.0], [1.0, 0.0, 5.0]])
    x = observation(2, StateFeatures(np.inf, 3, 1.0), pos, np.array([50.0, 0, 5]), 1.0, sp)
    assert x.shape == (N_FEATURES,) and x[:5].tolist() == [0, 0, 1, 0, 0]
    assert np.all((x >= 0) & (x <= 2)) and np.all(np.isfinite(x))


def _short(duration: float) -> ScenarioConfig:
    data = yaml.safe_load((ROOT / "scenarios" / "paper-32.yaml").read_text())
    data["duration"] = duration
    return ScenarioConfig.model_validate(data)


def test_a_trained_dqn_round_trips_and_flies_deterministically(tmp_path: Path) -> None:
    sc = _short(4.0)
    tr = train_dqn_scenario(sc, DQNParams(sessions=2, batch=4), seed=3, date="2026-01-01")
    f = load_dqn(tr.file.save(tmp_path / "d.json"))
    assert f.provenance["seed"] == 3 and f.column_order == "3a"
    eps = [run_episode(sc, DQNPolicy(f, sc.base_gain), np.random.default_rng(9)) for _ in range(2)]
    acts = [[d.action for d in e.env.timeline] for e in eps]
    assert acts[0] == acts[1] and all(0 <= a < 11 for a in acts[0]) and len(acts[0]) >= 3


def test_a_bad_dqn_file_names_the_file(tmp_path: Path) -> None:
    p = tmp_path / "bad.json"
    p.write_text(json.dumps({"fileversion": 2}))
    with pytest.raises(ValueError, match=r"bad\.json.*fileversion"):
        load_dqn(p)
    with pytest.raises(ValueError, match="not a DQN file"):
        load_dqn(tmp_path / "missing.json")


def test_shipped_dqn_loads() -> None:
    f = load_dqn(ROOT / "qtables" / "dqn-paper-32.json")
    assert f.provenance["scenario"] == "paper-32" and f.provenance["sessions"] == 100
