"""Exact linear and circular control uncertainty (docs/definitions.md §LCU and CCU).

``CCU(q; V_r, V_l, T)`` is the largest fraction ``u`` such that no constant wheel-speed
pair in the box ``[V_r(1-u), V_r(1+u)] x [V_l(1-u), V_l(1+u)]`` makes the robot touch a
segment during ``[0, T]`` (continuous time). ``LCU(q; V, T)`` is the CCU of the straight
nominal ``V_r = V_l = V`` (``V > 0`` forward, ``V < 0`` backward).

Method: bisection on ``u`` (safe-at-``u`` is monotone because the boxes are nested), each
step testing ``4 * n_side`` controls on the boundary of the box (the driftless argument of
docs/definitions.md §LCU and CCU shows the boundary covers the interior) with the exact
swept-arc collision of :mod:`cuf_gym.geometry.collision`. The result is the largest
bisection value known safe: a lower bound of the CCU within ``tol`` (for the sampled
boundary).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import _kernels
from ..geometry.collision import as_configs
from ..geometry.robot import Robot
from ..geometry.workspace import Workspace

__all__ = ["DEFAULT_N_SIDE", "box_params", "exact_ccu", "exact_lcu", "exact_lcu_rays"]

#: Controls sampled per side of the perturbation box. Doubling it to 64 changes no value
#: of the test suite by more than 1 % (``tests/test_lcu_exact.py::test_density``).
DEFAULT_N_SIDE = 32


@lru_cache(maxsize=8)
def box_params(n_side: int) -> NDArray[np.float64]:
    """Perimeter parameters of the ``4 n_side`` sampled box-boundary controls (cached)."""
    return _kernels.box_params(n_side)


def exact_ccu(
    robot: Robot,
    workspace: Workspace,
    q: ArrayLike,
    v_r: ArrayLike,
    v_l: ArrayLike,
    T: float = 0.5,
    *,
    u_max: float = 10.0,
    tol: float = 1e-3,
    n_side: int = DEFAULT_N_SIDE,
    parallel: bool = False,
) -> float | NDArray[np.float64]:
    """Exact circular control uncertainty (dimensionless fraction of the wheel speeds).

    :param q: configuration ``(3,)`` or ``(K, 3)``, world frame [unit, unit, rad].
    :param v_r: nominal right-wheel speed [unit/s], scalar or ``(K,)``.
    :param v_l: nominal left-wheel speed [unit/s], scalar or ``(K,)``.
    :param T: control period [s].
    :param u_max: cap of the result (default 10).
    :param tol: bisection tolerance on ``u`` (absolute).
    :param n_side: controls sampled per side of the perturbation box.
    :param parallel: spread a batch over all cores (Numba threads).
    :returns: a float for ``q`` of shape ``(3,)``, else ``(K,)``; 0 in collision.
    """
    qs, single = as_configs(q)
    vr = np.broadcast_to(np.asarray(v_r, dtype=np.float64), (len(qs),)).copy()
    vl = np.broadcast_to(np.asarray(v_l, dtype=np.float64), (len(qs),)).copy()
    if not (np.all(np.isfinite(vr)) and np.all(np.isfinite(vl))):
        raise ValueError("wheel speeds must be finite")
    if not (np.isfinite(T) and T > 0):
        raise ValueError(f"T must be a positive duration [s], got {T}")
    if not (u_max > 0 and tol > 0 and n_side >= 1):
        raise ValueError("need u_max > 0, tol > 0 and n_side >= 1")
    kernel = _kernels.ccu_batch_parallel if parallel else _kernels.ccu_batch
    out = kernel(
        robot.vertices,
        workspace.segments,
        qs,
        vr,
        vl,
        float(T),
        robot.wheelbase,
        float(u_max),
        float(tol),
        box_params(int(n_side)),
    )
    return float(out[0]) if single else out


def exact_lcu(
    robot: Robot,
    workspace: Workspace,
    q: ArrayLike,
    V: float = 1.0,
    T: float = 0.5,
    **options,
) -> float | NDArray[np.float64]:
    """Exact linear control uncertainty: :func:`exact_ccu` with ``v_r = v_l = V``.

    ``V > 0`` is forward motion, ``V < 0`` backward [unit/s]. Options as for
    :func:`exact_ccu`.
    """
    if not np.isfinite(V) or V == 0:
        raise ValueError(f"V must be a non-zero finite speed [unit/s], got {V}")
    return exact_ccu(robot, workspace, q, V, V, T, **options)


def exact_lcu_rays(
    robot: Robot,
    workspace: Workspace,
    q: ArrayLike,
    V: float = 1.0,
    T: float = 0.5,
    *,
    u_max: float = 10.0,
    tol: float = 1e-3,
    n_side: int = DEFAULT_N_SIDE,
) -> float | NDArray[np.float64]:
    """Exact LCU computed as the template build computes it (all cores): per segment, in
    the segment's frame, the minimum over the sampled perturbation rays of each ray's
    first collision (:mod:`cuf_gym.lcu._build_kernels`), then the minimum over segments.

    Same definition, sampling and tolerance as :func:`exact_lcu`; the two agree within
    ``tol`` except where the sampled box is not monotone in ``u``: this method returns a
    value at which every sampled control is safe and just above which one collides, the
    bisection of :func:`exact_lcu` may step over such a collision (or find a lower one)."""
    from . import _build_kernels

    if not np.isfinite(V) or V == 0:
        raise ValueError(f"V must be a non-zero finite speed [unit/s], got {V}")
    if not (np.isfinite(T) and T > 0 and u_max > 0 and tol > 0 and n_side >= 1):
        raise ValueError("need T > 0, u_max > 0, tol > 0 and n_side >= 1")
    qs, single = as_configs(q)
    out = np.empty(len(qs))
    reach = robot.characteristic_length + (1.0 + u_max) * abs(V) * T
    _build_kernels.lcu_workspace(
        robot.vertices, workspace.segments, np.ascontiguousarray(qs, dtype=np.float64), float(V), float(T),
        robot.wheelbase, float(u_max), float(tol), np.sort(box_params(int(n_side))), reach, out,
    )  # fmt: skip
    return float(out[0]) if single else out
