"""The task spec, the observation codec and the agents' binding to them."""

from __future__ import annotations

import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from agents import ConventionalFollower, RegulatedPurePursuit, RobustFollower, run_episode
from cuf_gym.envs.task import Task
from cuf_gym.lcu import field as field_module

PF = "cuf_gym/PathFollowing-v0"


def test_task_carries_what_a_model_based_agent_may_know() -> None:
    env = gym.make(PF, scenario="general", cu_robot=0.35, sensor_noise=(0.1, 0.05, 0.02), safety_buffer=0.1)
    with pytest.raises(RuntimeError, match="reset"):
        _ = env.unwrapped.task
    env.reset(seed=0, options={"start": "sim3"})
    task = env.unwrapped.task
    assert isinstance(task, Task)
    assert task.cu_robot == 0.35 and task.sensor_noise == (0.1, 0.05, 0.02) and task.safety_buffer == 0.1
    assert task.direction == -1 and task.T == 0.5 and task.time_limit == pytest.approx(288.0, abs=1.0)
    assert task.workspace is env.unwrapped.scenario.workspace and task.robot.a_max > 0
    expected = math.hypot(0.1, 0.05) + task.robot.characteristic_length * 0.02
    assert task.sensing_margin == pytest.approx(expected)
    q = env.unwrapped.true_pose
    assert task.field(q) == pytest.approx(env.unwrapped.field(q))


def test_codec_decodes_without_the_env() -> None:
    """A pickled task (another process) decodes the env's observations as the env does,
    and the decoded quantities match the true ones where there is no sensor noise."""
    env = gym.make(PF, scenario="random", sensor_noise=0.0, cu_robot=0.0)
    obs, info = env.reset(seed=3)
    task = pickle.loads(pickle.dumps(env.unwrapped.task))
    for _ in range(5):
        obs, _, _, _, info = env.step(np.array([0.6, 0.2]))
    d = task.codec.decode(obs)
    np.testing.assert_allclose(d["pose"], info["true_pose"], atol=1e-4)
    assert d["y_e"] == pytest.approx(info["y_e"], abs=1e-5)
    assert d["lcu_forward"] == pytest.approx(info["lcu_true_forward"], rel=1e-5)
    assert d["time_left"] == pytest.approx(task.time_limit - info["t"], abs=1e-3)
    assert d["v"] == pytest.approx(info["command"][0], abs=1e-6)
    # theta_m relative to the heading, and in the world frame when the pose is known
    offset = math.remainder(d["theta_m"] - d["pose"][2] - d["theta_m_relative"], 2 * math.pi)
    assert offset == pytest.approx(0.0)


def test_lcu_entries_resolve_the_values_that_occur() -> None:
    """The LCU entries spread over their range: an LCU of 0.2 reads 0.2 / 1.2, not 0.02."""
    env = gym.make(PF, scenario="general", sensor_noise=0.0)
    obs, info = env.reset(seed=0)
    layout = env.unwrapped.layout
    f = obs[layout.slices["lcu"]][0]
    lcu = info["lcu_true_forward"]
    assert f == pytest.approx(lcu / (lcu + 1.0), rel=1e-5)
    ye = obs[layout.slices["path"]][0]
    assert ye == pytest.approx(info["y_e"] / (abs(info["y_e"]) + 2.0), rel=1e-5)


def test_follower_uses_the_envs_cu_robot_and_the_robots_length() -> None:
    env = gym.make(PF, scenario="general", cu_robot=0.8)
    agent = RobustFollower(env)
    env.reset(seed=0)
    agent.reset(seed=0)
    assert agent.params.cu_robot == 0.8
    assert agent.params.l_c == env.unwrapped.robot.characteristic_length
    assert RobustFollower(env, cu_robot=0.3).given_params.cu_robot == 0.3


def test_agents_built_before_the_first_reset_load_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    env = gym.make(PF, scenario="random")

    def no_field(*args, **kwargs):
        raise AssertionError("construction built a field")

    monkeypatch.setattr(field_module.LCUField, "__init__", no_field)
    agents = [RobustFollower(env), ConventionalFollower(env), RegulatedPurePursuit(env)]
    monkeypatch.undo()
    for agent in agents:
        ep = run_episode(env, agent, seed=1, max_steps=5)
        assert ep.steps == 5 and not ep.collided


def test_agents_run_beside_a_vector_env_given_the_task() -> None:
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(PF, scenario="random") for _ in range(2)])
    obs, _ = envs.reset(seed=[5, 6])
    agents = [RobustFollower(), RobustFollower()]
    tasks = envs.get_attr("task")
    assert tasks[0].scenario.name != tasks[1].scenario.name
    for agent, task in zip(agents, tasks, strict=True):
        agent.reset(seed=0, task=task)
    for _ in range(3):
        actions = np.stack([a.act(o) for a, o in zip(agents, obs, strict=True)])
        obs, *_ = envs.step(actions)
    single = gym.make(PF, scenario="random")
    o, _ = single.reset(seed=5)
    solo = RobustFollower(single)
    solo.reset(seed=0)
    first = solo.act(o)
    agents[0].reset(seed=0, task=tasks[0])
    np.testing.assert_array_equal(first, agents[0].act(envs.reset(seed=[5, 6])[0][0]))
    with pytest.raises(ValueError, match="task="):
        RobustFollower().reset(seed=0)


@pytest.mark.parametrize("bad", [math.nan, -1.0, math.inf])
def test_agent_parameters_are_validated(bad: float) -> None:
    with pytest.raises(ValueError, match="cu_robot"):
        RobustFollower(cu_robot=bad)
    with pytest.raises(ValueError, match="l_c"):
        ConventionalFollower(l_c=bad)
    with pytest.raises(ValueError, match="V"):
        RegulatedPurePursuit(V=bad)


def test_a_reset_keeps_the_task_while_what_it_holds_is_the_same() -> None:
    """A reset keeps the last task while all it is made of is the same, and makes a new
    one when any of it changes (here the direction, and the noise set between resets)."""
    env = gym.make(PF, scenario="general").unwrapped
    env.reset(seed=0)
    first = env.task
    env.reset()
    assert env.task is first
    env.reset(options={"direction": -1, "start": "sim3"})
    assert env.task is not first and env.task.direction == -1
    env.cu_robot = 0.35
    env.reset()
    assert env.task.cu_robot == 0.35 and env.task.direction == 1
    kept = env.task
    env.reset()
    assert env.task is kept
