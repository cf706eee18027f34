"""RobustFollower (Algorithm 6.2) and the baselines through the real environment loop."""

from __future__ import annotations

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401  (registers the environments)
from agents import (
    ConventionalFollower,
    Mode,
    RegulatedPurePursuit,
    RobustFollower,
    SB3Agent,
    SeedFollower,
    run_episode,
)
from agents._follower_kernels import keep_curvature
from agents.control_law import commanded_curvature
from cuf_gym import scenarios
from cuf_gym.command_check import CommandCheck
from cuf_gym.geometry import (
    Workspace,
    command_bounds,
    swept_collides,
    wrap_angle,
)
from cuf_gym.scenarios import build_data
from tests.reference import command_check as reference


def make(scenario: str, **kw) -> gym.Env:
    return gym.make("cuf_gym/PathFollowing-v0", scenario=scenario, **kw)


def test_noise_free_straight_run_converges():
    """From (y_e, theta_e) = (10, pi/2), no noise, the seed's §6.1 gains: the lateral error
    ends below 0.05."""
    env = make("straight", cu_robot=0.0, sensor_noise=0.0)
    agent = RobustFollower(env, k1=10.0, k2=10.0, l_c=10.0, verify_commands=False)
    ep = run_episode(env, agent, seed=0)
    assert not ep.collided
    assert abs(ep.infos[-1]["y_e"]) < 0.05
    assert abs(ep.infos[0]["y_e"]) > 9.0


class ScriptedField:
    """A field whose LCU at single poses is ``values[k]`` (the test sets ``k`` each period);
    batches (the heading search) peak at the heading of the last single pose, so a turn
    toward ``theta_m`` ends at once."""

    def __init__(self, values, u_max=10.0):
        self.values = list(values)
        self.u_max = u_max
        self.k = 0
        self.heading = 0.0

    def __call__(self, q, direction=1):
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            self.heading = q[2]
            return self.values[self.k]
        return 5.0 - np.abs(np.angle(np.exp(1j * (q[:, 2] - self.heading))))

    def gradient(self, q, direction=1):
        return np.array([0.0, 1.0])


class Scripted(RobustFollower):
    script: ScriptedField

    @property
    def field(self):
        return self.script


def test_recovery_starts_below_lcu_min_and_ends_above_lcu_max():
    env = make("general", cu_robot=0.0, sensor_noise=0.0)
    agent = Scripted(env, verify_commands=False, recovery_cycles=50)
    lcu = [0.5, 0.5, 0.15] + [0.5] * 12 + [0.9, 1.05, 0.5]
    agent.script = ScriptedField(lcu)
    obs, _ = env.reset(seed=0, options={"start": "sim1"})
    agent.reset(seed=0)
    modes = []
    for k in range(len(lcu)):
        agent.script.k = k
        obs, *_ = env.step(agent.act(obs))
        modes.append(agent.mode)
    assert modes[:2] == [Mode.FOLLOWING, Mode.FOLLOWING]
    assert modes[2] is not Mode.FOLLOWING and agent.recovery_count == 1  # 0.15 < lcu_min
    # between lcu_min and lcu_max recovery goes on, above lcu_max it ends
    assert all(m is not Mode.FOLLOWING for m in modes[3:16])
    assert modes[16] is Mode.FOLLOWING and modes[17] is Mode.FOLLOWING
    assert agent.recovery_count == 1


class RefuseMotion:
    """A command check that accepts only standing still."""

    def first_safe(self, pose, candidates):
        return next(((v, w) for v, w in candidates if v == 0.0 and w == 0.0), None)


def test_recovery_starts_when_the_check_keeps_the_robot_at_rest():
    """LCU well above lcu_min, every moving command refused: after stall_periods at rest
    the follower starts the recovery (a tight corner)."""
    env = make("general", cu_robot=0.0, sensor_noise=0.0)
    agent = Scripted(env, stall_periods=3)
    agent.script = ScriptedField([0.8] * 6)
    obs, _ = env.reset(seed=0, options={"start": "sim1"})
    agent.reset(seed=0)
    agent._check = RefuseMotion()
    modes = []
    for k in range(6):
        agent.script.k = k
        obs, *_ = env.step(agent.act(obs))
        modes.append(agent.mode)
    assert modes[:3] == [Mode.FOLLOWING] * 3 and modes[3] is not Mode.FOLLOWING
    assert agent.recovery_count == 1


