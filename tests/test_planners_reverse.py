"""Backward motion: reverse edges in the CCUF lattice with a switching cost, and
the margins of backward steps (docs/planners.md)."""

from __future__ import annotations

import numpy as np
import pytest
from test_planners import _assert_collision_free, _box_collisions

from agents.planning import CCUFPlanner, LCUFPlanner
from cuf_gym.geometry import Robot, Workspace, vw_to_wheels
from cuf_gym.lcu import exact_lcu

T = 0.5


@pytest.fixture(scope="module")
def dead_end() -> Workspace:
    """A corridor 14 wide closed at x = 40: too narrow for the default robot (19.3 x 9) to
    turn around."""
    return Workspace.boundary([[-60, -7], [40, -7], [40, 7], [-60, 7]])


def test_a_dead_end_needs_reverse_edges(default_robot: Robot, dead_end: Workspace) -> None:
    start, goal = np.array([20.0, 0.0, 0.0]), np.array([-20.0, 0.0, 0.0])
    forward = CCUFPlanner(default_robot, dead_end, estimate_lcu=False, reverse=False).plan(start, goal)
    assert not forward.success and "no path" in forward.reason
    plan = CCUFPlanner(default_robot, dead_end, estimate_lcu=False, reverse=True).plan(start, goal)
    assert plan.success, plan.reason
    # the default ("auto") searches forward first, then with reverse edges: the same plan
    auto = CCUFPlanner(default_robot, dead_end, estimate_lcu=False).plan(start, goal)
    assert auto.success and "exhausted" in auto.stats["reverse_fallback"]
    np.testing.assert_array_equal(auto.controls, plan.controls)
    assert np.all(plan.controls[:, 0] < 0)  # straight back out, no switch needed
    _assert_collision_free(default_robot, dead_end, plan)
    # the margins are the backward ones: exact backward LCU computed apart ...
    back = np.asarray(exact_lcu(default_robot, dead_end, plan.poses[::8], -1.0, T))
    np.testing.assert_allclose(plan.lcu_exact[::8], back)
    # ... and the CCU of the backward wheel speeds by brute force of its definition
    vr, vl = vw_to_wheels(plan.controls[:, 0], plan.controls[:, 1], default_robot.wheelbase)
    poses, vr, vl = plan.poses[:-1:6], vr[::6], vl[::6]
    assert _box_collisions(default_robot, dead_end, poses, vr, vl, 0.95 * plan.min_ccu, T) == 0
    assert _box_collisions(default_robot, dead_end, poses, vr, vl, 4.0 * plan.min_ccu, T) > 0


def test_switching_cost(default_robot: Robot) -> None:
    """Goal straight behind the start in an open room: with reverse edges the plan backs
    up; a switching cost far above the time to turn around makes it drive forward only,
    and forward-only never reverses."""
    room = Workspace.boundary([[-70, -40], [70, -40], [70, 40], [-70, 40]])
    start, goal = np.array([10.0, 0.0, 0.0]), np.array([-10.0, 0.0, 0.0])
    kw = dict(estimate_lcu=False, time_budget=60.0)
    back = CCUFPlanner(default_robot, room, reverse=True, **kw).plan(start, goal)  # type: ignore[arg-type]
    assert back.success and np.all(back.controls[:, 0] < 0)
    # a goal facing away: back up, then a switch would be needed only with a penalty-free turn
    far = np.array([-10.0, 0.0, np.pi])
    plan = CCUFPlanner(default_robot, room, reverse=True, switch_cost=1e3, **kw).plan(start, far)  # type: ignore[arg-type]
    assert plan.success, plan.reason
    v = plan.controls[:, 0]
    assert np.count_nonzero(np.diff(np.sign(v))) == 0
    with pytest.raises(ValueError, match="switch_cost"):
        CCUFPlanner(default_robot, room, switch_cost=-1.0, estimate_lcu=False)
    with pytest.raises(ValueError, match="reverse"):
        CCUFPlanner(default_robot, room, reverse="yes", estimate_lcu=False)
    with pytest.raises(ValueError, match="reverse"):
        LCUFPlanner(default_robot, room, reverse=None)


def test_lcuf_backward_from_start_and_goal(default_robot: Robot, dead_end: Workspace) -> None:
    """LCUF from start and goal alone (the default ``reverse="auto"``): the geodesic
    (forward) finds no way out of the dead end, the CCUF fallback with reverse edges does,
    and the optimizer keeps its backward speeds within the speed and acceleration limits;
    forward-only LCUF fails."""
    start, goal = np.array([20.0, 0.0, 0.0]), np.array([-20.0, 0.0, 0.0])
    forward = LCUFPlanner(default_robot, dead_end, ccuf_expansions=500, reverse=False).plan(start, goal)
    assert not forward.success and forward.steps == 0 and "not reachable" in forward.reason
    planner = LCUFPlanner(default_robot, dead_end)
    plan = planner.plan(start, goal)
    assert plan.success, plan.reason
    assert [a["guess"] for a in plan.stats["attempts"]] == ["geodesic", "ccuf"]
    v, w = plan.controls.T
    assert np.all(v < 0) and np.all(-v >= planner.params.v_min - 1e-12) and np.all(-v <= 1.0 + 1e-12)
    assert np.all(np.abs(np.diff(v)) <= default_robot.a_max * T + 1e-9)
    assert np.all(np.abs(np.diff(w)) <= default_robot.alpha_max * T + 1e-9)
    _assert_collision_free(default_robot, dead_end, plan)
    back = np.asarray(exact_lcu(default_robot, dead_end, plan.poses[::8], -1.0, T))
    np.testing.assert_allclose(plan.lcu_exact[::8], back)
    assert plan.min_lcu_exact > 0.5
