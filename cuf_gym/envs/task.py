"""What a model-based agent may know of an episode: :class:`Task`.

Every cuf_gym env publishes one at each reset (``env.unwrapped.task``). Agents and
wrappers bind to it instead of to env internals, so they also run on a vector env or in
another process: a task is picklable (its estimated field is rebuilt on first use there,
from templates memoized per process).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..geometry.robot import Robot
from ..geometry.workspace import Workspace
from ..lcu.field import LCUField
from ..path import ReferencePath
from ..scenarios import Pose, Scenario
from .actions import ActionMap
from .observation import ObservationCodec

__all__ = ["Task"]


@dataclass(frozen=True, eq=False)
class Task:
    """The known parts of one episode of a cuf_gym env (the robot's true state is not).

    :param scenario: robot, workspace (the map) and reference path.
    :param T: control period [s].
    :param cu_robot: bound of the multiplicative wheel-speed noise: each wheel speed is
        multiplied by ``1 + U[-cu_robot, cu_robot]``.
    :param sensor_noise: bounds ``(dx, dy, dtheta)`` [unit, unit, rad] of the uniform
        pose-sensing noise.
    :param safety_buffer: distance to a wall below which the env reports a near miss
        [unit] (``info["near_miss"]``, a cost; a collision is touching).
    :param lcu_V: nominal speed of the estimated LCU field [unit/s].
    :param direction: ``+1`` forward along the path, ``-1`` backward.
    :param time_limit: episode time limit [s].
    :param actions: the action mapping.
    :param codec: the observation codec (decodes an observation without the env).
    :param goal: goal pose ``(x, y, theta)`` [unit, unit, rad]: Navigation's episode
        goal, else the scenario's.
    :param _field: the estimated field, if already built (else built on first use).
    """

    scenario: Scenario
    T: float
    cu_robot: float
    sensor_noise: tuple[float, float, float]
    safety_buffer: float
    lcu_V: float
    direction: int
    time_limit: float
    actions: ActionMap
    codec: ObservationCodec
    goal: Pose
    _field: LCUField | None = field(default=None, repr=False)

    @property
    def robot(self) -> Robot:
        """The robot: polygon, wheelbase and the velocity and acceleration limits
        (``v_max``, ``w_max``, ``a_max``, ``alpha_max``)."""
        return self.scenario.robot

    @property
    def workspace(self) -> Workspace:
        """The walls."""
        return self.scenario.workspace

    @property
    def path(self) -> ReferencePath:
        """The reference path (world frame)."""
        return self.scenario.path

    @property
    def sensing_margin(self) -> float:
        """Bound of the sensed-pose error seen as a displacement of body points [unit]:
        ``hypot(dx, dy) + l_c dtheta`` (every body point lies within it of its sensed
        place)."""
        dx, dy, dth = self.sensor_noise
        return math.hypot(dx, dy) + self.robot.characteristic_length * dth

    @property
    def field(self) -> LCUField:
        """The estimated LCU field of the workspace (speed ``lcu_V``, period ``T``), built
        on first use (templates are memoized per process)."""
        if self._field is None:
            object.__setattr__(self, "_field", LCUField(self.robot, self.workspace, V=self.lcu_V, T=self.T))
        assert self._field is not None
        return self._field

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_field"] = None  # rebuilt on use
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
