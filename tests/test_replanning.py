"""ReplanningFollower: replans from the sensed pose while following, keeps only good replans."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from agents.planning import LCUFPlanner, ReplanningFollower
from agents.planning.plan import failed_plan
from agents.robust_follower import Mode

NAV = "cuf_gym/Navigation-v0"


def _run(agent: ReplanningFollower, env: gym.Env, steps: int, seed: int = 0) -> None:
    obs, _ = env.reset(seed=seed)
    agent.reset(seed=seed)
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(agent.act(obs))
        assert not (terminated or truncated)


def test_replans_start_at_the_sensed_pose_and_become_the_path() -> None:
    env = gym.make(NAV, scenario="passage90")
    agent = ReplanningFollower(env, replan_every=4)
    _run(agent, env, 13)
    assert agent.replans == 3, "a replan every 4 periods after the first plan"
    assert agent.replans_kept >= 1 and agent.replan_seconds > 0
    plan = agent.plan
    assert plan is not None and plan.success and plan.stats.get("guess") == "warm"
    # the followed path is the spline through the kept plan, which starts at the pose
    # sensed when it was made
    assert np.allclose(agent.path.point(0.0), plan.poses[0, :2], atol=1e-6)
    assert agent.scenario.path is agent.path
    # the follower's compiled sensing follows the new path, not the first one
    q = np.asarray(agent.path.point(3.0).tolist() + [0.1])
    for hint in (None, 2.0):
        agent._s_hint = hint
        want = (*agent.path.errors(q, hint), agent.field._value(q[0], q[1], q[2], agent.direction))
        assert agent._sense(q) == want


def test_a_failed_replan_keeps_the_current_path(monkeypatch: pytest.MonkeyPatch) -> None:
    def fails(self, previous, start=None, *, shift=1, exact=False):
        return failed_plan("lcuf", np.asarray(start), previous.goal, 0.5, "collides", 0.0, {})

    monkeypatch.setattr(LCUFPlanner, "replan", fails)
    env = gym.make(NAV, scenario="passage90")
    agent = ReplanningFollower(env, replan_every=3)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    obs, *_ = env.step(agent.act(obs))
    first, path = agent.plan, agent.path
    for _ in range(6):
        obs, *_ = env.step(agent.act(obs))
    assert agent.replans == 2 and agent.replans_kept == 0
    assert agent.plan is first and agent.path is path


def test_no_replan_while_recovering(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[int] = []
    monkeypatch.setattr(ReplanningFollower, "_replan", lambda self, q: calls.append(1))
    env = gym.make(NAV, scenario="passage90")
    agent = ReplanningFollower(env, replan_every=1)
    obs, _ = env.reset(seed=0)
    agent.reset(seed=0)
    obs, *_ = env.step(agent.act(obs))
    agent.mode = Mode.STABILIZING
    agent.target = agent.sensed_pose(obs)
    agent.act(obs)
    assert calls == []


@pytest.mark.parametrize("bad", [0, -2, 1.5, "3"])
def test_replan_every_must_be_a_positive_integer(bad) -> None:
    with pytest.raises(ValueError, match="replan_every"):
        ReplanningFollower(replan_every=bad)
