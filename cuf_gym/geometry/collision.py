"""Static and continuous (swept-arc) collision of a robot with a workspace (docs/definitions.md §Collision).

Closed sets: touching counts as collision. Poses ``q = (x, y, theta)`` are world-frame
[unit, unit, rad]; controls ``(v, w)`` [unit/s, rad/s] held for ``T`` seconds.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _kernels
from .limits import check_coordinates
from .robot import Robot
from .workspace import Workspace

__all__ = ["clearance", "collides", "swept_collides"]

#: Batches at least this large run on all cores; smaller ones on one (a parallel kernel's
#: start-up costs more than a few queries, up to milliseconds on a loaded machine).
PARALLEL_MIN = 256


def as_configs(q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    """``q`` as a contiguous ``(K, 3)`` float array and whether it was a single ``(3,)``.

    ``ValueError`` for another shape, or a value that is not finite or beyond
    :data:`~cuf_gym.geometry.limits.MAX_COORDINATE`."""
    arr = np.asarray(q, dtype=np.float64)
    single = arr.shape == (3,)
    arr = np.ascontiguousarray(arr.reshape(1, 3) if single else arr)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(
            f"configurations must have shape (3,) or (K, 3) as (x, y, theta), got shape {np.shape(q)}"
        )
    check_coordinates(arr, "configuration")
    return arr, single


def collides(
    robot: Robot, workspace: Workspace, q: ArrayLike, *, parallel: bool = True
) -> bool | NDArray[np.bool_]:
    """Robot at ``q`` ``(3,)`` or ``(K, 3)`` overlaps or touches a segment.

    ``parallel``: batches of at least :data:`PARALLEL_MIN` configurations run on all
    cores (Numba threads); ``False`` keeps every batch on one core."""
    qs, single = as_configs(q)
    wide = parallel and len(qs) >= PARALLEL_MIN
    kernel = _kernels.static_collides_batch if wide else _kernels.static_collides_serial
    out = kernel(robot.vertices, workspace.segments, qs)
    return bool(out[0]) if single else out


def swept_collides(
    robot: Robot,
    workspace: Workspace,
    q: ArrayLike,
    v: ArrayLike,
    w: ArrayLike,
    T: float,
    *,
    parallel: bool = True,
) -> bool | NDArray[np.bool_]:
    """Continuous collision over ``[0, T]`` [s] of the exact arc of ``(v, w)`` [unit/s,
    rad/s] from ``q`` (world frame).

    ``q`` ``(3,)`` or ``(K, 3)``; ``v`` and ``w`` broadcast to ``(K,)``. Includes the
    overlap at ``t = 0``. Exact up to floating point: no time stepping (docs/definitions.md §Collision).
    ``parallel`` as for :func:`collides`.
    """
    qs, single = as_configs(q)
    v_arr = np.broadcast_to(np.asarray(v, dtype=np.float64), (len(qs),)).copy()
    w_arr = np.broadcast_to(np.asarray(w, dtype=np.float64), (len(qs),)).copy()
    if not (np.all(np.isfinite(v_arr)) and np.all(np.isfinite(w_arr))):
        raise ValueError("controls must be finite")
    if not (np.isfinite(T) and T >= 0):
        raise ValueError(f"T must be a finite non-negative duration [s], got {T}")
    wide = parallel and len(qs) >= PARALLEL_MIN
    kernel = _kernels.swept_collides_batch if wide else _kernels.swept_collides_serial
    out = kernel(robot.vertices, workspace.segments, qs, v_arr, w_arr, float(T))
    return bool(out[0]) if single else out


def clearance(robot: Robot, workspace: Workspace, q: ArrayLike) -> float:
    """Euclidean distance [unit] between the robot polygon at ``q`` ``(3,)`` and the
    nearest segment; 0 when they touch or overlap."""
    qs, _ = as_configs(q)
    return float(_kernels.clearance_one(robot.vertices, workspace.segments, qs[0, 0], qs[0, 1], qs[0, 2]))
