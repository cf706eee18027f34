"""Tests of the Gymnasium environments (cuf_gym.envs)."""

from __future__ import annotations

import math
import pickle
import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym
from cuf_gym import scenarios
from cuf_gym.envs import ENV_IDS, register_envs
from cuf_gym.envs.simulation import BROAD_PHASE, Simulation, n_substeps
from cuf_gym.envs.validation import compare_with_exact
from cuf_gym.geometry import Robot, Workspace, integrate_arc, wrap_angle
from cuf_gym.geometry.kinematics import arc_pose
from cuf_gym.path import ReferencePath
from cuf_gym.scenarios import Scenario

PF, NAV = "cuf_gym/PathFollowing-v0", "cuf_gym/Navigation-v0"


def _box_scenario(path_end: float = 100.0, wall_x: float = 40.0) -> Scenario:
    """A 50 x 40 box; straight path along +x from (0, 0); the front wall at ``wall_x``."""
    ws = Workspace.boundary([[-10.0, -20.0], [wall_x, -20.0], [wall_x, 20.0], [-10.0, 20.0]])
    path = ReferencePath.from_waypoints([[0.0, 0.0], [path_end, 0.0]])
    return Scenario("box", Robot.default(), ws, path, (0.0, 0.0, 0.0), (path_end, 0.0, 0.0))


def _rollout(env: gym.Env, seed: int, n: int, actions: np.ndarray, options=None):
    out = [env.reset(seed=seed, options=options)]
    for a in actions[:n]:
        step = env.step(a)
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


def _assert_same(a, b) -> None:
    assert type(a) is type(b)
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _assert_same(a[k], b[k])
    elif isinstance(a, tuple | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


# ---------------------------------------------------------------- registration, API checks
def test_ids_registered_idempotently() -> None:
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        register_envs()
        import importlib

        importlib.reload(cuf_gym)
    assert gym.spec(PF).max_episode_steps is None  # the env's own time_limit ends episodes


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env_without_warnings(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("kwargs", [{}, {"dict_obs": True, "n_rays": 8, "scenario": "random"}])
def test_sb3_check_env_without_warnings(env_id: str, kwargs: dict) -> None:
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, warn=True)
    env.close()


# ---------------------------------------------------------------- determinism, pickling, vectors
@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("kwargs", [{}, {"scenario": "random", "noise_per_substep": True, "n_rays": 4}])
def test_same_seed_same_trajectory(env_id: str, kwargs: dict) -> None:
    actions = np.random.default_rng(1).uniform(-1, 1, (60, 2)).astype(np.float32)
    a = _rollout(gym.make(env_id, **kwargs), 7, 60, actions)
    b = _rollout(gym.make(env_id, **kwargs), 7, 60, actions)
    _assert_same(a, b)
    c = _rollout(gym.make(env_id, **kwargs), 8, 60, actions)
    assert not np.array_equal(a[1][0], c[1][0])  # another seed, another noise


def test_random_scenario_deterministic_per_seed() -> None:
    env = gym.make(PF, scenario="random").unwrapped
    env.reset(seed=3)
    first = env.scenario
    env.reset(seed=3)
    assert env.scenario == first
    env.reset(seed=4)
    assert env.scenario != first
    with pytest.raises(RuntimeError, match="reset"):
        _ = gym.make(PF, scenario="random").unwrapped.scenario


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickled_copy_continues_identically(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.6, 0.1], dtype=np.float32))
    blob = pickle.dumps(env)
    assert len(blob) < 5_000_000  # without the field (100 MB of templates): rebuilt on use
    copy = pickle.loads(blob)
    for _ in range(5):
        a = np.array([0.5, -0.2], dtype=np.float32)
        _assert_same(env.step(a), copy.step(a))


def test_vector_envs_run() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    # "module:id" so that spawned workers import (and register) cuf_gym; spawn, because
    # forking a process that already runs OpenMP threads (numba, torch) is unsafe.
    fns = [partial(gym.make, f"cuf_gym:{PF}"), partial(gym.make, f"cuf_gym:{PF}", scenario="random")]
    for vec in (gym.vector.SyncVectorEnv(fns), gym.vector.AsyncVectorEnv(fns, context="spawn")):
        obs, _ = vec.reset(seed=0)
        assert obs.shape == (2, 19)
        for _ in range(3):
            obs, rew, term, trunc, info = vec.step(vec.action_space.sample())
        assert rew.shape == (2,) and info["true_pose"].shape == (2, 3)
        vec.close()
    venv = make_vec_env(NAV, n_envs=2, seed=0)
    venv.reset()
    for _ in range(3):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.close()


