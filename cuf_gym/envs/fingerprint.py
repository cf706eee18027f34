"""What an env computes, as a short hash, and the source revision of the package.

A trained policy is only as good as the env it was trained on: :func:`env_fingerprint`
runs one fixed scripted rollout of an env (seeded resets, seeded uniform actions) and
hashes what it returned, rounded to :data:`FINGERPRINT_DECIMALS` decimals, so two envs
with the same fingerprint gave the same observations, rewards and episode ends on that
rollout. The rounding makes the hash one of the env, not of the CPU: another instruction
set moves the float64 results in their last bits (about 1e-13 on this rollout, numpy's and
libm's vectorized transcendental functions), far below the rounding, while any change of
behaviour moves them far above it. A policy records the fingerprint
of its env when it is saved; a later fingerprint that differs says the env changed
underneath it. :func:`commit_id` is the git revision the package runs from, when it runs
from a git checkout.
"""

from __future__ import annotations

import hashlib
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from . import register_envs

__all__ = ["FINGERPRINT_DECIMALS", "FINGERPRINT_STEPS", "commit_id", "env_fingerprint"]

#: Steps of the scripted rollout of :func:`env_fingerprint` (about a second of env time).
FINGERPRINT_STEPS = 200
#: Decimals every hashed value is rounded to: well above the last-bit differences between
#: CPUs (1e-13), well below a change of behaviour.
FINGERPRINT_DECIMALS = 6
#: Hex digits of the fingerprint (of the sha256 digest).
_DIGITS = 16


def _hash_values(h: Any, values: Any) -> None:
    """Feed ``values`` into the hash ``h``: the float64 bytes of the values rounded to
    :data:`FINGERPRINT_DECIMALS` decimals (``-0.0`` made ``0.0``), a dict key by key in sorted
    order (each key's name first)."""
    if isinstance(values, Mapping):
        for key in sorted(values):
            h.update(str(key).encode())
            _hash_values(h, values[key])
        return
    rounded = np.round(np.asarray(values, dtype=np.float64), FINGERPRINT_DECIMALS) + 0.0
    h.update(np.ascontiguousarray(rounded).tobytes())


def env_fingerprint(
    env_id: str, env_kwargs: Mapping[str, Any] | None = None, steps: int = FINGERPRINT_STEPS
) -> str:
    """A 16-hex-digit sha256 of one scripted rollout of ``gym.make(env_id, **env_kwargs)``.

    The rollout resets with seed 0, then takes ``steps`` actions drawn uniformly in
    ``[-1, 1]`` (the action space's shape) from ``np.random.default_rng(0)``, resetting with
    the next seed (1, 2, ...) whenever an episode ends. The hash covers every observation
    (those of a reset too), and per step the reward and the terminated and truncated flags,
    each rounded to :data:`FINGERPRINT_DECIMALS` decimals. It is a property of the env's
    code, its data (scenarios, LCU templates) and ``env_kwargs``: equal inputs give equal
    hashes, on this machine and on another CPU, and any change of behaviour on the rollout
    changes the hash.

    :param env_id: a registered Gymnasium id (``"cuf_gym/PathFollowing-v0"``).
    :param env_kwargs: keyword arguments of ``gym.make`` (default none).
    :param steps: steps of the rollout, ``>= 1``.
    :raises TypeError: ``env_id`` is not a string, or ``steps`` not an integer.
    :raises ValueError: ``steps < 1``.
    """
    if not isinstance(env_id, str):
        raise TypeError(f"env_id must be a registered env id (a string), got {type(env_id).__name__}")
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer):
        raise TypeError(f"steps must be an integer, got {type(steps).__name__}")
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    register_envs()
    env = gym.make(env_id, **dict(env_kwargs or {}))
    try:
        rng = np.random.default_rng(0)
        shape = env.action_space.shape
        h = hashlib.sha256()
        seed = 0
        obs, _ = env.reset(seed=seed)
        _hash_values(h, obs)
        for _ in range(int(steps)):
            action = rng.uniform(-1.0, 1.0, shape).astype(np.float32)
            obs, reward, terminated, truncated, _ = env.step(action)
            _hash_values(h, obs)
            _hash_values(h, [reward, terminated, truncated])
            if terminated or truncated:
                seed += 1
                obs, _ = env.reset(seed=seed)
                _hash_values(h, obs)
    finally:
        env.close()
    return h.hexdigest()[:_DIGITS]


def commit_id() -> str | None:
    """The git commit (40 hex digits) checked out where the package runs from, or ``None``
    when the package does not sit at the top of a git checkout (an installed wheel), git is
    missing or fails. Never raises."""
    top = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(
            ["git", "-C", str(top), "rev-parse", "--show-toplevel", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
        lines = done.stdout.split()
        if done.returncode != 0 or len(lines) != 2 or Path(lines[0]).resolve() != top:
            return None
        return lines[1]
    except (OSError, subprocess.SubprocessError, ValueError):
        return None
