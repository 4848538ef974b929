"""Deep Q-learning: the flight's numpy forward pass is the PyTorch network it was trained as, the
agent finds a bandit's best action, files round-trip, and the same episode loop flies it.

Tests that train need PyTorch (the ``[dqn]`` extra) and skip, saying so, where it is missing;
``make install`` installs it, so they run in CI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gcs.rl.actions import N_ACTIONS
from gcs.rl.dqn import MLP, N_FEATURES, DQNParams, DQNPolicy, load_dqn, observation
from gcs.rl.dqn_torch import build_net, export, train_dqn
from gcs.rl.policies import run_episode
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.states import StateFeatures, StateParams
from gcs.rl.training import train_dqn_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"


def _torch():  # type: ignore[no-untyped-def]
    return pytest.importorskip("torch", reason="the [dqn] extra (PyTorch) is not installed")


@settings(max_examples=25, deadline=None)
@given(
    hidden=st.lists(st.integers(1, 40), min_size=0, max_size=3),
    seed=st.integers(0, 2**32 - 1),
    scale=st.floats(0.01, 100.0),
)
@example(hidden=[], seed=0, scale=1.0)  # no hidden layer: a linear map
def test_numpy_forward_agrees_with_torch(hidden: list[int], seed: int, scale: float) -> None:
    """The flight's numpy forward pass of the exported weights is the trained torch network."""
    torch = _torch()
    rng = np.random.default_rng(seed)
    net = build_net([N_FEATURES, *hidden, N_ACTIONS], rng)
    with torch.no_grad():  # non-zero biases too, so their export is checked
        for m in net:
            if isinstance(m, torch.nn.Linear):
                m.bias.copy_(torch.from_numpy(rng.normal(size=m.bias.shape)))
    x = rng.uniform(-scale, scale, size=(64, N_FEATURES)).astype(np.float32)
    with torch.no_grad():
        want = net(torch.from_numpy(x)).double().numpy()
    exported = MLP.from_dict(json.loads(json.dumps(export(net).to_dict())))
    got = exported.forward(x)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4 * scale)
    np.testing.assert_array_equal(
        np.argmax(got, axis=1)[got.max(1) - np.sort(got)[:, -2] > 1e-3 * scale],
        np.argmax(want, axis=1)[got.max(1) - np.sort(got)[:, -2] > 1e-3 * scale],
    )


def test_a_file_with_the_wrong_shape_is_refused() -> None:
    rng = np.random.default_rng(0)
    good = {
        "sizes": [N_FEATURES, 4, N_ACTIONS],
        "w": [rng.normal(size=(N_FEATURES, 4)).tolist(), rng.normal(size=(4, N_ACTIONS)).tolist()],
        "b": [[0.0] * 4, [0.0] * N_ACTIONS],
    }
    assert MLP.from_dict(good).forward(np.zeros(N_FEATURES)).shape == (1, N_ACTIONS)
    with pytest.raises(ValueError, match="expected shape"):
        MLP.from_dict({**good, "b": [[0.0] * 3, [0.0] * N_ACTIONS]})
    with pytest.raises(ValueError, match="inputs"):
        MLP.from_dict(
            {
                "sizes": [3, N_ACTIONS],
                "w": [np.zeros((3, N_ACTIONS)).tolist()],
                "b": [[0.0] * N_ACTIONS],
            }
        )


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
    _torch()
    obs = np.zeros(N_FEATURES)
    obs[0] = 1.0
    params = DQNParams(gamma=0.0, sessions=100, batch=16, reward_scale=1.0, lr=5e-3)
    a = train_dqn(Bandit(), params, np.random.default_rng(0), observe=lambda: obs)
    b = train_dqn(Bandit(), params, np.random.default_rng(0), observe=lambda: obs)
    assert int(np.argmax(a.net.forward(obs)[0])) == 3
    np.testing.assert_array_equal(a.net.w[0], b.net.w[0])
    np.testing.assert_array_equal(a.net.w[-1], b.net.w[-1])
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
    _torch()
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


@pytest.mark.parametrize(
    "name,scenario", [("dqn-paper-32", "paper-32"), ("dqn-indoor-3", "indoor-3")]
)
def test_shipped_dqn_loads(name: str, scenario: str) -> None:
    f = load_dqn(ROOT / "qtables" / f"{name}.json")
    assert f.provenance["scenario"] == scenario and f.provenance["sessions"] == 100
    assert str(f.provenance["library"]).startswith("torch ")


def test_training_without_pytorch_says_how_to_install_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import builtins

    from gcs.cli import main

    real_import = builtins.__import__

    def no_torch(name: str, *args: object, **kwargs: object) -> object:
        if name == "torch" or name.startswith("torch."):
            raise ImportError("No module named 'torch'")
        return real_import(name, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", no_torch)
    sc = str(ROOT / "scenarios" / "indoor-3.yaml")
    status = main(["train", sc, "--method", "dqn", "--out", str(tmp_path / "d.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and "[dqn]" in err[0], err
    assert not (tmp_path / "d.json").exists()
    # Flying the shipped network still works without it: the forward pass is numpy.
    f = load_dqn(ROOT / "qtables" / "dqn-indoor-3.json")
    assert DQNPolicy(f, 1.0).choose_observed(0, np.zeros(N_FEATURES))[0] in range(11)
