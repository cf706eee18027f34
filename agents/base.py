"""The interface every agent meets, classical or learned.

An agent is reset at the start of every episode, with a seed and the episode's
:class:`~cuf_gym.envs.task.Task` (what it may know: robot, map, path, period, noise
bounds), and maps an observation to an action in the env's action space::

    agent = RobustFollower(env)
    obs, info = env.reset(seed=0)
    agent.reset(seed=0)  # binds to env.unwrapped.task
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs))
        if terminated or truncated:
            break

:func:`agents.rollout.run_episode` runs exactly this loop. Classical agents read the
map and path from the task (the seed's controller knows its workspace) but take the
robot's state only from the observation (the noisy, sensed pose), never from ``info``.
Built without an env (``RobustFollower()``), an agent takes the task at reset
(``agent.reset(seed, task=...)``): so it runs beside a vector env (``envs.get_attr(
"task")``) or in another process.
"""

from __future__ import annotations

import abc
from dataclasses import replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from cuf_gym.envs.base import RobotEnv
from cuf_gym.envs.task import Task
from cuf_gym.lcu.field import LCUField
from cuf_gym.scenarios import Scenario

__all__ = ["Agent", "ClassicalAgent"]


class Agent(abc.ABC):
    """Maps observations of one env to actions of its action space."""

    #: Short name used in benchmark tables.
    name: str = "agent"

    def reset(self, seed: int | None = None, task: Task | None = None) -> None:  # noqa: B027
        """Start a new episode; every random choice of the agent flows from ``seed``.
        ``task``: the episode's task (model-based agents bind to it; stateless ones need
        nothing)."""

    @abc.abstractmethod
    def act(self, observation: Any) -> NDArray[np.float32]:
        """The action for ``observation``."""


class ClassicalAgent(Agent):
    """Base of the model-based agents: binds to the episode's task at every reset (robot,
    scenario, estimated field, control period, observation codec, action map), keeps
    its parameters (a frozen dataclass ``Params`` with a ``direction`` field, overridden
    by keyword; fields left ``None`` take their value from the task at reset, see
    :meth:`_prepare`), converts ``(v, w)`` commands to actions, and resets the episode
    state every path follower has: the direction of motion, the path-projection hint and
    the last command. Construction loads nothing (no field, no templates).

    :param env: a ``cuf_gym`` environment (wrapped or not) whose ``task`` the agent binds
        to at each reset; ``None``: pass ``task=`` to :meth:`reset`.
    :param params: the agent's parameters (default ``Params()``).
    :param overrides: fields of ``params`` to replace, e.g. ``k2=7.5``.
    """

    Params: ClassVar[type]

    def __init__(self, env: gym.Env | None = None, params: Any = None, **overrides: Any) -> None:
        self._env: RobotEnv | None = None
        if env is not None:
            base = env.unwrapped
            if not isinstance(base, RobotEnv):
                raise TypeError(
                    f"{type(base).__name__} is not a cuf_gym environment (no task); pass a cuf_gym env "
                    "or None and give the task to reset()"
                )
            self._env = base
        if params is not None and not issubclass(type(params), self.Params):  # (keeps the type of params)
            raise TypeError(f"params must be a {self.Params.__name__} or None, got {type(params).__name__}")
        self.given_params = replace(params if params is not None else self.Params(), **overrides)
        self.params = self.given_params
        self._task: Task | None = None

    def _prepare(self, params: Any, task: Task) -> Any:
        """Hook: the parameters for ``task`` (fill fields left ``None`` from it, derive
        gains), called at every reset."""
        return params

    def reset(self, seed: int | None = None, task: Task | None = None) -> None:
        if task is None:
            if self._env is None:
                raise ValueError(f"{type(self).__name__} was built without an env: pass task= to reset()")
            task = self._env.task
        if not isinstance(task, Task):
            raise TypeError(f"task must be a cuf_gym Task (env.unwrapped.task), got {type(task).__name__}")
        self._task = task
        self.robot = task.robot
        self.T = task.T
        self.params = self._prepare(self.given_params, task)
        d = self.params.direction
        self.direction = d if d is not None else task.direction
        self._s_hint: float | None = None
        self._v = 0.0
        self._w = 0.0

    @property
    def task(self) -> Task:
        """The task bound at the last reset."""
        if self._task is None:
            raise RuntimeError(f"{type(self).__name__}.reset() binds the agent to an episode: call it first")
        return self._task

    @property
    def scenario(self) -> Scenario:
        """The episode's scenario (it may change at reset, e.g. ``scenario="random"``)."""
        return self.task.scenario

    @property
    def field(self) -> LCUField:
        """The estimated LCU field of the episode's workspace."""
        return self.task.field

    def sensed_pose(self, observation: Any) -> NDArray[np.float64]:
        """The observed (noisy) pose ``(x, y, theta)`` carried by ``observation``."""
        return self.task.codec.pose(observation)

    def to_action(self, v: float, w: float) -> NDArray[np.float32]:
        """The action that commands ``(v, w)`` [unit/s, rad/s]."""
        return self.task.actions.from_vw(v, w)
