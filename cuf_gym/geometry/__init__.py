"""Geometry kernel: robot, workspace, kinematics and collision (pure NumPy/Numba)."""

from .collision import collides, swept_collides
from .kinematics import integrate_arc, vw_to_wheels, wheels_to_vw, wrap_angle
from .robot import Robot
from .workspace import Workspace

__all__ = [
    "Robot",
    "Workspace",
    "collides",
    "integrate_arc",
    "swept_collides",
    "vw_to_wheels",
    "wheels_to_vw",
    "wrap_angle",
]
