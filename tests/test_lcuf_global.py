"""LCUF from the start and goal alone: the clearance-aware geodesic guess, the
restarts, reproducibility and the time cap (docs/planners.md)."""

from __future__ import annotations

import numpy as np
import pytest
from test_planners import _assert_collision_free, _box_collisions

from agents.planning import LCUFParams, LCUFPlanner
from agents.planning._blas import single_blas_thread
from agents.planning.guess import GeodesicGuess, clearance_geodesic
from cuf_gym import scenarios
from cuf_gym._compat import openblas_thread_controls
from cuf_gym.geometry import Workspace
from cuf_gym.lcu import LCUField, exact_lcu
from cuf_gym.path import ReferencePath

T = 0.5


@pytest.fixture(scope="module")
def passage():
    sc = scenarios.load("passage90")
    return sc, LCUField(sc.robot, sc.workspace)


def _two_gaps() -> Workspace:
    """A 120 x 60 room split by a wall at x = 60 with a narrow gap (10 wide, on the
    straight line from start to goal; the robot is 9 wide) and a wide one (30 wide,
    above it)."""
    room = Workspace.boundary([[0, 0], [120, 0], [120, 60], [0, 60]])
    wall = [[58, -1], [62, -1], [62, 11], [58, 11]], [[58, 21], [62, 21], [62, 26], [58, 26]]
    top = [[58, 56], [62, 56], [62, 61], [58, 61]]
    return room + Workspace.obstacle(wall[0]) + Workspace.obstacle(wall[1]) + Workspace.obstacle(top)


def _crossing_y(xy: np.ndarray, x: float) -> float:
    """The y at which the polyline ``xy`` first crosses the vertical line ``x``."""
    i = int(np.flatnonzero((xy[:-1, 0] - x) * (xy[1:, 0] - x) <= 0)[0])
    a, b = xy[i], xy[i + 1]
    t = (x - a[0]) / (b[0] - a[0]) if b[0] != a[0] else 0.0
    return float(a[1] + t * (b[1] - a[1]))


def test_geodesic_trades_length_for_clearance(default_robot):
    """Without the risk term the guess takes the narrow gap on the straight line; with it,
    the wide gap, where the exact LCU (computed apart, at the crossing) is larger."""
    ws = _two_gaps()
    field = LCUField(default_robot, ws)
    start, goal = np.array([20.0, 16.0, 0.0]), np.array([100.0, 16.0, 0.0])
    crossing = {}
    for w_risk in (0.0, 1.0):
        guess = GeodesicGuess(w_risk=w_risk)
        xy, info = clearance_geodesic(default_robot, ws, field, start, goal, params=guess)
        assert xy is not None, info
        np.testing.assert_array_equal(xy[0], start[:2])
        np.testing.assert_array_equal(xy[-1], goal[:2])
        crossing[w_risk] = _crossing_y(xy, 60.0)
    assert 11.0 < crossing[0.0] < 21.0  # the narrow gap
    assert 26.0 < crossing[1.0] < 56.0  # the wide gap
    at = np.array([[56.0, crossing[w], 0.0] for w in (0.0, 1.0)])
    lcu = np.asarray(exact_lcu(default_robot, ws, at, 1.0, T))
    assert lcu[1] > lcu[0] + 0.3


def test_geodesic_reports_a_walled_off_goal(default_robot):
    ws = _two_gaps() + Workspace.obstacle([[58, 10], [62, 10], [62, 22], [58, 22]])
    ws = ws + Workspace.obstacle([[58, 25], [62, 25], [62, 57], [58, 57]])
    xy, info = clearance_geodesic(default_robot, ws, None, [20.0, 16.0, 0.0], [100.0, 16.0, 0.0])
    assert xy is None and "not reachable" in info["reason"]


def test_lcuf_from_start_and_goal_alone(passage):
    """passage90: the straight line crosses the inner wall; the default guess does not.
    The margin holds by brute force of the LCU definition at sampled poses, and a box
    four times larger collides (so the check can fail)."""
    sc, field = passage
    straight = LCUFPlanner(sc.robot, sc.workspace, field=field, guess="straight", restarts=0)
    bad = straight.plan(sc.start, sc.goal)
    assert not bad.success and "collides" in bad.reason
    plan = LCUFPlanner(sc.robot, sc.workspace, field=field).plan(sc.start, sc.goal)
    assert plan.success, plan.reason
    assert [a["guess"] for a in plan.stats["attempts"]] == ["geodesic"]
    _assert_collision_free(sc.robot, sc.workspace, plan)
    assert plan.min_lcu_exact > 1.5  # CCUF (coarse, default): 1.07
    poses = plan.poses[::6]
    ones = np.ones(len(poses))
    assert _box_collisions(sc.robot, sc.workspace, poses, ones, ones, 0.95 * plan.min_lcu_exact, T) == 0
    assert _box_collisions(sc.robot, sc.workspace, poses, ones, ones, 4.0 * plan.min_lcu_exact, T) > 0


