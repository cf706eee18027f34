"""CCUF and LCUF planners (docs/planners.md): optimality on a small exact lattice, pruning,
budgets, JSON, continuous-collision verification, LCUF improvement and its gradient."""

from __future__ import annotations

import heapq
import math
import time

import numpy as np
import pytest
from conftest import corridor

from agents import CCUFPlanner, LCUFPlanner, Plan
from agents.planning import ControlSet, rollout_controls
from agents.planning.lcuf import _Optimizer
from cuf_gym.geometry import Robot, Workspace, collides, integrate_arc, swept_collides, vw_to_wheels
from cuf_gym.lcu import exact_ccu, exact_lcu
from cuf_gym.path import ReferencePath

CELL = 2.0
M = 4  # periods per edge
T = 0.5
#: forward 2 units (one cell), or turn in place by +-pi/2: every arc ends on a lattice point
EXACT_CONTROLS = ControlSet(((1.0, 0.0), (0.0, math.pi / 4), (0.0, -math.pi / 4)))


@pytest.fixture(scope="module")
def small_robot() -> Robot:
    """1.6 x 1.0 rectangle centred on the axle, wheelbase 1."""
    return Robot(np.array([[-0.8, -0.5], [0.8, -0.5], [0.8, 0.5], [-0.8, 0.5]]), wheelbase=1.0)


def _room(block_low: float = 2.9, block_high: float = 6.0) -> Workspace:
    """A 16 x 10 room with a block over ``6 <= x <= 10``: a tight lane below it (row
    ``y = 2``) and a wide one above (row ``y = 8``)."""
    room = Workspace.boundary([[0, 0], [16, 0], [16, 10], [0, 10]])
    return room + Workspace.obstacle([[6, block_low], [10, block_low], [10, block_high], [6, block_high]])


START, GOAL = np.array([2.0, 4.0, 0.0]), np.array([14.0, 4.0, 0.0])


def _planner(robot, ws, **kw) -> CCUFPlanner:
    opts = dict(
        controls=EXACT_CONTROLS,
        cell=CELL,
        heading_bins=4,
        steps_per_edge=M,
        T=T,
        goal_distance=0.5,
        goal_heading=0.1,
        time_budget=30.0,
        margin=0.0,
    )
    opts.update(kw)
    return CCUFPlanner(robot, ws, estimate_lcu=False, **opts)


def _brute_force_graph(robot, ws, planner: CCUFPlanner):
    """Every lattice edge reachable from START, built independently of the planner from
    canonical cell poses: ``{node: [(succ, cost, min_ccu)]}``."""
    p = planner.params
    u = EXACT_CONTROLS.array()
    graph: dict[tuple, list] = {}
    todo = [(0, 0, 0)]
    origin = START
    while todo:
        node = todo.pop()
        if node in graph:
            continue
        q0 = np.array([origin[0] + node[0] * CELL, origin[1] + node[1] * CELL, node[2] * math.pi / 2])
        edges = []
        for v, w in u:
            poses = [q0]
            for _ in range(M):
                poses.append(integrate_arc(poses[-1], v, w, T))
            starts = np.array(poses[:-1])
            if np.any(swept_collides(robot, ws, starts, v, w, T)):
                continue
            vr, vl = vw_to_wheels(v, w, robot.wheelbase)
            ccu = exact_ccu(
                robot, ws, starts, np.full(M, vr), np.full(M, vl), T, u_max=p.ccu_cap, tol=p.ccu_tol
            )
            if ccu.min() < p.margin or ccu.min() <= 0:
                continue
            cost = float(np.sum(T * (1.0 + p.w_risk / np.minimum(ccu, p.ccu_cap))))
            end = poses[-1]
            succ = (
                round((end[0] - origin[0]) / CELL),
                round((end[1] - origin[1]) / CELL),
                round(end[2] / (math.pi / 2)) % 4,
            )
            if succ != node:
                edges.append((succ, cost, float(ccu.min())))
                todo.append(succ)
        graph[node] = edges
    return graph


def _goal_node():
    return (round((GOAL[0] - START[0]) / CELL), round((GOAL[1] - START[1]) / CELL), 0)


def _dijkstra(graph, source, target) -> float:
    dist = {source: 0.0}
    heap = [(0.0, source)]
    while heap:
        d, n = heapq.heappop(heap)
        if n == target:
            return d
        if d > dist[n]:
            continue
        for s, c, _ in graph[n]:
            if d + c < dist.get(s, math.inf):
                dist[s] = d + c
                heapq.heappush(heap, (d + c, s))
    return math.inf


