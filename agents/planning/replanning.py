"""Plan, follow, and replan as it goes (docs/planners.md, Real-time replanning): an agent for
``cuf_gym/Navigation-v1``.

:class:`ReplanningFollower` plans at the episode's first step as
:class:`~agents.planning.follow.PlanThenFollow` does, follows the plan with the verified
robust follower, and every ``replan_every`` periods while following re-optimizes the plan
from the sensed pose with :meth:`LCUFPlanner.replan <agents.planning.lcuf.LCUFPlanner.replan>`
(a warm start: the current plan from the pose nearest the robot on). A replan that
collides or misses the goal is dropped and the current path kept; a successful one
becomes the followed path, so the path starts where the robot is and the follower's
errors restart near zero. Replanning waits while the follower recovers (its turning and
stabilizing modes steer to a point of the current path).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from cuf_gym.envs.task import Task

from ..robust_follower import Mode, RobustFollowerParams
from .ccuf import CCUFParams
from .follow import PlanThenFollow
from .lcuf import LCUFParams, LCUFPlanner

__all__ = ["ReplanningFollower"]


class ReplanningFollower(PlanThenFollow):
    """:class:`PlanThenFollow` that replans from the sensed pose every ``replan_every``
    periods with LCUF's warm start.

    :param env: a ``cuf_gym`` environment with a goal (``Navigation-v1``).
    :param params: :class:`RobustFollowerParams` of the follower.
    :param planner: the first plan's planner, as :class:`PlanThenFollow` (default ``"lcuf"``).
    :param ccuf: :class:`CCUFParams` of the CCUF planner.
    :param lcuf: :class:`LCUFParams` of the LCUF planner; replanning uses them with
        ``restarts=0`` (a failed warm start keeps the current path instead of planning
        afresh, which costs seconds).
    :param replan_every: periods between replans (default 10, 5 s at ``T = 0.5``); >= 1.
    :param extension: length of the straight extension past the plan's end [unit].

    State (besides :class:`PlanThenFollow`'s): :attr:`replans` (warm starts tried this
    episode), :attr:`replans_kept` (those that became the followed path) and
    :attr:`replan_seconds` (their total wall time [s]).
    """

    name = "ReplanningFollower"

    def __init__(
        self,
        env: gym.Env | None = None,
        params: RobustFollowerParams | None = None,
        *,
        planner: Literal["lcuf", "ccuf", "ccuf+lcuf"] = "lcuf",
        ccuf: CCUFParams | None = None,
        lcuf: LCUFParams | None = None,
        replan_every: int = 10,
        extension: float = 3.0,
        **overrides: Any,
    ) -> None:
        if not (isinstance(replan_every, int | np.integer) and replan_every >= 1):
            raise ValueError(f"replan_every must be an integer >= 1 [periods], got {replan_every!r}")
        self.replan_every = int(replan_every)
        super().__init__(env, params, planner=planner, ccuf=ccuf, lcuf=lcuf, extension=extension, **overrides)

    def reset(self, seed: int | None = None, task: Task | None = None) -> None:
        super().reset(seed, task)
        self.replans = self.replans_kept = 0
        self.replan_seconds = 0.0
        self._since_plan = 0
        self._replanner: LCUFPlanner | None = None

    def act(self, observation: Any) -> NDArray[np.float32]:
        if self.plan is not None:
            self._since_plan += 1
            if self._since_plan >= self.replan_every and self.mode is Mode.FOLLOWING:
                self._replan(self.sensed_pose(observation))
        return super().act(observation)

    def _replan(self, q: NDArray[np.float64]) -> None:
        """Warm-start LCUF from the sensed pose ``q``; keep the result if it succeeds."""
        plan = self.plan
        self._since_plan = 0
        if plan is None or not plan.success or plan.steps < 1:
            return
        if self._replanner is None:
            params = replace(self.lcuf_params, restarts=0)
            self._replanner = LCUFPlanner(self.robot, self.task.scenario.workspace, params, field=self.field)
        # the plan's pose nearest the robot (the plan's time runs ahead of or behind the robot's)
        shift = int(np.argmin(np.hypot(*(plan.poses[:, :2] - q[:2]).T)))
        t0 = time.perf_counter()
        try:
            new = self._replanner.replan(plan, q, shift=shift)
        except ValueError:  # the sensed pose is in a wall or off the map: keep the path
            new = None
        self.replans += 1
        self.replan_seconds += time.perf_counter() - t0
        if new is None or not new.success or len(new.poses) < 2:
            return
        goal = np.asarray(self.task.goal, dtype=np.float64)
        self.plan = new
        self.path = self._path_of(new, goal)
        self._scenario = replace(self.task.scenario, path=self.path)
        self._s_hint = None  # a new path: project afresh
        self.replans_kept += 1

    @property
    def replan_rate(self) -> float:
        """Fraction of this episode's replans that were kept (NaN before the first)."""
        return self.replans_kept / self.replans if self.replans else math.nan
