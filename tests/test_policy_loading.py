"""Policies as data: a policy folder loads without unpickling, its files are checked, a
folder is found by path and a shipped policy by name, and a policy knows its env (its
recorded env fingerprint is compared with today's)."""

from __future__ import annotations

import json
import pickle
import re
import shutil
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import cloudpickle  # noqa: E402
import stable_baselines3 as sb3  # noqa: E402

import agents  # noqa: E402
from agents import load_policy  # noqa: E402
from agents.bench import registry  # noqa: E402
from agents.rl import TrainConfig, policies, shipped_policy_names  # noqa: E402
from agents.rl.train import train  # noqa: E402
from agents.sb3_policy import SB3Agent  # noqa: E402
from cuf_gym.cli import main  # noqa: E402
from cuf_gym.envs.fingerprint import commit_id, env_fingerprint  # noqa: E402

#: The env the training defaults to.
PF = TrainConfig().env_id


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A PPO policy trained for 64 steps (a folder in the data format)."""
    config = TrainConfig(
        algo="ppo",
        steps=64,
        seed=5,
        n_envs=1,
        eval_every=64,
        eval_episodes=1,
        hyperparameters={"n_steps": 64, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [16]}},
    )
    out = tmp_path_factory.mktemp("tiny") / "ppo"
    return train(config, out, progress_bar=False, command="cuf-gym train X")


def _copy(folder: Path, to: Path) -> Path:
    shutil.copytree(folder, to)
    return to


def _edit_meta(folder: Path, **changes: Any) -> None:
    meta = json.loads((folder / "meta.json").read_text())
    for key, value in changes.items():
        if value is None:
            meta.pop(key, None)
        else:
            meta[key] = value
    (folder / "meta.json").write_text(json.dumps(meta))


def _observations(space: gym.spaces.Box, n: int = 16) -> np.ndarray:
    """``n`` observations of ``space``'s shape, uniform in [-3, 3], from a seeded generator."""
    rng = np.random.default_rng(1)
    return rng.uniform(-3.0, 3.0, (n, *space.shape)).astype(np.float32)


def _env_id(folder: Path) -> str:
    return str(json.loads((folder / "meta.json").read_text())["env_id"])


def test_data_load_gives_the_actions_of_sb3s_own_load(tiny: Path) -> None:
    agent = load_policy(tiny)
    reference = sb3.PPO.load(tiny / "model.zip", device="cpu")
    obs = _observations(reference.observation_space)
    np.testing.assert_array_equal(
        agent.model.predict(obs, deterministic=True)[0], reference.predict(obs, deterministic=True)[0]
    )
    env = gym.make(agent.env_id, scenario="general", **agent.env_kwargs)
    raw, _ = env.reset(seed=0)
    want, _ = reference.predict(agent.normalization(raw), deterministic=True)
    np.testing.assert_array_equal(agent.act(raw), want)
    meta = agent.meta
    assert meta["version"] == 2 and meta["policy"]["policy_kwargs"]["net_arch"] == [16]
    assert meta["policy"]["policy_kwargs"]["activation_fn"] == "Tanh"
    assert set(meta["files"]) >= {"model.zip", "normalize.json", "evaluations.npz"}
    assert meta["env_fingerprint"] == env_fingerprint(agent.env_id, {"obs_mode": "policy"})
    assert meta["commit"] == commit_id() and len(meta["templates_hash"]) == 64


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_policy_spec_rebuilds_the_network_of_other_kwargs(algo: str, tmp_path: Path) -> None:
    import torch

    from agents.rl.policy_format import build_policy, policy_spec, read_weights

    env = gym.make(PF, obs_mode="policy")
    kwargs = {"net_arch": {"pi": [8], "vf": [12]} if algo == "ppo" else {"pi": [8], "qf": [12]}}
    extra = {"buffer_size": 100} if algo == "sac" else {}
    policy_kwargs = {**kwargs, "activation_fn": torch.nn.ReLU}
    model = getattr(sb3, algo.upper())(
        "MlpPolicy", env, seed=2, device="cpu", policy_kwargs=policy_kwargs, **extra
    )
    model.save(tmp_path / "model.zip")
    spec = json.loads(json.dumps(policy_spec(model)))
    policy = build_policy(spec, read_weights(tmp_path / "model.zip"))
    obs = _observations(model.observation_space)
    np.testing.assert_array_equal(
        policy.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )


