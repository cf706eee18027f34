"""The result of a motion planner (docs/planners.md): a control sequence, its poses and its
certified uncertainty margins.

A :class:`Plan` holds ``K`` controls ``(v, w)`` [unit/s, rad/s], one per control period
``T`` [s] (zero-order hold), and the ``K + 1`` poses they reach from the start, integrated
in closed form (:func:`cuf_gym.geometry.integrate_arc`). :func:`evaluate_controls` fills
in everything else the same way for every planner:

* ``lcu_exact`` ``(K + 1,)``: exact LCU (speed ``|V| = 1``, period ``T``) at every
  pose, in the direction of travel (forward, or backward where the step from that pose
  has ``v < 0``; the end pose takes the last step's); its minimum is the margin of
  **Proposition 4.2**;
* ``lcu_estimated`` ``(K + 1,)``: the estimated field (templates, chapter 5) at the same
  poses;
* ``ccu_exact`` ``(K,)``: exact CCU of every step's own wheel speeds from its start pose;
  its minimum is the margin of **Proposition 4.1**: a robot that stays on the path with a
  control uncertainty up to ``min_ccu`` (a fraction of the wheel speeds) is collision-free;
* ``collision_free``: every step checked with the exact continuous sweep
  (:func:`cuf_gym.geometry.swept_collides`). A planner returns ``success=False`` when it
  is not.

Smoothness (Table 5.1): ``control_variation = sum |dv| + |dw|`` over consecutive steps
[unit/s + rad/s] and ``curvature_variation = sum |d kappa|`` with ``kappa = w / v``
[1/unit] (steps with ``|v| < 1e-9`` are skipped).

Plans are saved as JSON (``format: "cuf_gym.plan"``, ``version: 1``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuf_gym.geometry import (
    Robot,
    Workspace,
    collides,
    integrate_arc,
    swept_collides,
    vw_to_wheels,
    wrap,
    wrap_angle,
)
from cuf_gym.geometry.limits import check_coordinates
from cuf_gym.jsonio import read_json, write_json_atomic
from cuf_gym.lcu import LCUField, exact_ccu, exact_lcu

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.axes import Axes

__all__ = [
    "Plan",
    "Planner",
    "PlannerParams",
    "certify",
    "check_pose",
    "evaluate_controls",
    "failed_plan",
    "rollout_controls",
    "within_goal",
]

_KIND = "cuf_gym.plan"
_VERSION = 1


def rollout_controls(start: ArrayLike, controls: ArrayLike, T: float) -> NDArray[np.float64]:
    """Poses ``(K + 1, 3)`` reached by holding each control ``(v, w)`` of ``controls``
    ``(K, 2)`` for ``T`` [s] from ``start`` (exact arcs; headings not wrapped)."""
    q = np.asarray(start, dtype=np.float64).reshape(3)
    u = np.asarray(controls, dtype=np.float64).reshape(-1, 2)
    poses = np.empty((len(u) + 1, 3))
    poses[0] = q
    for k, (v, w) in enumerate(u):
        poses[k + 1] = integrate_arc(poses[k], v, w, T)
    return poses


@dataclass(eq=False)
class Plan:
    """A planned control sequence with its poses and uncertainty margins.

    :param planner: name of the planner that produced it.
    :param start: start pose ``(x, y, theta)`` [unit, unit, rad].
    :param goal: requested goal pose.
    :param T: control period [s].
    :param poses: ``(K + 1, 3)`` poses at the start of every period and the end pose.
    :param controls: ``(K, 2)`` controls ``(v, w)`` [unit/s, rad/s].
    :param lcu_exact: ``(K + 1,)`` exact LCU (``|V| = 1``, period ``T``) at the poses, in
        the direction of travel (backward where the step from the pose has ``v < 0``).
    :param lcu_estimated: ``(K + 1,)`` estimated (template) LCU at the poses (NaN when
        the planner had no field).
    :param ccu_exact: ``(K,)`` exact CCU of each step's wheel speeds from its start pose.
    :param collision_free: every step verified with the exact continuous sweep.
    :param success: the planner reached the goal tolerance with a verified path.
    :param reason: why not, when ``success`` is False ("" otherwise).
    :param wall_time: planner wall time [s], search and evaluation.
    :param stats: search statistics (expansions, edges evaluated, CCU queries, ...).
    """

    planner: str
    start: NDArray[np.float64]
    goal: NDArray[np.float64]
    T: float
    poses: NDArray[np.float64]
    controls: NDArray[np.float64]
    lcu_exact: NDArray[np.float64]
    lcu_estimated: NDArray[np.float64]
    ccu_exact: NDArray[np.float64]
    collision_free: bool
    success: bool
    reason: str = ""
    wall_time: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.start = np.asarray(self.start, dtype=np.float64).reshape(3)
        self.goal = np.asarray(self.goal, dtype=np.float64).reshape(3)
        self.controls = np.asarray(self.controls, dtype=np.float64).reshape(-1, 2)
        k = len(self.controls)
        self.poses = np.asarray(self.poses, dtype=np.float64).reshape(k + 1, 3)
        self.lcu_exact = np.array(self.lcu_exact, dtype=np.float64).reshape(k + 1)
        self.lcu_estimated = np.array(self.lcu_estimated, dtype=np.float64).reshape(k + 1)
        self.ccu_exact = np.array(self.ccu_exact, dtype=np.float64).reshape(k)
        self.T = float(self.T)

    # ------------------------------------------------------------------ metrics
    @property
    def steps(self) -> int:
        """Number of control periods ``K``."""
        return len(self.controls)

    @property
    def duration(self) -> float:
        """``K T`` [s]."""
        return self.steps * self.T

    @property
    def length(self) -> float:
        """Path length of the axle centre, ``sum |v| T`` [unit]."""
        return float(np.sum(np.abs(self.controls[:, 0])) * self.T)

    @property
    def min_lcu_exact(self) -> float:
        """Proposition 4.2 margin: minimum exact LCU along the path (0 for an empty plan)."""
        return float(self.lcu_exact.min()) if self.lcu_exact.size else 0.0

    @property
    def min_lcu_estimated(self) -> float:
        """Minimum estimated LCU along the path."""
        return float(self.lcu_estimated.min()) if self.lcu_estimated.size else 0.0

    @property
    def min_ccu(self) -> float:
        """Proposition 4.1 margin: minimum exact CCU of the steps (0 for an empty plan)."""
        return float(self.ccu_exact.min()) if self.ccu_exact.size else 0.0

    @property
    def control_variation(self) -> float:
        """``sum |dv| + |dw|`` over consecutive controls [unit/s + rad/s]."""
        if self.steps < 2:
            return 0.0
        return float(np.sum(np.abs(np.diff(self.controls, axis=0))))

    @property
    def curvature_variation(self) -> float:
        """``sum |d kappa|``, ``kappa = w / v`` [1/unit], skipping steps with ``v = 0``."""
        v, w = self.controls[:, 0], self.controls[:, 1]
        moving = np.abs(v) > 1e-9
        kappa = w[moving] / v[moving]
        return float(np.sum(np.abs(np.diff(kappa)))) if kappa.size > 1 else 0.0

    @property
    def goal_error(self) -> tuple[float, float]:
        """Distance [unit] and absolute heading difference [rad] of the end pose to the goal."""
        end = self.poses[-1]
        d = float(math.hypot(end[0] - self.goal[0], end[1] - self.goal[1]))
        return d, float(abs(wrap_angle(end[2] - self.goal[2])))

    def summary(self) -> dict[str, Any]:
        """The Table 5.1 numbers as a flat dict."""
        d, dth = self.goal_error
        return {
            "planner": self.planner,
            "success": self.success,
            "reason": self.reason,
            "wall_time_s": self.wall_time,
            "steps": self.steps,
            "duration_s": self.duration,
            "length": self.length,
            "min_lcu_exact": self.min_lcu_exact,
            "min_lcu_estimated": self.min_lcu_estimated,
            "min_ccu": self.min_ccu,
            "control_variation": self.control_variation,
            "curvature_variation": self.curvature_variation,
            "goal_distance": d,
            "goal_heading_error": dth,
            "collision_free": self.collision_free,
        }

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready body (without ``format``/``version``)."""
        return {
            "planner": self.planner,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "T": self.T,
            "poses": self.poses.tolist(),
            "controls": self.controls.tolist(),
            "lcu_exact": _floats(self.lcu_exact),
            "lcu_estimated": _floats(self.lcu_estimated),
            "ccu_exact": _floats(self.ccu_exact),
            "collision_free": bool(self.collision_free),
            "success": bool(self.success),
            "reason": self.reason,
            "wall_time": float(self.wall_time),
            "stats": _jsonable(self.stats),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        keys = (
            "planner",
            "start",
            "goal",
            "T",
            "poses",
            "controls",
            "lcu_exact",
            "lcu_estimated",
            "ccu_exact",
            "collision_free",
            "success",
        )
        missing = [k for k in keys if k not in data]
        if missing:
            raise ValueError(f"plan is missing {', '.join(missing)}")
        return cls(
            planner=str(data["planner"]),
            start=data["start"],
            goal=data["goal"],
            T=data["T"],
            poses=data["poses"],
            controls=data["controls"],
            lcu_exact=data["lcu_exact"],
            lcu_estimated=data["lcu_estimated"],
            ccu_exact=data["ccu_exact"],
            collision_free=bool(data["collision_free"]),
            success=bool(data["success"]),
            reason=str(data.get("reason", "")),
            wall_time=float(data.get("wall_time", 0.0)),
            stats=dict(data.get("stats", {})),
        )

    def save(self, path: str | os.PathLike) -> None:
        """Write the plan as JSON (atomically)."""
        write_json_atomic(path, _KIND, _VERSION, self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike) -> Plan:
        """Read a plan written by :meth:`save`."""
        return cls.from_dict(read_json(path, _KIND, _VERSION))

    # ------------------------------------------------------------------ plotting
    def plot(
        self,
        ax: Axes | None = None,
        *,
        robot: Robot | None = None,
        workspace: Workspace | None = None,
        every: int = 8,
        color: str = "tab:red",
        label: str | None = None,
    ) -> Axes:
        """Draw the path (axle centre), the robot outline every ``every`` steps (when
        ``robot`` is given) and the workspace (when given). Creates a figure if ``ax`` is
        None. :returns: the axes."""
        from cuf_gym import plotting

        if ax is None:
            _, ax = plotting.new_figure()
        if workspace is not None:
            plotting.draw_workspace(ax, workspace)
        ax.plot(
            self.poses[:, 0],
            self.poses[:, 1],
            "-",
            color=color,
            lw=1.5,
            label=label or self.planner,
            zorder=6,
        )
        if robot is not None and self.steps:
            idx = sorted(set(range(0, self.steps + 1, max(1, every))) | {self.steps})
            plotting.draw_robot(ax, robot, self.poses[idx], color=color, linewidths=0.8, heading=False)
        ax.plot(*self.goal[:2], "x", color="k", ms=8, mew=2, zorder=7)
        ax.set_aspect("equal")
        return ax


def _floats(a: NDArray[np.float64]) -> list:
    """A float array as a JSON list, NaN as null (strict JSON)."""
    return [None if not math.isfinite(x) else x for x in a.tolist()]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def evaluate_controls(
    robot: Robot,
    workspace: Workspace,
    start: ArrayLike,
    goal: ArrayLike,
    controls: ArrayLike,
    T: float,
    *,
    planner: str,
    field: LCUField | None = None,
    parallel: bool = False,
    goal_tolerance: tuple[float, float] | None = None,
    stats: dict[str, Any] | None = None,
    wall_time: float = 0.0,
    reason: str = "",
    exact: bool = True,
) -> Plan:
    """Build a :class:`Plan` from ``controls`` ``(K, 2)``: integrate the exact arcs, check
    every step with the continuous sweep, compute exact LCU at the poses and exact CCU of
    every step (default options of :func:`cuf_gym.lcu.exact_ccu`), and the estimated LCU
    from ``field`` (NaN when None). ``parallel``: spread the exact computations over all
    cores (else one core).

    ``success`` is True only if ``reason`` is empty, the path is collision-free and (when
    ``goal_tolerance = (distance [unit], heading [rad])`` is given) the end pose is within it.
    ``exact=False`` skips the exact LCU and CCU (their arrays are NaN, and so are
    ``min_lcu_exact`` and ``min_ccu``; for real-time replanning): the sweep still decides
    ``collision_free``.
    """
    u = np.asarray(controls, dtype=np.float64).reshape(-1, 2)
    poses = rollout_controls(start, u, T)
    if len(u):
        hits = np.asarray(
            swept_collides(robot, workspace, poses[:-1], u[:, 0], u[:, 1], T, parallel=parallel)
        )
        collision_free = not bool(hits.any())
        v_r, v_l = vw_to_wheels(u[:, 0], u[:, 1], robot.wheelbase)
        if exact:
            ccu = np.asarray(exact_ccu(robot, workspace, poses[:-1], v_r, v_l, T, parallel=parallel))
        else:
            ccu = np.full(len(u), np.nan)
    else:
        hits = np.zeros(0, dtype=bool)
        collision_free = not bool(collides(robot, workspace, poses[0], parallel=parallel))
        ccu = np.zeros(0)
    # the LCU in the direction of travel: of the step that starts there (the end pose: the last step's)
    back = np.concatenate([u[:, 0] < 0, u[-1:, 0] < 0]) if len(u) else np.zeros(1, dtype=bool)
    lcu = np.full(len(poses), np.nan)
    lcu_est = np.full(len(poses), np.nan)
    for sel, sign in ((~back, 1), (back, -1)):
        if not sel.any():
            continue
        if exact or not len(u):
            lcu[sel] = np.asarray(exact_lcu(robot, workspace, poses[sel], float(sign), T, parallel=parallel))
        if field is not None:
            lcu_est[sel] = np.asarray(field(poses[sel], sign))
    plan = Plan(
        planner=planner,
        start=start,  # type: ignore[arg-type]  # __post_init__ converts it
        goal=goal,  # type: ignore[arg-type]
        T=T,
        poses=poses,
        controls=u,
        lcu_exact=lcu,
        lcu_estimated=lcu_est,
        ccu_exact=ccu,
        collision_free=collision_free,
        success=False,
        reason=reason,
        wall_time=wall_time,
        stats=dict(stats or {}),
    )
    if not reason:
        if not collision_free:
            first = int(np.argmax(hits))
            plan.reason = f"step {first} collides under the exact continuous sweep"
        elif goal_tolerance is not None:
            d, dth = plan.goal_error
            if d > goal_tolerance[0] + 1e-9 or dth > goal_tolerance[1] + 1e-9:
                plan.reason = f"end pose misses the goal tolerance (distance {d:.3g}, heading {dth:.3g} rad)"
    plan.success = not plan.reason
    return plan


class PlannerParams(Protocol):
    """The parameters that :func:`certify` reads from a planner."""

    @property
    def T(self) -> float:
        """Control period [s]."""
        ...

    @property
    def goal_distance(self) -> float:
        """Goal tolerance on position [unit]."""
        ...

    @property
    def goal_heading(self) -> float:
        """Goal tolerance on heading [rad]."""
        ...

    @property
    def parallel(self) -> bool:
        """Exact evaluations on all cores."""
        ...


class Planner(Protocol):
    """What :func:`certify` relies on: :class:`~agents.planning.CCUFPlanner` and
    :class:`~agents.planning.LCUFPlanner` satisfy it."""

    name: str
    robot: Robot
    workspace: Workspace

    @property
    def params(self) -> PlannerParams:
        """Period, goal tolerances and the ``parallel`` flag."""
        ...

    @property
    def field(self) -> LCUField | None:
        """The estimated field that fills ``lcu_estimated`` (None: NaN)."""
        ...

    def plan(self, start: ArrayLike, goal: ArrayLike) -> Plan:
        """Plan from ``start`` to ``goal`` (poses ``(x, y, theta)``)."""
        ...


def certify(
    planner: Planner,
    start: ArrayLike,
    goal: ArrayLike,
    controls: ArrayLike,
    stats: dict[str, Any],
    exact: bool = True,
) -> Plan:
    """The :class:`Plan` of a planner's controls: :func:`evaluate_controls` with the
    planner's robot, workspace, name, field and parameters (``T``, ``parallel``, goal
    tolerances); ``exact=False`` skips the exact margins."""
    p = planner.params
    return evaluate_controls(
        planner.robot, planner.workspace, start, goal, controls, p.T, planner=planner.name,
        field=planner.field, parallel=p.parallel, goal_tolerance=(p.goal_distance, p.goal_heading),
        stats=stats, exact=exact,
    )  # fmt: skip


def check_pose(robot: Robot, workspace: Workspace, q: ArrayLike, what: str) -> NDArray[np.float64]:
    """``q`` as a ``(3,)`` pose ``(x, y, theta)`` [unit, unit, rad] that a planner can
    start from or aim at, or a one-line error naming it (``what``: "start" or "goal"):
    ``TypeError`` when it is not numbers, ``ValueError`` when it is not of shape ``(3,)``,
    not finite or beyond :data:`~cuf_gym.geometry.MAX_COORDINATE`, outside the map (the
    bounding box :attr:`~cuf_gym.geometry.Workspace.bounds` of the segments; any position
    in an empty workspace), a pose where the robot touches a wall, or one where it is
    inside an obstacle (:meth:`~cuf_gym.geometry.Workspace.closed_side`)."""
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what} must be a pose (x, y, theta) of 3 numbers, got {q!r}") from exc
    if arr.shape != (3,):
        raise ValueError(
            f"{what} must be a pose (x, y, theta) of shape (3,), got shape {arr.shape}: {arr.tolist()}"
        )
    check_coordinates(arr, what)
    if len(workspace):
        x0, y0, x1, y1 = workspace.bounds
        if not (x0 <= arr[0] <= x1 and y0 <= arr[1] <= y1):
            raise ValueError(
                f"{what} {arr.tolist()} is outside the map (the walls span x in [{x0:g}, {x1:g}], "
                f"y in [{y0:g}, {y1:g}]); pick a {what} inside it"
            )
    if collides(robot, workspace, arr):
        raise ValueError(
            f"{what} {arr.tolist()} puts the robot on or into a wall; pick a collision-free {what}"
        )
    if workspace.closed_side(robot.footprint(arr)[:1])[0]:  # clear of the walls: one vertex tells
        raise ValueError(
            f"{what} {arr.tolist()} puts the robot inside an obstacle (on the closed side of the walls); "
            f"pick a {what} in free space"
        )
    return arr


