"""LCUF-based motion planner: optimize the control history to maximize the minimum
estimated LCU along the path (seed chapters 3 and 5; docs/planners.md).

**Variables.** ``K`` controls ``(v_k, w_k)``, one per period ``T`` (``K`` fixed by the
initial guess). Each channel is a piecewise-linear function of the step index through
``knots`` evenly spaced knots, parametrized by its first value and the increments between
knots, so the bounds of L-BFGS-B on the increments (``|increment| <= a_max T * steps per
knot``) enforce the acceleration limits exactly; the controls are then clipped to
``v_min <= v <= v_max``, ``|w| <= w_max`` (clipping is 1-Lipschitz, so it keeps the
acceleration limits).

**Objective** (minimized)::

    J = -softmin_beta(LCU_est(q_0), ..., LCU_est(q_K))
        + goal_weight * |p_K - p_goal|^2 + heading_weight * wrap(theta_K - theta_goal)^2

with ``softmin_beta(l) = -log(sum exp(-beta l)) / beta`` (a smooth lower bound of the
minimum, within ``log(K + 1) / beta``), poses ``q_k`` integrated in closed form from the
controls, ``LCU_est`` the template field (forward, ``V = 1``, period ``T``). The gradient
is exact for the integration (adjoint through the closed-form arcs), uses the field's own
``(x, y)`` gradient and a forward difference in heading.

**Initial guess.** A :class:`Plan` (e.g. from :class:`CCUFPlanner`), a reference path
(sampled every ``v_init T``), controls, or by default the clearance-aware geodesic of
:mod:`agents.planning.guess` smoothed into a spline (``guess="straight"``: the straight
line to the goal). A path's controls come from a closed-loop pure pursuit of it and are
fitted by least squares; a first optimization phase tracks the guess's positions and
headings (so that the smoothed controls do not drift away from it), then the objective
above is optimized, keeping the best point whose rollout passes the exact sweep; while
the end pose misses the goal tolerance the terminal weights are multiplied by 4 and the
optimization resumed (``penalty_rounds`` times).

**Restarts.** An attempt that collides or misses the goal is followed by the next guess
(``restarts`` of them): the given ``init``, the geodesic, a wider geodesic, the CCUF
coarse plan. **Budgets**: iteration counts decide, so a call is reproducible;
``time_budget`` [s] only caps all attempts together (``stats["time_capped"]``). The exact
evaluation of the result (sweep, exact LCU and CCU) comes after it. :meth:`LCUFPlanner.replan`
re-optimizes a previous plan shifted by one period (real-time replanning).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from cuf_gym.geometry import Robot, Workspace, arc_delta, collides, integrate_arc, swept_collides, wrap_angle
from cuf_gym.lcu import LCUField
from cuf_gym.path import ReferencePath

from ._blas import single_blas_thread
from .ccuf import CCUFPlanner
from .guess import GeodesicGuess, clearance_geodesic
from .plan import Plan, certify, check_pose, failed_plan, rollout_controls, within_goal

__all__ = ["LCUFParams", "LCUFPlanner"]


@dataclass(frozen=True)
class LCUFParams:
    """Parameters of :class:`LCUFPlanner`.

    :param T: control period [s].
    :param knots: knots per control channel.
    :param v_min: lowest speed magnitude [unit/s] (> 0).
    :param beta: sharpness of the soft minimum [1 / LCU].
    :param goal_weight: terminal position penalty [1/unit^2].
    :param heading_weight: terminal heading penalty [1/rad^2].
    :param v_init: speed used to sample a reference path or the straight-line guess [unit/s].
    :param track_iterations: iterations of the tracking phase.
    :param max_iterations: iterations of the main phase (per penalty round).
    :param penalty_rounds: times the terminal weights may be multiplied by 4 when the end
        pose misses the goal tolerance (penalty continuation).
    :param time_budget: wall-time cap of all attempts [s] (the iteration counts decide).
    :param goal_distance: goal tolerance on position for ``success`` [unit].
    :param goal_heading: goal tolerance on heading [rad].
    :param theta_step: heading step of the forward difference of the field [rad].
    :param parallel: evaluate the exact margins on all cores.
    :param guess: the default initial guess, ``"geodesic"`` or ``"straight"``.
    :param restarts: further guesses tried when an attempt fails.
    :param ccuf_expansions: expansion budget of the CCUF fallback guess.
    :param geodesic: :class:`~agents.planning.guess.GeodesicGuess` of the geodesic guess.
    :param smooth_window: moving-average window of the geodesic before the spline [unit].
    :param track_heading: heading weight of the tracking phase, as a fraction of the
        robot's characteristic length (a lever arm).
    :param replan_track_iterations: tracking iterations of :meth:`LCUFPlanner.replan`.
    :param replan_iterations: main iterations of :meth:`LCUFPlanner.replan`.
    :param reverse: ``True``: keep the sign of every step's speed from the guess (backward
        motion) and give the CCUF fallback guess reverse edges; ``"auto"`` (default): keep
        the signs too, with a CCUF fallback that adds reverse edges only when its forward
        lattice has no way to the goal (so forward guesses stay forward); ``False``:
        forward motion only.
    """

    T: float = 0.5
    knots: int = 16
    v_min: float = 0.2
    beta: float = 20.0
    goal_weight: float = 0.05
    heading_weight: float = 2.0
    v_init: float = 1.0
    track_iterations: int = 300
    max_iterations: int = 150
    penalty_rounds: int = 3
    time_budget: float = 10.0
    goal_distance: float = 2.0
    goal_heading: float = math.pi / 8
    theta_step: float = 1e-3
    parallel: bool = False
    guess: Literal["geodesic", "straight"] = "geodesic"
    restarts: int = 2
    ccuf_expansions: int = 20_000
    geodesic: GeodesicGuess = GeodesicGuess()
    smooth_window: float = 4.0
    track_heading: float = 0.25
    replan_track_iterations: int = 20
    reverse: bool | Literal["auto"] = "auto"
    replan_iterations: int = 40

    def __post_init__(self) -> None:
        if self.knots < 2:
            raise ValueError(f"knots must be >= 2, got {self.knots}")
        for name in (
            "T",
            "v_min",
            "beta",
            "v_init",
            "time_budget",
            "goal_distance",
            "goal_heading",
            "theta_step",
        ):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.goal_weight < 0 or self.heading_weight < 0:
            raise ValueError("goal_weight and heading_weight must be >= 0")
        if self.track_iterations < 0 or self.max_iterations < 0 or self.penalty_rounds < 0:
            raise ValueError("iteration counts must be >= 0")
        if self.restarts < 0 or self.ccuf_expansions < 1 or not self.smooth_window >= 0:
            raise ValueError("need restarts >= 0, ccuf_expansions >= 1 and smooth_window >= 0")
        if self.reverse not in (True, False, "auto"):
            raise ValueError(f"reverse must be True, False or 'auto', got {self.reverse!r}")
        if self.guess not in ("geodesic", "straight"):
            raise ValueError(f"guess must be 'geodesic' or 'straight', got {self.guess!r}")


PoseLoss = Callable[[NDArray[np.float64]], tuple[float, NDArray[np.float64]]]


class LCUFPlanner:
    """Control-history optimization on the estimated LCU field (see the module docstring).

    :param robot: the robot (its velocity and acceleration limits bound the controls).
    :param workspace: the segments.
    :param params: :class:`LCUFParams`; keyword arguments override its fields.
    :param field: a prebuilt estimated field (``V = 1``, period ``T``).
    """

    name = "LCUF"

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        params: LCUFParams | None = None,
        field: LCUField | None = None,
        **overrides,
    ) -> None:
        self.robot = robot
        self.workspace = workspace
        self.params = replace(params or LCUFParams(), **overrides)
        if self.params.v_min > robot.v_max:
            raise ValueError("v_min exceeds the robot's v_max")
        self.field = field if field is not None else LCUField(robot, workspace, 1.0, self.params.T)

    # ------------------------------------------------------------------ public
    def plan(
        self, start: ArrayLike, goal: ArrayLike, init: Plan | ReferencePath | ArrayLike | None = None
    ) -> Plan:
        """Optimize from ``start`` to ``goal`` (poses ``(x, y, theta)`` [unit, unit, rad],
        world frame). ``init``: a :class:`Plan` from the same start, a
        :class:`ReferencePath`, controls ``(K, 2)`` [unit/s, rad/s] with ``K >= 2``, or
        None (the geodesic guess).

        A plan that misses the goal or collides comes back with ``success=False`` and the
        reason. Bad input raises before any optimization: a start or goal that is not a
        finite pose of shape ``(3,)``, lies outside the map or puts the robot on a wall
        (:func:`~agents.planning.plan.check_pose`), or a bad ``init``. A start already
        within the goal tolerance (e.g. ``start == goal``) gives a successful plan of zero
        steps."""
        t0 = time.perf_counter()
        p = self.params
        start = check_pose(self.robot, self.workspace, start, "start")
        goal = check_pose(self.robot, self.workspace, goal, "goal")
        if within_goal(start, goal, p):
            plan = certify(self, start, goal, np.zeros((0, 2)), {"steps": 0, "knots": p.knots})
            plan.wall_time = time.perf_counter() - t0
            return plan
        deadline = t0 + p.time_budget
        attempts: list[dict[str, Any]] = []
        best: tuple[tuple[int, float], NDArray[np.float64], dict[str, Any]] | None = None
        for label in self._attempt_labels(init)[: 1 + p.restarts]:
            if attempts and time.perf_counter() > deadline:
                break
            if label == "geodesic-wide" and any(a["guess"] == "geodesic" and a["no_guess"] for a in attempts):
                continue  # the same grid: no path there either
            stats, controls, why = self._attempt(label, start, goal, init, deadline)
            attempts.append(
                {
                    "guess": label,
                    "ok": not why,
                    "no_guess": controls is None,
                    "reason": why,
                    "time_s": stats["attempt_time_s"],
                }
            )
            if controls is None:
                continue
            end = rollout_controls(start, controls, p.T)[-1]
            rank = (0 if not why else 1 if "goal" in why else 2, math.hypot(*(end[:2] - goal[:2])))
            if best is None or rank < best[0]:
                best = (rank, controls, stats)
            if not why:
                break
        t1 = time.perf_counter()
        if best is None:
            stats = {"knots": p.knots, "attempts": attempts, "optimize_time_s": t1 - t0}
            why = "; ".join(f"{a['guess']}: {a['reason']}" for a in attempts)
            return failed_plan(self.name, start, goal, p.T, f"no initial guess: {why}", t1 - t0, stats)
        _, controls, stats = best
        stats.update(attempts=attempts, optimize_time_s=t1 - t0)
        plan = certify(self, start, goal, controls, stats)
        plan.wall_time = time.perf_counter() - t0
        plan.stats["evaluation_time_s"] = plan.wall_time - stats["optimize_time_s"]
        return plan

    def replan(
        self, previous: Plan, start: ArrayLike | None = None, *, shift: int = 1, exact: bool = False
    ) -> Plan:
        """Real-time replanning from a warm start: the ``previous`` plan (to the same goal)
        shifted by ``shift`` periods, re-optimized from ``start`` (default: the previous
        plan's pose after ``shift`` periods; e.g. the sensed pose) for ``replan_iterations``
        iterations after ``replan_track_iterations`` of tracking the previous poses.

        The result is verified with the exact continuous sweep; its exact LCU and CCU are
        computed only with ``exact=True`` (otherwise NaN: they cost more than the
        optimization). When the warm start fails (collides or misses the goal) and
        ``restarts > 0``, it plans afresh with :meth:`plan` (``stats["replan_fallback"]``
        says why)."""
        t0 = time.perf_counter()
        p = self.params
        if shift < 0:
            raise ValueError(f"shift must be >= 0, got {shift}")
        goal = previous.goal
        k = min(shift, previous.steps)
        start = check_pose(self.robot, self.workspace, previous.poses[k] if start is None else start, "start")
        stats: dict[str, Any] = {"guess": "warm", "knots": p.knots, "shift": k}
        u = previous.controls[k:]
        if within_goal(start, goal, p) or not len(u):
            return self._zero_or_fresh(start, goal, t0, stats, exact)
        if len(u) < 2:
            u = np.vstack([u, u[-1:]])
        ref = rollout_controls(previous.poses[k], u, p.T)
        stats["steps"] = len(u)
        with single_blas_thread():
            controls = self._optimize(
                start, goal, ref, u, t0 + p.time_budget, stats,
                track_iterations=p.replan_track_iterations, max_iterations=p.replan_iterations,
            )  # fmt: skip
        q = rollout_controls(start, controls, p.T)
        hits = np.asarray(
            swept_collides(self.robot, self.workspace, q[:-1], controls[:, 0], controls[:, 1], p.T)
        )
        why = "collides" if hits.any() else "" if within_goal(q[-1], goal, p) else "misses the goal"
        if why and p.restarts > 0:
            fresh = self.plan(start, goal)
            fresh.stats["replan_fallback"] = f"the warm start {why}"
            fresh.wall_time = time.perf_counter() - t0
            return fresh
        stats["optimize_time_s"] = time.perf_counter() - t0
        plan = certify(self, start, goal, controls, stats, exact=exact)
        plan.wall_time = time.perf_counter() - t0
        plan.stats["evaluation_time_s"] = plan.wall_time - stats["optimize_time_s"]
        return plan

    def _zero_or_fresh(self, start, goal, t0: float, stats: dict[str, Any], exact: bool) -> Plan:
        """A zero-step plan at the goal, or a fresh plan when the previous one is used up."""
        if within_goal(start, goal, self.params):
            plan = certify(self, start, goal, np.zeros((0, 2)), stats | {"steps": 0}, exact=exact)
            plan.wall_time = time.perf_counter() - t0
            return plan
        return self.plan(start, goal)

    def objective(self, goal: ArrayLike, controls: ArrayLike, start: ArrayLike) -> float:
        """The main objective ``J`` of ``controls`` ``(K, 2)`` from ``start`` (for tests)."""
        u = np.asarray(controls, dtype=np.float64).reshape(-1, 2)
        q = rollout_controls(start, u, self.params.T)
        return self._objective(np.asarray(goal, dtype=np.float64), dirs=_directions(u))(q)[0]

    # ------------------------------------------------------------------ internals
    def _attempt_labels(self, init) -> list[str]:
        """The initial guesses in the order they are tried (see :attr:`LCUFParams.restarts`)."""
        first = ["init"] if init is not None else ["straight"] if self.params.guess == "straight" else []
        return first + ["geodesic", "geodesic-wide", "ccuf"]

    def _attempt(
        self, label: str, start, goal, init, deadline: float
    ) -> tuple[dict[str, Any], NDArray[np.float64] | None, str]:
        """One optimization from the guess ``label``: its statistics, controls (None when
        no guess could be made) and why it fails ("" when its rollout is collision-free
        and ends within the goal tolerance)."""
        p = self.params
        t0 = time.perf_counter()
        knots = p.knots * (2 if label == "geodesic-wide" else 1)
        stats: dict[str, Any] = {"guess": label, "knots": knots}
        try:
            guess = init if label == "init" else _Guess(label, deadline)
            ref_poses, raw = self._initial_guess(start, goal, guess, stats)
        except _NoGuess as exc:
            stats["attempt_time_s"] = time.perf_counter() - t0
            return stats, None, str(exc)
        stats["steps"] = len(raw)
        stats["guess_time_s"] = time.perf_counter() - t0
        with single_blas_thread():
            controls = self._optimize(start, goal, ref_poses, raw, deadline, stats, knots)
        stats["attempt_time_s"] = time.perf_counter() - t0
        u = controls
        q = rollout_controls(start, u, p.T)
        hits = np.asarray(swept_collides(self.robot, self.workspace, q[:-1], u[:, 0], u[:, 1], p.T))
        if hits.any():
            return stats, controls, f"step {int(np.argmax(hits))} collides under the exact continuous sweep"
        if not within_goal(q[-1], goal, p):
            return stats, controls, "end pose misses the goal tolerance"
        return stats, controls, ""

    # ------------------------------------------------------------------ internals
    def _optimize(
        self,
        start: NDArray[np.float64],
        goal: NDArray[np.float64],
        ref_poses: NDArray[np.float64],
        raw: NDArray[np.float64],
        deadline: float,
        stats: dict[str, Any],
        knots: int | None = None,
        track_iterations: int | None = None,
        max_iterations: int | None = None,
    ) -> NDArray[np.float64]:
        """The two phases (tracking the guess's positions, then the objective with penalty
        continuation); ``deadline`` (``time.perf_counter`` [s]) only caps them (then
        ``stats["time_capped"]`` is True). Returns the controls ``(K, 2)`` and records the
        iteration counts in ``stats``. The main phase keeps the best point whose rollout
        passes the exact sweep, so a collision-free tracked guess is never lost."""
        p = self.params
        signs = np.where(raw[:, 0] < 0, -1.0, 1.0) if p.reverse is not False else None
        opt = _Optimizer(self, start, len(raw), deadline, knots or p.knots, signs)
        dirs = np.concatenate([opt.s, opt.s[-1:]]).astype(int)
        z = opt.fit(raw)
        stats["initial_min_lcu_estimated"] = self._min_lcu(start, opt.controls(z))
        ref_xy, ref_th = ref_poses[:, :2], np.unwrap(ref_poses[:, 2])
        lever2 = (p.track_heading * self.robot.characteristic_length) ** 2

        def track(q):
            d = q[:, :2] - ref_xy
            dth = wrap_angle(q[:, 2] - ref_th)
            grad = np.empty_like(q)
            grad[:, :2] = 2.0 * d / len(q)
            grad[:, 2] = 2.0 * lever2 * dth / len(q)
            return float((np.sum(d * d) + lever2 * np.sum(dth * dth)) / len(q)), grad

        t0 = time.perf_counter()
        n_track = p.track_iterations if track_iterations is None else track_iterations
        n_main = p.max_iterations if max_iterations is None else max_iterations
        z, it1 = opt.minimize(z, track, n_track)
        stats["track_time_s"] = time.perf_counter() - t0
        stats["tracked_min_lcu_estimated"] = self._min_lcu(start, opt.controls(z))
        stats["tracked_collision_free"] = opt.collision_free(z)
        scale, it2, rounds = 1.0, 0, 0
        while True:
            z, its = opt.minimize(z, self._objective(goal, scale, dirs), n_main, keep_feasible=True)
            it2 += its
            end = rollout_controls(start, opt.controls(z), p.T)[-1]
            if within_goal(end, goal, p) or rounds >= p.penalty_rounds or opt.capped:
                break
            scale *= 4.0
            rounds += 1
        stats.update(
            track_iterations=it1,
            iterations=it2,
            penalty_rounds=rounds,
            objective_evaluations=opt.evaluations,
            time_capped=opt.capped,
        )
        return opt.controls(z)

    def _min_lcu(self, start: NDArray[np.float64], controls: NDArray[np.float64]) -> float:
        """Minimum estimated LCU (in the direction of travel) along the rollout of ``controls``."""
        q = rollout_controls(start, controls, self.params.T)
        return float(np.min(_field_along(self.field, q, _directions(controls))[0]))

    def _objective(
        self, goal: NDArray[np.float64], scale: float = 1.0, dirs: NDArray[np.int64] | None = None
    ) -> PoseLoss:
        """``J`` of the poses; ``dirs`` ``(K + 1,)``: the direction of travel at every pose
        (+1 forward, -1 backward: the field's backward templates; default all forward)."""
        p = self.params
        field = self.field
        wp, wh = scale * p.goal_weight, scale * p.heading_weight

        def loss(q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
            lcu, gxy = _field_along(field, q, dirs)
            qp = q.copy()
            qp[:, 2] += p.theta_step
            gth = (_field_along(field, qp, dirs)[0] - lcu) / p.theta_step
            lo = float(lcu.min())
            e = np.exp(-p.beta * (lcu - lo))
            s = e.sum()
            softmin = lo - math.log(s) / p.beta
            wts = e / s
            grad = np.empty_like(q)
            grad[:, :2] = -wts[:, None] * gxy
            grad[:, 2] = -wts * gth
            dx, dy = q[-1, 0] - goal[0], q[-1, 1] - goal[1]
            dth = float(wrap_angle(q[-1, 2] - goal[2]))
            j = -softmin + wp * (dx * dx + dy * dy) + wh * dth * dth
            grad[-1, 0] += 2 * wp * dx
            grad[-1, 1] += 2 * wp * dy
            grad[-1, 2] += 2 * wh * dth
            return j, grad

        return loss

    def _initial_guess(
        self, start, goal, init, stats: dict[str, Any]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Reference poses ``(K + 1, 3)`` and raw controls ``(K, 2)`` of the guess."""
        p = self.params
        if isinstance(init, Plan):
            if init.steps < 2:
                raise ValueError(
                    f"init plan has {init.steps} steps, LCUF needs at least 2 "
                    f"(init.success={init.success}: {init.reason or 'no reason'}); pass another init or None"
                )
            if abs(init.T - p.T) > 1e-12:
                raise ValueError(
                    f"init plan has T = {init.T} s, the planner T = {p.T} s; plan both with one T"
                )
            gap = math.hypot(*(init.start[:2] - start[:2]))
            if gap > p.goal_distance:
                raise ValueError(
                    f"init plan starts at {init.start.tolist()}, {gap:.3g} unit from the start "
                    f"{start.tolist()}; plan the guess from the same start"
                )
            return init.poses, init.controls
        if isinstance(init, ReferencePath):
            poses = init.sample_every(p.v_init * p.T)
        elif isinstance(init, _Guess) and init.label == "straight":
            d = float(np.hypot(*(goal[:2] - start[:2])))
            k = max(2, math.ceil(d / (p.v_init * p.T)))
            a = np.linspace(0.0, 1.0, k + 1)[:, None]
            xy = start[:2] + a * (goal[:2] - start[:2])
            heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
            poses = np.column_stack([xy, np.full(k + 1, heading)])
        elif isinstance(init, _Guess) and init.label in ("geodesic", "geodesic-wide"):
            gp = p.geodesic
            if init.label == "geodesic-wide":
                gp = replace(gp, w_risk=4.0 * gp.w_risk if gp.w_risk > 0 else 1.0)
            xy, info = clearance_geodesic(self.robot, self.workspace, self.field, start, goal, params=gp)
            stats["geodesic"] = info
            if xy is None:
                raise _NoGuess(info["reason"])
            # the smoothest of these spline guesses whose poses are collision-free
            w = p.smooth_window
            for window, lead, every in ((w, 2.0, 2.0), (0.5 * w, 1.0, 2.0), (0.0, 0.5, 0.5)):
                poses = _smooth_path(xy, window, start, goal, lead, every).sample_every(p.v_init * p.T)
                if not np.any(collides(self.robot, self.workspace, poses)):
                    break
            info["smooth_window"] = window
        elif isinstance(init, _Guess) and init.label == "ccuf":
            ccuf = CCUFPlanner(
                self.robot, self.workspace, field=self.field, controls="coarse", T=p.T, reverse=p.reverse,
                goal_distance=p.goal_distance, goal_heading=p.goal_heading,
                max_expansions=p.ccuf_expansions, time_budget=max(1e-3, init.deadline - time.perf_counter()),
            )  # fmt: skip
            found = ccuf.plan(start, goal)
            stats["ccuf"] = {"success": found.success, "reason": found.reason, "steps": found.steps}
            if not found.success or found.steps < 2:
                raise _NoGuess(f"no CCUF plan ({found.reason})")
            return _extend_to_goal(found.poses, found.controls, goal, p)
        else:
            u = _guess_controls(init)
            return rollout_controls(start, u, p.T), u
        return poses, _pursuit_controls(start, poses, self.robot, p)


@dataclass(frozen=True)
class _Guess:
    """One of the planner's own initial guesses (as opposed to a user's ``init``)."""

    label: str
    deadline: float = math.inf


class _NoGuess(Exception):
    """No initial guess could be made (the plan fails with this reason)."""


def _smooth_path(
    xy: NDArray[np.float64], window: float, start: NDArray[np.float64], goal: NDArray[np.float64],
    lead: float = 2.0, every: float = 2.0, ds: float = 0.5,
) -> ReferencePath:  # fmt: skip
    """A spline through the polyline ``xy`` ``(P, 2)`` (from the start's position to the
    goal's) resampled every ``ds``, smoothed by a moving average over ``window`` [unit]
    (end points kept), that leaves the start along its heading and reaches the goal along
    its heading (a straight lead of ``lead`` [unit] at both ends), through waypoints
    ``every`` [unit] apart."""
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    xy = xy[keep]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    n = max(2, math.ceil(s[-1] / ds) + 1)
    t = np.linspace(0.0, s[-1], n)
    pts = np.column_stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])])
    half = int(round(0.5 * window / ds))
    if half > 0 and n > 2:
        pad = np.vstack([np.repeat(pts[:1], half, 0), pts, np.repeat(pts[-1:], half, 0)])
        kernel = np.ones(2 * half + 1) / (2 * half + 1)
        pts = np.column_stack([np.convolve(pad[:, i], kernel, mode="valid") for i in range(2)])
    lead = min(lead, 0.25 * s[-1])
    ahead = start[:2] + lead * np.array([math.cos(start[2]), math.sin(start[2])])
    behind = goal[:2] - lead * np.array([math.cos(goal[2]), math.sin(goal[2])])
    far = (np.hypot(*(pts - start[:2]).T) > 2 * lead) & (np.hypot(*(pts - goal[:2]).T) > 2 * lead)
    mid = pts[far][:: max(1, int(round(every / ds)))]
    way = np.vstack([start[:2], ahead, mid, behind, goal[:2]])
    keep = np.concatenate([[True], np.hypot(*np.diff(way, axis=0).T) > 1e-6])
    return ReferencePath.from_waypoints(way[keep])


def _pursuit_controls(
    start: NDArray[np.float64], poses: NDArray[np.float64], robot: Robot, p: LCUFParams
) -> NDArray[np.float64]:
    """Controls ``(K, 2)`` that follow the reference ``poses`` ``(K + 1, 3)`` from ``start``
    in closed loop (pure pursuit of the pose ``lookahead`` periods ahead; the speed that
    reaches the next reference position along the heading), within the speed and turn
    rate limits: a guess that stays near the reference where open-loop differences of its
    poses drift away."""
    k_all = len(poses) - 1
    out = np.empty((k_all, 2))
    q = np.asarray(start, dtype=np.float64).copy()
    look = 4
    for k in range(k_all):
        c, s_ = math.cos(q[2]), math.sin(q[2])
        ex, ey = poses[k + 1, 0] - q[0], poses[k + 1, 1] - q[1]
        v = min(max((ex * c + ey * s_) / p.T, p.v_min), robot.v_max)
        tx, ty = poses[min(k + look, k_all), :2] - q[:2]
        lx, ly = tx * c + ty * s_, -tx * s_ + ty * c  # target in the body frame
        d2 = lx * lx + ly * ly
        w = 2.0 * v * ly / d2 if d2 > 1e-12 else 0.0
        w = min(max(w, -robot.w_max), robot.w_max)
        out[k] = v, w
        q = integrate_arc(q, v, w, p.T)
    return out


def _guess_controls(init: object) -> NDArray[np.float64]:
    """``init`` as initial controls ``(K, 2)`` [unit/s, rad/s], ``K >= 2``, finite, or a
    one-line ``TypeError``/``ValueError`` that names it."""
    try:
        u = np.asarray(init, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            "init must be a Plan, a ReferencePath, controls of shape (K, 2) or None, "
            f"got {type(init).__name__}"
        ) from exc
    if u.ndim != 2 or u.shape[1] != 2 or len(u) < 2:
        raise ValueError(
            f"init controls must have shape (K, 2) with K >= 2 as (v, w) rows, got shape {u.shape}"
        )
    if not np.all(np.isfinite(u)):
        k = int(np.argmax(~np.isfinite(u).all(axis=1)))
        raise ValueError(f"init control {k} = {u[k].tolist()} is not finite; pass finite (v, w) rows")
    return u


class _Optimizer:
    """The knot parametrization, the closed-form rollout and its adjoint gradient."""

    def __init__(
        self,
        planner: LCUFPlanner,
        start: NDArray[np.float64],
        steps: int,
        deadline: float = math.inf,
        knots: int | None = None,
        signs: NDArray[np.float64] | None = None,
    ) -> None:
        p, r = planner.params, planner.robot
        self.s = np.ones(steps) if signs is None else np.asarray(signs, dtype=np.float64)
        self.robot, self.workspace = r, planner.workspace
        self.deadline = deadline
        self.capped = False
        self.T = p.T
        self.start = start
        self.K = steps
        n = min(knots or p.knots, steps)
        self.n = n
        knots_at = np.linspace(0.0, steps - 1, n)
        spacing = knots_at[1] - knots_at[0] if n > 1 else 1.0
        # M: (K, n) linear interpolation between knots; C: first value + cumulative increments.
        m = np.zeros((steps, n))
        k = np.arange(steps, dtype=np.float64)
        i = np.clip(np.searchsorted(knots_at, k, side="right") - 1, 0, n - 2)
        frac = (k - knots_at[i]) / spacing
        m[np.arange(steps), i] = 1.0 - frac
        m[np.arange(steps), i + 1] = frac
        self.L = m @ np.tril(np.ones((n, n)))
        dv, dw = r.a_max * p.T * spacing, r.alpha_max * p.T * spacing
        self.lo = np.array([p.v_min, -r.w_max])
        self.hi = np.array([r.v_max, r.w_max])
        self.bounds = (
            [(p.v_min, r.v_max)] + [(-dv, dv)] * (n - 1) + [(-r.w_max, r.w_max)] + [(-dw, dw)] * (n - 1)
        )
        self.evaluations = 0

    def raw(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.column_stack([self.L @ z[: self.n], self.L @ z[self.n :]])

    def controls(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Controls ``(K, 2)``: the speed channel is the magnitude, times each step's sign."""
        u = np.clip(self.raw(z), self.lo, self.hi)
        u[:, 0] *= self.s
        return u

    def fit(self, raw: NDArray[np.float64]) -> NDArray[np.float64]:
        """Knot parameters whose controls best fit ``raw`` ``(K, 2)`` (least squares), within bounds."""
        target = np.column_stack([np.abs(raw[:, 0]), raw[:, 1]])
        coef, *_ = np.linalg.lstsq(self.L, np.clip(target, self.lo, self.hi), rcond=None)
        z = np.concatenate([coef[:, 0], coef[:, 1]])
        b = np.array(self.bounds)
        return np.clip(z, b[:, 0], b[:, 1])

    def value_and_grad(self, z: NDArray[np.float64], loss: PoseLoss) -> tuple[float, NDArray[np.float64]]:
        self.evaluations += 1
        raw = self.raw(z)
        u = np.clip(raw, self.lo, self.hi)
        u[:, 0] *= self.s
        q = _rollout(self.start, u, self.T)
        j, dq = loss(q)
        du = _adjoint(q, u, self.T, dq)
        du[:, 0] *= self.s
        du[(raw < self.lo) | (raw > self.hi)] = 0.0
        grad = np.concatenate([self.L.T @ du[:, 0], self.L.T @ du[:, 1]])
        return j, grad

    def collision_free(self, z: NDArray[np.float64]) -> bool:
        """The rollout of ``z`` passes the exact continuous sweep."""
        u = self.controls(z)
        q = _rollout(self.start, u, self.T)
        return not bool(np.any(swept_collides(self.robot, self.workspace, q[:-1], u[:, 0], u[:, 1], self.T)))

    def minimize(
        self, z, loss: PoseLoss, iterations: int, keep_feasible: bool = False
    ) -> tuple[NDArray[np.float64], int]:
        """L-BFGS-B from ``z`` for at most ``iterations`` iterations (or until the time
        cap). Returns the best point seen (with ``keep_feasible``, the best whose rollout
        is collision-free, when ``z`` is) and the iteration count."""
        if iterations == 0 or self.capped or time.perf_counter() > self.deadline:
            self.capped = self.capped or iterations > 0
            return z, 0
        best = {"j": math.inf, "z": z}
        feasible = keep_feasible and self.collision_free(z)
        count = [0]

        def fun(x):
            j, g = self.value_and_grad(x, loss)
            if j < best["j"] and (not feasible or self.collision_free(x)):
                best.update(j=j, z=x.copy())
            return j, g

        def callback(intermediate_result):
            count[0] += 1
            if time.perf_counter() > self.deadline:
                self.capped = True
                raise StopIteration

        minimize(
            fun,
            z,
            jac=True,
            method="L-BFGS-B",
            bounds=self.bounds,
            callback=callback,
            options={"maxiter": iterations, "maxfun": 4 * iterations + 20},
        )
        return best["z"], count[0]


def _extend_to_goal(
    poses: NDArray[np.float64], controls: NDArray[np.float64], goal: NDArray[np.float64], p: LCUFParams
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A lattice plan that ends within the goal tolerance but not at the goal (CCUF stops
    at the edge of its goal disc), continued straight to the goal position at
    ``v_init`` in the direction of its last step: the optimizer keeps the number of steps,
    so it needs room to end inside the tolerance."""
    end = poses[-1]
    d = math.hypot(goal[0] - end[0], goal[1] - end[1])
    if d <= 0.25 * p.goal_distance:
        return poses, controls
    n = math.ceil(d / (p.v_init * p.T))
    sign = -1.0 if controls[-1, 0] < 0 else 1.0
    more = np.tile([sign * d / (n * p.T), 0.0], (n, 1))
    u = np.vstack([controls, more])
    return rollout_controls(poses[0], u, p.T), u


def _directions(controls: NDArray[np.float64]) -> NDArray[np.int64]:
    """Direction of travel ``(K + 1,)`` at the poses of ``controls`` ``(K, 2)``: the sign of
    the step from each pose (forward for ``v >= 0``), the end pose the last step's."""
    d = np.where(np.asarray(controls)[:, 0] < 0, -1, 1)
    return np.concatenate([d, d[-1:]]) if len(d) else np.ones(1, dtype=np.int64)


def _field_along(
    field: LCUField, q: NDArray[np.float64], dirs: NDArray[np.int64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Estimated LCU ``(K + 1,)`` and its ``(x, y)`` gradient at poses ``q`` in the
    directions ``dirs`` (None: forward)."""
    if dirs is None or np.all(dirs > 0):
        return field.evaluate(q)
    lcu, grad = np.empty(len(q)), np.empty((len(q), 2))
    for sign in (1, -1):
        sel = dirs == sign
        if sel.any():
            lcu[sel], grad[sel] = field.evaluate(q[sel], sign)
    return lcu, grad


def _rollout(start: NDArray[np.float64], u: NDArray[np.float64], T: float) -> NDArray[np.float64]:
    """Vectorized :func:`rollout_controls` (prefix sums of the closed-form arcs of
    :func:`~cuf_gym.geometry.arc_delta`; equal up to rounding). The heading change of a
    period, ``2 (w T / 2)``, is exactly ``w T``, so the headings come first."""
    v, w = u[:, 0], u[:, 1]
    q = np.empty((len(u) + 1, 3))
    q[0] = start
    q[1:, 2] = start[2] + np.cumsum(w * T)
    dx, dy, _ = arc_delta(q[:-1, 2], v, w, T)
    q[1:, 0] = start[0] + np.cumsum(dx)
    q[1:, 1] = start[1] + np.cumsum(dy)
    return q


def _adjoint(
    q: NDArray[np.float64], u: NDArray[np.float64], T: float, dq: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``dJ/du`` ``(K, 2)`` from ``dJ/dq`` ``(K + 1, 3)`` through the closed-form arcs
    ``x' = x + c cos(m)``, ``y' = y + c sin(m)``, ``theta' = theta + w T`` with
    ``h = w T / 2``, ``m = theta + h``, ``c = v T sin(h) / h``."""
    v, w = u[:, 0], u[:, 1]
    h = 0.5 * w * T
    small = np.abs(h) < 1e-6
    hs = np.where(small, 1.0, h)
    sc = np.where(small, 1.0 - h * h / 6.0, np.sin(hs) / hs)
    dsc = np.where(small, -h / 3.0, (hs * np.cos(hs) - np.sin(hs)) / (hs * hs))
    mid = q[:-1, 2] + h
    cm, sm = np.cos(mid), np.sin(mid)
    c = v * T * sc
    dc_dw = v * T * dsc * 0.5 * T
    # partial derivatives of the step map
    fx_th, fy_th = -c * sm, c * cm
    fx_v, fy_v = T * sc * cm, T * sc * sm
    fx_w, fy_w = dc_dw * cm - c * sm * 0.5 * T, dc_dw * sm + c * cm * 0.5 * T
    # Adjoints of q_{k+1}: x and y carry over unchanged (reverse cumulative sums of dJ/dq);
    # theta adds the lever arms of the later steps.
    lx = np.cumsum(dq[:0:-1, 0])[::-1]  # lx[k] = sum_{j > k} dJ/dx_j
    ly = np.cumsum(dq[:0:-1, 1])[::-1]
    arm = lx * fx_th + ly * fy_th  # theta_k -> x_{k+1}, y_{k+1}
    lt = np.cumsum(dq[:0:-1, 2] + np.concatenate([[0.0], arm[:0:-1]]))[::-1]
    out = np.empty_like(u)
    out[:, 0] = lx * fx_v + ly * fy_v
    out[:, 1] = lx * fx_w + ly * fy_w + lt * T
    return out
