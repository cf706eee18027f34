"""The fast paths of the env step and of the follower compute what the plain ones do, bit
for bit, on many more inputs than the recorded trajectories of
``test_replay.py``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cuf_gym import scenarios
from cuf_gym.lcu.field import LCUField
from tests.reference import field_search as reference


def _poses(sc: scenarios.Scenario, rng: np.random.Generator, n: int) -> np.ndarray:
    """Poses along the path with lateral offsets up to 8 unit (near and in the walls) and
    any heading, plus uniform ones over the bounds."""
    path = sc.path
    s = rng.uniform(0.0, path.length, n)
    x, y, th = path.pose(s).T
    off = rng.uniform(-8.0, 8.0, n)
    near = np.column_stack([x - off * np.sin(th), y + off * np.cos(th), rng.uniform(-np.pi, np.pi, n)])
    x0, y0, x1, y1 = sc.workspace.bounds
    box = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(-4.0, 4.0, n)])
    return np.concatenate([near, box])


@pytest.mark.parametrize("name", ["general", "passage90", "random-7"])
def test_max_over_heading_equals_the_plain_search(name: str) -> None:
    """The cut search over heading (a heading evaluated only until it cannot beat the best)
    returns what the plain search that evaluates every heading in full returns, bit for
    bit, for the env's (16, 8) and the default (2 n_theta, 12) search."""
    sc = scenarios.random_corridor(int(name[7:])) if name.startswith("random") else scenarios.load(name)
    field = LCUField(sc.robot, sc.workspace)
    xy = _poses(sc, np.random.default_rng(7), 150)[:, :2]
    for n_scan, n_refine in ((16, 8), (2 * field.templates.grid.n_theta, 12)):
        m, theta_m = field.max_over_theta(xy, n_scan=n_scan, n_refine=n_refine)
        want = np.array([reference.max_over_heading(field, x, y, n_scan, n_refine) for x, y in xy])
        assert np.array_equal(np.column_stack([m, theta_m]), want)
    assert np.mean(m > 1.0) > 0.2 and np.mean(m < 0.5) > 0.05  # in the open and near walls


def test_heading_hints_change_no_value() -> None:
    """The hints of the search over heading (the last call's heading of the maximum, and
    the segments that decided its scanned headings) only order the work: hinted toward any
    heading and any segments, the features are those of the unhinted search, bit for bit."""
    sc = scenarios.load("passage90")
    field = LCUField(sc.robot, sc.workspace)
    rng = np.random.default_rng(3)
    qs = _poses(sc, rng, 200)
    n_seg = len(sc.workspace.segments)
    for q in qs:
        field._features_out[5] = math.nan
        field._deciders[:] = -1
        want = field.features(q)
        for hint in np.linspace(-math.pi, math.pi, 7):
            field._features_out[5] = hint
            field._deciders[:] = rng.integers(-1, n_seg, field._deciders.shape)
            assert np.array_equal(field.features(q), want)


@pytest.mark.parametrize("name", ["general", "passage90", "random-7", "random-8"])
def test_features_equal_the_plain_kernels(name: str) -> None:
    """``LCUField.features`` (one compiled call, the maximum over heading with cuts) equals
    ``evaluate`` forward and backward and ``max_over_theta(n_scan=16, n_refine=8)``."""
    sc = scenarios.random_corridor(int(name[7:])) if name.startswith("random") else scenarios.load(name)
    field = LCUField(sc.robot, sc.workspace)
    qs = _poses(sc, np.random.default_rng(len(name)), 1500)
    fwd, grad = field.evaluate(qs, 1)
    bwd, _ = field.evaluate(qs, -1)
    m, theta_m = field.max_over_theta(qs[:, :2], n_scan=16, n_refine=8)
    want = np.column_stack([fwd, bwd, grad, m, theta_m])
    got = np.array([field.features(q) for q in qs])
    assert np.array_equal(got, want)
    assert np.mean(fwd == 0.0) > 0.05 and np.mean(m > 1.0) > 0.2  # near walls and in the open


