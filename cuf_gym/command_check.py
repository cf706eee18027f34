"""Verification of a control command against the exact swept collision.

A command ``(v, w)`` held for one period is safe for a robot whose wheel speeds may be off
by a fraction ``cu_robot`` when the CCU of the command is at least ``cu_robot``
(Proposition 4.1 for one period). Under acceleration limits that is not enough: the next
period must again have a safe command, and the robot cannot stop at once. So a command is
accepted only if it **and the hardest braking after it, down to a stop**, are safe:

* the pose is only known to within the sensing error, so the robot polygon is grown by
  the sensing margin (every body point of the true robot lies within
  ``e_p + l_c e_theta`` of the sensed one), shrunk to 90 % of the sensed clearance where
  the walls are closer than that unless ``strict`` (such a pose cannot be told apart from a
  colliding one), plus ``wall_margin`` (0 for an env's task: its collision is touching);
* each later braking period starts from the nominal predicted pose, with the polygon
  replaced by its error hull (:meth:`cuf_gym.Robot.error_hull`: each vertex grown by the
  position error plus its distance from the axle times the heading error) of the
  deviation that the wheel-speed errors of the earlier periods can have caused (heading
  ``cu (|v_r| + |v_l|) T / B`` per period, position ``cu max(|v_r|, |v_l|) T`` plus the
  heading error times the distance travelled).

Whoever follows an accepted command and then brakes whenever no new command is accepted
never collides, up to the sampling of the perturbation box and the sensing bound.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _command_kernels as _kernels
from .geometry import Robot, Workspace, clearance, limit_command
from .lcu.exact import box_params

if TYPE_CHECKING:
    from .envs.task import Task

__all__ = ["CommandCheck"]


class CommandCheck:
    """Picks the first command of a list that is verified safe, braking included.

    :param robot: the robot.
    :param workspace: the walls.
    :param cu_robot: bound of the multiplicative wheel-speed error (docs/following.md).
    :param sensing_margin: bound of the sensed-pose error seen as a displacement of body
        points [unit].
    :param T: control period [s].
    :param n_side: box-boundary samples per side.
    :param wall_margin: distance to a wall that already counts as collision [unit].
    :param max_periods: longest braking sequence checked; a command that needs more to
        stop is rejected. ``None``: the periods of the top speeds ``(v_max, w_max)`` and
        of the hardest braking after them, down to the stopped period.
    :param strict: always grow the robot by the whole sensing margin. Then no motion is
        accepted while the sensed robot is closer to a wall than that margin (the robot
        waits); otherwise the margin shrinks to 90 % of the sensed clearance there, which
        lets it move away from the wall but no longer covers the whole sensing error.
    """

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        cu_robot: float,
        sensing_margin: float,
        T: float,
        n_side: int = 8,
        wall_margin: float = 0.0,
        max_periods: int | None = None,
        strict: bool = True,
    ) -> None:
        self.robot = robot
        self.workspace = workspace
        self.cu_robot = float(cu_robot)
        self.sensing_margin = float(sensing_margin)
        self.T = float(T)
        self.wall_margin = float(wall_margin)
        if max_periods is None:  # counted as the kernels brake: the round-off of the
            # repeated a_max T steps can leave a speed of 1e-16 for one period more
            v, w, max_periods = robot.v_max, robot.w_max, 1
            while (v, w) != (0.0, 0.0):
                v, w = limit_command(0.0, 0.0, v, w, robot, self.T)
                max_periods += 1
        self.max_periods = int(max_periods)
        self.strict = bool(strict)
        self._args = _kernels.BrakingArgs.for_check(
            robot, workspace.segments, self.cu_robot, self.T, box_params(int(n_side)), self.max_periods
        )
        self._packed = tuple(self._args)  # the form the kernels take (module _command_kernels)

    @classmethod
    def for_task(
        cls, task: Task, cu_robot: float | None = None, sensing_margin: float | None = None
    ) -> CommandCheck:
        """The check for an env's episode: its robot, walls and period, no wall margin (the
        env's collision is touching; its safety buffer only reports near misses), and its
        ``cu_robot`` and sensing margin (:attr:`Task.sensing_margin`) unless given."""
        return cls(
            task.robot,
            task.workspace,
            task.cu_robot if cu_robot is None else cu_robot,
            task.sensing_margin if sensing_margin is None else sensing_margin,
            task.T,
        )

    def is_safe(self, pose: ArrayLike, v: float, w: float, margin: float | None = None) -> bool:
        """``(v, w)`` then the hardest braking to a stop are safe from the sensed ``pose``;
        ``margin`` overrides the first period's growth of the robot [unit]."""
        x, y, th = (float(c) for c in pose)  # type: ignore[union-attr, arg-type]
        if margin is None:
            margin = self.first_margin((x, y, th))
        return bool(_kernels.braking_safe(self._packed, x, y, th, float(v), float(w), margin))

    def kernel_args(self) -> _kernels.BrakingArgs:
        """The check's arguments of the compiled check
        (:func:`cuf_gym._command_kernels.first_braking_safe`, :func:`~cuf_gym._command_kernels.braking_safe`,
        and the follower's cycle that calls it): its robot, walls and constants and its work
        arrays, which every check overwrites (one check at a time). Hand it to a kernel as
        ``tuple(args)``: the kernels read it back by name (module
        :mod:`cuf_gym._command_kernels`)."""
        return self._args

    def first_margin(self, pose: ArrayLike) -> float:
        """Growth of the robot for the first period at the sensed ``pose`` [unit]."""
        margin = self.sensing_margin
        if margin > 0 and not self.strict:
            gap = clearance(self.robot, self.workspace, pose) - self.wall_margin
            margin = max(0.0, min(margin, 0.9 * gap))
        return margin + self.wall_margin

    def first_safe(
        self, pose: ArrayLike, candidates: Iterable[tuple[float, float]] | NDArray[np.float64]
    ) -> tuple[float, float] | None:
        """The first ``(v, w)`` [unit/s, rad/s] of ``candidates`` that :meth:`is_safe`, else
        ``None``. ``candidates``: pairs, or a float64 table ``(K, 2)`` that the caller keeps
        (used as it is: a hot loop allocates nothing)."""
        if isinstance(candidates, np.ndarray):
            table = candidates
        else:
            table = np.array(list(candidates), dtype=np.float64).reshape(-1, 2)
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])  # type: ignore[index, arg-type]
        margin = float(self.first_margin((x, y, th)))
        i = _kernels.first_braking_safe(self._packed, x, y, th, table, margin)
        return None if i < 0 else (float(table[i, 0]), float(table[i, 1]))