def within_goal(q: NDArray[np.float64], goal: NDArray[np.float64], params: PlannerParams) -> bool:
    """Pose ``q`` ``(3,)`` is within the goal tolerances of ``params`` (distance [unit] and
    heading [rad]) of ``goal`` ``(3,)``."""
    return (
        math.hypot(q[0] - goal[0], q[1] - goal[1]) <= params.goal_distance
        and abs(wrap(float(q[2] - goal[2]))) <= params.goal_heading
    )


def failed_plan(
    planner: str,
    start: ArrayLike,
    goal: ArrayLike,
    T: float,
    reason: str,
    wall_time: float,
    stats: dict[str, Any],
) -> Plan:
    """A plan with no steps that says why none was found (its margins are 0)."""
    return Plan(
        planner=planner,
        start=start,  # type: ignore[arg-type]  # __post_init__ converts it
        goal=goal,  # type: ignore[arg-type]
        T=T,
        poses=np.asarray(start, dtype=np.float64).reshape(1, 3),
        controls=np.zeros((0, 2)),
        lcu_exact=np.zeros(1),
        lcu_estimated=np.zeros(1),
        ccu_exact=np.zeros(0),
        collision_free=False,
        success=False,
        reason=reason,
        wall_time=wall_time,
        stats=dict(stats),
    )
