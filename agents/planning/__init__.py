"""Motion planners with certified control-uncertainty margins (seed chapters 3-5, docs/planners.md):
:class:`CCUFPlanner` (A* on a lattice of exact-CCU edges) and :class:`LCUFPlanner`
(control-sequence optimization on the estimated LCU field), both returning a
:class:`Plan`, and the seed's read-off of a plan's safe speed and tolerable control
uncertainty (:func:`read_off`); the agents :class:`PlanThenFollow` and
:class:`ReplanningFollower`; and :class:`OMPLPlanner`, a baseline on the optional ``ompl`` bindings."""

from .ccuf import CCUFParams, CCUFPlanner, ControlSet
from .follow import PlanThenFollow
from .lcuf import LCUFParams, LCUFPlanner
from .ompl_planner import OMPLParams, OMPLPlanner
from .plan import Plan, evaluate_controls, rollout_controls
from .readoff import ReadOff, read_off, tolerable_cu_at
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
    "ReadOff",
    "ReplanningFollower",
    "evaluate_controls",
    "read_off",
    "rollout_controls",
    "tolerable_cu_at",
]
