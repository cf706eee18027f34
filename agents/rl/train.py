"""Training of stable-baselines3 policies on the cuf_gym envs (extra ``rl``).

:func:`train` builds ``n_envs`` training envs in one process (``DummyVecEnv``: the env
step is cheap beside the networks), each ``gym.make(env_id, scenario="random",
starts="random", obs_mode=...)`` with ``cu_robot`` drawn at every reset
(:class:`RandomNoise`), optionally behind the :class:`~cuf_gym.wrappers.SafetyShield`,
normalizes observations and rewards (``VecNormalize``), evaluates every
``eval_every`` steps on separately seeded training-range corridors (``EvalCallback``,
curve in ``evaluations.npz``), checkpoints, shows SB3's progress bar, and writes into
``out``: ``model.zip``, ``normalize.json`` (the observation statistics the policy needs
at run time), ``meta.json`` (config, command, steps, seed, wall time, library
versions, last evaluation, what loads the network as data and the files' checksums,
:mod:`.policy_format`; the commit, env fingerprint and templates hash,
:func:`.policies.provenance`) and optionally TensorBoard logs.

The folder is written under a temporary name beside ``out`` and renamed to ``out`` when
complete, so an interrupted run leaves no folder under that name (and removes its
temporary one). An ``out`` that holds files is refused unless ``force`` replaces it.
"""

from __future__ import annotations

import json
import math
import os
import secrets
import shlex
import shutil
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import numpy as np

import cuf_gym  # noqa: F401  (registers the envs)
from cuf_gym.wrappers import SafetyShield

from ..sb3_policy import ObsNormalization
from .config import TrainConfig
from .lagrangian import CostPenalty, LagrangeCallback, LagrangeMultiplier
from .policies import provenance
from .policy_format import FORMAT, FORMAT_VERSION, META_NAME, file_checksums, policy_spec

if TYPE_CHECKING:  # pragma: no cover - typing only
    from stable_baselines3.common.vec_env import VecEnv

    from cuf_gym.envs.base import RobotEnv

__all__ = ["RandomNoise", "SuccessInfo", "library_versions", "make_env", "train"]


class RandomNoise(gym.Wrapper):
    """Draws the env's ``cu_robot`` uniformly in ``cu_range`` before every reset (from a
    generator seeded by the first seeded reset), so one policy sees every noise level."""

    def __init__(self, env: gym.Env, cu_range: tuple[float, float]) -> None:
        super().__init__(env)
        self.cu_range = (float(cu_range[0]), float(cu_range[1]))
        self._rng = np.random.default_rng(0)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])
        cast("RobotEnv", self.env.unwrapped).cu_robot = float(self._rng.uniform(*self.cu_range))
        return self.env.reset(seed=seed, options=options)


class SuccessInfo(gym.Wrapper):
    """Copies ``info["success"]`` to ``info["is_success"]`` at the end of an episode, the
    key SB3's ``EvalCallback`` reads for its success rate."""

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            info["is_success"] = bool(info["success"])
        return obs, reward, terminated, truncated, info


def make_env(config: TrainConfig, multiplier: LagrangeMultiplier | None = None) -> Callable[[], gym.Env]:
    """A function that builds one training env of ``config`` (for a vector env); with a
    ``multiplier``, its rewards are ``ppo_lagrangian``'s (:class:`.lagrangian.CostPenalty`)."""

    def build() -> gym.Env:
        from stable_baselines3.common.monitor import Monitor

        env: gym.Env = RandomNoise(gym.make(config.env_id, **config.env_kwargs), config.cu_range)
        if config.shield:
            env = SafetyShield(env, penalty=config.shield_penalty)
        env = Monitor(SuccessInfo(env))  # episode returns of the env's own rewards
        if multiplier is not None:
            env = CostPenalty(env, multiplier)
        if config.reward_scale != 1.0:
            env = gym.wrappers.TransformReward(env, lambda r: config.reward_scale * float(r))
        return env

    return build