def _widest(graph, source, target) -> float:
    best = {source: math.inf}
    heap = [(-math.inf, source)]
    while heap:
        b, n = heapq.heappop(heap)
        b = -b
        if n == target:
            return b
        if b < best[n]:
            continue
        for s, _, c in graph[n]:
            nb = min(b, c)
            if nb > best.get(s, -1.0):
                best[s] = nb
                heapq.heappush(heap, (-nb, s))
    return 0.0


def _path_rows(plan: Plan) -> float:
    """Mean y of the path under the block (x in [6, 10]): 2 = tight lane, 8 = wide lane."""
    xy = plan.poses[:, :2]
    under = (xy[:, 0] >= 6) & (xy[:, 0] <= 10)
    return float(xy[under, 1].mean())


@pytest.mark.parametrize("w_risk", [0.0, 4.0])
def test_astar_is_optimal_on_the_lattice(small_robot, w_risk):
    ws = _room()
    planner = _planner(small_robot, ws, w_risk=w_risk)
    plan = planner.plan(START, GOAL)
    assert plan.success, plan.reason
    graph = _brute_force_graph(small_robot, ws, planner)
    best = _dijkstra(graph, (0, 0, 0), _goal_node())
    assert plan.stats["cost"] == pytest.approx(best, rel=1e-6)


def test_risk_term_changes_the_route(small_robot):
    """The optimality test above only means something if the risk term matters here."""
    ws = _room()
    fast = _planner(small_robot, ws, w_risk=0.0).plan(START, GOAL)
    safe = _planner(small_robot, ws, w_risk=4.0).plan(START, GOAL)
    assert _path_rows(fast) == pytest.approx(2.0, abs=0.1)
    assert _path_rows(safe) == pytest.approx(8.0, abs=0.1)
    assert safe.min_ccu > fast.min_ccu
    assert safe.duration > fast.duration


def test_bottleneck_mode_maximizes_min_ccu(small_robot):
    ws = _room()
    planner = _planner(small_robot, ws, mode="bottleneck", w_risk=0.0, ccu_cap=10.0)
    plan = planner.plan(START, GOAL)
    assert plan.success, plan.reason
    widest = _widest(_brute_force_graph(small_robot, ws, planner), (0, 0, 0), _goal_node())
    q = planner.params.bottleneck_quantum
    assert plan.stats["bottleneck_search"] == pytest.approx(
        math.floor(min(widest, planner.params.ccu_cap) / q + 1e-9) * q
    )
    assert plan.min_ccu >= plan.stats["bottleneck_search"] - 2e-3
    assert plan.min_ccu > 2.0 and _path_rows(plan) == pytest.approx(8.0, abs=0.1)


def _box_collisions(robot, ws, poses, vr, vl, u, T, n=48, seed=0) -> int:
    """Brute force of the CCU definition (docs/definitions.md): how many of ``n`` random wheel-speed
    pairs in the perturbation box of size ``u`` around each ``(vr[k], vl[k])`` (corners
    included) collide from ``poses[k]`` within ``T``, by the exact sweep of each pair."""
    rng = np.random.default_rng(seed)
    corners = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]])
    ab = np.concatenate([corners, rng.uniform(-1.0, 1.0, (n - 4, 2))])
    k = np.repeat(np.arange(len(poses)), n)
    r = np.repeat(vr, n) * (1.0 + u * np.tile(ab[:, 0], len(poses)))
    lft = np.repeat(vl, n) * (1.0 + u * np.tile(ab[:, 1], len(poses)))
    v, w = 0.5 * (r + lft), (r - lft) / robot.wheelbase
    return int(np.sum(swept_collides(robot, ws, poses[k], v, w, T)))


@pytest.mark.parametrize("margin", [0.3, 0.8])
def test_pruning_respects_the_margin(small_robot, margin):
    """Every step keeps the margin by the brute-force definition of the CCU: no wheel
    speeds in the box of size ``margin`` collide; in a box three times larger some do
    (so the check can fail)."""
    ws = _room()
    plan = _planner(small_robot, ws, margin=margin, w_risk=0.0).plan(START, GOAL)
    assert plan.success, plan.reason
    vr, vl = vw_to_wheels(plan.controls[:, 0], plan.controls[:, 1], small_robot.wheelbase)
    assert _box_collisions(small_robot, ws, plan.poses[:-1], vr, vl, margin, T) == 0
    assert _box_collisions(small_robot, ws, plan.poses[:-1], vr, vl, 3.0 * plan.min_ccu + 0.5, T) > 0


