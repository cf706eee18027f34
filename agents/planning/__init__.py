"""Motion planners with certified control-uncertainty margins (seed chapters 3-5, docs/planners.md):
:class:`CCUFPlanner` (A* on a lattice of exact-CCU edges) and :class:`LCUFPlanner`
(control-sequence optimization on the estimated LCU field), both returning a
:class:`Plan`; the agents :class:`PlanThenFollow` and
:class:`ReplanningFollower`; and :class:`OMPLPlanner`, a baseline on the optional ``ompl`` bindings."""

from .ccuf import CCUFParams, CCUFPlanner, ControlSet
from .follow import PlanThenFollow
from .lcuf import LCUFParams, LCUFPlanner
from .ompl_planner import OMPLParams, OMPLPlanner
from .plan import Plan, evaluate_controls, rollout_controls
from .replanning import ReplanningFollower

__all__ = [
    "CCUFParams",
    "CCUFPlanner",
    "ControlSet",
    "LCUFParams",
    "LCUFPlanner",
    "OMPLParams",
    "OMPLPlanner",
    "Plan",
    "PlanThenFollow",
    "ReplanningFollower",
    "evaluate_controls",
    "rollout_controls",
]
