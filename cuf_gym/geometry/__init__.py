"""Geometry kernel: robot, workspace, kinematics and collision (pure NumPy/Numba)."""

from .collision import clearance, collides, swept_collides
from .kinematics import (
    arc_delta,
    arc_pose,
    command_bounds,
    integrate_arc,
    limit_command,
    vw_to_wheels,
    wheels_to_vw,
    wrap,
    wrap_angle,
)
from .limits import MAX_COORDINATE
from .robot import Robot
from .workspace import Workspace

__all__ = [
    "MAX_COORDINATE",
    "Robot",
    "Workspace",
    "arc_delta",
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
