"""The "conventional path follower" the seed contrasts with (chapter 6).

Control law (6.6) with ``w = w_R + w_e`` at a constant speed: no LCU, no safe speed, no
recovery. The same gains as :class:`agents.RobustFollower` (Table 6.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cuf_gym.envs.task import Task
from cuf_gym.geometry import limit_command

from .base import ClassicalAgent
from .control_law import commanded_curvature
from .params import check_direction, check_positive, fill_from_task

__all__ = ["ConventionalFollower", "ConventionalFollowerParams"]


@dataclass(frozen=True)
class ConventionalFollowerParams:
    """:param k1: lateral gain. :param k2: heading gain. :param l_c: characteristic length
    [unit] (``None``: the robot's). :param V: constant speed magnitude [unit/s].
    :param direction: ``+1`` forward, ``-1`` backward, ``None`` the env's."""

    k1: float = 10.0
    k2: float = 5.0
    l_c: float | None = None
    V: float = 1.0
    direction: int | None = None

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "l_c", "V"):
            check_positive(self, name)
        check_direction(self)


class ConventionalFollower(ClassicalAgent):
    """Law (6.6) at constant speed ``V``, within the velocity and acceleration limits."""

    name = "ConventionalFollower"

    Params = ConventionalFollowerParams

    def _prepare(self, params: ConventionalFollowerParams, task: Task) -> ConventionalFollowerParams:
        return fill_from_task(params, task)

    def act(self, observation: Any) -> NDArray[np.float32]:
        p = self.params
        q = self.sensed_pose(observation)
        s, y_e, theta_e, kappa_r = self.scenario.path.errors(q, self._s_hint)
        self._s_hint = s
        kappa = commanded_curvature(y_e, theta_e, kappa_r, self.direction, p.k1, p.k2, p.l_c)
        v, _ = limit_command(self.direction * p.V, 0.0, self._v, self._w, self.robot, self.T)
        v, w = limit_command(v, kappa * v, self._v, self._w, self.robot, self.T)
        self._v, self._w = v, w
        return self.to_action(v, w)
