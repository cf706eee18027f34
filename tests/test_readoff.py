"""Tests of the seed's CCUF control sets and of the read-off of a plan's safe speed and
tolerable control uncertainty (agents/planning/readoff.py)."""

import numpy as np
import pytest

from agents.planning import CCUFParams, ControlSet, evaluate_controls, read_off, tolerable_cu_at
from cuf_gym import scenarios
from cuf_gym.geometry import vw_to_wheels
from cuf_gym.lcu import exact_ccu

TOL = 1e-3  # exact_ccu's default bisection tolerance


@pytest.fixture(scope="module")
def case():
    """A plan of the seed's speeds out of the passage90 start: straight, a left arc at the
    minimum speed, a right arc, straight at the minimum speed."""
    sc = scenarios.load("passage90")
    u = np.array([(0.6, 0.0)] * 8 + [(0.4, 0.2)] * 4 + [(0.6, -0.2)] * 4 + [(0.4, 0.0)] * 4)
    plan = evaluate_controls(sc.robot, sc.workspace, sc.start, sc.goal, u, 0.5, planner="test")
    assert plan.collision_free
    return sc, plan


def _ccu_at_period(sc, plan, k: int, c: float) -> float:
    """Exact CCU of step k with its own wheel speeds held for c T (the speed-period trade)."""
    v_r, v_l = vw_to_wheels(*plan.controls[k], sc.robot.wheelbase)
    return float(exact_ccu(sc.robot, sc.workspace, plan.poses[k], v_r, v_l, c * plan.T))


def test_seed_control_sets() -> None:
    first, second = ControlSet.preset("seed"), ControlSet.preset("seed_fine")
    assert first == ControlSet.seed(1) and second == ControlSet.seed(2)
    for cs in (first, second):
        v = cs.array()[:, 0]
        assert v.min() == 0.4 and v.max() == 0.6  # "the minimum value (0.4 unit/second)"
    # the second search: more turn rates for a given speed, the same speeds
    for speed in (0.4, 0.6):
        n1 = np.sum(first.array()[:, 0] == speed)
        n2 = np.sum(second.array()[:, 0] == speed)
        assert (n1, n2) == (3, 5)
    assert second.array()[:, 1].min() >= -0.2 and CCUFParams(controls="seed_fine").controls == second
    with pytest.raises(ValueError, match="two CCUF searches"):
        ControlSet.seed(3)


def test_safe_speed_against_the_exact_ccu_at_the_scaled_period(case) -> None:
    sc, plan = case
    cu = 3.0  # above some steps' CCU and below others'
    ro = read_off(plan, sc.robot, sc.workspace, cu)
    np.testing.assert_array_equal(ro.tolerable_cu, plan.ccu_exact)
    np.testing.assert_array_equal(ro.speed, np.abs(plan.controls[:, 0]))
    with np.errstate(divide="ignore"):  # w = 0: no turn-rate limit
        limit = np.minimum(sc.robot.v_max / ro.speed, sc.robot.w_max / np.abs(plan.controls[:, 1]))
    for k in range(plan.steps):
        c = ro.safe_scale[k]
        assert _ccu_at_period(sc, plan, k, c) >= cu - TOL  # safe at the reported scale
        if ro.at_limit[k]:
            assert c == pytest.approx(limit[k])
        else:  # and unsafe just beyond it (monotone in the scale)
            assert _ccu_at_period(sc, plan, k, c + 2e-3 * limit[k]) < cu
    slower = plan.ccu_exact < cu
    assert slower.any() and (~slower).any()
    assert np.all(ro.safe_speed[slower] < ro.speed[slower])
    assert np.all(ro.safe_speed[~slower] >= ro.speed[~slower])
    np.testing.assert_allclose(ro.safe_speed, ro.safe_scale * ro.speed)


def test_seed_read_off_claims(case) -> None:
    """Figs. 4.5-4.6: with the path's minimum CCU as the required uncertainty, every step is
    safe at its own speed, the step of the minimum CCU at no more, and at the speed the
    read-off gives (at least the set's minimum speed) every step keeps the minimum CCU
    whatever its turn rate."""
    sc, plan = case
    ro = read_off(plan, sc.robot, sc.workspace)
    assert ro.required_cu == plan.min_ccu == ro.min_tolerable_cu
    assert np.all(ro.safe_scale >= 1.0)
    k = int(np.argmin(plan.ccu_exact))
    assert ro.safe_scale[k] == pytest.approx(1.0, abs=2e-3)
    assert ro.max_speed >= ro.speed.min() - 1e-12 and ro.max_speed == ro.safe_speed[ro.binding_step]
    for speed in (ro.max_speed, ro.speed.min()):  # "below 0.4 unit/second"
        assert np.all(tolerable_cu_at(plan, sc.robot, sc.workspace, speed) >= plan.min_ccu - TOL)
    faster = tolerable_cu_at(plan, sc.robot, sc.workspace, ro.max_speed * 1.05)
    assert faster[ro.binding_step] < plan.min_ccu


def test_lower_requirement_allows_more_speed(case) -> None:
    sc, plan = case
    strict, loose = (read_off(plan, sc.robot, sc.workspace, cu) for cu in (3.5, 2.0))
    assert np.all(loose.safe_speed >= strict.safe_speed) and loose.max_speed > strict.max_speed
    easy = read_off(plan, sc.robot, sc.workspace, 0.5)
    assert easy.at_limit.all() and easy.max_speed == pytest.approx(sc.robot.v_max)


def test_turn_in_place_and_rest() -> None:
    sc = scenarios.load("general")
    start = sc.starts["sim1"]
    u = np.array([(0.5, 0.0), (0.0, 0.2), (0.0, 0.0), (0.5, 0.1)])
    plan = evaluate_controls(sc.robot, sc.workspace, start, start, u, 0.5, planner="test")
    ro = read_off(plan, sc.robot, sc.workspace, 0.3)
    assert ro.safe_speed[1] == 0.0 and ro.safe_scale[1] > 0  # the turn rate scales
    assert np.isnan(ro.safe_scale[2]) and ro.safe_speed[2] == 0.0
    assert ro.binding_step in (0, 3) and np.isfinite(ro.max_speed)
    ccu = tolerable_cu_at(plan, sc.robot, sc.workspace, 0.25)
    assert ccu[1] == pytest.approx(plan.ccu_exact[1]) and ccu[2] == pytest.approx(plan.ccu_exact[2])


def test_bad_input(case) -> None:
    sc, plan = case
    unevaluated = evaluate_controls(
        sc.robot, sc.workspace, sc.start, sc.goal, plan.controls, 0.5, planner="test", exact=False
    )
    with pytest.raises(ValueError, match="no exact CCU"):
        read_off(unevaluated, sc.robot, sc.workspace)
    empty = evaluate_controls(sc.robot, sc.workspace, sc.start, sc.goal, np.zeros((0, 2)), 0.5, planner="t")
    with pytest.raises(ValueError, match="no steps"):
        read_off(empty, sc.robot, sc.workspace)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="required_cu"):
            read_off(plan, sc.robot, sc.workspace, bad)
    with pytest.raises(ValueError, match="resolution"):
        read_off(plan, sc.robot, sc.workspace, resolution=1.0)
    with pytest.raises(ValueError, match="speed"):
        tolerable_cu_at(plan, sc.robot, sc.workspace, 0.0)
    with pytest.raises(TypeError):
        read_off(plan.controls, sc.robot, sc.workspace)  # type: ignore[arg-type]