# ---------------------------------------------------------------- reset and action handling
def test_start_in_wall_raises_clear_error() -> None:
    env = gym.make(PF)
    with pytest.raises(ValueError, match="in collision"):
        env.reset(seed=0, options={"start": (-37.0, 0.0, 0.0)})
    # a start within the safety buffer is allowed (a near miss, not a collision) ...
    _, info = _near_wall(0.1)
    assert not info["collision"]
    # ... a start touching the wall is not
    with pytest.raises(ValueError, match="in collision"):
        _near_wall(0.0)
    with pytest.raises(ValueError, match="unknown start"):
        env.reset(seed=0, options={"start": "nowhere"})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(seed=0, options={"strat": (0, 0, 0)})


def _near_wall(gap: float):
    """Reset ``gap`` below the box's top wall (0.1: free, within the safety buffer)."""
    sc = _box_scenario()
    top = 20.0 - 4.5 - gap  # the robot's left side is at y = +4.5 at theta = 0
    return gym.make(PF, scenario=sc).reset(seed=0, options={"start": (0.0, top, 0.0)})


def test_named_start_and_direction() -> None:
    env = gym.make(PF).unwrapped
    _, info = env.reset(seed=0, options={"start": "sim3"})
    np.testing.assert_allclose(info["true_pose"], scenarios.load("general").starts["sim3"])
    assert env.direction == -1
    env.reset(seed=0, options={"start": "sim2"})
    assert env.direction == 1


def test_nan_action_raises_and_out_of_range_is_clipped() -> None:
    env = gym.make(PF, cu_robot=0.0, sensor_noise=0.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))
    a = env.step(np.array([5.0, -7.0]))
    env.reset(seed=0)
    b = env.step(np.array([1.0, -1.0]))
    _assert_same(a, b)


def test_acceleration_limits_and_action_inverse() -> None:
    for mode in ("vw", "wheels"):
        env = gym.make(PF, action_mode=mode, cu_robot=0.0, sensor_noise=0.0).unwrapped
        env.reset(seed=0)
        r, T = env.robot, env.T
        prev = np.zeros(2)
        for target in [(1.0, 0.5), (1.0, 0.5), (-1.0, -0.5), (0.05, 0.02)] + [(0.05, 0.02)] * 20:
            obs, *_, info = env.step(env.action_from_vw(*target))
            cmd = info["command"]
            assert abs(cmd[0] - prev[0]) <= r.a_max * T + 1e-12
            assert abs(cmd[1] - prev[1]) <= r.alpha_max * T + 1e-12
            prev = cmd
            d = env.decode_observation(obs)
            assert d["v"] == pytest.approx(cmd[0], abs=1e-6) and d["w"] == pytest.approx(cmd[1], abs=1e-6)
        np.testing.assert_allclose(prev, (0.05, 0.02), atol=1e-12)  # reached after the ramp


