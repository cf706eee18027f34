"""A stable-baselines3 policy as an :class:`agents.base.Agent` (extra ``rl``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .base import Agent

__all__ = ["SB3Agent"]


class SB3Agent(Agent):
    """Wraps a trained SB3 model so that it runs through :func:`agents.rollout.run_episode`
    like the classical agents.

    :param model: any SB3 ``BaseAlgorithm`` (PPO, SAC, ...).
    :param deterministic: act with the policy's mode instead of sampling.
    """

    name = "SB3"

    def __init__(self, model: Any, deterministic: bool = True) -> None:
        self.model = model
        self.deterministic = deterministic
        self.name = f"SB3-{type(model).__name__}"

    @classmethod
    def load(cls, path: str | Path, algo: str = "PPO", **kwargs: Any) -> SB3Agent:
        """Load a model saved by SB3's ``model.save(path)``; ``algo`` names its class."""
        import stable_baselines3

        algo_cls = getattr(stable_baselines3, algo, None)
        if algo_cls is None:
            raise ValueError(f"unknown stable-baselines3 algorithm {algo!r}")
        return cls(algo_cls.load(path), **kwargs)

    def act(self, observation: Any) -> NDArray[np.float32]:
        action, _ = self.model.predict(observation, deterministic=self.deterministic)
        return np.asarray(action, dtype=np.float32)
