"""The interface every agent meets, classical or learned.

An agent is built from an environment, is reset with a seed at the start of every
episode and maps an observation to an action in the env's action space::

    agent = RobustFollower(env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
        if terminated or truncated:
            break

:func:`agents.rollout.run_episode` runs exactly this loop. Classical agents may read the
scenario's map and path from the env (the seed's controller knows its workspace) but
take the robot's state only from the observation (the noisy, sensed pose), never from
``info``.
"""

from __future__ import annotations

import abc
from dataclasses import replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

__all__ = ["Agent", "ClassicalAgent"]


class Agent(abc.ABC):
    """Maps observations of one env to actions of its action space."""

    #: Short name used in benchmark tables.
    name: str = "agent"

    def reset(self, seed: int | None = None) -> None:  # noqa: B027 - stateless agents need nothing
        """Start a new episode; every random choice of the agent flows from ``seed``."""

    @abc.abstractmethod
    def act(self, observation: Any) -> NDArray[np.float32]:
        """The action for ``observation``."""


class ClassicalAgent(Agent):
    """Base of the model-based agents: keeps the env's robot, scenario, estimated field and
    control period, its parameters (a frozen dataclass ``Params`` with a ``direction``
    field, overridden by keyword), converts ``(v, w)`` commands to actions, and resets the
    episode state every path follower has: the direction of motion, the path-projection
    hint and the last command.

    :param env: a ``cuf_gym`` environment (wrapped or not).
    :param params: the agent's parameters (default ``Params()``).
    :param overrides: fields of ``params`` to replace, e.g. ``k2=7.5``.
    """

    Params: ClassVar[type]

    def __init__(self, env: gym.Env, params: Any = None, **overrides: Any) -> None:
        base = env.unwrapped
        for attr in ("robot", "scenario", "field", "T", "observed_pose", "action_from_vw"):
            if not hasattr(base, attr):
                raise TypeError(f"{type(base).__name__} is not a cuf_gym environment (no {attr!r})")
        self.env = base
        self.robot = base.robot
        self.T = float(base.T)
        self.params = self._prepare(replace(params or self.Params(), **overrides))
        self.reset()

    def _prepare(self, params: Any) -> Any:
        """Hook: derive parameters (e.g. a gain from others) once at construction."""
        return params

    def reset(self, seed: int | None = None) -> None:
        d = self.params.direction
        self.direction = d if d is not None else int(getattr(self.env, "direction", 1))
        self._s_hint: float | None = None
        self._v = 0.0
        self._w = 0.0

    @property
    def scenario(self):
        """The env's current scenario (it may change at reset, e.g. ``scenario="random"``)."""
        return self.env.scenario

    @property
    def field(self):
        """The env's estimated LCU field of the current workspace."""
        return self.env.field

    def sensed_pose(self, observation: Any) -> NDArray[np.float64]:
        """The observed (noisy) pose ``(x, y, theta)`` carried by ``observation``."""
        return self.env.observed_pose(observation)

    def to_action(self, v: float, w: float) -> NDArray[np.float32]:
        """The action that commands ``(v, w)`` [unit/s, rad/s]."""
        return self.env.action_from_vw(v, w)
