"""PlanThenFollow from the random starts of a Navigation env: it drives its plan forward, to the
goal, whatever direction of motion the drawn start carries."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from agents.planning import PlanThenFollow, ReplanningFollower
from agents.robust_follower import RobustFollowerParams
from agents.rollout import run_episode
from cuf_gym import scenarios
from cuf_gym.envs import NavigationEnv

NAV = "cuf_gym/Navigation-v1"
#: A held-out corridor and the env seed whose random start is a "backward" one (direction -1),
#: 10.8 unit from the goal.
CORRIDOR_SEED = 2**31
BACKWARD_SEED = 5


def _backward_env() -> gym.Env:
    env = gym.make(NAV, scenario=scenarios.random_corridor(CORRIDOR_SEED), cu_robot=0.2, starts="random")
    env.reset(seed=BACKWARD_SEED)
    assert _nav(env).direction == -1  # the case under test: the task carries direction -1
    return env


def _nav(env: gym.Env) -> NavigationEnv:
    base = env.unwrapped
    assert isinstance(base, NavigationEnv)
    return base


def test_plan_from_a_backward_start_is_driven_to_the_goal() -> None:
    env = _backward_env()
    agent = PlanThenFollow(env, planner="lcuf")
    ep = run_episode(env, agent, seed=BACKWARD_SEED, max_steps=200)
    assert agent.plan is not None and agent.plan.success
    assert ep.reached and not ep.collided, (ep.steps, ep.true_poses[-1])
    goal = np.asarray(_nav(env).goal)
    assert np.hypot(*(ep.true_poses[-1, :2] - goal[:2])) < np.hypot(*(ep.true_poses[0, :2] - goal[:2]))


@pytest.mark.parametrize("agent_type", [PlanThenFollow, ReplanningFollower])
def test_followers_of_a_plan_go_forward_on_a_backward_task(agent_type: type[PlanThenFollow]) -> None:
    env = _backward_env()
    agent = agent_type(env)
    agent.reset(seed=BACKWARD_SEED)
    assert agent.direction == 1 and agent.params.direction == 1


def test_backward_direction_is_refused() -> None:
    env = gym.make(NAV, scenario="general")
    with pytest.raises(ValueError, match="direction"):
        PlanThenFollow(env, direction=-1)
    with pytest.raises(ValueError, match="direction"):
        PlanThenFollow(env, RobustFollowerParams(direction=-1))
    assert PlanThenFollow(env, direction=1).given_params.direction == 1