def library_versions() -> dict[str, str | None]:
    """Versions of the libraries a trained policy depends on."""
    out: dict[str, str | None] = {"python": sys.version.split()[0]}
    for pkg in ("cuf_gym", "stable-baselines3", "torch", "gymnasium", "numpy"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _command_line() -> str:
    """The running command, as a user would type it (``cuf-gym train ...``)."""
    return " ".join([Path(sys.argv[0]).name] + [shlex.quote(a) for a in sys.argv[1:]])


def _check_out(out: Path, force: bool) -> None:
    """Refuse an ``out`` that is a file, or a folder holding files without ``force``."""
    if out.is_file():
        raise ValueError(f"--out {str(out)!r} is a file; give a folder for the policy")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ValueError(
            f"--out {str(out)!r} exists and holds files: give another folder, or --force "
            "(train(..., force=True)) to replace it"
        )


def _move_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished folder ``tmp`` to ``out``, replacing a folder already there."""
    if not out.exists():
        os.replace(tmp, out)
        return
    old = _new_folder_beside(out, "old")
    os.replace(out, old / out.name)
    os.replace(tmp, out)
    shutil.rmtree(old, ignore_errors=True)


def _new_folder_beside(out: Path, kind: str) -> Path:
    """A new empty folder ``.<name>.<kind>-<random>`` beside ``out`` (the umask's mode)."""
    for _ in range(100):
        folder = out.with_name(f".{out.name}.{kind}-{secrets.token_hex(4)}")
        try:
            folder.mkdir()
            return folder
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name beside {out}")


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    force: bool = False,
    progress_bar: bool = True,
    tensorboard: str | Path | None = None,
    command: str | None = None,
) -> Path:
    """Train a policy with ``config`` and save it as the folder ``out``.

    The files are written into a temporary folder beside ``out``, renamed to ``out`` at
    the end: an interrupted or failed run leaves no ``out`` and removes the temporary one.

    :param force: replace an ``out`` that holds files (refused otherwise; an empty folder
        is replaced).
    :param progress_bar: SB3's progress bar (needs ``rich``).
    :param tensorboard: a folder for TensorBoard logs (needs ``tensorboard``).
    :param command: the command line recorded in ``meta.json`` (default ``sys.argv``).
    :returns: the folder.
    :raises ValueError: ``out`` is a file or holds files (without ``force``), or
        ``tensorboard`` without the package.
    """
    out = Path(out)
    _check_out(out, force)
    if tensorboard is not None:
        try:
            import tensorboard as _  # noqa: F401
        except ImportError:
            raise ValueError("--tensorboard needs the tensorboard package: pip install tensorboard") from None
    target = Path(os.path.abspath(out))  # a name to put a temporary folder beside, also for "."
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _new_folder_beside(target, "partial")
    try:
        _train_into(config, tmp, progress_bar, tensorboard, command)
        _move_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _train_into(
    config: TrainConfig,
    folder: Path,
    progress_bar: bool,
    tensorboard: str | Path | None,
    command: str | None,
) -> None:
    """The body of :func:`train`: train and write every file into ``folder`` (empty),
    ``meta.json`` last."""
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    kwargs = config.model_kwargs()
    gamma = float(kwargs.get("gamma", 0.99))
    lagrange = (
        LagrangeMultiplier(config.cost_limit, config.lagrange_lr) if config.algo == "ppo_lagrangian" else None
    )
    venv: VecEnv = DummyVecEnv([make_env(config, lagrange) for _ in range(config.n_envs)])
    venv.seed(config.seed)
    norm_obs = config.normalize_obs
    norm_reward = config.reward_normalized
    venv = VecNormalize(venv, norm_obs=norm_obs, norm_reward=norm_reward, clip_obs=10.0, gamma=gamma)
    eval_env: VecEnv = DummyVecEnv([make_env(config)])
    eval_env.seed(config.seed + 1_000_003)
    eval_env = VecNormalize(eval_env, norm_obs=norm_obs, norm_reward=False, clip_obs=10.0, training=False)
    algo_cls = sb3.PPO if config.algo == "ppo_lagrangian" else getattr(sb3, config.algo.upper())
    model = algo_cls(
        "MlpPolicy",
        venv,
        seed=config.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=None if tensorboard is None else str(tensorboard),
        **kwargs,
    )
    every = max(1, config.eval_every // config.n_envs)
    callbacks: list[BaseCallback] = [
        EvalCallback(
            eval_env,
            n_eval_episodes=config.eval_episodes,
            eval_freq=every,
            log_path=str(folder),
            best_model_save_path=None,
            deterministic=True,
            verbose=0,
        ),
    ]
    if config.checkpoints:
        checkpoints = str(folder / "checkpoints")
        callbacks.append(CheckpointCallback(every, checkpoints, name_prefix="model", save_vecnormalize=True))
    if lagrange is not None:
        callbacks.append(LagrangeCallback(lagrange))
    t0 = time.perf_counter()
    model.learn(config.steps, callback=callbacks, progress_bar=progress_bar)
    wall = time.perf_counter() - t0
    model.save(folder / "model.zip")
    n_obs = int(np.prod(venv.observation_space.shape or (0,)))
    normalization = (  # without norm_obs, the identity: the network saw the raw observations
        ObsNormalization.from_vec_normalize(venv)
        if norm_obs
        else ObsNormalization(np.zeros(n_obs), np.ones(n_obs), clip_obs=1e9, epsilon=0.0)
    )
    (folder / "normalize.json").write_text(json.dumps(normalization.to_dict()))
    with np.load(folder / "evaluations.npz") as evals:
        results = evals["results"]
    env_kwargs = {"obs_mode": config.obs_mode}
    meta = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "algo": config.algo,
        "env_id": config.env_id,
        "env_kwargs": env_kwargs,
        "policy": policy_spec(model),
        "config": config.to_dict(),
        "command": command if command is not None else _command_line(),
        "steps": int(model.num_timesteps),
        "seed": config.seed,
        "wall_time_s": round(wall, 1),
        "versions": library_versions(),
        "last_eval_mean_return": float(np.mean(results[-1])) if len(results) else math.nan,
        **provenance(config.env_id, env_kwargs),
    }
    if lagrange is not None:  # (lambda, mean episodic cost, episodes) after each rollout
        meta["lagrange"] = [list(row) for row in lagrange.history]
    venv.close()
    eval_env.close()
    meta["files"] = file_checksums(folder)
    (folder / META_NAME).write_text(json.dumps(meta, indent=2))