def test_margin_above_every_route_reports_no_path(small_robot):
    # the widest route's bottleneck is 2.4 (turning in place), see the bottleneck test
    plan = _planner(small_robot, _room(), margin=2.5, ccu_cap=10.0, w_risk=0.0).plan(START, GOAL)
    assert not plan.success
    assert "no path" in plan.reason


def test_blocked_passage_reports_no_path_quickly(small_robot):
    """A wall across the room with a gap a point passes but the robot cannot."""
    ws = Workspace.boundary([[0, 0], [16, 0], [16, 10], [0, 10]])
    ws = ws + Workspace.obstacle([[7.5, -1], [8.5, -1], [8.5, 4.6], [7.5, 4.6]])
    ws = ws + Workspace.obstacle([[7.5, 5.4], [8.5, 5.4], [8.5, 11], [7.5, 11]])
    budget = 5.0
    t0 = time.perf_counter()
    plan = _planner(small_robot, ws, time_budget=budget).plan(START, GOAL)
    assert time.perf_counter() - t0 < budget + 0.5
    assert not plan.success and "no path" in plan.reason, plan.reason
    assert plan.steps == 0


def test_time_budget_is_respected(small_robot):
    """A large open map: the search cannot finish and must stop at its budget."""
    ws = Workspace.boundary([[0, 0], [400, 0], [400, 400], [0, 400]])
    ws = ws + Workspace.obstacle([[200, -1], [201, -1], [201, 401], [200, 401]])
    ws = ws + Workspace.obstacle(
        [[100, 100], [101, 100], [101, 300], [100, 300]]
    )  # not a line in the geodesic
    planner = _planner(small_robot, ws, time_budget=0.5, w_risk=1.0, margin=0.1)
    t0 = time.perf_counter()
    plan = planner.plan([50.0, 200.0, 0.0], [350.0, 200.0, 0.0])
    elapsed = time.perf_counter() - t0
    assert not plan.success
    assert "no path" in plan.reason or "budget" in plan.reason
    assert elapsed < 0.5 + 0.5


BAD_POSES = [
    # (pose, error type, message pattern); the room spans [0, 16] x [0, 10]
    ([0.2, 4.0, 0.0], ValueError, r"puts the robot on or into a wall; pick a collision-free"),
    ([8.0, 4.0, 0.0], ValueError, r"inside an obstacle \(on the closed side of the walls\); pick"),
    ([30.0, 4.0, 0.0], ValueError, r"outside the map \(the walls span x in \[0, 16\], y in \[0, 10\]\)"),
    ([np.nan, 4.0, 0.0], ValueError, r"= \[nan, 4.0, 0.0\] is not finite"),
    ([2e7, 4.0, 0.0], ValueError, "beyond MAX_COORDINATE"),
    ([14.0, 4.0], ValueError, r"pose \(x, y, theta\) of shape \(3,\), got shape \(2,\)"),
    ([[14.0, 4.0, 0.0]], ValueError, r"got shape \(1, 3\)"),
    ("14, 4, 0", TypeError, "of 3 numbers"),
]


@pytest.mark.parametrize("pose, kind, match", BAD_POSES)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_ccuf_rejects_bad_start_and_goal(small_robot, pose, kind, match, which):
    """One-line errors that name the pose, raised before any search."""
    args = (pose, GOAL) if which == "start" else (START, pose)
    with pytest.raises(kind, match=match) as err:
        _planner(small_robot, _room()).plan(*args)
    assert str(err.value).startswith(which) and "\n" not in str(err.value)


@pytest.mark.parametrize("goal", [START, START + [0.3, -0.2, 0.05]])
def test_ccuf_start_within_the_goal_tolerance_is_a_plan_of_zero_steps(small_robot, goal):
    ws = _room()
    plan = _planner(small_robot, ws).plan(START, goal)
    assert plan.success and plan.reason == "" and plan.steps == 0 and plan.collision_free
    np.testing.assert_array_equal(plan.poses, [START])
    assert plan.lcu_exact.shape == (1,) and plan.min_lcu_exact > 0