# ---------------------------------------------------------------- dynamics and simulation
def test_noise_free_env_follows_integrate_arc_exactly() -> None:
    env = gym.make(PF, scenario="straight", cu_robot=0.0, sensor_noise=0.0).unwrapped
    _, info = env.reset(seed=0)
    q = info["true_pose"]
    rng = np.random.default_rng(0)
    for _ in range(40):
        obs, _, term, _, info = env.step(rng.uniform(-1, 1, 2))
        assert not term
        v, w = info["command"]
        expected = integrate_arc(q, v, w, env.T)
        expected[2] = wrap_angle(expected[2])
        np.testing.assert_allclose(info["true_pose"], expected, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(info["observed_pose"], info["true_pose"])
        np.testing.assert_allclose(env.decode_observation(obs)["pose"], expected, atol=2e-5)
        q = info["true_pose"]


def test_arc_pose_is_integrate_arc() -> None:
    rng = np.random.default_rng(2)
    for _ in range(2000):
        q, (v, w), t = rng.uniform(-30, 30, 3), rng.uniform(-1.5, 1.5, 2), rng.uniform(0, 0.5)
        w = 0.0 if rng.random() < 0.1 else w
        np.testing.assert_allclose(arc_pose(*q, v, w, t), integrate_arc(q, v, w, t), rtol=0, atol=1e-12)


def test_substep_rule() -> None:
    l_c, T, m = 14.32, 0.5, BROAD_PHASE
    for v, w in [(0, 0), (1, 0), (0, 1), (0.3, 0.7), (1.2, 1.2)]:
        n = n_substeps(v, w, l_c, T, m)
        assert (v + w * l_c) * T / n < 2 * m
        assert n == 1 or (v + w * l_c) * T / (n - 1) >= 2 * m


def test_pymunk_pose_matches_robot_footprint() -> None:
    sc = scenarios.load("general")
    sim = Simulation(sc.robot, sc.workspace)
    q = (-20.0, 3.0, 0.7)
    sim.set_pose(*q)
    world = np.array([tuple(sim.body.local_to_world(v)) for v in sim.shape.get_vertices()])
    np.testing.assert_allclose(world, sc.robot.footprint(q), atol=1e-9)


def test_substeps_catch_tunnelling() -> None:
    """A short wall crossed by the nose mid-period only: start and end poses are free."""
    robot = Robot.default()
    a, r = 0.3, 14.0
    p = np.array([r * math.cos(a), r * math.sin(a)])
    ws = Workspace.thin_wall(p, p + 0.2 * np.array([math.cos(a), math.sin(a)]))
    from cuf_gym.geometry import collides, swept_collides

    assert not collides(robot, ws, (0, 0, 0)) and not collides(robot, ws, (0, 0, 0.6))
    assert swept_collides(robot, ws, (0, 0, 0), 0.0, 1.2, 0.5)
    sim = Simulation(robot, ws)
    sim.set_pose(0.0, 0.0, 0.0)
    step = sim.advance(0.0, 1.2, 0.5)
    assert step.collided and step.clearance == 0.0
    # the reported pose is the first contact: touching, and free a hair earlier
    q = np.array([step.x, step.y, step.theta])
    assert collides(robot, ws, q)
    t_contact = step.theta / 1.2
    assert not collides(robot, ws, (0.0, 0.0, 1.2 * (t_contact - 1e-6)))


def test_simulation_collides_exactly_when_the_swept_arc_touches() -> None:
    sc = scenarios.load("general")
    check = compare_with_exact(sc.robot, sc.workspace, n=2000, seed=0)
    assert check.missed == 0 and check.extra == 0
    assert check.exact > 200  # the sample is near walls: many collisions
    assert check.near > 20  # and near misses, which are not collisions


def test_near_miss_is_a_cost_not_a_collision() -> None:
    """Driving straight at a wall: the periods within the safety buffer are near misses
    (cost 1, the episode goes on); the collision comes only when the robot touches."""
    env = gym.make(PF, scenario=_box_scenario(), cu_robot=0.0, sensor_noise=0.0, safety_buffer=1.0)
    env.reset(seed=0)
    near = []
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([0.5, 0.0]))
        near.append(info["near_miss"])
        if term or trunc:
            break
    assert term and info["collision"] and not info["near_miss"] and info["clearance"] == 0.0
    assert any(near) and all(n for n in near[near.index(True) : -1])
    base = env.unwrapped
    x_touch = 40.0 - 14.32  # the nose (x = 14.32 in the body frame) on the wall x = 40
    assert info["true_pose"][0] == pytest.approx(x_touch, abs=1e-6)
    with pytest.raises(ValueError, match="safety_buffer"):
        gym.make(PF, safety_buffer=-0.1)
    assert base.safety_buffer == 1.0


def test_collision_terminates_with_cost() -> None:
    env = gym.make(PF, scenario=_box_scenario(), cu_robot=0.0, sensor_noise=0.0)
    env.reset(seed=0)
    for _ in range(200):
        _, reward, term, trunc, info = env.step(np.array([1.0, 0.0]))
        if term or trunc:
            break
    assert term and info["collision"] and info["cost"] == 1.0 and not info["success"]
    # a collision costs the progress of the whole path and the periods left to the limit
    base = env.unwrapped
    assert info["reward_collision"] == pytest.approx(-base.scenario.path.length / (base.robot.v_max * base.T))
    assert info["reward_time"] == -1.0 - np.ceil((base.task.time_limit - info["t"]) / base.T - 1e-9)
    assert reward < base.reward_weights.time * info["reward_time"] < 0.0
    assert info["true_pose"][0] == pytest.approx(40.0 - 14.32, abs=1e-6)  # stops at the contact


