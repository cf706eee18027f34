"""One loop for every agent: run an episode, record what happened."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from .base import Agent

__all__ = ["Episode", "run_episode"]


@dataclass
class Episode:
    """What one episode did. Poses are world-frame ``(x, y, theta)`` [unit, unit, rad], one
    row per period including the start; ``infos`` are the env's ``info`` dicts per step."""

    seed: int | None
    true_poses: NDArray[np.float64]
    actions: NDArray[np.float32]
    rewards: NDArray[np.float64]
    infos: list[dict[str, Any]] = field(repr=False)
    terminated: bool
    truncated: bool
    act_seconds: NDArray[np.float64] = field(repr=False)
    agent_state: list[dict[str, Any]] = field(repr=False, default_factory=list)

    @property
    def steps(self) -> int:
        return len(self.actions)

    @property
    def collided(self) -> bool:
        return bool(self.infos and self.infos[-1].get("collision", False))

    @property
    def reached(self) -> bool:
        """Ended by reaching the path end / goal (terminated without a collision)."""
        return self.terminated and not self.collided

    def series(self, key: str) -> NDArray[np.float64]:
        """``info[key]`` over the steps."""
        return np.array([info[key] for info in self.infos], dtype=np.float64)


def run_episode(
    env: gym.Env,
    agent: Agent,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
    record_state: tuple[str, ...] = (),
) -> Episode:
    """Reset ``env`` and ``agent`` with ``seed`` and step until the episode ends.

    :param record_state: agent attributes to record each step (e.g. ``("mode", "lcu")``).
    """
    obs, info = env.reset(seed=seed, options=options)
    agent.reset(seed=seed)
    poses = [np.asarray(info["true_pose"], dtype=np.float64)]
    actions: list[NDArray[np.float32]]
    actions, rewards, infos, act_s, states = [], [], [], [], []
    terminated = truncated = False
    while not (terminated or truncated) and (max_steps is None or len(actions) < max_steps):
        t0 = time.perf_counter()
        action = agent.act(obs)
        act_s.append(time.perf_counter() - t0)
        obs, reward, terminated, truncated, info = env.step(action)
        actions.append(np.asarray(action, dtype=np.float32))
        rewards.append(float(reward))
        infos.append(info)
        poses.append(np.asarray(info["true_pose"], dtype=np.float64))
        if record_state:
            states.append({k: getattr(agent, k) for k in record_state})
    return Episode(
        seed=seed,
        true_poses=np.array(poses),
        actions=np.array(actions, dtype=np.float32).reshape(-1, 2),
        rewards=np.array(rewards),
        infos=infos,
        terminated=bool(terminated),
        truncated=bool(truncated),
        act_seconds=np.array(act_s),
        agent_state=states,
    )
