"""Replay of recorded trajectories of the envs and the robust follower, bit for bit.

Trained policies ship with the package, so what the envs compute must not change:
observations, rewards, infos, terminations, the random draws and their order, and the
decisions of :class:`~agents.RobustFollower`. ``tests/data/replay.npz`` holds, for a few
env configurations (both tasks on ``general``, ``passage90`` and random corridors, LCU
observations on, other options in :data:`ENV_CASES`), the reset and step outputs under
actions from a seeded generator (resetting on the end of an episode), and, for a few
RobustFollower episodes, its actions and state next to the env outputs.

Integers, booleans and strings compare exactly; floats (the float32 observations, the
float64 rewards and info values) within :data:`FLOAT_TOL`, relative and absolute. On one
machine the values repeat bit for bit, but another CPU can differ in the last bits
(numpy's vectorized transcendental functions depend on the instruction set): the
recording of one machine replayed on another differed by at most 7.5e-12. A change of
behaviour moves a trajectory by far more. Regenerate the file only for an intended change
of the env (which breaks the shipped policies)::

    python tests/test_replay.py --record
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401  (registers the environments)

DATA = Path(__file__).resolve().parent / "data" / "replay.npz"
#: Tolerance of the float comparisons (relative and absolute): far above the last-bit
#: differences between machines, far below any change of behaviour.
FLOAT_TOL = 1e-9
PF, NAV = "cuf_gym/PathFollowing-v0", "cuf_gym/Navigation-v0"
STEPS = 150

#: name -> (env id, make kwargs, action kind, seed)
ENV_CASES: dict[str, tuple[str, dict[str, Any], str, int]] = {
    "pf_general": (PF, {"scenario": "general"}, "uniform", 1),
    "pf_general_forward": (PF, {"scenario": "general"}, "forward", 2),
    "pf_passage90": (PF, {"scenario": "passage90"}, "forward", 3),
    "pf_random": (PF, {"scenario": "random", "starts": "random"}, "forward", 4),
    "pf_general_exact_sensor": (PF, {"scenario": "general", "sensor_noise": 0.0}, "forward", 5),
    "pf_general_substep_noise": (
        PF,
        {"scenario": "general", "noise_per_substep": True, "cu_robot": 0.4, "starts": "random"},
        "uniform",
        6,
    ),
    "pf_passage90_lidar_dict": (
        PF,
        {"scenario": "passage90", "n_rays": 8, "dict_obs": True, "obs_mode": "policy"},
        "forward",
        7,
    ),
    "nav_general": (NAV, {"scenario": "general"}, "uniform", 11),
    "nav_general_forward": (NAV, {"scenario": "general", "starts": "random"}, "forward", 12),
    "nav_passage90": (NAV, {"scenario": "passage90"}, "forward", 13),
    "nav_random": (NAV, {"scenario": "random", "starts": "random"}, "forward", 14),
}

#: name -> (scenario, env kwargs, reset seed, reset options, max steps)
FOLLOWER_CASES: dict[str, tuple[str, dict[str, Any], int, dict[str, Any] | None, int]] = {
    "rf_general_sim2": ("general", {}, 21, {"start": "sim2"}, 150),
    "rf_general_sim3": ("general", {}, 22, {"start": "sim3"}, 150),
    "rf_general_random": ("general", {"starts": "random", "cu_robot": 0.4}, 23, None, 150),
    "rf_passage90": ("passage90", {}, 24, None, 150),
    "rf_passage90_random": ("passage90", {"starts": "random"}, 25, None, 150),
    "rf_general_near_wall": ("general", {"starts": "random"}, 28, None, 150),
}


def _actions(kind: str, seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32)
    a = rng.uniform(-1.0, 1.0, (n, 2))
    a[:, 0] = rng.uniform(-0.3, 1.0, n)  # mostly forward: the robot travels the map
    return a.astype(np.float32)


def _flat_obs(obs: Any) -> np.ndarray:
    if isinstance(obs, dict):
        return np.concatenate([np.asarray(obs[k], dtype=np.float32) for k in sorted(obs)])
    return np.asarray(obs, dtype=np.float32)


def _flat_info(info: dict[str, Any]) -> tuple[str, np.ndarray]:
    """Keys with their Python types (a signature string) and the values as float64."""
    keys, values = [], []
    for k, v in info.items():
        keys.append(f"{k}:{type(v).__name__}")
        values.extend(np.asarray(v, dtype=np.float64).reshape(-1).tolist())
    return ",".join(keys), np.array(values, dtype=np.float64)


class _Recorder:
    def __init__(self) -> None:
        self.obs: list[np.ndarray] = []
        self.info: list[np.ndarray] = []
        self.signatures: list[str] = []  # distinct info key signatures
        self.keys: list[int] = []  # per record: index of its signature
        self.scalars: list[tuple[float, float, float]] = []  # reward, terminated, truncated

    def add(self, obs: Any, info: dict[str, Any], reward: float, terminated: bool, truncated: bool) -> None:
        keys, values = _flat_info(info)
        self.obs.append(_flat_obs(obs))
        self.info.append(values)
        if keys not in self.signatures:
            self.signatures.append(keys)
        self.keys.append(self.signatures.index(keys))
        self.scalars.append((float(reward), float(terminated), float(truncated)))

    def arrays(self, prefix: str) -> dict[str, np.ndarray]:
        sizes = {len(v) for v in self.info}
        info = (
            np.stack(self.info)
            if len(sizes) == 1
            else np.array([np.pad(v, (0, max(sizes) - len(v)), constant_values=np.nan) for v in self.info])
        )
        return {
            f"{prefix}/obs": np.stack(self.obs),
            f"{prefix}/info": info,
            f"{prefix}/signatures": np.array(self.signatures),
            f"{prefix}/keys": np.array(self.keys, dtype=np.int64),
            f"{prefix}/scalars": np.array(self.scalars, dtype=np.float64),
        }


def run_env_case(name: str) -> dict[str, np.ndarray]:
    """Reset and step outputs of one :data:`ENV_CASES` configuration."""
    env_id, kwargs, kind, seed = ENV_CASES[name]
    env = gym.make(env_id, **kwargs).unwrapped
    rec = _Recorder()
    obs, info = env.reset(seed=seed)
    rec.add(obs, info, 0.0, False, False)
    for a in _actions(kind, seed, STEPS):
        obs, reward, terminated, truncated, info = env.step(a)
        rec.add(obs, info, reward, terminated, truncated)
        if terminated or truncated:
            obs, info = env.reset()
            rec.add(obs, info, 0.0, False, False)
    return rec.arrays(name)


def run_follower_case(name: str) -> dict[str, np.ndarray]:
    """A RobustFollower episode: its actions and state, and the env's outputs."""
    from agents import RobustFollower

    scenario, kwargs, seed, options, max_steps = FOLLOWER_CASES[name]
    env = gym.make(PF, scenario=scenario, **kwargs).unwrapped
    agent = RobustFollower(env)
    rec = _Recorder()
    obs, info = env.reset(seed=seed, options=options)
    agent.reset(seed=seed)
    rec.add(obs, info, 0.0, False, False)
    actions, state = [], []
    for _ in range(max_steps):
        action = agent.act(obs)
        actions.append(np.asarray(action, dtype=np.float32))
        state.append((agent.mode.value, agent.lcu, agent.recovery_count, agent.unverified_steps))
        obs, reward, terminated, truncated, info = env.step(action)
        rec.add(obs, info, reward, terminated, truncated)
        if terminated or truncated:
            break
    out = rec.arrays(name)
    out[f"{name}/actions"] = np.array(actions, dtype=np.float32)
    out[f"{name}/mode"] = np.array([s[0] for s in state])
    out[f"{name}/agent"] = np.array([s[1:] for s in state], dtype=np.float64)
    return out