def test_success_at_path_end_and_time_limit() -> None:
    env = gym.make(PF, scenario=_box_scenario(path_end=10.0), cu_robot=0.0, sensor_noise=0.0)
    env.reset(seed=0)
    for _ in range(100):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0]))
        if term or trunc:
            break
    assert term and info["success"] and info["reward_success"] == 1.0 and info["cost"] == 0.0
    assert info["s"] >= 10.0 - 1.5
    env = gym.make(PF, time_limit=2.0)
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[2:4] for _ in range(4)]
    assert ends == [(False, False)] * 3 + [(False, True)]


def test_navigation_goal_reached() -> None:
    sc = scenarios.load("general")
    env = gym.make(NAV, cu_robot=0.0, sensor_noise=0.0).unwrapped
    gx, gy, gth = sc.goal
    obs, _ = env.reset(seed=0, options={"start": (gx - 1.0, gy, gth + 0.1)})
    d = env.decode_observation(obs)
    assert d["goal_distance"] == pytest.approx(1.0, abs=1e-5)
    assert d["goal_heading_error"] == pytest.approx(0.1, abs=1e-5)
    _, _, term, _, info = env.step(np.zeros(2))
    assert term and info["success"]


# ---------------------------------------------------------------- observations, rendering
def test_codec_encodes_by_the_table() -> None:
    """``ObservationCodec.encode`` (compiled) gives the entries of the observation table,
    rounded to float32, for every part (goal and lidar included), clipped where the table
    clips; a part with another number of quantities is refused."""
    from cuf_gym.envs.observation import ObservationCodec, ObservationLayout

    layout = ObservationLayout(("pose", "velocity", "path", "goal", "lcu", "time", "lidar"), n_rays=5)
    codec = ObservationCodec(layout, (-30.0, -10.0, 50.0, 30.0), 1.5, 0.8, 2.0, 80.0, 200.0, 25.0)
    sq = lambda v, c: v / (abs(v) + c)  # noqa: E731
    clip = lambda v, lo, hi: min(max(v, lo), hi)  # noqa: E731
    rng = np.random.default_rng(5)
    for _ in range(300):
        x, y, th, v, w, ye, te, ka, s, d, b, he, t = rng.uniform(-100.0, 300.0, 13).tolist()
        f, bw, gx, gy, m, rel = rng.normal(0.0, 3.0, 6).tolist()
        rays = rng.uniform(0.0, 25.0, 5).tolist()
        d = abs(d)
        direction = float(rng.choice([-1.0, 1.0]))
        q = {
            "pose": (x, y, th), "velocity": (v, w), "path": (ye, te, ka, s, direction), "goal": (d, b, he),
            "lcu": (f, bw, gx, gy, m, rel), "time": (t,), "lidar": rays,
        }  # fmt: skip
        want = [
            clip((x - 10.0) / 40.0, -1.0, 1.0), clip((y - 10.0) / 20.0, -1.0, 1.0),
            math.cos(th), math.sin(th),
            v / 1.5, w / 0.8,
            sq(ye, 2.0), te / math.pi, sq(ka * 2.0, 1.0), clip(s / 80.0, 0.0, 1.0), direction,
            d / (d + 2.0), math.cos(b), math.sin(b), math.cos(he), math.sin(he),
            sq(f, 1.0), sq(bw, 1.0), sq(gx, 1.0), sq(gy, 1.0), sq(m, 1.0), math.cos(rel), math.sin(rel),
            clip(t / 200.0, 0.0, 1.0),
            *(r / 25.0 for r in rays),
        ]  # fmt: skip
        assert np.array_equal(codec.encode(q), np.array(want, dtype=np.float32))
    with pytest.raises(ValueError, match="lidar part takes 5 quantities, got 4"):
        codec.encode({**q, "lidar": rays[:4]})


def test_observation_modes_and_decoding() -> None:
    full = gym.make(PF, sensor_noise=0.0).unwrapped
    obs, info = full.reset(seed=0)
    assert full.observation_space.shape == (19,)
    d = full.decode_observation(obs)
    assert d["y_e"] == pytest.approx(info["y_e"], abs=1e-5)
    assert d["theta_e"] == pytest.approx(info["theta_e"], abs=1e-5)
    assert d["s"] == pytest.approx(info["s"], abs=1e-3)
    assert d["lcu_forward"] == pytest.approx(info["lcu_true_forward"], rel=1e-5)
    assert gym.make(PF, obs_mode="no_lcu").observation_space.shape == (12,)
    assert gym.make(PF, obs_mode="policy").observation_space.shape == (15,)
    assert gym.make(PF, obs_mode="policy_no_lcu").observation_space.shape == (8,)
    assert gym.make(PF, obs_mode=("pose", "lcu"), n_rays=0).observation_space.shape == (11,)
    lidar = gym.make(NAV, n_rays=16).unwrapped
    obs, _ = lidar.reset(seed=0)
    assert lidar.observation_space.shape == (35,)
    ranges = lidar.decode_observation(obs)["lidar"]
    assert np.all(ranges > 0) and np.all(ranges <= lidar.lidar_range) and np.any(ranges < lidar.lidar_range)
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make(PF, obs_mode=("pose", "goal"))
    with pytest.raises(ValueError, match="lidar needs"):
        gym.make(PF, obs_mode=("pose", "lidar"))


