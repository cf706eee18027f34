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

#: Registered environment ids; ``-v0`` keeps version 0's observation presets
#: (the ``obs_version`` argument), ``-v1`` is the current version.
ENV_IDS = (
    "cuf_gym/PathFollowing-v1",
    "cuf_gym/Navigation-v1",
    "cuf_gym/PathFollowing-v0",
    "cuf_gym/Navigation-v0",
)
_ENTRY_POINTS = {
    "PathFollowing": "cuf_gym.envs.path_following:PathFollowingEnv",
    "Navigation": "cuf_gym.envs.navigation:NavigationEnv",
}


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (idempotent). No ``max_episode_steps``:
    an episode ends by time only through the env's own ``time_limit`` [s]."""
    for env_id in ENV_IDS:
        if env_id not in registry:
            name, version = env_id.split("/")[1].split("-v")
            register(id=env_id, entry_point=_ENTRY_POINTS[name], kwargs={"obs_version": int(version)})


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