def test_bad_control_sets(small_robot):
    with pytest.raises(ValueError, match="v_max"):
        CCUFPlanner(small_robot, _room(), controls=ControlSet(((2.0, 0.0),)), estimate_lcu=False)
    with pytest.raises(ValueError, match="margin"):
        CCUFPlanner(small_robot, _room(), margin=5.0, ccu_cap=2.0, estimate_lcu=False)


def test_expansion_budget(small_robot):
    plan = _planner(small_robot, _room(), max_expansions=3).plan(START, GOAL)
    assert not plan.success and "expansion budget" in plan.reason


def test_plan_round_trips_through_json(small_robot, tmp_path):
    plan = _planner(small_robot, _room(), w_risk=1.0, margin=0.2).plan(START, GOAL)
    path = tmp_path / "plan.json"
    plan.save(path)
    again = Plan.load(path)
    for name in ("poses", "controls", "lcu_exact", "ccu_exact", "start", "goal"):
        np.testing.assert_array_equal(getattr(again, name), getattr(plan, name))
    np.testing.assert_array_equal(np.isnan(again.lcu_estimated), np.isnan(plan.lcu_estimated))
    a, b = again.summary(), plan.summary()
    assert a.keys() == b.keys()
    for key in a:
        same_nan = isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key])
        assert same_nan or a[key] == b[key], key
    assert again.stats == plan.stats
    assert (again.success, again.reason, again.T) == (plan.success, plan.reason, plan.T)
    with pytest.raises(ValueError, match="format"):
        (tmp_path / "bad.json").write_text('{"format": "other", "version": 1}')
        Plan.load(tmp_path / "bad.json")


def _assert_collision_free(robot, ws, plan: Plan, n_sub: int = 40):
    """The plan's poses are the exact arcs of its controls, and the robot is clear of the
    walls at ``n_sub`` poses along every period (static overlap, not the planner's sweep)."""
    poses = rollout_controls(plan.start, plan.controls, plan.T)
    np.testing.assert_allclose(poses, plan.poses, atol=1e-9)
    t = np.linspace(0.0, plan.T, n_sub + 1)
    along = integrate_arc(poses[:-1, None, :], plan.controls[:, None, 0], plan.controls[:, None, 1], t)
    assert not np.any(collides(robot, ws, along.reshape(-1, 3)))
    assert plan.collision_free


def test_ccuf_paths_are_collision_free(small_robot):
    ws = _room()
    for kw in (dict(w_risk=0.0), dict(w_risk=2.0, margin=0.3), dict(mode="bottleneck")):
        plan = _planner(small_robot, ws, **kw).plan(START, GOAL)
        assert plan.success, plan.reason
        _assert_collision_free(small_robot, ws, plan)


def test_ccuf_on_a_generic_lattice(small_robot):
    """Hybrid lattice (arcs off the cell centres) with the coarse preset: success within
    the goal tolerance and a verified path."""
    ws = _room()
    planner = CCUFPlanner(
        small_robot,
        ws,
        estimate_lcu=False,
        cell=1.0,
        controls="coarse",
        goal_distance=1.0,
        goal_heading=0.4,
        margin=0.1,
        time_budget=20.0,
    )
    plan = planner.plan([2.0, 8.0, 0.0], [14.0, 8.0, 0.0])
    assert plan.success, plan.reason
    assert plan.goal_error[0] <= 1.0 and plan.goal_error[1] <= 0.4
    _assert_collision_free(small_robot, ws, plan)
    assert np.all(np.isnan(plan.lcu_estimated))


# ---------------------------------------------------------------------- LCUF
@pytest.fixture(scope="module")
def lcuf_world(default_robot):
    ws = corridor(half_width=12.0, x0=-60.0, x1=60.0)
    return default_robot, ws, LCUFPlanner(default_robot, ws, time_budget=3.0)


def test_lcuf_gradient_matches_finite_differences(lcuf_world):
    robot, ws, planner = lcuf_world
    start = np.array([-30.0, -2.0, 0.0])
    opt = _Optimizer(planner, start, 40)
    rng = np.random.default_rng(0)
    z = opt.fit(np.column_stack([np.full(40, 0.7), rng.uniform(-0.05, 0.05, 40)]))
    weights = rng.normal(size=(41, 3))

    def loss(q):
        return float(np.sum(weights * q)), weights.copy()

    _, grad = opt.value_and_grad(z, loss)
    eps = 1e-6
    numeric = [
        (opt.value_and_grad(z + eps * e, loss)[0] - opt.value_and_grad(z - eps * e, loss)[0]) / (2 * eps)
        for e in np.eye(len(z))
    ]
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-6)


