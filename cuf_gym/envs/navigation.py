"""Goal reaching under control and sensing uncertainty (the planning problem of seed
chapters 3-5, docs/planners.md, as a closed-loop task)."""

from __future__ import annotations

import math
from typing import Any, Literal

from ..arguments import vector
from ..geometry.collision import collides
from ..geometry.kinematics import wrap
from .base import RobotEnv

__all__ = ["NavigationEnv"]


class NavigationEnv(RobotEnv):
    r"""
    ## Description

    The robot of :class:`~cuf_gym.envs.path_following.PathFollowingEnv`, with the same
    dynamics, noise and Pymunk simulation, must reach a goal **pose** of the scenario
    (``general``: ``(26, 4, 0.016)``) without a reference path: the observation gives
    the goal relative to the robot instead of path errors. This is the closed-loop
    version of the planning problem of the seed (docs/planners.md): reach the goal while keeping
    the control uncertainty the robot can tolerate (the LCU in the observation) high.

    ## Action Space

    As PathFollowing: ``Box(-1, 1, (2,), float32)`` mapped to ``(v, w) = (a0 v_max,
    a1 w_max)`` (or wheel speeds with ``action_mode="wheels"``), then limited to
    ``|dv| <= a_max T``, ``|dw| <= alpha_max T`` relative to the previous command.

    ## Observation Space

    A flat ``Box`` (float32), shape ``(20,)`` with the defaults (``(19,)`` in ``-v0``,
    without 18; or a ``Dict`` with
    ``dict_obs=True``), all at the **observed** pose; ``d`` is the distance to the goal
    and ``b`` the goal bearing in the robot frame:

    | Num   | Observation                                   | Unit   | Min | Max |
    |-------|-----------------------------------------------|--------|-----|-----|
    | 0-1   | ``x``, ``y`` normalized by the workspace bounds | -    | -1  | 1   |
    | 2-3   | ``cos theta``, ``sin theta``                  | -      | -1  | 1   |
    | 4-5   | ``v / v_max``, ``w / w_max`` (command)        | -      | -1  | 1   |
    | 6     | ``d / (d + l_c)``, goal distance              | unit   | 0   | 1   |
    | 7-8   | ``cos b``, ``sin b``, goal bearing            | rad    | -1  | 1   |
    | 9-10  | ``cos``, ``sin`` of ``theta - theta_goal``    | rad    | -1  | 1   |
    | 11-17 | LCU part (as PathFollowing 11-17)             | -      | see | PF  |
    | 18    | ``cu_robot``, the wheel-speed noise bound     | -      | 0   | 1   |
    | 19    | time left ``/ time_limit``                    | s      | 0   | 1   |
    | 20... | ``n_rays`` lidar ranges ``/ lidar_range``     | unit   | 0   | 1   |

    ``obs_mode``: ``"full"``, ``"no_lcu"``, ``"policy"``, ``"policy_no_lcu"`` (as
    PathFollowing, without ``lcu_ahead``: there is no path to follow) or a tuple from
    ``("pose", "velocity", "goal", "lcu", "lcu_robot", "noise", "time", "lidar")``.

    ## Rewards

    Weighted terms of :class:`RewardWeights` from the true pose (each in
    ``info["reward_<name>"]``): ``progress`` ``(d_prev - d) / (v_max T)``; ``lateral``
    ``-d / D`` (``D`` the workspace diagonal); ``heading`` ``-|theta - theta_goal| / pi
    * max(0, 1 - d / l_c)`` (only near the goal); ``time``, ``effort``, ``smoothness``,
    ``success`` as PathFollowing; ``collision`` minus the start's goal distance over
    ``v_max T`` (the progress of a whole episode). ``info`` carries the same keys as
    PathFollowing (``s``, ``y_e``, ``theta_e`` against the scenario's path, for
    diagnostics only; ``lcu_true`` in the direction of the commanded ``v``, forward
    when ``v = 0``) plus ``goal_distance`` and ``goal_heading_error``.

    ## Starting State

    The scenario's ``start`` (or a random one with ``starts="random"``), command
    ``(0, 0)``; ``reset(options=...)`` takes ``start`` (pose or start name), ``command``
    and ``goal`` (a pose, default the scenario's ``goal``, or a drawn one with
    ``goals="random"``; a goal in collision or outside the workspace bounds raises
    ``ValueError``). A drawn goal lies on the scenario's reference path (so it is free and
    reachable), at an arc length drawn uniformly among those at least
    :attr:`MIN_GOAL_SEPARATION` from the start's projection, ahead or behind, heading along
    the path from the start towards it.

    ## Episode End

    Termination: collision, or the goal reached (``d <= tolerance.distance`` = 1.5 unit
    and ``|theta - theta_goal| <= tolerance.heading`` = 0.3 rad). Truncation: the time
    limit (default ``4 length / v_max + 60`` s with the scenario's path length), the only
    one. Stepping after the end without ``reset()`` raises ``RuntimeError``.

    ## Arguments

    As PathFollowing (``direction`` is ignored), and:

    - ``goals``: ``"scenario"`` (default: the scenario's goal) or ``"random"`` (a goal drawn
      at every reset from the env's generator, see Starting State: the training
      distribution of the navigation policies).

    >>> import gymnasium as gym
    >>> import cuf_gym
    >>> env = gym.make("cuf_gym/Navigation-v1", scenario="general", sensor_noise=0.0)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (20,)

    ## Version History

    - v1: the presets gain the part ``noise`` (``cu_robot``); ``"policy"`` sees the field's
      gradient in the robot frame (``lcu_robot``). Dynamics, rewards and ``info`` are those
      of v0, whose presets stay available as ``Navigation-v0``.
    - v0: initial version. A collision is touching; before the ``safety_buffer`` argument the
      robot collided within 0.2 unit of a wall (that distance is now a near miss, a cost in
      ``info``).
    """

    TASK_PART = "goal"
    TASK_OPTIONS = frozenset({"goal"})
    TASK_INFO_KEYS = ("goal_distance", "goal_heading_error")
    #: Smallest arc length [unit] between the start's projection and a drawn goal.
    MIN_GOAL_SEPARATION = 15.0
    #: Draws of a goal before falling back to the scenario's.
    GOAL_DRAWS = 20

    def __init__(self, *args: Any, goals: Literal["scenario", "random"] = "scenario", **kwargs: Any) -> None:
        if goals not in ("scenario", "random"):
            raise ValueError(f"goals must be 'scenario' or 'random', got {goals!r}")
        #: Where an episode's goal comes from when ``reset`` is not given one.
        self.goals = goals
        super().__init__(*args, **kwargs)

    @property
    def goal(self) -> tuple[float, float, float]:
        """Goal pose ``(x, y, theta)`` of the episode."""
        return self._goal

    def _drawn_goal(self) -> tuple[float, float, float]:
        """A goal pose on the reference path (see the class docstring) clear of the walls,
        from the env's generator (up to :attr:`GOAL_DRAWS` draws); the scenario's goal when
        the path is too short to keep the separation or no draw is clear."""
        path, gap, ws = self.scenario.path, self.MIN_GOAL_SEPARATION, self.scenario.workspace
        s0 = path.project(self._q[:2]).s
        behind, ahead = max(0.0, s0 - gap), max(0.0, path.length - s0 - gap)
        if behind + ahead <= 0.0:
            return self.scenario.goal
        for _ in range(self.GOAL_DRAWS):
            u = float(self.np_random.uniform(0.0, behind + ahead))
            s = u if u < behind else s0 + gap + (u - behind)
            x, y, th = (float(v) for v in path.pose(s))
            goal = (x, y, th if s > s0 else wrap(th + math.pi))
            if not collides(self.robot, ws, goal):
                return goal
        return self.scenario.goal

    def _task_reset(self, options: dict[str, Any]) -> None:
        default = self._drawn_goal() if self.goals == "random" else self.scenario.goal
        g = vector(options.get("goal", default), "options['goal']", 3, "(a pose (x, y, theta))")
        ws = self.scenario.workspace
        x0, y0, x1, y1 = ws.bounds
        pose = tuple(round(float(v), 4) for v in g)
        if not (x0 <= g[0] <= x1 and y0 <= g[1] <= y1):
            raise ValueError(
                f"goal pose {pose} is outside the map: x must lie in [{x0:g}, {x1:g}] "
                f"and y in [{y0:g}, {y1:g}]"
            )
        if collides(self.robot, ws, g):
            raise ValueError(f"goal pose {pose} is in collision with a wall; move it into free space")
        if ws.closed_side(self.robot.footprint(g)[:1])[0]:  # clear of the walls: one vertex tells
            raise ValueError(
                f"goal pose {pose} is inside an obstacle (on the closed side of the walls); move it into "
                "free space"
            )
        self._goal = (float(g[0]), float(g[1]), float(g[2]))
        self._diagonal = max(math.hypot(x1 - x0, y1 - y0), 1.0)
        self._d: float | None = None
        self._task_true()
        self._d_start: float | None = self._d

    def _task_true(self) -> None:
        x, y, th = self._q
        gx, gy, gth = self._goal
        d = math.hypot(gx - x, gy - y)
        self._d_prev = d if self._d is None else self._d
        self._d, self._he = d, wrap(th - gth)

    def _episode_goal(self) -> tuple[float, float, float]:
        return self._goal

    def _episode_progress(self) -> float:
        assert self._d_start is not None  # set at reset
        return self._d_start / (self.robot.v_max * self.T)

    def _is_success(self) -> bool:
        assert self._d is not None  # set at reset
        return self._d <= self.tolerance.distance and abs(self._he) <= self.tolerance.heading

    def _lcu_direction(self) -> int:
        return 1 if self._v_cmd >= 0.0 else -1

    def _reward_terms(self, collided: bool, success: bool) -> dict[str, float]:
        assert self._d is not None  # set at reset
        terms = {
            "progress": (self._d_prev - self._d) / (self.robot.v_max * self.T),
            "lateral": -self._d / self._diagonal,
            "heading": -abs(self._he) / math.pi * max(0.0, 1.0 - self._d / self.l_c),
        }
        terms.update(self._common_terms(collided, success))
        return terms

    def _task_info(self, info: dict[str, Any]) -> None:
        info["goal_distance"] = self._d
        info["goal_heading_error"] = self._he