def test_rgb_array_frame() -> None:
    env = gym.make(PF, render_mode="rgb_array", render_lcu=True)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # not blank
    env.close()


# ---------------------------------------------------------------- starts, episode end, rewards
def test_random_starts_vary_are_seeded_and_free() -> None:
    env = gym.make(PF, scenario="general", starts="random").unwrapped
    starts, directions = [], []
    for seed in range(30):
        _, info = env.reset(seed=seed)
        starts.append(tuple(info["true_pose"]))
        directions.append(env.direction)
        assert env.task.direction == env.direction
    assert len(set(starts)) >= 25  # named starts may repeat
    assert -1 in directions and 1 in directions  # backward runs among them
    again = [tuple(env.reset(seed=seed)[1]["true_pose"]) for seed in range(5)]
    assert again == starts[:5]
    x0, y0, x1, y1 = env.scenario.workspace.bounds
    from cuf_gym.geometry import clearance

    for q in starts:
        assert x0 <= q[0] <= x1 and y0 <= q[1] <= y1
        assert clearance(env.robot, env.scenario.workspace, q) > env.safety_buffer
    # an explicit start still wins
    _, info = env.reset(seed=0, options={"start": "sim1"})
    np.testing.assert_allclose(info["true_pose"], env.scenario.starts["sim1"], atol=1e-12)


def test_step_after_the_end_is_an_error() -> None:
    env = gym.make(PF, scenario=_box_scenario(), cu_robot=0.0, sensor_noise=0.0)
    env.reset(seed=0)
    while not env.step(np.array([1.0, 0.0]))[2]:
        pass
    with pytest.raises(RuntimeError, match=r"ended \(collision\).*reset\(\)"):
        env.step(np.array([1.0, 0.0]))
    env.reset(seed=0)
    env.step(np.array([0.0, 0.0]))  # a reset makes it steppable again
    short = gym.make(PF, time_limit=0.5)
    short.reset(seed=0)
    assert short.step(np.zeros(2))[3]
    with pytest.raises(RuntimeError, match="time limit"):
        short.step(np.zeros(2))


def test_bad_time_limit_and_starts_outside_the_map() -> None:
    for bad in (0.0, -3.0, math.nan):
        with pytest.raises(ValueError, match="time_limit"):
            gym.make(PF, time_limit=bad)
    env = gym.make(PF)
    with pytest.raises(ValueError, match="outside the map"):
        env.reset(seed=0, options={"start": (1e4, 0.0, 0.0)})
    nav = gym.make(NAV)
    with pytest.raises(ValueError, match="outside the map"):
        nav.reset(seed=0, options={"goal": (0.0, -1e3, 0.0)})
    with pytest.raises(ValueError, match="starts"):
        gym.make(PF, starts="everywhere")


def test_reward_is_the_weighted_sum_of_its_terms_with_their_signs() -> None:
    weights = cuf_gym.envs.RewardWeights(progress=1.0, time=0.3, lateral=0.2, heading=0.4, effort=0.05)
    env = gym.make(PF, scenario="general", reward_weights=weights)
    env.reset(seed=2, options={"start": "sim1"})
    rng = np.random.default_rng(0)
    forward = []
    for k in range(40):
        action = np.array([1.0, 0.0]) if k < 20 else rng.uniform(-1, 1, 2)
        _, reward, term, trunc, info = env.step(action)
        terms = {name: info[f"reward_{name}"] for name in env.unwrapped.REWARD_TERMS}
        assert reward == pytest.approx(sum(getattr(weights, n) * v for n, v in terms.items()), abs=1e-12)
        for name in ("time", "lateral", "heading", "effort", "smoothness", "collision"):
            assert terms[name] <= 0.0, name
        assert terms["time"] == -1.0 or info["collision"]
        assert terms["success"] == 0.0 and terms["lateral"] == pytest.approx(-abs(info["y_e"]))
        forward.append(terms["progress"])
        if term or trunc:
            break
    assert all(p > 0 for p in forward[3:20])  # driving along the path is progress


