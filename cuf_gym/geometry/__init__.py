"""Geometry kernel: robot, workspace, kinematics and collision (pure NumPy/Numba)."""

from .collision import clearance, collides, swept_collides
from .kinematics import (
    arc_pose,
    command_bounds,
    integrate_arc,
    limit_command,
    vw_to_wheels,
    wheels_to_vw,
    wrap,
    wrap_angle,
)
from .robot import Robot
from .workspace import Workspace

__all__ = [
    "Robot",
    "Workspace",
    "arc_pose",
    "clearance",
    "collides",
    "command_bounds",
    "integrate_arc",
    "limit_command",
    "swept_collides",
    "vw_to_wheels",
    "wheels_to_vw",
    "wrap",
    "wrap_angle",
]