@pytest.mark.parametrize(
    "last, asked, expected",
    [
        ((0.0, 0.0), (0.5, 0.1), (0.1, 0.02)),  # from rest: v by a_max T, w = kappa v
        ((0.2, 0.0), (0.8, 0.4), (0.2, 0.1)),  # w lags: no faster than kappa = 0.5 allows
        ((1.0, 0.0), (1.0, 0.5), (0.9, 0.1)),  # no speed keeps kappa: slowest reachable
        ((0.3, 0.05), (-0.2, 0.0), (0.2, 0.0)),  # cannot reverse yet: stop as fast as possible
    ],
)
def test_keep_curvature_within_the_limits(last, asked, expected):
    """Table 6.1 limits, T = 0.5: |dv| <= 0.1 and |dw| <= 0.1 per period."""
    env = make("general")
    env.reset(seed=0)
    agent = RobustFollower(env)
    agent.reset(seed=0)
    agent._v, agent._w = last
    bounds = command_bounds(agent._v, agent._w, agent.robot, agent.T)
    np.testing.assert_allclose(keep_curvature(*asked, *bounds), expected, atol=1e-12)


def test_stabilizing_legs_alternate_direction():
    env = make("general", cu_robot=0.0, sensor_noise=0.0)
    agent = Scripted(env, verify_commands=False, leg_periods=3, recovery_cycles=50)
    agent.script = ScriptedField([0.1] + [0.5] * 20)
    obs, _ = env.reset(seed=0, options={"start": "sim1"})
    agent.reset(seed=0)
    signs = []
    for k in range(21):
        agent.script.k = k
        obs, *_ = env.step(agent.act(obs))
        if agent.mode is Mode.STABILIZING:
            signs.append(np.sign(agent._v))
    assert 1.0 in signs and -1.0 in signs


@pytest.mark.parametrize("cu", [0.2, 0.4])
def test_robust_follower_never_collides_from_a_start_near_the_walls(cu):
    """sim2 starts with the rear corner half a unit from a wall (exact LCU 0.14)."""
    env = make("general", cu_robot=cu)
    for seed in range(3):
        ep = run_episode(
            env, RobustFollower(env, cu_robot=cu), seed=seed, options={"start": "sim2"}, max_steps=150
        )
        assert not ep.collided


def test_conventional_follower_collides_where_the_robust_one_does_not():
    """sim4 (sim2's start near the top wall, wheel-speed noise 0.4): the conventional
    follower touches a wall, the robust one does not (same seed, same noise draws up to
    its first different command)."""
    env = make("general", cu_robot=0.4)
    ep = run_episode(env, ConventionalFollower(env), seed=0, options={"start": "sim2"})
    assert ep.collided  # the seed's point: a conventional follower hits the wall
    ep = run_episode(env, RobustFollower(env), seed=0, options={"start": "sim2"}, max_steps=200)
    assert not ep.collided


@pytest.mark.parametrize("agent_cls", [RobustFollower, ConventionalFollower])
def test_followers_complete_sim1(agent_cls):
    env = make("general")
    ep = run_episode(env, agent_cls(env), seed=0, options={"start": "sim1"})
    assert ep.reached and not ep.collided
    assert np.all(np.abs(ep.actions) <= 1.0)


def test_pure_pursuit_follows_the_path_on_passage90():
    env = make("passage90")
    ep = run_episode(env, RegulatedPurePursuit(env), seed=0)
    assert ep.reached and not ep.collided
    assert np.mean(np.abs(ep.series("y_e"))) < 1.0


