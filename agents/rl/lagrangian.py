"""PPO-Lagrangian on stable-baselines3: constrained RL on the env's ``info["cost"]``.

The constrained problem is ``max J_r`` subject to ``J_c <= cost_limit``, ``J_c`` the
expected episodic cost (``info["cost"]``: 1 for a period that collides or passes a wall
closer than the safety buffer, Safety-Gymnasium's convention). Its Lagrangian relaxation
trains PPO on the reward ``(r - lambda c) / (1 + lambda)`` and updates the multiplier
once per rollout by projected gradient ascent on the constraint violation,
``lambda <- max(0, lambda + lr (J_c - cost_limit))``, ``J_c`` the mean cost of the
episodes that ended in the rollout (the scheme of Safety-Gymnasium's and OmniSafe's
``PPOLag``; the division by ``1 + lambda`` keeps the reward's scale as ``lambda`` grows).
Unlike ``PPOLag``, one critic learns the combined reward, which moves with ``lambda``.

:class:`CostPenalty` wraps each training env and :class:`LagrangeCallback` performs the
update; both share one :class:`LagrangeMultiplier`, so the envs must run in the training
process (``DummyVecEnv``, as :func:`agents.rl.train.train` builds them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["CostPenalty", "LagrangeCallback", "LagrangeMultiplier"]


@dataclass
class LagrangeMultiplier:
    """The multiplier ``lambda >= 0`` and its update (see the module docstring).

    :param cost_limit: the episodic cost allowed, ``J_c <= cost_limit``.
    :param lr: step size of the update per rollout.
    :param value: the current ``lambda``.
    """

    cost_limit: float
    lr: float
    value: float = 0.0
    #: Episodic costs of the episodes ended since the last update.
    ended: list[float] = field(default_factory=list)
    #: ``(lambda, mean episodic cost, episodes)`` after each update.
    history: list[tuple[float, float, int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cost_limit) and self.cost_limit >= 0):
            raise ValueError(f"cost_limit must be a finite episodic cost >= 0, got {self.cost_limit!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr must be a positive step size, got {self.lr!r}")

    def update(self) -> None:
        """One ascent step on the episodes ended since the last update (none: no step)."""
        if not self.ended:
            return
        mean = sum(self.ended) / len(self.ended)
        self.value = max(0.0, self.value + self.lr * (mean - self.cost_limit))
        self.history.append((self.value, mean, len(self.ended)))
        self.ended.clear()


class CostPenalty(gym.Wrapper):
    """Trains on ``(r - lambda c) / (1 + lambda)`` with ``c = info["cost"]`` and records
    each episode's total cost into the shared multiplier. ``info["reward_task"]`` keeps the
    env's own reward."""

    def __init__(self, env: gym.Env, multiplier: LagrangeMultiplier) -> None:
        super().__init__(env)
        self.multiplier = multiplier
        self._cost = 0.0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._cost = 0.0
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        cost = float(info["cost"])
        self._cost += cost
        if terminated or truncated:
            self.multiplier.ended.append(self._cost)
        lam = self.multiplier.value
        info["reward_task"] = reward
        return obs, (float(reward) - lam * cost) / (1.0 + lam), terminated, truncated, info


class LagrangeCallback(BaseCallback):
    """Updates the multiplier at the end of every rollout and logs it
    (``train/lagrange_multiplier``, ``train/episode_cost``)."""

    def __init__(self, multiplier: LagrangeMultiplier) -> None:
        super().__init__()
        self.multiplier = multiplier

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self.multiplier.update()
        if self.multiplier.history:
            lam, cost, _ = self.multiplier.history[-1]
            self.logger.record("train/lagrange_multiplier", lam)
            self.logger.record("train/episode_cost", cost)