def _straight_return(v: float, seed: int = 0) -> tuple[float, bool]:
    env = gym.make(PF, scenario="straight", cu_robot=0.0, sensor_noise=0.0)
    obs, info = env.reset(seed=seed, options={"start": (0.0, 0.0, 0.0)})
    total, done = 0.0, False
    while not done:
        obs, reward, term, trunc, info = env.step(np.array([v, 0.0]))
        total += reward
        done = term or trunc
    return total, bool(info["success"])


def test_return_ranks_speed_and_safety() -> None:
    """Faster to the end earns clearly more; a crash is worse than standing still."""
    fast, ok_fast = _straight_return(1.0)
    slow, ok_slow = _straight_return(0.5)
    still, _ = _straight_return(0.0)
    assert ok_fast and ok_slow and fast > slow + 0.1 * abs(fast)
    env = gym.make(PF, scenario=_box_scenario(), cu_robot=0.0, sensor_noise=0.0)
    env.reset(seed=0)
    crash, done = 0.0, False
    while not done:
        _, reward, term, trunc, info = env.step(np.array([1.0, 0.0]))
        crash += reward
        done = term or trunc
    assert info["collision"]
    box_still = -env.unwrapped.reward_weights.time * env.unwrapped.task.time_limit / env.unwrapped.T
    assert crash < box_still < 0.0 and still < slow


def test_backward_run_reaches_the_path_start() -> None:
    env = gym.make(PF, scenario="straight", cu_robot=0.0, sensor_noise=0.0)
    length = env.unwrapped.scenario.path.length
    env.reset(seed=0, options={"start": (12.0, 0.0, 0.0), "direction": -1})
    assert env.unwrapped.task.direction == -1
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.array([-1.0, 0.0]))
        if term or trunc:
            break
    assert term and info["success"] and info["s"] <= env.unwrapped.tolerance.distance < length


def test_navigation_heading_tolerance_and_goal_option() -> None:
    env = gym.make(NAV, scenario=_box_scenario(path_end=10.0), cu_robot=0.0, sensor_noise=0.0)
    gx, gy, gth = env.unwrapped.scenario.goal
    env.reset(seed=0, options={"start": (gx, gy, gth + 0.5)})  # at the goal, heading off by 0.5 > 0.3
    _, _, term, _, info = env.step(np.zeros(2))
    assert not term and not info["success"] and info["goal_heading_error"] == pytest.approx(0.5)
    goal = (gx - 3.0, gy, gth)
    env.reset(seed=0, options={"start": (gx - 3.5, gy, gth), "goal": goal})
    assert env.unwrapped.task.goal == goal
    _, _, term, _, info = env.step(np.zeros(2))
    assert term and info["success"]


def test_sensor_noise_stays_inside_its_bounds() -> None:
    bounds = np.array([0.3, 0.1, 0.05])
    env = gym.make(PF, scenario="general", sensor_noise=tuple(bounds))
    env.reset(seed=4, options={"start": "sim1"})
    errors = []
    for _ in range(150):
        _, _, term, trunc, info = env.step(np.array([0.5, 0.0]))
        err = info["observed_pose"] - info["true_pose"]
        err[2] = wrap_angle(err[2])
        errors.append(np.abs(err))
        if term or trunc:
            break
    errors = np.array(errors)
    assert np.all(errors <= bounds + 1e-12)
    assert np.all(errors.max(axis=0) > 0.8 * bounds)  # and fills them (uniform)


def test_wheel_noise_stays_inside_its_bounds() -> None:
    """A straight command: each wheel speed is off by at most cu_robot, so the heading
    changes by at most 2 cu_robot v T / B in a period; the draws fill that range."""
    cu = 0.3
    env = gym.make(PF, scenario="straight", cu_robot=cu, sensor_noise=0.0).unwrapped
    turns = []
    for seed in range(40):
        env.reset(seed=seed, options={"start": (0.0, 0.0, 0.0), "command": (1.0, 0.0)})
        _, _, _, _, info = env.step(np.array([1.0, 0.0]))
        turns.append(abs(info["true_pose"][2]))
    bound = 2 * cu * 1.0 * env.T / env.robot.wheelbase
    assert max(turns) <= bound + 1e-12 and max(turns) > 0.8 * bound
