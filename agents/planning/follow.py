"""Plan once, then follow the plan robustly (docs/planners.md, then docs/following.md): an agent for
``cuf_gym/Navigation-v1``.

At the first :meth:`~PlanThenFollow.act` of an episode the agent plans from the sensed
pose to the env's goal with :class:`LCUFPlanner` (by default), :class:`CCUFPlanner` or both
(LCUF initialized from the CCUF plan), turns the plan's poses into a reference path (a cubic
spline through them, extended by ``extension`` units along the goal heading so that the
follower drives through the goal region instead of stopping short) and from then on acts
as :class:`~agents.robust_follower.RobustFollower` (Algorithm 6.2) on that path. If
planning fails (or the sensed start is one the planners refuse: in a wall, off the map),
it follows the scenario's own reference path and says so in :attr:`~PlanThenFollow.plan`
(``success=False`` and the reason); a start already within the goal tolerance (a plan of
zero steps) follows the scenario's path too.

Either path ends at the goal (the scenario's goal is its path's end), so the agent always
follows it forward, whatever direction of motion the env's task carries: a Navigation env
with ``starts="random"`` keeps the drawn start's direction (``-1`` for a ``"backward"``
start), which the env itself ignores; followed backward, the plan would take the robot
away from the goal, to its own start.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from cuf_gym.envs.task import Task
from cuf_gym.path import ReferencePath
from cuf_gym.scenarios import Scenario

from ..robust_follower import RobustFollower, RobustFollowerParams
from .ccuf import CCUFParams, CCUFPlanner
from .lcuf import LCUFParams, LCUFPlanner
from .plan import Plan, failed_plan

__all__ = ["PlanThenFollow"]


class PlanThenFollow(RobustFollower):
    """Plan with the CCUF/LCUF planners at the episode's first step, then follow.

    :param env: a ``cuf_gym`` environment with a goal (``Navigation-v1``).
    :param params: :class:`RobustFollowerParams` of the follower.
    :param planner: ``"lcuf"`` (default: LCUF from the start and goal alone, with its
        clearance-aware initial guess and restarts; its result depends on iteration
        counts, not on the machine's speed), ``"ccuf"`` (the CCUF lattice search, whose
        time budget is wall time), or ``"ccuf+lcuf"`` (LCUF initialized from the CCUF
        plan, keeping the CCUF plan when LCUF fails). On 27 held-out corridor episodes
        from random starts (``benchmarks/navigation_bench.py``, docs/planners.md) LCUF
        planned from every start and CCUF from 23, every plan was followed to the goal,
        and LCUF's plans kept larger margins (median minimum exact LCU 1.67 against 1.46).
    :param ccuf: :class:`CCUFParams` of the CCUF planner (default: goal tolerances 1 unit
        and 0.25 rad, forward motion only, since the follower drives in one direction
        per episode).
    :param lcuf: :class:`LCUFParams` of the LCUF planner (the same defaults).
    :param extension: length of the straight extension past the plan's end [unit].
    :raises ValueError: ``params.direction`` is ``-1`` (the followed path runs from the
        robot to the goal: it is driven forward).

    State: :attr:`plan` (the :class:`Plan` of this episode, None before the first act),
    :attr:`path` (the followed reference path).
    """

    name = "PlanThenFollow"

    def __init__(
        self,
        env: gym.Env | None = None,
        params: RobustFollowerParams | None = None,
        *,
        planner: Literal["lcuf", "ccuf", "ccuf+lcuf"] = "lcuf",
        ccuf: CCUFParams | None = None,
        lcuf: LCUFParams | None = None,
        extension: float = 3.0,
        **overrides: Any,
    ) -> None:
        if planner not in ("lcuf", "ccuf", "ccuf+lcuf"):
            raise ValueError(f"planner must be 'lcuf', 'ccuf' or 'ccuf+lcuf', got {planner!r}")
        if not (math.isfinite(extension) and extension >= 0):
            raise ValueError(f"extension must be a non-negative length [unit], got {extension}")
        self.planner = planner
        # forward plans: the follower drives one direction per episode (no cusps)
        self.ccuf_params = ccuf or CCUFParams(goal_distance=1.0, goal_heading=0.25, reverse=False)
        self.lcuf_params = lcuf or LCUFParams(goal_distance=1.0, goal_heading=0.25, reverse=False)
        self.extension = float(extension)
        self.plan: Plan | None = None
        self.path: ReferencePath | None = None
        self._scenario: Scenario | None = None
        super().__init__(env, params, **overrides)
        if self.given_params.direction == -1:
            raise ValueError(
                "params.direction must be +1 or None: PlanThenFollow drives its path forward, to the goal"
            )

    def _prepare(self, params: RobustFollowerParams, task: Task) -> RobustFollowerParams:
        """The follower's parameters for ``task``, forward along the path (module docstring)."""
        return super()._prepare(replace(params, direction=1), task)

    def reset(self, seed: int | None = None, task: Task | None = None) -> None:
        super().reset(seed, task)
        self.plan = None
        self.path = None
        self._scenario = None

    @property
    def scenario(self) -> Scenario:
        """The task's scenario with the planned path as its reference path (after planning)."""
        return self._scenario if self._scenario is not None else self.task.scenario

    def act(self, observation: Any) -> NDArray[np.float32]:
        if self.plan is None:
            self._make_plan(self.sensed_pose(observation))
        return super().act(observation)

    # ------------------------------------------------------------------ planning
    def _make_plan(self, start: NDArray[np.float64]) -> None:
        env_scenario = self.task.scenario
        goal = np.asarray(self.task.goal, dtype=np.float64)
        robot, ws, field = self.robot, env_scenario.workspace, self.field
        plan: Plan
        try:
            if self.planner == "lcuf":
                plan = LCUFPlanner(robot, ws, self.lcuf_params, field=field).plan(start, goal)
            else:
                plan = CCUFPlanner(robot, ws, self.ccuf_params, field=field).plan(start, goal)
                if self.planner == "ccuf+lcuf" and plan.success:
                    refined = LCUFPlanner(robot, ws, self.lcuf_params, field=field).plan(
                        start, goal, init=plan
                    )
                    plan = refined if refined.success else plan
        except ValueError as exc:  # the sensed start is in a wall or off the map
            plan = failed_plan(self.planner, start, goal, self.T, f"not planned: {exc}", 0.0, {})
        self.plan = plan
        if plan.success and len(plan.poses) >= 2:
            self.path = self._path_of(plan, goal)
            self._scenario = replace(env_scenario, path=self.path)
        else:
            self.path = env_scenario.path
            self._scenario = env_scenario

    def _path_of(self, plan: Plan, goal: NDArray[np.float64]) -> ReferencePath:
        """Spline through the plan's positions, then straight on along the goal heading."""
        xy = plan.poses[:, :2]
        keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-6])
        xy = xy[keep]
        if self.extension > 0:
            heading = goal[2]
            tail = xy[-1] + np.outer(
                np.linspace(0.5, 1.0, 2) * self.extension, [math.cos(heading), math.sin(heading)]
            )
            xy = np.vstack([xy, tail])
        return ReferencePath.from_waypoints(xy)
