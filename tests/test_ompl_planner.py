"""The OMPL baseline (issue 15): its path-to-controls conversion always, the planner where
the optional ``ompl`` bindings are installed."""

from __future__ import annotations

import numpy as np
import pytest
from test_planners import _assert_collision_free

from agents.planning import OMPLPlanner, rollout_controls
from agents.planning.ompl_planner import arcs_through, ompl_available
from cuf_gym import scenarios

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
    sc = scenarios.load("passage90")
    plan = OMPLPlanner(sc.robot, sc.workspace, planning_time=1.0).plan(sc.start, sc.goal)
    assert plan.planner == "OMPL"
    assert plan.success, plan.reason
    _assert_collision_free(sc.robot, sc.workspace, plan)
    assert plan.lcu_exact.shape == (plan.steps + 1,) and plan.min_ccu > 0


def test_ompl_planner_without_the_bindings(monkeypatch):
    from agents.planning import ompl_planner

    monkeypatch.setattr(ompl_planner, "ompl_available", lambda: False)
    sc = scenarios.load("general")
    with pytest.raises(ImportError, match="pip install ompl"):
        OMPLPlanner(sc.robot, sc.workspace)