@pytest.mark.parametrize(
    ("scenario", "kwargs", "options", "params"),
    [
        ("general", {}, {"start": "sim3"}, {}),
        ("passage90", {"starts": "random"}, None, {"end_speed": 0.0}),
        ("general", {"starts": "random", "cu_robot": 0.3}, None, {"direction": -1}),
    ],
)
def test_follow_cycle_decides_as_the_followers_methods(
    scenario: str, kwargs: dict, options: dict | None, params: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    """RobustFollower's compiled following period (``follow_cycle``) takes the actions and
    reaches the state that its Python methods (``_sense``, ``_follow``, ``_limit`` called
    one by one, with the field's and the path's own methods) do, bit for bit, over whole
    episodes that follow, recover and brake."""
    import gymnasium as gym

    import cuf_gym  # noqa: F401  (registers the environments)
    from agents import RobustFollower
    from agents.robust_follower import Mode

    def episode(plain: bool) -> tuple[np.ndarray, list]:
        env = gym.make("cuf_gym/PathFollowing-v0", scenario=scenario, **kwargs)
        agent = RobustFollower(env, **params)
        obs, _ = env.reset(seed=5, options=options)
        agent.reset(seed=5)
        if plain:  # no bound arrays: every period through the Python methods
            monkeypatch.setattr(agent, "_bound", lambda: None)
        actions, states = [], []
        for _ in range(250):
            a = agent.act(obs)
            actions.append(a)
            states.append((agent.mode, agent.lcu, agent.recovery_count, agent.unverified_steps))
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        return np.array(actions), states

    fast, fast_states = episode(plain=False)
    plain, plain_states = episode(plain=True)
    assert np.array_equal(fast, plain) and fast_states == plain_states
    modes = {state[0] for state in fast_states}
    assert Mode.FOLLOWING in modes and len(fast) > 50


@pytest.mark.parametrize("kwargs", [{}, {"sensor_noise": 0.0}, {"obs_mode": "policy"}])
def test_step_observation_equals_the_path_and_field_calls(kwargs: dict) -> None:
    """The env step's observation and LCU info (the projections and the field's values
    from one compiled call) are those that the path's ``project`` and the field's
    ``features`` and ``pair`` give, encoded by the task's codec, bit for bit."""
    import gymnasium as gym

    import cuf_gym  # noqa: F401  (registers the environments)
    from cuf_gym.geometry.kinematics import wrap

    env = gym.make("cuf_gym/PathFollowing-v0", scenario="general", starts="random", **kwargs).unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(11)
    checked = 0
    for a in rng.uniform(-1.0, 1.0, (300, 2)).astype(np.float32):
        s_hint, s_obs_hint = env._s, env._s_obs
        obs, _, terminated, truncated, info = env.step(a)
        q, (xo, yo, tho) = env._q, env._q_obs
        field, path, codec = env.field, env.scenario.path, env.task.codec
        assert (info["lcu_true_forward"], info["lcu_true_backward"]) == field.pair(*q)
        true = path.project(q[:2], s_hint)
        assert (info["s"], info["y_e"], info["theta_e"]) == (true.s, true.y_e, wrap(q[2] - true.theta_R))
        p = path.project((xo, yo), s_obs_hint)
        f = field.features((xo, yo, tho)).tolist()
        quantities = {
            "pose": (xo, yo, tho),
            "velocity": (env._v_cmd, env._w_cmd),
            "path": (p.y_e, wrap(tho - p.theta_R), p.kappa_R, p.s, float(env.direction)),
            "lcu": (*f[:5], wrap(f[5] - tho)),
            "time": (env._time_limit - env._t,),
        }
        assert np.array_equal(obs, codec.encode({k: quantities[k] for k in env.obs_parts}))
        checked += 1
        if terminated or truncated:
            env.reset()
    assert checked == 300