def record(path: Path = DATA) -> None:
    arrays: dict[str, np.ndarray] = {}
    for name in ENV_CASES:
        arrays.update(run_env_case(name))
    for name in FOLLOWER_CASES:
        arrays.update(run_follower_case(name))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    for name in [*ENV_CASES, *FOLLOWER_CASES]:
        sc = arrays[f"{name}/scalars"]
        modes = arrays.get(f"{name}/mode")
        extra = f", modes {sorted(set(modes.tolist()))}" if modes is not None else ""
        print(
            f"{name}: {len(sc)} records, {int(sc[:, 1].sum())} terminated, "
            f"{int(sc[:, 2].sum())} truncated{extra}"
        )
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")


@pytest.fixture(scope="module")
def recorded() -> dict[str, np.ndarray]:
    with np.load(DATA) as data:
        return {k: data[k] for k in data.files}


def _assert_same(name: str, got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    for key in sorted(k for k in want if k.startswith(f"{name}/")):
        g, w = got[key], want[key]
        assert g.shape == w.shape, f"{key}: shape {g.shape} != recorded {w.shape}"
        if g.dtype.kind == "f":
            equal = np.isclose(g, w, rtol=FLOAT_TOL, atol=FLOAT_TOL, equal_nan=True)
        else:
            equal = g == w
        if not np.all(equal):
            rows = np.nonzero(~np.all(np.reshape(equal, (len(g), -1)), axis=1))[0] if g.ndim else []
            raise AssertionError(f"{key}: differs from the recording first at record {rows[:1]}")


@pytest.mark.parametrize("name", list(ENV_CASES))
def test_env_replay(name: str, recorded: dict[str, np.ndarray]) -> None:
    """Observations, rewards, terminations and infos equal the recording."""
    _assert_same(name, run_env_case(name), recorded)


@pytest.mark.parametrize("name", list(FOLLOWER_CASES))
def test_follower_replay(name: str, recorded: dict[str, np.ndarray]) -> None:
    """RobustFollower's actions and state, and the env's outputs, equal the recording."""
    _assert_same(name, run_follower_case(name), recorded)


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: python tests/test_replay.py --record")
    record()