def test_accepted_commands_and_their_braking_are_exactly_free():
    """What CommandCheck accepts from the true pose (no sensing error), held for one period
    with the nominal wheel speeds, is collision-free under the exact sweep."""
    env = make("general")
    sc = env.unwrapped.scenario
    check = CommandCheck(sc.robot, sc.workspace, 0.2, 0.0, 0.5)
    rng = np.random.default_rng(0)
    path_q = sc.path.sample_every(1.0)
    accepted = 0
    for q0 in path_q[rng.integers(0, len(path_q), 200)]:
        q = q0 + rng.uniform([-2, -2, -0.3], [2, 2, 0.3])
        v, w = rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)
        if check.is_safe(q, v, w):
            accepted += 1
            assert not swept_collides(sc.robot, sc.workspace, q, v, w, 0.5)
    assert 10 < accepted < 200


@pytest.mark.parametrize("scenario", ["general", "passage90"])
def test_command_check_matches_its_reference(scenario):
    """The compiled check (gap broad phase, early exit) decides exactly as the reference."""
    sc = make(scenario).unwrapped.scenario
    check = CommandCheck(sc.robot, sc.workspace, 0.2, 0.3, 0.5, wall_margin=0.2)
    rng = np.random.default_rng(1)
    path_q = sc.path.sample_every(1.0)
    verdicts = []
    for q0 in path_q[rng.integers(0, len(path_q), 150)]:
        q = tuple(q0 + rng.uniform([-3, -3, -0.3], [3, 3, 0.3]))
        v, w = rng.uniform(-1.0, 1.0), rng.uniform(-0.4, 0.4)
        margin = check.first_margin(q)
        verdict = check.is_safe(q, v, w, margin)
        assert verdict == reference.is_safe(check, q, v, w, margin), (q, v, w)
        verdicts.append(verdict)
    assert 10 < sum(verdicts) < 140


def test_sb3_policy_runs_through_the_same_loop():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    env = make("general")
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=0, device="cpu")
    ep = run_episode(env, SB3Agent(model), seed=0, options={"start": "sim1"}, max_steps=20)
    assert ep.steps > 0 and ep.actions.shape[1] == 2


def test_bad_parameters():
    env = make("general")
    with pytest.raises(ValueError, match="lcu_min"):
        RobustFollower(env, lcu_min=2.0)
    with pytest.raises(ValueError, match="safety_factor"):
        RobustFollower(env, safety_factor=1.0)
    with pytest.raises(TypeError, match="not a cuf_gym environment"):
        RobustFollower(gym.make("CartPole-v1"))


def test_a_recovery_pinned_at_a_wall_escapes():
    """Sim 4 (sim 2 with cu_robot = 0.4) in the first reconstruction of ``general`` (its top
    wall 0.15-0.5 unit lower above the sim 2 start): the recovery drives the robot to
    within a hundredth of a unit of the top wall, where its manoeuvre asks for no motion.
    The escape (a verified ascent of the field) gets it out: it reaches the path's end
    without a collision, and every escape command verifies against an independent check."""
    lower = {-22.0: 13.0, -15.0: 12.8, -10.0: 12.8}
    top = [(x, lower.get(float(x), y)) for x, y in build_data._GENERAL_TOP]
    general = scenarios.load("general")
    walls = Workspace.boundary(np.array(build_data._GENERAL_BOTTOM + top[::-1], dtype=np.float64))
    env = make(dataclasses.replace(general, workspace=walls), cu_robot=0.4, sensor_noise=0.0)
    agent = RobustFollower(env, cu_robot=0.4)
    check = None
    obs, _ = env.reset(seed=0, options={"start": "sim2"})
    agent.reset(seed=0)
    for _ in range(576):
        before = agent.escapes
        q = agent.sensed_pose(obs)
        action = agent.act(obs)
        if agent.escapes > before:
            check = check or CommandCheck.for_task(agent.task, 0.4)
            assert check.is_safe(q, agent._v, agent._w)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    assert agent.escapes > 0 and check is not None
    assert info["success"] and not info["collision"]


