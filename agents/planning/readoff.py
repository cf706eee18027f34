"""The seed's read-off of a safe speed and a tolerable control uncertainty from a plan
(chapter 4, Figs. 4.5-4.6; docs/planners.md §Reading off a plan).

The seed reads two numbers off a CCUF path: the robot may follow it with "linear
velocity below 0.4 unit/second" and "uncertainty in its velocity control less than 3.2
or 320 %". The second is Proposition 4.1: the **tolerable control uncertainty** of a step
is the exact CCU of its wheel speeds from its start pose (``Plan.ccu_exact``), and the
path tolerates the minimum of them. The first comes from the speed dependence of the CCU:
the steps whose CCU equals the minimum are those at the minimum speed 0.4 of the control
set, and at that speed every step keeps at least the minimum CCU "regardless of the
value of the optimal angular velocity".

Here, for every step ``k`` with start pose ``q_k``, wheel speeds ``(V_r, V_l)`` and
period ``T``, and a required control uncertainty ``CU_req`` (default: the plan's minimum
CCU, the seed's read-off):

* the **safe scale** ``c_k`` is the largest factor such that the step's command scaled
  by ``c_k`` (the same curvature, speed ``c_k |v_k|``) still has
  ``CCU(q_k; c V_r, c V_l, T) >= CU_req``, at most the factor that brings ``|v|`` or
  ``|w|`` to the robot's limit (``at_limit``). The CCU is non-increasing in ``c``: the
  speed trades with the period, ``CCU(q; c V_r, c V_l, T) = CCU(q; V_r, V_l, c T)``
  (docs/definitions.md §LCU and CCU, property 3), and the sweep over ``[0, c T]`` grows
  with ``c``. So ``c_k`` is found by bisection on ``c``, each step one batched
  :func:`~cuf_gym.lcu.exact_ccu` test of the box at ``CU_req``;
* the **safe speed** ``c_k |v_k|`` [unit/s] (0 for a turn in place);
* :attr:`ReadOff.max_speed`: the minimum of the safe speeds over the moving steps, the
  one speed at which a robot that keeps every step's curvature tolerates ``CU_req``
  everywhere on the path (the seed's "below 0.4 unit/second").

A robot that stays on the path at a speed up to ``max_speed`` with a control
uncertainty up to ``CU_req`` is collision-free (Proposition 4.1 at the scaled commands).
The read-off holds at the plan's poses: a robot at another speed covers another distance
per period, so the poses of its periods differ from the plan's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cuf_gym.geometry import Robot, Workspace, vw_to_wheels
from cuf_gym.lcu import exact_ccu

from .plan import Plan

__all__ = ["ReadOff", "read_off", "tolerable_cu_at"]


@dataclass(frozen=True, eq=False)
class ReadOff:
    """Safe speed and tolerable control uncertainty along a plan, one value per step.

    :param speed: ``(K,)`` planned speed ``|v_k|`` [unit/s].
    :param tolerable_cu: ``(K,)`` exact CCU of each step at its planned speed (the plan's
        ``ccu_exact``; dimensionless fraction of the wheel speeds).
    :param required_cu: the control uncertainty the safe speeds are read for.
    :param safe_scale: ``(K,)`` largest factor of the step's command (same curvature) with
        ``CCU >= required_cu``, within ``resolution`` of the robot-limit factor; NaN for a
        step at rest (``v = w = 0``), which no factor changes.
    :param safe_speed: ``(K,)`` ``safe_scale * speed`` [unit/s] (0 for a turn in place
        and at rest).
    :param at_limit: ``(K,)`` the robot's ``v_max`` or ``w_max`` stopped the scale, not
        the CCU (the CCU's own safe speed is higher).
    """

    speed: NDArray[np.float64]
    tolerable_cu: NDArray[np.float64]
    required_cu: float
    safe_scale: NDArray[np.float64]
    safe_speed: NDArray[np.float64]
    at_limit: NDArray[np.bool_]

    @property
    def min_tolerable_cu(self) -> float:
        """Proposition 4.1 margin: the smallest tolerable CU along the plan."""
        return float(self.tolerable_cu.min())

    @property
    def max_speed(self) -> float:
        """The largest speed [unit/s] at which every moving step, keeping its curvature,
        tolerates ``required_cu``: the minimum safe speed over the steps with ``v != 0``
        (NaN when no step moves)."""
        moving = self.speed > 0
        return float(self.safe_speed[moving].min()) if moving.any() else math.nan

    @property
    def binding_step(self) -> int:
        """Index of the moving step that sets :attr:`max_speed` (-1 when no step moves)."""
        moving = np.flatnonzero(self.speed > 0)
        return int(moving[np.argmin(self.safe_speed[moving])]) if len(moving) else -1


def read_off(
    plan: Plan,
    robot: Robot,
    workspace: Workspace,
    required_cu: float | None = None,
    *,
    resolution: float = 1e-3,
    parallel: bool = False,
) -> ReadOff:
    """Safe speed and tolerable control uncertainty of every step of ``plan`` (see the
    module docstring).

    :param plan: a plan with its exact CCU (any planner; ``Plan.ccu_exact`` finite).
    :param robot: the robot the plan was made for (polygon, wheelbase, ``v_max``,
        ``w_max``).
    :param workspace: its workspace.
    :param required_cu: the control uncertainty to read the safe speeds for
        (dimensionless, > 0); default the plan's minimum CCU, the seed's read-off.
    :param resolution: bisection resolution of the scale, relative to the robot-limit
        factor (the reported scale is known safe and within it of the exact one).
    :param parallel: spread the CCU batches over all cores.
    """
    u = _check_plan(plan)
    cu = plan.min_ccu if required_cu is None else float(required_cu)
    if not (math.isfinite(cu) and cu > 0):
        raise ValueError(f"required_cu must be a positive fraction, got {cu} (a plan with min CCU 0?)")
    if not (math.isfinite(resolution) and 0 < resolution < 1):
        raise ValueError(f"resolution must be in (0, 1), got {resolution}")
    v_r, v_l = vw_to_wheels(u[:, 0], u[:, 1], robot.wheelbase)
    speed, turn = np.abs(u[:, 0]), np.abs(u[:, 1])
    rest = (speed == 0) & (turn == 0)
    with np.errstate(divide="ignore"):
        limit = np.minimum(robot.v_max / speed, robot.w_max / turn)
    idx = np.flatnonzero(~rest)

    def safe(rows: NDArray[np.int64], scale: NDArray[np.float64]) -> NDArray[np.bool_]:
        # Only whether the box at ``cu`` is safe matters: with u_max = tol = cu exact_ccu
        # returns cu exactly when it is, and skips the bisection below cu when it is not.
        got = exact_ccu(
            robot, workspace, plan.poses[rows], scale * v_r[rows], scale * v_l[rows], plan.T,
            u_max=cu, tol=cu, parallel=parallel,
        )  # fmt: skip
        return np.asarray(got) >= cu

    at_limit = np.zeros(len(u), dtype=bool)
    at_limit[idx] = safe(idx, limit[idx])
    lo = np.where(at_limit, limit, 0.0)  # known safe (0: the pose itself)
    hi = limit.copy()  # known unsafe where not at the limit
    first = idx[~at_limit[idx] & (limit[idx] > 1.0)]  # the planned command first: usually safe
    ok = safe(first, np.ones(len(first)))
    lo[first[ok]], hi[first[~ok]] = 1.0, 1.0
    while True:
        todo = idx[hi[idx] - lo[idx] > resolution * limit[idx]]
        if not len(todo):
            break
        mid = 0.5 * (lo[todo] + hi[todo])
        ok = safe(todo, mid)
        lo[todo[ok]] = mid[ok]
        hi[todo[~ok]] = mid[~ok]
    scale = np.where(rest, np.nan, lo)
    return ReadOff(
        speed=speed,
        tolerable_cu=plan.ccu_exact.copy(),
        required_cu=cu,
        safe_scale=scale,
        safe_speed=np.where(rest, 0.0, lo * speed),
        at_limit=at_limit,
    )


def tolerable_cu_at(
    plan: Plan, robot: Robot, workspace: Workspace, speed: float, *, parallel: bool = False
) -> NDArray[np.float64]:
    """Exact CCU ``(K,)`` of every step of ``plan`` driven at ``speed`` [unit/s] with the
    step's curvature (its command scaled by ``speed / |v_k|``), from the step's start
    pose; a turn in place or a step at rest keeps its command. Default options of
    :func:`~cuf_gym.lcu.exact_ccu`."""
    u = _check_plan(plan)
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be positive [unit/s], got {speed}")
    v = np.abs(u[:, 0])
    scale = np.divide(speed, v, out=np.ones(len(u)), where=v > 0)
    v_r, v_l = vw_to_wheels(scale * u[:, 0], scale * u[:, 1], robot.wheelbase)
    return np.asarray(exact_ccu(robot, workspace, plan.poses[:-1], v_r, v_l, plan.T, parallel=parallel))


def _check_plan(plan: Plan) -> NDArray[np.float64]:
    """The plan's controls ``(K, 2)``; ``ValueError`` for a plan without steps or exact CCU."""
    if not isinstance(plan, Plan):
        raise TypeError(f"need a Plan, got {type(plan).__name__}")
    if plan.steps == 0:
        raise ValueError("the plan has no steps to read off")
    if not np.all(np.isfinite(plan.ccu_exact)):
        raise ValueError(
            "the plan has no exact CCU (evaluated with exact=False): "
            "evaluate it again with agents.planning.evaluate_controls(..., exact=True)"
        )
    return plan.controls
