"""The v1 observation parts (``lcu_robot``, ``lcu_ahead``, ``noise``) and presets, against
plain computations from the path's and the field's own calls."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401  (registers the environments)
from cuf_gym.envs.observation import AHEAD_TIMES, PRESETS_BY_VERSION
from cuf_gym.geometry.kinematics import wrap


def _plain_ahead(env, s: float) -> list[float]:
    """The minimum of the field along the path over each look-ahead, by a plain loop over
    the profile's arc lengths (every ``v_max T`` from 0, ends rounded outward)."""
    path, field, d = env.scenario.path, env.field, env.direction
    n = max(2, math.ceil(path.length / (env.robot.v_max * env.T)) + 1)
    grid = np.linspace(0.0, path.length, n)
    step = grid[1] - grid[0]
    values = [float(field(path.pose(si), d)) for si in grid]
    out = []
    for t in AHEAD_TIMES:
        a, b = sorted((s / step, (s + d * t * env.robot.v_max) / step))
        lo, hi = (min(max(int(k), 0), n - 1) for k in (math.floor(a), math.ceil(b)))
        out.append(min(values[lo : hi + 1]))
    return out


@pytest.mark.parametrize("start", ["sim1", "sim3"])
def test_policy_observation_equals_the_plain_quantities(start: str) -> None:
    """``PathFollowing-v1``'s ``"policy"`` observation: velocity, path errors, the field's
    features with the gradient turned into the robot frame, the minima ahead, ``cu_robot``
    and the time left, encoded by the codec, bit for bit (a backward run included)."""
    env = gym.make("cuf_gym/PathFollowing-v1", scenario="general", obs_mode="policy", cu_robot=0.3).unwrapped
    assert env.obs_parts == ("velocity", "path", "lcu_robot", "lcu_ahead", "noise", "time")
    obs, _ = env.reset(seed=3, options={"start": start})
    rng = np.random.default_rng(3)
    for k in range(40):
        s_obs_hint = env._s_obs
        if k:
            obs, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 2).astype(np.float32))
            if terminated or truncated:
                break
        xo, yo, tho = env.sensed_pose
        p = env.scenario.path.project((xo, yo), s_obs_hint if k else None)
        f = env.field.features((xo, yo, tho)).tolist()
        c, s = math.cos(tho), math.sin(tho)
        quantities = {
            "velocity": env.command,
            "path": (p.y_e, wrap(tho - p.theta_R), p.kappa_R, p.s, float(env.direction)),
            "lcu_robot": (f[0], f[1], c * f[2] + s * f[3], c * f[3] - s * f[2], f[4], wrap(f[5] - tho)),
            "lcu_ahead": _plain_ahead(env, p.s),
            "noise": (0.3,),
            "time": (env.task.time_limit - env._t,),
        }
        assert np.array_equal(obs, env.task.codec.encode(quantities)), k


def test_robot_frame_gradient_decodes_to_the_world_one_turned() -> None:
    """Decoded, the ``lcu_robot`` gradient is the ``lcu`` (world-frame) gradient turned by
    minus the sensed heading."""
    env = gym.make("cuf_gym/PathFollowing-v1", scenario="general", obs_mode=("pose", "lcu", "lcu_robot"))
    obs, _ = env.reset(seed=0, options={"start": "sim2"})
    d = env.unwrapped.decode_observation(obs)
    th = env.unwrapped.sensed_pose[2]
    gx, gy = d["lcu_gradient"]
    turned = (math.cos(th) * gx + math.sin(th) * gy, -math.sin(th) * gx + math.cos(th) * gy)
    np.testing.assert_allclose(d["lcu_gradient_robot"], turned, atol=1e-5)


def test_v0_presets_are_unchanged_and_v1_adds_parts() -> None:
    """``-v0`` keeps its presets (the replay test pins their values); ``-v1``'s ``"full"``
    is v0's with ``lcu_ahead`` and ``noise``, and its entries that v0 also has are equal."""
    v0 = gym.make("cuf_gym/PathFollowing-v0", scenario="general").unwrapped
    v1 = gym.make("cuf_gym/PathFollowing-v1", scenario="general").unwrapped
    assert v0.obs_parts == ("pose", "velocity", "path", "lcu", "time")
    assert v1.obs_parts == ("pose", "velocity", "path", "lcu", "lcu_ahead", "noise", "time")
    o0, _ = v0.reset(seed=1)
    o1, _ = v1.reset(seed=1)
    keep = [i for i, name in enumerate(v1.layout.names) if name.split(".")[0] in v0.obs_parts]
    assert np.array_equal(o0, o1[keep])
    nav = gym.make("cuf_gym/Navigation-v1", scenario="general", obs_mode="policy").unwrapped
    assert nav.obs_parts == ("velocity", "goal", "lcu_robot", "noise", "time")
    assert set(PRESETS_BY_VERSION[1]) == set(PRESETS_BY_VERSION[0])


def test_unknown_observation_version_is_refused() -> None:
    with pytest.raises(ValueError, match="observation version"):
        gym.make("cuf_gym/PathFollowing-v1", obs_version=7)


def test_lean_info_holds_the_keys_asked_for_with_the_same_values() -> None:
    """``info_keys`` gives exactly those keys, with the values of the full ``info``; the
    trajectory is the same; an unknown key is refused with the known ones listed."""
    full = gym.make("cuf_gym/PathFollowing-v1", scenario="general", starts="random")
    keys = ("success", "cost", "s")
    lean = gym.make("cuf_gym/PathFollowing-v1", scenario="general", starts="random", info_keys=keys)
    for env in (full, lean):
        env.reset(seed=5)
    rng = np.random.default_rng(5)
    for a in rng.uniform(-1.0, 1.0, (30, 2)).astype(np.float32):
        o1, r1, t1, u1, i1 = full.step(a)
        o2, r2, t2, u2, i2 = lean.step(a)
        assert np.array_equal(o1, o2) and r1 == r2 and (t1, u1) == (t2, u2)
        assert list(i2) == ["success", "cost", "s"] and all(i2[k] == i1[k] for k in i2)
        if t1 or u1:
            break
    assert set(full.unwrapped.info_key_names()) == set(i1)
    with pytest.raises(ValueError, match="unknown info_keys"):
        gym.make("cuf_gym/PathFollowing-v1", info_keys=("succes",))
