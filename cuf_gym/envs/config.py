"""Parameters of the environments: reward weights and episode-end tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["GoalTolerance", "RewardWeights"]


def _check_non_negative(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise ValueError(f"{type(obj).__name__}.{f.name} must be a finite number >= 0, got {value!r}")
        object.__setattr__(obj, f.name, float(value))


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
