"""PlanThenFollow's fallbacks when planning fails or is refused."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from agents.planning import LCUFPlanner, PlanThenFollow
from agents.planning.plan import failed_plan

NAV = "cuf_gym/Navigation-v0"


def _first_act(monkeypatch: pytest.MonkeyPatch, plan_impl) -> PlanThenFollow:
    monkeypatch.setattr(LCUFPlanner, "plan", plan_impl)
    env = gym.make(NAV, scenario="general")
    agent = PlanThenFollow(env, planner="lcuf")
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    action = agent.act(obs)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    return agent


def test_failed_plan_falls_back_to_the_scenario_path(monkeypatch: pytest.MonkeyPatch) -> None:
    def fails(self, start, goal, init=None):
        return failed_plan("lcuf", start, goal, 0.5, "stalled", 0.0, {})

    agent = _first_act(monkeypatch, fails)
    assert agent.plan is not None and not agent.plan.success and agent.plan.reason == "stalled"
    assert agent.path is agent.task.scenario.path and agent.scenario is agent.task.scenario


def test_refused_start_falls_back_with_the_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuses(self, start, goal, init=None):
        raise ValueError("start puts the robot on or into a wall")

    agent = _first_act(monkeypatch, refuses)
    assert not agent.plan.success and "into a wall" in agent.plan.reason
    assert agent.path is agent.task.scenario.path
