"""What a goal-reaching episode adds to its benchmark record: the first plan of a planner
agent and the shortest collision-free path it is measured against.

- ``plan_success`` (``None``: not a planner agent), ``planning_s`` [s] (wall time of the
  agent's first step, which plans; a process's first episode also loads kernels there),
  ``plan_min_ccu`` [-] (the plan's certified margin, Proposition 4.1), ``plan_min_lcu_exact``
  [-] (the smallest exact LCU along it, Proposition 4.2) and ``plan_length`` [unit]; the
  last three ``None`` when the plan failed;
- ``plan_xy``: every :data:`PLAN_STRIDE`-th position of a successful first plan, rounded to
  3 decimals (``[]`` otherwise); ``replans``: the replans of a replanning agent (``None``
  otherwise);
- ``reference_length`` [unit]: :func:`reference_length` from the start to the goal, for the
  agents that drive to the goal (the navigation agents and ``RobustFollower[to goal]``),
  ``None`` otherwise or when the grid finds no way.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from ..planning.guess import GeodesicGuess, clearance_geodesic
from ..planning.plan import Plan
from ..rollout import Episode

__all__ = ["NAVIGATION_FIELDS", "PLAN_STRIDE", "plan_fields", "reference_length"]

_OPTIONAL_NUMBER = (int, float, type(None))
#: The fields of this module and the JSON types they hold.
NAVIGATION_FIELDS: dict[str, tuple[type, ...]] = {
    "plan_success": (bool, type(None)),
    "planning_s": _OPTIONAL_NUMBER,
    "plan_min_ccu": _OPTIONAL_NUMBER,
    "plan_min_lcu_exact": _OPTIONAL_NUMBER,
    "plan_length": _OPTIONAL_NUMBER,
    "plan_xy": (list,),
    "replans": (int, type(None)),
    "reference_length": _OPTIONAL_NUMBER,
}
#: Every how many plan poses ``plan_xy`` keeps one.
PLAN_STRIDE = 4
#: The shortest-path reference: the C-space grid of the LCUF guess without risk or turn costs.
_SHORTEST = GeodesicGuess(w_risk=0.0, turn_cost=0.0)


@functools.lru_cache(maxsize=256)
def _reference(label: str, start: tuple[float, float, float], goal: tuple[float, float, float]) -> float:
    from .episode import load_scenario

    sc = load_scenario(label)
    xy, _ = clearance_geodesic(sc.robot, sc.workspace, None, start, goal, params=_SHORTEST)
    return math.nan if xy is None else float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def reference_length(
    label: str, start: tuple[float, float, float], goal: tuple[float, float, float]
) -> float | None:
    """Length [unit] of the shortest collision-free path of the robot (axle centre) from
    ``start`` to ``goal`` (world frame) in the scenario ``label``: forward moves on the
    configuration-space grid of :func:`~agents.planning.guess.clearance_geodesic` (1-unit
    cells, 16 headings, the whole polygon collision-free at every state), turning in place
    free; ``None`` when the grid has no way. An approximation: with 16 directions a straight
    run comes out up to about 3 % longer, and a move is checked at its end states (and its
    axle segment), not swept. Cached per process (about 0.1-0.4 s a call)."""
    length = _reference(label, tuple(start), tuple(goal))  # type: ignore[arg-type]
    return None if math.isnan(length) else length


def plan_fields(episode: Episode | None, replans: int | None = None) -> dict[str, Any]:
    """The plan fields of an episode run with ``record_state=("plan",)`` (``None``: the
    agent does not plan, every field ``None``) and a replanning agent's ``replans``."""
    plan: Plan | None = None
    if episode is not None and episode.agent_state:
        plan = episode.agent_state[0]["plan"]
    if episode is None or plan is None:
        none = {k: None for k in NAVIGATION_FIELDS if k != "reference_length"}
        return none | {"plan_xy": [], "replans": replans}
    ok = plan.success
    return {
        "plan_success": ok,
        "planning_s": float(episode.act_seconds[0]),
        "plan_min_ccu": plan.min_ccu if ok else None,
        "plan_min_lcu_exact": plan.min_lcu_exact if ok else None,
        "plan_length": plan.length if ok else None,
        "plan_xy": np.round(plan.poses[::PLAN_STRIDE, :2], 3).tolist() if ok else [],
        "replans": replans,
    }
