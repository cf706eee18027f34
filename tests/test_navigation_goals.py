"""Drawn navigation goals (``goals="random"``): on the path, clear, apart from the start, seeded."""

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from cuf_gym.envs.navigation import NavigationEnv
from cuf_gym.geometry.collision import collides
from cuf_gym.scenarios import Scenario


def _goals(seed: int, n: int) -> list[tuple[tuple[float, ...], Scenario, tuple[float, ...]]]:
    """``n`` episodes' (goal, scenario, start) from seeds ``seed, seed + 1, ...``."""
    env = gym.make("cuf_gym/Navigation-v1", scenario="random", starts="random", goals="random")
    out = []
    for k in range(n):
        env.reset(seed=seed + k)
        base = env.unwrapped
        assert isinstance(base, NavigationEnv)
        out.append((base.goal, base.scenario, base.true_pose))
    return out


def test_drawn_goals_lie_on_the_path_clear_and_apart_from_the_start():
    kinds = set()
    for goal, scenario, start in _goals(0, 12):
        path = scenario.path
        proj = path.project(goal[:2])
        assert abs(proj.y_e) < 1e-6  # on the reference path
        assert not collides(scenario.robot, scenario.workspace, goal)
        s0 = path.project(start[:2]).s
        assert abs(proj.s - s0) >= NavigationEnv.MIN_GOAL_SEPARATION - 1e-6
        theta_r = proj.theta_R
        along = np.cos(goal[2] - theta_r)  # +1: heading along the path, -1: against it
        assert abs(abs(along) - 1.0) < 1e-6
        assert (along > 0) == (proj.s > s0)  # heading from the start towards the goal
        kinds.add(proj.s > s0)
    assert kinds == {True, False}  # goals ahead and behind among 12 draws


def test_drawn_goals_follow_the_seed_and_the_default_is_the_scenario_goal():
    first = [g for g, _, _ in _goals(5, 3)]
    again = [g for g, _, _ in _goals(5, 3)]
    assert first == again
    env = gym.make("cuf_gym/Navigation-v1", scenario="random", starts="random")
    env.reset(seed=5)
    base = env.unwrapped
    assert base.goal == tuple(float(v) for v in base.scenario.goal)
    assert first[0] != base.goal
    # a goal passed to reset wins over a drawn one
    env2 = gym.make("cuf_gym/Navigation-v1", scenario="general", goals="random")
    env2.reset(seed=0, options={"goal": (26.0, 4.0, 0.016)})
    assert env2.unwrapped.goal == (26.0, 4.0, 0.016)


def test_bad_goals_argument_is_refused():
    with pytest.raises(ValueError, match="goals must be"):
        gym.make("cuf_gym/Navigation-v1", goals="anywhere")
