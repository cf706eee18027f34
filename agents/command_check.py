"""Verification of one control command against the exact swept collision.

A command ``(v, w)`` held for one period is safe for a robot whose wheel speeds may be off
by a fraction ``cu_robot`` when the CCU of the command is at least ``cu_robot``
(Proposition 4.1 for one period). The pose is only known to within the sensing error,
so the check uses the robot polygon grown by ``sensing_margin`` (every body point of the
true robot lies within ``e_p + l_c e_theta`` of the sensed one).
"""

from __future__ import annotations

from collections.abc import Iterable

from cuf_gym import Robot, Workspace
from cuf_gym.geometry import vw_to_wheels
from cuf_gym.lcu.exact import box_is_safe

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
    """

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        cu_robot: float,
        sensing_margin: float,
        T: float,
        n_side: int = 8,
    ) -> None:
        self.robot = robot.inflated(sensing_margin) if sensing_margin > 0 else robot
        self.workspace = workspace
        self.cu_robot = float(cu_robot)
        self.T = float(T)
        self.n_side = int(n_side)

    def is_safe(self, pose, v: float, w: float) -> bool:
        """Every wheel-speed error within ``cu_robot`` leaves the grown robot free for ``T``."""
        v_r, v_l = vw_to_wheels(v, w, self.robot.wheelbase)
        return box_is_safe(
            self.robot,
            self.workspace,
            pose,
            float(v_r),
            float(v_l),
            self.cu_robot,
            self.T,
            n_side=self.n_side,
        )

    def first_safe(self, pose, candidates: Iterable[tuple[float, float]]) -> tuple[float, float] | None:
        """The first ``(v, w)`` of ``candidates`` that :meth:`is_safe`, else ``None``."""
        for v, w in candidates:
            if self.is_safe(pose, v, w):
                return v, w
        return None
