"""Training pipeline smoke test, policy loading and the shipped policies."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import cuf_gym  # noqa: E402,F401
from agents import load_policy, run_episode  # noqa: E402
from agents.rl import TrainConfig, shipped_policy_names  # noqa: E402
from agents.rl.train import RandomNoise, train  # noqa: E402
from cuf_gym.wrappers import SafetyShield  # noqa: E402


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = TrainConfig(
        algo="ppo",
        steps=256,
        seed=3,
        n_envs=2,
        shield=True,
        eval_every=256,
        eval_episodes=1,
        hyperparameters={"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    )
    return train(config, tmp_path_factory.mktemp("ppo"), progress_bar=False, command="test")


def test_training_pipeline_end_to_end(tiny_policy: Path) -> None:
    for name in ("model.zip", "normalize.json", "meta.json", "evaluations.npz"):
        assert (tiny_policy / name).is_file()
    meta = json.loads((tiny_policy / "meta.json").read_text())
    assert meta["steps"] >= 256 and meta["seed"] == 3 and meta["command"] == "test"
    assert meta["config"]["shield"] and meta["env_kwargs"] == {"obs_mode": "policy"}
    assert meta["versions"]["stable-baselines3"]


def test_load_policy_round_trip(tiny_policy: Path) -> None:
    agent = load_policy(tiny_policy)
    assert agent.env_id == "cuf_gym/PathFollowing-v1"
    env = gym.make(agent.env_id, scenario="general", **agent.env_kwargs)
    obs, _ = env.reset(seed=0)
    norm = json.loads((tiny_policy / "normalize.json").read_text())
    expected = np.clip(
        (obs - np.array(norm["mean"])) / np.sqrt(np.array(norm["var"]) + norm["epsilon"]), -10, 10
    )
    want, _ = agent.model.predict(expected.astype(np.float32), deterministic=True)
    np.testing.assert_allclose(agent.act(obs), want, atol=1e-6)
    ep = run_episode(SafetyShield(env), agent, seed=0, max_steps=10)
    assert ep.steps == 10 and ep.actions.shape == (10, 2)
    with pytest.raises(ValueError, match="obs_mode"):
        agent.act(gym.make(agent.env_id).reset(seed=0)[0])  # the full observation: wrong shape


def test_load_policy_errors(tiny_policy: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no policy"):
        load_policy("no-such-policy")
    broken = tmp_path / "broken"
    shutil.copytree(tiny_policy, broken)
    (broken / "normalize.json").unlink()
    with pytest.raises(FileNotFoundError, match="normalize.json"):
        load_policy(broken)
    old = tmp_path / "old"
    shutil.copytree(tiny_policy, old)
    meta = json.loads((old / "meta.json").read_text())
    meta["versions"]["stable-baselines3"] = "1.8.0"
    (old / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="stable-baselines3 1.8.0"):
        load_policy(old)
    (old / "meta.json").write_text("{not json")
    with pytest.raises(ValueError, match="corrupt"):
        load_policy(old)


def test_random_noise_draws_cu_robot_per_reset_from_the_seed() -> None:
    env = RandomNoise(gym.make("cuf_gym/PathFollowing-v0", scenario="straight"), (0.1, 0.4))
    draws = []
    for seed in (0, None, None, 0):
        env.reset(seed=seed)
        draws.append(env.unwrapped.task.cu_robot)
    assert all(0.1 <= d <= 0.4 for d in draws) and draws[0] == draws[3] and len(set(draws[:3])) == 3


@pytest.mark.parametrize("name", shipped_policy_names())
def test_shipped_policies_load_and_act(name: str) -> None:
    agent = load_policy(name)
    meta = agent.meta
    assert meta["steps"] > 0 and meta["wall_time_s"] > 0 and " train" in meta["command"]  # how to retrain
    env = gym.make(agent.env_id, scenario="general", **agent.env_kwargs)
    ep = run_episode(env, agent, seed=0, options={"start": "sim1"}, max_steps=5)
    assert ep.steps == 5 and np.all(np.abs(ep.actions) <= 1.0)


def test_train_command_runs_sac_on_navigation_and_rejects_bad_values(tmp_path: Path, capsys) -> None:
    from cuf_gym.cli import main

    out = tmp_path / "sac_nav"
    args = ["train", "--algo", "sac", "--env", "Navigation-v0", "--steps", "64", "--n-envs", "1"]
    assert main([*args, "--eval-every", "64", "--seed", "2", "--out", str(out), "--no-progress"]) == 0
    assert json.loads((out / "meta.json").read_text())["env_id"] == "cuf_gym/Navigation-v0"
    assert load_policy(out).env_id == "cuf_gym/Navigation-v0"
    assert main(["train", "--env", "Nowhere-v0", "--out", str(tmp_path / "x")]) == 2
    assert "unknown env 'Nowhere-v0'" in capsys.readouterr().err
    assert main(["train", "--obs-mode", "everything", "--steps", "8", "--out", str(tmp_path / "y")]) == 2