def test_lcuf_restarts_from_the_geodesic_when_the_init_collides(passage):
    sc, field = passage
    line = ReferencePath.from_waypoints([sc.start[:2], sc.goal[:2]])
    once = LCUFPlanner(sc.robot, sc.workspace, field=field, restarts=0).plan(sc.start, sc.goal, init=line)
    assert not once.success and "collides" in once.reason
    plan = LCUFPlanner(sc.robot, sc.workspace, field=field).plan(sc.start, sc.goal, init=line)
    assert plan.success, plan.reason
    attempts = plan.stats["attempts"]
    assert [a["guess"] for a in attempts] == ["init", "geodesic"]
    assert not attempts[0]["ok"] and "collides" in attempts[0]["reason"] and attempts[1]["ok"]
    assert plan.stats["guess"] == "geodesic"


def test_lcuf_is_reproducible_and_the_time_budget_only_caps(passage):
    sc, field = passage
    a = LCUFPlanner(sc.robot, sc.workspace, field=field).plan(sc.start, sc.goal)
    b = LCUFPlanner(sc.robot, sc.workspace, field=field, time_budget=1000.0).plan(sc.start, sc.goal)
    assert not a.stats["time_capped"] and not b.stats["time_capped"]
    np.testing.assert_array_equal(a.controls, b.controls)
    np.testing.assert_array_equal(a.lcu_exact, b.lcu_exact)
    capped = LCUFPlanner(sc.robot, sc.workspace, field=field, time_budget=0.05).plan(sc.start, sc.goal)
    assert capped.stats["time_capped"]
    assert capped.stats["iterations"] < a.stats["iterations"]


def test_single_blas_thread_restores_the_thread_counts():
    libs = openblas_thread_controls()
    before = [get() for get, _ in libs]
    with single_blas_thread():
        assert all(get() == 1 for get, _ in libs)
    assert [get() for get, _ in libs] == before


def test_guess_parameters_are_checked():
    for bad in (dict(cell=0.0), dict(lcu_floor=-1.0), dict(w_risk=-1.0), dict(lcu_floor=3.0, lcu_cap=2.0)):
        with pytest.raises(ValueError):
            GeodesicGuess(**bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="guess must be"):
        LCUFParams(guess="line")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="restarts"):
        LCUFParams(restarts=-1)


def test_lcuf_replans_from_the_shifted_plan(passage):
    """Warm start: the previous plan shifted by one period, from a slightly perturbed
    start. Collision-free by a dense static check apart from the planner's sweep, keeps
    the previous estimated margin within 10 %; exact margins only on request."""
    sc, field = passage
    planner = LCUFPlanner(sc.robot, sc.workspace, field=field)
    first = planner.plan(sc.start, sc.goal)
    assert first.success, first.reason
    start = first.poses[1] + np.array([0.05, -0.05, 0.01])
    again = planner.replan(first, start)
    assert again.success, again.reason
    assert again.stats["guess"] == "warm" and "replan_fallback" not in again.stats
    assert again.steps == first.steps - 1
    np.testing.assert_array_equal(again.start, start)
    _assert_collision_free(sc.robot, sc.workspace, again)
    assert np.all(np.isnan(again.lcu_exact)) and np.all(np.isnan(again.ccu_exact))
    assert again.min_lcu_estimated >= 0.9 * first.min_lcu_estimated
    exact = planner.replan(first, start, exact=True)
    np.testing.assert_array_equal(exact.controls, again.controls)
    lcu = np.asarray(exact_lcu(sc.robot, sc.workspace, exact.poses[::10], 1.0, T))
    np.testing.assert_allclose(exact.lcu_exact[::10], lcu)
    assert exact.min_lcu_exact >= 0.9 * first.min_lcu_exact
    with pytest.raises(ValueError, match="shift"):
        planner.replan(first, shift=-1)
