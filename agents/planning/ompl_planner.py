"""An OMPL baseline: what a user would pick instead of the dissertation's planners.

:class:`OMPLPlanner` plans with the Open Motion Planning Library's Python bindings (the
``ompl`` package on PyPI, 2.x; not a dependency of ``cuf_gym``: install it with
``pip install ompl``) in a Reeds-Shepp (forward and backward) or Dubins (forward) space
of turning radius ``turning_radius``, with the project's exact polygon test
(:func:`~cuf_gym.geometry.collides`) as the state validity checker, and the path length as
the objective. The path is interpolated every ``|v| T`` along its length and turned into
one control ``(v, w)`` per period (the arc through consecutive states), which
:func:`~agents.planning.plan.certify` then evaluates like every planner's: the exact
sweep decides ``collision_free``, and the margins are the exact LCU and CCU.

OMPL's planners stop at a wall-clock ``planning_time``: unlike CCUF and LCUF, the same
call may give different plans (``seed`` fixes OMPL's sampler, not the time).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from cuf_gym.geometry import Robot, Workspace, collides, wrap_angle
from cuf_gym.lcu import LCUField

from .plan import Plan, certify, check_pose, failed_plan

__all__ = ["OMPLParams", "OMPLPlanner", "arcs_through", "ompl_available"]

_SEEDED = False


def ompl_available() -> bool:
    """The ``ompl`` Python bindings import."""
    try:
        import ompl.base  # noqa: F401
        import ompl.geometric  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass(frozen=True)
class OMPLParams:
    """Parameters of :class:`OMPLPlanner`.

    :param space: ``"reedsshepp"`` (forward and backward) or ``"dubins"`` (forward).
    :param planner: ``"rrtstar"``, ``"bitstar"`` or ``"rrtconnect"``.
    :param turning_radius: radius of the space's arcs [unit] (``v_max / w_max`` = 1 for
        the default robot).
    :param planning_time: OMPL's wall-clock budget [s].
    :param T: control period [s].
    :param speed: ``|v|`` of the controls [unit/s].
    :param resolution: state validity resolution along motions (fraction of the space's
        extent).
    :param goal_distance: goal tolerance on position for ``success`` [unit].
    :param goal_heading: goal tolerance on heading [rad].
    :param seed: seed of OMPL's random number generator, taken by the first plan of the
        process only (OMPL's rule; None: OMPL's own).
    :param parallel: exact evaluations on all cores.
    """

    space: Literal["reedsshepp", "dubins"] = "reedsshepp"
    planner: Literal["rrtstar", "bitstar", "rrtconnect"] = "rrtstar"
    turning_radius: float = 1.0
    planning_time: float = 1.0
    T: float = 0.5
    speed: float = 1.0
    resolution: float = 0.002
    goal_distance: float = 2.0
    goal_heading: float = math.pi / 8
    seed: int | None = 0
    parallel: bool = False

    def __post_init__(self) -> None:
        if self.space not in ("reedsshepp", "dubins"):
            raise ValueError(f"space must be 'reedsshepp' or 'dubins', got {self.space!r}")
        if self.planner not in ("rrtstar", "bitstar", "rrtconnect"):
            raise ValueError(f"planner must be 'rrtstar', 'bitstar' or 'rrtconnect', got {self.planner!r}")
        for name in ("turning_radius", "planning_time", "T", "speed", "resolution", "goal_distance"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


class OMPLPlanner:
    """OMPL's sampling-based planners on the project's collision test (module docstring).

    :param robot: the robot.
    :param workspace: the segments (their bounding box bounds the space).
    :param params: :class:`OMPLParams`; keyword arguments override its fields.
    :param field: estimated field to report the plan's estimated LCU (built on first use
        unless ``estimate_lcu=False``).
    :raises ImportError: without the ``ompl`` bindings.
    """

    name = "OMPL"

    def __init__(
        self,
        robot: Robot,
        workspace: Workspace,
        params: OMPLParams | None = None,
        *,
        field: LCUField | None = None,
        estimate_lcu: bool = True,
        **overrides: Any,
    ) -> None:
        if not ompl_available():
            raise ImportError("OMPLPlanner needs the ompl Python bindings: pip install ompl")
        self.robot = robot
        self.workspace = workspace
        self.params = replace(params or OMPLParams(), **overrides)
        if self.params.speed > robot.v_max + 1e-12:
            raise ValueError("speed exceeds the robot's v_max")
        self._field = field
        self._estimate_lcu = bool(estimate_lcu)

    @property
    def field(self) -> LCUField | None:
        if self._field is None and self._estimate_lcu:
            self._field = LCUField(self.robot, self.workspace, 1.0, self.params.T)
        return self._field

    def plan(self, start: ArrayLike, goal: ArrayLike) -> Plan:
        """Plan from ``start`` to ``goal`` (poses ``(x, y, theta)``); never raises for an
        unreachable goal (``success`` and ``reason`` say what happened)."""
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        t0 = time.perf_counter()
        p = self.params
        start = check_pose(self.robot, self.workspace, start, "start")
        goal = check_pose(self.robot, self.workspace, goal, "goal")
        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        global _SEEDED
        if p.seed is not None and not _SEEDED:  # OMPL takes a seed once per process
            ou.RNG.setSeed(int(p.seed) + 1)  # and refuses 0
            _SEEDED = True
        if p.space == "reedsshepp":
            space = ob.ReedsSheppStateSpace(p.turning_radius)
        else:
            space = ob.DubinsStateSpace(p.turning_radius)
        bounds = ob.RealVectorBounds(2)
        x0, y0, x1, y1 = self.workspace.bounds if len(self.workspace) else (-1e3, -1e3, 1e3, 1e3)
        bounds.setLow(0, x0)
        bounds.setLow(1, y0)
        bounds.setHigh(0, x1)
        bounds.setHigh(1, y1)
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        robot, ws = self.robot, self.workspace
        checks = [0]

        def valid(state) -> bool:
            checks[0] += 1
            q = np.array([state.getX(), state.getY(), state.getYaw()])
            return not bool(collides(robot, ws, q))

        setup.setStateValidityChecker(valid)
        setup.getSpaceInformation().setStateValidityCheckingResolution(p.resolution)
        a, b = space.allocState(), space.allocState()
        a.setX(float(start[0]))
        a.setY(float(start[1]))
        a.setYaw(float(start[2]))
        b.setX(float(goal[0]))
        b.setY(float(goal[1]))
        b.setYaw(float(goal[2]))
        setup.setStartAndGoalStates(a, b)
        si = setup.getSpaceInformation()
        planners = {"rrtstar": og.RRTstar, "bitstar": og.BITstar, "rrtconnect": og.RRTConnect}
        setup.setPlanner(planners[p.planner](si))
        solved = setup.solve(p.planning_time)
        stats: dict[str, Any] = {"validity_checks": checks[0], "ompl_status": str(solved)}
        if not setup.haveExactSolutionPath():
            return failed_plan(
                self.name, start, goal, p.T, f"OMPL found no exact solution ({solved})",
                time.perf_counter() - t0, stats,
            )  # fmt: skip
        path = setup.getSolutionPath()
        length = float(path.length())
        n = max(2, math.ceil(length / (p.speed * p.T)))
        path.interpolate(n + 1)
        at = [path.getState(i) for i in range(n + 1)]
        states = np.array([[s.getX(), s.getY(), s.getYaw()] for s in at])
        stats.update(ompl_length=length, search_time_s=time.perf_counter() - t0)
        controls = arcs_through(states, p.T)
        plan = certify(self, start, goal, controls, stats)
        plan.wall_time = time.perf_counter() - t0
        return plan


def arcs_through(states: NDArray[np.float64], T: float) -> NDArray[np.float64]:
    """Controls ``(K, 2)``: the constant ``(v, w)`` arc of one period ``T`` from each of
    ``states`` ``(K + 1, 3)`` with the heading change to the next and the chord length to
    it, backward (``v < 0``) where the next position lies behind the heading."""
    d = np.diff(states[:, :2], axis=0)
    dth = wrap_angle(np.diff(states[:, 2]))
    chord = np.hypot(d[:, 0], d[:, 1])
    mid = states[:-1, 2] + 0.5 * dth
    sign = np.where(d[:, 0] * np.cos(mid) + d[:, 1] * np.sin(mid) < 0, -1.0, 1.0)
    v = sign * chord / (T * np.sinc(dth / (2 * np.pi)))  # chord = |v| T sinc(w T / 2)
    return np.column_stack([v, dth / T])
