"""The OMPL baseline: its path-to-controls conversion always, the planner where
the optional ``ompl`` bindings are installed."""

from __future__ import annotations

import numpy as np
import pytest
from test_planners import _assert_collision_free

from agents.planning import OMPLPlanner, rollout_controls
from agents.planning.ompl_planner import arcs_through, ompl_available
from cuf_gym import scenarios
from cuf_gym.geometry import swept_collides

T = 0.5


def test_arcs_through_recovers_the_controls_of_a_rollout():
    """States made by the exact arcs of known controls (forward, backward, turning, straight)
    give those controls back; a wrong conversion (e.g. the chord as the speed) would not."""
    rng = np.random.default_rng(3)
    v = rng.uniform(0.3, 1.0, 40) * np.where(np.arange(40) < 25, 1.0, -1.0)
    w = rng.uniform(-1.0, 1.0, 40)
    w[5:9] = 0.0
    u = np.column_stack([v, w])
    states = rollout_controls([3.0, -2.0, 0.4], u, T)
    np.testing.assert_allclose(arcs_through(states, T), u, rtol=1e-9, atol=1e-12)


@pytest.mark.skipif(not ompl_available(), reason="the optional ompl bindings are not installed")
def test_ompl_plan_is_certified_like_the_others():
    """OMPL's path, turned into constant-arc control periods, goes through the same exact
    certification as the project's planners. RRT* runs on a wall-clock budget and its
    length-optimal paths graze the walls, so a run may end with a period whose arc
    touches a wall (OMPL validates sampled states, not the arcs between them): then the
    certification must say so, otherwise the plan must be collision-free."""
    sc = scenarios.load("passage90")
    plan = OMPLPlanner(sc.robot, sc.workspace, planning_time=1.0).plan(sc.start, sc.goal)
    assert plan.planner == "OMPL"
    if plan.steps == 0:  # no solution within the budget: said, not hidden
        assert not plan.success and "no exact solution" in plan.reason
        return
    assert plan.lcu_exact.shape == (plan.steps + 1,)
    if plan.success:
        _assert_collision_free(sc.robot, sc.workspace, plan)
        assert plan.min_ccu > 0
    else:
        assert "collides under the exact continuous sweep" in plan.reason or "misses" in plan.reason
        u = plan.controls
        hits = swept_collides(sc.robot, sc.workspace, plan.poses[:-1], u[:, 0], u[:, 1], T)
        assert np.any(hits) or "misses" in plan.reason


def test_ompl_planner_without_the_bindings(monkeypatch):
    from agents.planning import ompl_planner

    monkeypatch.setattr(ompl_planner, "ompl_available", lambda: False)
    sc = scenarios.load("general")
    with pytest.raises(ImportError, match="pip install ompl"):
        OMPLPlanner(sc.robot, sc.workspace)