def test_lcuf_improves_its_initial_guess(lcuf_world):
    """A guess that swerves toward the lower wall: the optimized path has a larger
    minimum LCU (estimated and exact), stays collision-free and ends near the goal."""
    robot, ws, planner = lcuf_world
    guess = ReferencePath.from_waypoints([[-35.0, 0.0], [-15.0, -5.0], [5.0, -5.0], [25.0, 0.0]])
    start, goal = guess.pose(0.0), guess.pose(guess.length)
    plan = planner.plan(start, goal, init=guess)
    assert plan.success, plan.reason
    guess_lcu = exact_lcu(robot, ws, guess.sample_every(0.5), 1.0, T).min()
    assert plan.min_lcu_estimated >= plan.stats["initial_min_lcu_estimated"]
    assert plan.min_lcu_exact > guess_lcu + 0.3
    _assert_collision_free(robot, ws, plan)
    # within the limits: speeds, turn rates and the acceleration limits per period
    v, w = plan.controls.T
    assert np.all((v >= planner.params.v_min - 1e-12) & (v <= robot.v_max + 1e-12))
    assert np.all(np.abs(w) <= robot.w_max + 1e-12)
    assert np.all(np.abs(np.diff(v)) <= robot.a_max * T + 1e-9)
    assert np.all(np.abs(np.diff(w)) <= robot.alpha_max * T + 1e-9)


def test_lcuf_margin_by_brute_force(lcuf_world):
    """Proposition 4.2 read off the plan: at poses along the optimized path, no straight
    nominal's box of size 0.95 min LCU collides (brute force of the definition); a box
    far larger does collide somewhere, so the check can fail."""
    robot, ws, planner = lcuf_world
    guess = ReferencePath.from_waypoints([[-35.0, 0.0], [-15.0, -5.0], [5.0, -5.0], [25.0, 0.0]])
    plan = planner.plan(guess.pose(0.0), guess.pose(guess.length), init=guess)
    assert plan.success, plan.reason
    poses = plan.poses[::4]
    ones = np.ones(len(poses))
    assert _box_collisions(robot, ws, poses, ones, ones, 0.95 * plan.min_lcu_exact, T) == 0
    assert _box_collisions(robot, ws, poses, ones, ones, 4.0 * plan.min_lcu_exact + 1.0, T) > 0


def test_lcuf_infeasible_problem_fails_cleanly(default_robot):
    """A wall across the corridor: the goal behind it cannot be reached. By default the
    geodesic guess says so before any optimization (no steps); from the straight line
    without restarts the optimizer tries and the plan says why it fails (no exception),
    its poses and margins still filled in."""
    ws = corridor(half_width=12.0) + Workspace.thin_wall([0.0, -12.0], [0.0, 12.0])
    default = LCUFPlanner(default_robot, ws, ccuf_expansions=200).plan([-30.0, 0.0, 0.0], [30.0, 0.0, 0.0])
    assert not default.success and default.steps == 0
    assert default.reason.startswith("no initial guess: geodesic: the goal is not reachable on the grid")
    planner = LCUFPlanner(default_robot, ws, time_budget=0.5, guess="straight", restarts=0)
    plan = planner.plan([-30.0, 0.0, 0.0], [30.0, 0.0, 0.0])
    assert not plan.success
    assert "collides" in plan.reason or "misses the goal" in plan.reason, plan.reason
    assert plan.steps > 0 and plan.poses.shape == (plan.steps + 1, 3)
    crossed = plan.poses[-1, 0] > 0.0
    assert not plan.collision_free if crossed else plan.goal_error[0] > planner.params.goal_distance


@pytest.mark.parametrize("pose, kind, match", BAD_POSES)
@pytest.mark.parametrize("which", ["start", "goal"])
def test_lcuf_rejects_bad_start_and_goal_before_optimizing(small_robot, pose, kind, match, which):
    planner = LCUFPlanner(small_robot, _room(), field=_NoField())
    planner._optimize = _no_call  # type: ignore[method-assign]
    args = (pose, GOAL) if which == "start" else (START, pose)
    with pytest.raises(kind, match=match) as err:
        planner.plan(*args)
    assert str(err.value).startswith(which) and "\n" not in str(err.value)


