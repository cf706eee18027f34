"""Gymnasium environments of cuf_gym (registered on ``import cuf_gym``).

- ``cuf_gym/PathFollowing-v0``: :class:`~.path_following.PathFollowingEnv`, follow a
  scenario's reference path to its end (seed chapter 6).
- ``cuf_gym/Navigation-v0``: :class:`~.navigation.NavigationEnv`, reach a goal pose
  without a path in the observation.

>>> import gymnasium as gym
>>> import cuf_gym
>>> env = gym.make("cuf_gym/PathFollowing-v0", scenario="random")
"""

from __future__ import annotations

import importlib
from typing import Any

from gymnasium.envs.registration import register, registry

__all__ = [
    "BROAD_PHASE",
    "DEFAULT_SAFETY_BUFFER",
    "ENV_IDS",
    "GoalTolerance",
    "NavigationEnv",
    "PathFollowingEnv",
    "RewardWeights",
    "Simulation",
    "Step",
    "Task",
    "register_envs",
]

#: Registered environment ids.
ENV_IDS = ("cuf_gym/PathFollowing-v0", "cuf_gym/Navigation-v0")


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (idempotent). No ``max_episode_steps``:
    an episode ends by time only through the env's own ``time_limit`` [s]."""
    if "cuf_gym/PathFollowing-v0" not in registry:
        register(
            id="cuf_gym/PathFollowing-v0",
            entry_point="cuf_gym.envs.path_following:PathFollowingEnv",
        )
    if "cuf_gym/Navigation-v0" not in registry:
        register(
            id="cuf_gym/Navigation-v0",
            entry_point="cuf_gym.envs.navigation:NavigationEnv",
        )


register_envs()

# The classes are imported on first use, so ``import cuf_gym`` stays light.
_LAZY = {
    "BROAD_PHASE": ".simulation",
    "DEFAULT_SAFETY_BUFFER": ".simulation",
    "GoalTolerance": ".config",
    "NavigationEnv": ".navigation",
    "PathFollowingEnv": ".path_following",
    "RewardWeights": ".config",
    "Simulation": ".simulation",
    "Step": ".simulation",
    "Task": ".task",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
