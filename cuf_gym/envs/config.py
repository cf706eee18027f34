"""Parameters of the environments: reward weights, episode-end tolerances, and the checks
and limits of the other arguments (docs/following.md for their meaning).

Limits (generous: far beyond any setting the envs were designed for, and each one is
where a value stops making sense or starts to cost unbounded memory or time):

- ``cu_robot`` in ``[0, 1)``: each wheel speed is multiplied by ``1 + U[-cu_robot,
  cu_robot]``, which must stay positive (a factor of 0 or less stops or reverses a wheel);
- ``sensor_noise`` ``(dx, dy, dtheta)``: ``dx, dy`` at most ``l_c`` [unit] (the robot's
  characteristic length: a position error beyond the robot's size), ``dtheta`` at most
  ``pi`` [rad];
- ``safety_buffer`` at most ``l_c`` [unit] (a near miss farther than the robot's size from
  a wall is none);
- ``n_rays`` at most :data:`MAX_RAYS`, ``lidar_range`` at most
  :data:`~cuf_gym.geometry.limits.MAX_COORDINATE` [unit].
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

from ..arguments import non_negative, number, vector

__all__ = ["MAX_RAYS", "GoalTolerance", "RewardWeights", "check_cu_robot", "check_sensor_noise"]

#: Most lidar rays of an observation (``n_rays``): every step casts each one.
MAX_RAYS = 1024


def check_cu_robot(value: object, name: str = "cu_robot") -> float:
    """``value`` as a control-uncertainty fraction of the wheel speeds in ``[0, 1)`` (module
    docstring); ``TypeError``/``ValueError`` naming ``name`` otherwise."""
    return number(value, name, low=0.0, high=1.0, high_open=True)


def check_sensor_noise(value: object, l_c: float) -> tuple[float, float, float]:
    """``sensor_noise`` (one bound for all three, or ``(dx, dy, dtheta)`` [unit, unit, rad])
    as three bounds within the module docstring's limits (``l_c`` [unit] the robot's
    characteristic length)."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        bounds = (value, value, value)
    else:
        bounds = tuple(vector(value, "sensor_noise", 3, "(dx, dy, dtheta) [unit, unit, rad]"))
    return (
        non_negative(bounds[0], "sensor_noise dx", "unit", high=l_c),
        non_negative(bounds[1], "sensor_noise dy", "unit", high=l_c),
        non_negative(bounds[2], "sensor_noise dtheta", "rad", high=math.pi),
    )


def _check_non_negative(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = non_negative(getattr(obj, f.name), f"{type(obj).__name__}.{f.name}")
        object.__setattr__(obj, f.name, value)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward terms; the reward is ``sum(weight * term)`` (see the task
    docstrings for each term's definition). All weights are dimensionless and ``>= 0``;
    the sign of each term is part of its definition (penalties are ``<= 0``).

    The defaults rank what matters: at full speed on the path a period earns about
    ``1 - 0.25 = 0.75``, so a run at half the speed earns a third less; a collision costs
    the progress of a whole episode and the time cost of every period left to the time
    limit, so it is worse than any run that reaches the end and worse than standing still.

    :param progress: progress along the path (PathFollowing) or toward the goal
        (Navigation) per step, in units of ``v_max T`` (so ``+1`` at full speed).
    :param time: ``-1`` per period; on a collision also minus the periods left to the
        time limit (the crashed robot spends them).
    :param lateral: PathFollowing: ``-|y_e|`` [unit]; Navigation: ``-d / D`` (distance to
        the goal over the workspace diagonal).
    :param heading: PathFollowing: ``-|theta_e| / pi``; Navigation: ``-|heading error| /
        pi``, faded in linearly within ``l_c`` of the goal.
    :param effort: ``-((v / v_max)^2 + (w / w_max)^2) / 2`` of the command.
    :param smoothness: ``-((dv / (a_max T))^2 + (dw / (alpha_max T))^2) / 2``, the command
        change relative to its limit.
    :param collision: on the step that collides, minus the ``progress`` of a whole episode
        (PathFollowing: ``length / (v_max T)``; Navigation: the start's goal distance over
        ``v_max T``).
    :param success: ``+1`` on the step that reaches the end of the path / the goal.
    """

    progress: float = 1.0
    time: float = 0.25
    lateral: float = 0.1
    heading: float = 0.1
    effort: float = 0.01
    smoothness: float = 0.05
    collision: float = 1.0
    success: float = 10.0

    def __post_init__(self) -> None:
        _check_non_negative(self)


@dataclass(frozen=True)
class GoalTolerance:
    """When the goal counts as reached.

    :param distance: largest distance of the axle centre from the goal position [unit]
        (PathFollowing: largest arc length left to the path end).
    :param heading: largest ``|theta - theta_goal|`` [rad] (Navigation only).
    """

    distance: float = 1.5
    heading: float = 0.3

    def __post_init__(self) -> None:
        _check_non_negative(self)
        if self.distance <= 0 or self.heading <= 0:
            raise ValueError(f"GoalTolerance needs positive distance and heading, got {self}")