def test_lcuf_start_in_a_wall_and_start_at_the_goal(lcuf_world, monkeypatch):
    robot, ws, planner = lcuf_world
    monkeypatch.setattr(planner, "_optimize", _no_call)
    with pytest.raises(ValueError, match=r"^start \[-30.0, 10.0, 0.0\] puts the robot on or into a wall"):
        planner.plan([-30.0, 10.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^goal \[0.0, -11.0, 0.0\] puts the robot on or into a wall"):
        planner.plan([-30.0, 0.0, 0.0], [0.0, -11.0, 0.0])
    plan = planner.plan([-30.0, 0.0, 0.0], [-30.0, 0.0, 0.0])
    assert plan.success and plan.steps == 0 and plan.collision_free
    assert plan.lcu_exact.shape == (1,) and plan.min_lcu_exact > 1.0  # mid-corridor


class _NoField:
    """Stands in for the estimated field where no optimization may run."""

    def __call__(self, q):
        raise AssertionError("the field was queried")


def _no_call(*args, **kwargs):
    raise AssertionError("the optimizer ran although the input is bad")


def test_lcuf_bad_init(lcuf_world, small_robot):
    robot, ws, planner = lcuf_world
    start, goal = np.array([-35.0, 0.0, 0.0]), np.array([-5.0, 0.0, 0.0])
    cases = [
        (np.zeros((10, 3)), ValueError, r"init controls must have shape \(K, 2\) with K >= 2.*\(10, 3\)"),
        (np.zeros((1, 2)), ValueError, r"K >= 2 .*got shape \(1, 2\)"),
        (np.array([[1.0, 0.0], [np.nan, 0.0]]), ValueError, r"init control 1 = \[nan, 0.0\] is not finite"),
        ("straight", TypeError, "init must be a Plan, a ReferencePath, controls of shape"),
        ({"controls": []}, TypeError, "got dict"),
    ]
    ccuf = _planner(small_robot, _room()).plan(START, GOAL)  # a plan from elsewhere, T = 0.5
    empty = _planner(small_robot, _room(), max_expansions=1).plan(START, GOAL)
    cases += [
        (empty, ValueError, r"init plan has 0 steps, LCUF needs at least 2 \(init.success=False: expansion"),
        (ccuf, ValueError, r"init plan starts at \[2.0, 4.0, 0.0\], 37.2 unit from the start"),
    ]
    for init, kind, match in cases:
        with pytest.raises(kind, match=match):
            planner.plan(start, goal, init=init)
    other_t = LCUFPlanner(robot, ws, field=planner.field, T=0.25)
    with pytest.raises(ValueError, match=r"init plan has T = 0.5 s, the planner T = 0.25 s"):
        other_t.plan([2.0, 4.0, 0.0], goal, init=ccuf)


def test_lcuf_initialized_from_a_ccuf_plan(lcuf_world):
    robot, ws, planner = lcuf_world
    start, goal = np.array([-35.0, 0.0, 0.0]), np.array([-5.0, -3.0, 0.0])
    ccuf = CCUFPlanner(robot, ws, field=planner.field, cell=2.0, margin=0.2, time_budget=20.0).plan(
        start, goal
    )
    assert ccuf.success, ccuf.reason
    plan = planner.plan(start, goal, init=ccuf)
    assert plan.success, plan.reason
    assert plan.steps == ccuf.steps
    assert plan.min_lcu_estimated >= plan.stats["tracked_min_lcu_estimated"] - 1e-9
    _assert_collision_free(robot, ws, plan)


# ---------------------------------------------------------------------- plan, then follow
def test_plan_then_follow_reaches_the_goal_on_navigation():
    import gymnasium as gym

    import cuf_gym  # noqa: F401  (registers the envs)
    from agents import run_episode
    from agents.planning import PlanThenFollow

    env = gym.make("cuf_gym/Navigation-v0", scenario="passage90")
    agent = PlanThenFollow(env, planner="lcuf")
    episode = run_episode(env, agent, seed=0)
    assert agent.plan is not None and agent.plan.success, agent.plan.reason
    assert agent.path is not None and agent.scenario.path is agent.path
    assert episode.reached and not episode.collided
    agent.reset(seed=1)
    assert agent.plan is None and agent.scenario is env.unwrapped.scenario
