"""Regulated Pure Pursuit (Macenski et al., 2023; Nav2's ``nav2_regulated_pure_pursuit``).

Pure pursuit steers on the arc through a lookahead point on the path: curvature
``kappa = 2 y_L / L^2`` with ``(x_L, y_L)`` the point in the robot frame and ``L`` its
distance. Nav2's regulation then lowers the speed

* by the **curvature heuristic**: below the radius ``min_radius`` the speed scales by
  ``radius / min_radius``;
* by the **proximity heuristic**: closer than ``proximity_distance`` to an obstacle the
  speed scales by ``clearance / proximity_distance`` (Nav2 reads the costmap; this agent
  reads the distance from the robot polygon to the nearest wall of the map);

never below ``min_speed``; the lookahead grows with speed (``lookahead_time``) within
``[min_lookahead, max_lookahead]``; a large heading error to the lookahead point turns
the robot in place first (``rotate_to_heading``). Nav2's lengths are for robots of about
half a metre; the defaults here are scaled to the project's robot (``l_c = 14.32``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cuf_gym.geometry import clearance, limit_command

from .base import ClassicalAgent
from .params import check_direction, check_positive

__all__ = ["RegulatedPurePursuit", "RegulatedPurePursuitParams"]


@dataclass(frozen=True)
class RegulatedPurePursuitParams:
    """:param V: desired speed [unit/s]. :param lookahead_time: lookahead per speed [s].
    :param min_lookahead: [unit]. :param max_lookahead: [unit]. :param min_radius: curvature
    heuristic radius [unit]. :param proximity_distance: proximity heuristic distance [unit].
    :param min_speed: lower bound of the regulated speed [unit/s]. :param rotate_to_heading:
    heading error above which the robot turns in place [rad]. :param direction: ``+1``,
    ``-1`` or ``None`` (the env's)."""

    V: float = 1.0
    lookahead_time: float = 12.0
    min_lookahead: float = 8.0
    max_lookahead: float = 16.0
    min_radius: float = 20.0
    proximity_distance: float = 4.0
    min_speed: float = 0.1
    rotate_to_heading: float = 0.785
    direction: int | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name != "direction":
                check_positive(self, f.name)
        if self.min_lookahead > self.max_lookahead:
            raise ValueError(
                f"need min_lookahead <= max_lookahead, got {self.min_lookahead} > {self.max_lookahead}"
            )
        check_direction(self)


class RegulatedPurePursuit(ClassicalAgent):
    """Nav2's Regulated Pure Pursuit controller as an agent (see the module docstring)."""

    name = "RegulatedPurePursuit"

    Params = RegulatedPurePursuitParams

    def act(self, observation: Any) -> NDArray[np.float32]:
        p = self.params
        d = self.direction
        q = self.sensed_pose(observation)
        path = self.scenario.path
        proj = path.project(q[:2], self._s_hint)
        self._s_hint = proj.s
        lookahead = min(max(p.lookahead_time * abs(self._v), p.min_lookahead), p.max_lookahead)
        target = path.point(proj.s + d * lookahead)
        # lookahead point in the frame of the direction of travel (heading + pi backward)
        heading = q[2] if d > 0 else q[2] + math.pi
        dx, dy = target[0] - q[0], target[1] - q[1]
        x_l = math.cos(heading) * dx + math.sin(heading) * dy
        y_l = -math.sin(heading) * dx + math.cos(heading) * dy
        dist2 = max(x_l * x_l + y_l * y_l, 1e-9)
        if abs(math.atan2(y_l, x_l)) > p.rotate_to_heading:
            v, w = 0.0, math.copysign(self.robot.w_max, y_l)
        else:
            kappa = 2.0 * y_l / dist2
            speed = p.V
            radius = 1.0 / max(abs(kappa), 1e-9)
            if radius < p.min_radius:
                speed *= radius / p.min_radius
            gap = clearance(self.robot, self.scenario.workspace, q)
            if gap < p.proximity_distance:
                speed *= gap / p.proximity_distance
            speed = max(speed, p.min_speed)
            v, w = d * speed, kappa * speed
        v, w = limit_command(v, w, self._v, self._w, self.robot, self.T)
        self._v, self._w = v, w
        return self.to_action(v, w)
