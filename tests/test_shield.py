"""The safety shield: verified actions only, never faster, unchanged when safe, and zero
collisions for a policy that drives into walls."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401
from cuf_gym.command_check import CommandCheck
from cuf_gym.geometry import limit_command
from cuf_gym.wrappers import SafetyShield

PF = "cuf_gym/PathFollowing-v0"


def _command(env: gym.Env, action) -> tuple[float, float]:
    base = env.unwrapped
    return limit_command(*base.task.actions.to_vw(action), *base.command, base.robot, base.T)


def test_shield_returns_verified_actions_never_faster_and_keeps_safe_ones() -> None:
    """Against an independent check built from the task: each returned action's command
    verifies (or is the braking, flagged when not even it verifies), its speed |v| never
    exceeds the requested command's, and an action that verifies comes back as is."""
    env = SafetyShield(gym.make(PF, scenario="general", starts="random"))
    rng = np.random.default_rng(0)
    kept = changed = 0
    for seed in range(4):
        env.reset(seed=seed)
        check = CommandCheck.for_task(env.unwrapped.task)
        for _ in range(60):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            q = env.unwrapped.sensed_pose
            asked = _command(env, action)
            safe = env.action(action)
            got = _command(env, safe)
            verified = check.is_safe(q, *got)
            assert verified or env._last["shield_unverified"]
            assert abs(got[0]) <= abs(asked[0]) + 1e-12
            if check.is_safe(q, *asked):
                assert safe is action and not env._last["shield_intervened"]
                kept += 1
            else:
                changed += 1
            _, _, term, trunc, info = env.step(action)
            assert not info["collision"]
            if term or trunc:
                break
    assert kept > 20 and changed > 20  # both branches exercised


@pytest.mark.parametrize("spin", [0.0, 1.0])
def test_wall_seeking_policy_never_collides_through_the_shield(spin: float) -> None:
    """Full speed ahead (and a spin), from random starts near walls on unseen corridors."""
    collisions = interventions = 0
    for seed in range(6):
        env = SafetyShield(gym.make(PF, scenario="random", starts="random", cu_robot=0.3))
        env.reset(seed=100 + seed)
        for _ in range(120):
            _, _, term, trunc, info = env.step(np.array([1.0, spin], dtype=np.float32))
            collisions += info["collision"]
            if term or trunc:
                break
        interventions += info["shield_interventions"]
    assert collisions == 0 and interventions > 0


def test_unshielded_wall_seeking_policy_does_collide() -> None:
    """The same policy without the shield: the test above can fail."""
    hits = 0
    for seed in range(6):
        env = gym.make(PF, scenario="random", starts="random", cu_robot=0.3)
        env.reset(seed=100 + seed)
        for _ in range(120):
            _, _, term, trunc, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
            if term or trunc:
                break
        hits += info["collision"]
    assert hits > 0


def test_safe_speed_mode_slows_down_near_walls() -> None:
    env = SafetyShield(gym.make(PF, scenario="general", sensor_noise=0.0), mode="safe_speed")
    env.reset(seed=0, options={"start": "sim2"})  # forward LCU ~0.14 there
    for _ in range(3):
        _, _, _, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert info["shield_intervened"] and info["shield_change"] > 0.1 and info["shield_seconds"] > 0


def test_shield_info_and_bad_arguments() -> None:
    env = SafetyShield(gym.make(PF))
    _, info = env.reset(seed=0)
    assert info["shield_interventions"] == 0 and info["shield_change"] == 0.0
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="mode"):
        SafetyShield(gym.make(PF), mode="off")
    with pytest.raises(ValueError, match="speeds"):
        SafetyShield(gym.make(PF), speeds=(0.5, 0.9))
    with pytest.raises(TypeError, match="cuf_gym"):
        SafetyShield(gym.make("CartPole-v1"))
