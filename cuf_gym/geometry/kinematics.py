"""Differential-drive kinematics in closed form (docs/definitions.md §Kinematics, seed (3.1)-(3.2)).

World frame: ``q = (x, y, theta)`` [unit, unit, rad]. A control ``(v, w)`` [unit/s, rad/s]
held for ``t`` seconds moves the robot on an exact circular arc (a straight line when
``w = 0``). Every function broadcasts over leading axes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import kernel
from . import _kernels
from ._kernels import arc_delta
from .robot import Robot

__all__ = [
    "arc_delta",
    "arc_pose",
    "command_bounds",
    "integrate_arc",
    "limit_command",
    "vw_to_wheels",
    "wheels_to_vw",
    "wrap",
    "wrap_angle",
]


def wrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles [rad] to ``(-pi, pi]``."""
    a = np.asarray(a, dtype=np.float64)
    out = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    # np.mod can round up to exactly 2 pi for arguments just above pi
    return np.where(out <= -np.pi, out + 2.0 * np.pi, out)


def wrap(a: float) -> float:
    """Wrap one angle [rad] to ``(-pi, pi]`` (the scalar :func:`wrap_angle`, for hot loops)."""
    out = math.pi - ((math.pi - a) % (2.0 * math.pi))  # the same operations as wrap_angle
    return out + 2.0 * math.pi if out <= -math.pi else out


#: :func:`wrap` compiled for kernels: the same operations, the same values.
wrap_kernel = kernel(inline=True)(wrap)


def wheels_to_vw(v_r: ArrayLike, v_l: ArrayLike, wheelbase: float) -> tuple[NDArray, NDArray]:
    """Wheel speeds [unit/s] to ``(v, w) = ((v_r + v_l)/2, (v_r - v_l)/B)``."""
    v_r, v_l = np.asarray(v_r, dtype=np.float64), np.asarray(v_l, dtype=np.float64)
    return 0.5 * (v_r + v_l), (v_r - v_l) / wheelbase


def vw_to_wheels(v: ArrayLike, w: ArrayLike, wheelbase: float) -> tuple[NDArray, NDArray]:
    """``(v, w)`` to wheel speeds ``(v_r, v_l) = (v + w B/2, v - w B/2)`` [unit/s]."""
    v, w = np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64)
    return v + 0.5 * wheelbase * w, v - 0.5 * wheelbase * w


def integrate_arc(q: ArrayLike, v: ArrayLike, w: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Pose after holding ``(v, w)`` for ``t`` seconds from ``q``, in closed form.

    Uses the chord form ``d = v t sinc(w t / 2)`` along heading ``theta + w t / 2``
    (:func:`arc_delta`), which is exact for arcs and stable as
    ``w -> 0``. The returned heading is not wrapped.
    """
    q = np.asarray(q, dtype=np.float64)
    v, w, t = (np.asarray(a, dtype=np.float64) for a in (v, w, t))
    dx, dy, dth = _kernels.arc_delta(q[..., 2], v, w, t)
    return np.stack(np.broadcast_arrays(q[..., 0] + dx, q[..., 1] + dy, q[..., 2] + dth), axis=-1)


def arc_pose(x: float, y: float, theta: float, v: float, w: float, t: float) -> tuple[float, float, float]:
    """Scalar twin of :func:`integrate_arc` for per-substep loops: the same function
    (:func:`arc_delta`) on floats, compiled. Heading not wrapped."""
    return _kernels.arc_step(float(x), float(y), float(theta), float(v), float(w), float(t))


def command_bounds(v_prev: float, w_prev: float, robot: Robot, T: float) -> tuple[float, float, float, float]:
    """``(v_lo, v_hi, w_lo, w_hi)`` [unit/s, rad/s]: the commands reachable within one
    period ``T`` [s] from the previous command under the velocity and acceleration limits
    (:func:`cuf_gym.geometry._kernels.reachable_commands`, which the braking check of
    :mod:`cuf_gym._command_kernels` compiles)."""
    return _kernels.reachable_commands(
        v_prev, w_prev, robot.a_max * T, robot.alpha_max * T, robot.v_max, robot.w_max
    )


def limit_command(
    v: float, w: float, v_prev: float, w_prev: float, robot: Robot, T: float
) -> tuple[float, float]:
    """Clip ``(v, w)`` [unit/s, rad/s] to the robot's velocity limits and to the
    acceleration limits over one period ``T`` [s] from the previous command."""
    v_lo, v_hi, w_lo, w_hi = _kernels.reachable_commands(
        v_prev, w_prev, robot.a_max * T, robot.alpha_max * T, robot.v_max, robot.w_max
    )  # command_bounds, one call less: this runs at every env step
    # min(max(v, v_lo), v_hi) written as conditionals (the same values)
    v = v_lo if v_lo > v else v
    v = v_hi if v_hi < v else v
    w = w_lo if w_lo > w else w
    w = w_hi if w_hi < w else w
    return float(v), float(w)