def test_loading_never_unpickles(tiny: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("unpickled")

    for module in (pickle, cloudpickle):
        monkeypatch.setattr(module, "loads", refuse)
        monkeypatch.setattr(module, "load", refuse)
    agent = load_policy(tiny)
    assert agent.act(np.zeros(agent.model.observation_space.shape, dtype=np.float32)).shape == (2,)


def test_a_tampered_or_missing_file_is_refused(tiny: Path, tmp_path: Path) -> None:
    for name in ("model.zip", "normalize.json", "evaluations.npz"):
        folder = _copy(tiny, tmp_path / name)
        with (folder / name).open("ab") as f:
            f.write(b" ")
        with pytest.raises(ValueError, match=f"{re.escape(name)} does not match its sha256"):
            load_policy(folder)
    folder = _copy(tiny, tmp_path / "missing")
    (folder / "normalize.json").unlink()
    with pytest.raises(FileNotFoundError, match="normalize.json"):
        load_policy(folder)


def test_a_folder_without_the_data_format_needs_trust_code(tiny: Path, tmp_path: Path) -> None:
    folder = _copy(tiny, tmp_path / "old")
    _edit_meta(folder, version=1, policy=None, files=None)
    with pytest.raises(ValueError, match="predates the data format") as exc:
        load_policy(folder)
    assert "cuf-gym train X" in str(exc.value) and "trust_code=True" in str(exc.value)
    trusted = load_policy(folder, trust_code=True)
    obs = _observations(trusted.model.observation_space)
    want = load_policy(tiny).model.predict(obs, deterministic=True)[0]
    np.testing.assert_array_equal(trusted.model.predict(obs, deterministic=True)[0], want)
    with pytest.raises(ValueError, match="trust_code=True"):
        SB3Agent.load(tiny / "model.zip")
    assert isinstance(SB3Agent.load(tiny / "model.zip", trust_code=True).model, sb3.PPO)


def test_meta_errors_are_clear(tiny: Path, tmp_path: Path) -> None:
    folder = _copy(tiny, tmp_path / "p")
    _edit_meta(folder, env_id=None)
    with pytest.raises(ValueError, match="has no env_id"):
        load_policy(folder)
    _edit_meta(folder, env_id=_env_id(tiny), algo="sac")
    with pytest.raises(ValueError, match="algo 'sac' does not match model.zip"):
        load_policy(folder)
    spec = json.loads((tiny / "meta.json").read_text())["policy"]
    _edit_meta(folder, algo="ppo", policy={**spec, "algorithm": "SAC"})
    with pytest.raises(ValueError, match="algo 'ppo' does not match"):
        load_policy(folder)
    _edit_meta(folder, algo="sac")
    with pytest.raises(ValueError, match="policy_kwargs do not fit SACPolicy"):
        load_policy(folder)
    wider = {**spec, "policy_kwargs": {**spec["policy_kwargs"], "net_arch": [32]}}
    _edit_meta(folder, algo="ppo", policy=wider)
    with pytest.raises(ValueError, match="weights are not those of a PPO MlpPolicy"):
        load_policy(folder)
    (folder / "meta.json").write_text('{"format": "cuf_gym-policy", "version": ')
    with pytest.raises(ValueError, match="corrupt meta.json"):
        load_policy(folder)


def test_shipped_names_and_user_paths_do_not_mix(tiny: Path, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _copy(tiny, tmp_path / "mine")
    with pytest.raises(FileNotFoundError, match="no policy named 'mine' is shipped") as exc:
        load_policy("mine")  # a folder of that name here is not a shipped policy
    assert all(name in str(exc.value) for name in shipped_policy_names())
    assert load_policy("./mine").env_id == load_policy(Path("mine")).env_id == _env_id(tiny)
    with pytest.raises(FileNotFoundError, match="no policy folder"):
        load_policy("elsewhere/mine")


def test_a_stale_env_fingerprint_warns_with_the_retrain_command(tiny: Path, tmp_path: Path) -> None:
    assert policies.policy_is_current(tiny)
    folder = _copy(tiny, tmp_path / "stale")
    _edit_meta(folder, env_fingerprint="0" * 16)
    assert not policies.policy_is_current(folder)
    with pytest.warns(UserWarning, match="env changed under it; retrain it with: cuf-gym train X"):
        load_policy(folder)


def test_env_fingerprint_is_repeatable_and_follows_the_env() -> None:
    straight = env_fingerprint(PF, {"scenario": "straight"}, steps=40)
    assert re.fullmatch("[0-9a-f]{16}", straight)
    assert env_fingerprint(PF, {"scenario": "straight"}, steps=40) == straight
    assert env_fingerprint(PF, {"scenario": "straight", "cu_robot": 0.4}, steps=40) != straight
    assert env_fingerprint(PF, {"scenario": "straight"}, steps=41) != straight
    with pytest.raises(ValueError, match="steps must be >= 1"):
        env_fingerprint(PF, steps=0)
    with pytest.raises(TypeError, match="env_id"):
        env_fingerprint(3)  # type: ignore[arg-type]
    assert commit_id() is None or re.fullmatch("[0-9a-f]{40}", commit_id() or "")


@pytest.mark.parametrize(("shift", "same"), [(3e-12, True), (1e-3, False)])
def test_env_fingerprint_ignores_last_bits_not_behaviour(shift: float, same: bool) -> None:
    """Another CPU moves float64 results by about 1e-13: the fingerprint stays; a change of
    behaviour (a reward off by 1e-3) moves it."""

    def shifted(**kwargs: Any) -> gym.Env:
        env = gym.make(PF, scenario="straight", **kwargs)
        return gym.wrappers.TransformReward(env, lambda r: float(r) + shift)

    env_id = f"cuf_gym_test/Shifted{abs(hash(shift))}-v0"
    gym.register(env_id, entry_point=shifted)
    try:
        fingerprint = env_fingerprint(env_id, steps=40)
    finally:
        gym.registry.pop(env_id)
    assert (fingerprint == env_fingerprint(PF, {"scenario": "straight"}, steps=40)) is same


def test_bench_of_classical_agents_opens_no_policy(tmp_path: Path, monkeypatch, capsys) -> None:
    def refuse(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a policy was loaded")

    monkeypatch.setattr(agents, "load_policy", refuse)
    monkeypatch.setattr(policies, "load_policy", refuse)
    registry.agent_specs.cache_clear()
    registry._policy.cache_clear()
    try:
        argv = ["bench", "--out", str(tmp_path), "--agents", "RobustFollower", "--scenarios", "straight"]
        assert main([*argv, "--seeds", "1", "--workers", "1"]) == 0
        assert "3 episodes run" in capsys.readouterr().out
        assert set(shipped_policy_names()) <= set(registry.agent_specs())  # listed all the same
    finally:
        registry.agent_specs.cache_clear()
        registry._policy.cache_clear()


@pytest.mark.shipped_policies
@pytest.mark.parametrize("name", shipped_policy_names())
def test_every_shipped_policy_matches_todays_env_fingerprint(name: str) -> None:
    assert policies.policy_is_current(name), (
        f"shipped policy {name!r} was trained on another env: retrain it with "
        f"{json.loads((policies.POLICY_DIR / name / 'meta.json').read_text()).get('command')}"
    )
    load_policy(name)


def test_bench_runs_a_policy_folder_plain_and_shielded(tiny: Path, tmp_path: Path, capsys) -> None:
    registry._policy.cache_clear()
    out = tmp_path / "bench"
    argv = ["bench", "--out", str(out), "--agents", "RobustFollower", "--scenarios", "straight"]
    assert main([*argv, "--policy", str(tiny), "--seeds", "1", "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "9 episodes run" in text  # RobustFollower, the policy and its shielded copy x 3 noise levels
    lines = (out / "results.jsonl").read_text().splitlines()[1:]
    names = {json.loads(line)["agent"] for line in lines}
    assert names == {"RobustFollower", tiny.as_posix(), tiny.as_posix() + "+shield"}
    assert f"| {tiny.as_posix()}+shield |" in text
    # a folder without a policy is a one-line usage error
    assert main([*argv, "--policy", str(tmp_path), "--seeds", "1", "--workers", "1"]) == 2
    assert "no policy there" in capsys.readouterr().err


def test_fast_deterministic_action_equals_sb3_predict(tiny: Path) -> None:
    agent = load_policy(tiny)
    assert agent._mean is not None  # PPO: the actor's forward pass
    space = gym.make(agent.env_id, **agent.env_kwargs).observation_space
    for obs in _observations(space, 64):
        expected, _ = agent.model.predict(agent.normalization(obs), deterministic=True)
        np.testing.assert_allclose(agent.act(obs), expected, rtol=1e-6, atol=1e-6)
    big = _observations(space, 1)[0] * 1e6  # far outside: the action is clipped as predict clips it
    expected, _ = agent.model.predict(agent.normalization(big), deterministic=True)
    np.testing.assert_array_equal(agent.act(big), expected)


def test_fast_deterministic_action_of_sac_equals_sb3_predict() -> None:
    env = gym.make(PF, obs_mode="policy")
    model = sb3.SAC("MlpPolicy", env, seed=3, device="cpu", buffer_size=100, policy_kwargs={"net_arch": [16]})
    agent = SB3Agent(model)
    assert agent._mean is not None  # SAC: tanh of the actor's mean, rescaled to the bounds
    observations = _observations(env.observation_space, 64)
    for obs in [*observations, observations[0] * 1e6]:  # the last saturates the tanh
        expected, _ = model.predict(obs, deterministic=True)
        np.testing.assert_allclose(agent.act(obs), expected, rtol=1e-6, atol=1e-6)
    assert load_policy("sac")._mean is not None  # the shipped SAC takes the same path


def _check_episodes() -> list[tuple[str, dict[str, Any]]]:
    """``(policy, episode)`` of every shipped policy's recorded check episodes."""
    out = []
    for name in shipped_policy_names():
        check = policies.POLICY_DIR / name / "check.json"
        if check.is_file():
            out += [(name, e) for e in json.loads(check.read_text())["episodes"]]
    return out


@pytest.mark.shipped_policies
@pytest.mark.parametrize("name, episode", _check_episodes())
def test_shipped_policy_does_what_it_did_on_its_check_episodes(name: str, episode: dict[str, Any]) -> None:
    from agents.bench.episode import EpisodeKey, run_record

    key = EpisodeKey(name, episode["scenario"], episode["cu_robot"], episode["seed"])
    record = run_record(key, {}, lcu_stride=1000)
    # On the machine that shipped it the episode repeats step for step; another CPU moves
    # the float64 state in its last bits, which can shift an episode's end by a step or two.
    close = abs(record["steps"] - episode["steps"]) <= max(2, 0.02 * episode["steps"])
    assert record["success"] == episode["success"] and close, (
        f"shipped policy {name!r} no longer does on {tuple(key)} what it did when shipped: retrain and ship "
        "it again (python -m benchmarks.rl_study train, evaluate validation, ship)"
    )