def test_seed_follower_is_the_seed_algorithm_alone(monkeypatch: pytest.MonkeyPatch):
    """SeedFollower: no check, no stall recovery, no turn-rate limit, theta_m over every
    heading; with these it still follows sim 1 to the end."""
    env = make("general")
    seed = SeedFollower(env)
    assert not seed.params.verify_commands and seed.params.stall_periods is None
    assert SeedFollower(env, verify_commands=True).params.verify_commands  # a keyword still wins
    ep = run_episode(env, SeedFollower(env), seed=0, options={"start": "sim1"})
    assert ep.reached and not ep.collided
    env.reset(seed=0, options={"start": "sim1"})
    robust = RobustFollower(env)
    for agent in (seed, robust):
        agent.reset(seed=0)
        agent._s_hint = 0.0
    assert seed._stoppable(1.0, -0.01) == 1.0 and robust._stoppable(1.0, -0.01) < 1.0
    # following with a large heading error: the seed turns at the law's rate w = kappa v,
    # the robust follower no faster than it can stop at the heading the law settles at
    for agent in (seed, robust):
        agent.lcu = 5.0
    errors = (0.0, 8.0, 2.5, 0.0)  # s, y_e, theta_e, kappa_R
    (v_s, w_s), (v_r, w_r) = seed._follow(*errors), robust._follow(*errors)
    kappa = commanded_curvature(8.0, 2.5, 0.0, 1, seed.params.k1, seed.params.k2, seed.params.l_c)
    assert v_s == v_r > 0 and w_s == pytest.approx(kappa * v_s) and abs(w_r) < abs(w_s)
    # a field whose best heading points back along the path (tangent + pi): the seed's
    # search finds it, the robust follower's window of +-pi/2 about the tangent cannot
    q = np.array(env.unwrapped.scenario.starts["sim1"])
    back = float(env.unwrapped.scenario.path.heading(0.0)) + np.pi
    fake = lambda poses, direction=1: np.cos(np.asarray(poses)[:, 2] - back)  # noqa: E731
    monkeypatch.setattr(RobustFollower, "field", property(lambda self: fake))
    assert abs(wrap_angle(seed._best_heading(q) - back)) < 0.05
    assert abs(wrap_angle(robust._best_heading(q) - back)) >= np.pi / 2 - 1e-9


def test_end_speed_ramps_down_to_the_path_end():
    """end_speed = 0 (the seed's user-given final speed): on the straight path the speed
    falls as the path's end nears, within what the deceleration limit can still stop from;
    without it the robot arrives at full speed."""
    env = make("straight", cu_robot=0.0, sensor_noise=0.0)
    length = env.unwrapped.scenario.path.length
    a_max = env.unwrapped.robot.a_max
    x, y, th = env.unwrapped.scenario.path.pose(length - 12.0)
    start = {"start": (float(x), float(y), float(th)), "command": (1.0, 0.0)}
    fast = run_episode(env, RobustFollower(env), seed=0, options=start)
    ramp = run_episode(env, RobustFollower(env, end_speed=0.0), seed=0, options=start)
    assert fast.reached and ramp.reached
    assert fast.infos[-1]["command"][0] >= 0.85
    T = env.unwrapped.T
    for info in ramp.infos:  # the command was issued up to v T = T unit before this s
        left = length - info["s"] + T
        assert info["command"][0] <= math.sqrt(2.0 * a_max * max(left, 0.0)) + a_max * T + 1e-9
    assert ramp.infos[-1]["command"][0] < 0.8 and ramp.steps > fast.steps  # 1.5 unit from the end
    with pytest.raises(ValueError, match="end_speed"):
        RobustFollower(env, end_speed=-1.0)


def test_reset_warns_where_the_projection_on_the_path_is_not_unique():
    """Conditions 6.1/6.2 at reset: the polynomial path's vertex is tighter than the
    robot's reach (a warning names the stretches); general's projection is unique."""
    env = make("polynomial")
    env.reset(seed=0)
    agent = RobustFollower(env)
    with pytest.warns(UserWarning, match="Algorithm 6.1"):
        agent.reset(seed=0)
    assert not agent.projection.unique and agent.projection.intervals
    env = make("general")
    env.reset(seed=0)
    agent = RobustFollower(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        agent.reset(seed=0)
    assert agent.projection.unique
