"""The bench's goal-reaching records: the first plan's fields, the shortest-path
reference, the path follower driven to the goal, and the navigation table."""

from __future__ import annotations

from agents.bench.episode import EpisodeKey, record_problem, run_record
from agents.bench.registry import TO_GOAL
from agents.bench.report import _navigation_table

_CORRIDOR = "corridor-2147483648"


def test_planner_record_carries_its_plan_and_the_reference():
    r = run_record(EpisodeKey("PlanThenFollow[lcuf]", "passage90", 0.2, 0), {}, lcu_stride=8)
    assert record_problem(r) is None
    assert r["plan_success"] is True and r["planning_s"] > 0.0
    # the certified margins: the exact LCU along the plan bounds the CCU from below (Prop. 4.2)
    assert 0.0 < r["plan_min_lcu_exact"] <= r["plan_min_ccu"] + 1e-9
    # no path to the goal is shorter than the grid's shortest by more than its 3 % bias
    assert r["plan_length"] >= 0.97 * r["reference_length"] - 1.0
    assert r["success"] and r["path_length"] >= 0.97 * r["reference_length"] - 1.5


def test_the_reference_follower_drives_forward_to_the_goal_from_a_backward_start():
    seed = next(
        s
        for s in range(3)
        if run_record(EpisodeKey("RobustFollower", _CORRIDOR, 0.2, s), {}, lcu_stride=8)["direction"] == -1
    )
    plain = run_record(EpisodeKey("RobustFollower", _CORRIDOR, 0.2, seed), {}, lcu_stride=8)
    to_goal = run_record(EpisodeKey(TO_GOAL, _CORRIDOR, 0.2, seed), {}, lcu_stride=8)
    assert plain["start"] == to_goal["start"] and plain["start_kind"] == "backward"
    assert to_goal["direction"] == 1 and to_goal["reference_length"] is not None
    assert (
        plain["reference_length"] is None
        and plain["plan_success"] is None
        and to_goal["plan_success"] is None
    )
    section = "\n".join(_navigation_table([plain, to_goal]))
    assert f"| {TO_GOAL} | 1 |" in section and "| RobustFollower |" not in section
    assert _navigation_table([plain]) == []
