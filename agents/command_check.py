"""Verification of one control command against the exact swept collision.

A command ``(v, w)`` held for one period is safe for a robot whose wheel speeds may be off
by a fraction ``cu_robot`` when the CCU of the command is at least ``cu_robot``
(Proposition 4.1 for one period). The pose is only known to within the sensing error,
so the check uses the robot polygon grown by the sensing margin (every body point of the
true robot lies within ``e_p + l_c e_theta`` of the sensed one), shrunk to 90 % of the
sensed clearance where the walls are closer than that (a sensed pose that close to a wall
cannot be told apart from a colliding one; the check then covers what it can), plus the
simulator's collision margin (walls of the environments are capsules of that radius).
"""

from __future__ import annotations

from collections.abc import Iterable

from numpy.typing import ArrayLike

from cuf_gym import Robot, Workspace
from cuf_gym.geometry import _kernels, clearance
from cuf_gym.lcu.exact import box_params

__all__ = ["CommandCheck"]


class CommandCheck:
    """Picks the first command of a list that is verified safe for one period.

    :param robot: the robot.
    :param workspace: the walls.
    :param cu_robot: bound of the multiplicative wheel-speed error (SPEC §5).
    :param sensing_margin: bound of the sensed-pose error seen as a displacement of body
        points [unit].
    :param T: control period [s].
    :param n_side: box-boundary samples per side (fewer than the reference CCU's: the check
        runs every period).
    :param wall_margin: distance to a wall that already counts as collision [unit].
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
    ) -> None:
        self.robot = robot
        self.workspace = workspace
        self.cu_robot = float(cu_robot)
        self.sensing_margin = float(sensing_margin)
        self.T = float(T)
        self.wall_margin = float(wall_margin)
        self._dirs = robot.offset_directions
        self._params = box_params(int(n_side))

    def first_safe(
        self, pose: ArrayLike, candidates: Iterable[tuple[float, float]]
    ) -> tuple[float, float] | None:
        """The first ``(v, w)`` of ``candidates`` whose whole perturbation box keeps the
        grown robot free for ``T``, else ``None``."""
        x, y, th = (float(c) for c in pose)
        margin = self.sensing_margin
        if margin > 0:
            gap = clearance(self.robot, self.workspace, (x, y, th)) - self.wall_margin
            margin = max(0.0, min(margin, 0.9 * gap))
        margin += self.wall_margin
        verts = self.robot.vertices + margin * self._dirs
        b = self.robot.wheelbase
        for v, w in candidates:
            v_r, v_l = v + 0.5 * b * w, v - 0.5 * b * w
            if _kernels.box_safe_one(
                verts, self.workspace.segments, x, y, th, v_r, v_l, self.cu_robot, self.T, b, self._params
            ):
                return v, w
        return None
