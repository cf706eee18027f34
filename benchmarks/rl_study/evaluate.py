"""Evaluate the study's runs on the validation and test tasks.

A *task* is a held-out corridor (seeds of their own, never trained on and distinct from
the bench's), a wheel-speed noise level and a start index 0, 1 or 2
(:func:`agents.bench.episode.start_for`: the three indices of a corridor and noise level
hold the three kinds, near the path, near a wall and backward, in an order of that cell's
own; a record says which kind it drew). Each task is one
episode of one independent start. On the test set every run is evaluated as trained,
(the variants of :data:`SHIELDED`) behind the shield, and (the LCU policies) with its LCU
entries frozen at their means over the policy's own training-distribution observations
and (the variants of :data:`REPLAYED`) replayed from other episodes: the input ablations. On the validation
set, which only chooses the run shipped per variant, each run is evaluated as trained.
The classical references are :data:`REFERENCES`. A navigation run's episodes aim at the
corridor's goal from the same starts. Records
(:func:`agents.bench.episode.run_record`) are appended to ``results/<set>.jsonl`` as they
finish, keyed by agent and task, so a rerun resumes.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from agents.base import Agent
from agents.bench.episode import EpisodeKey, run_record
from agents.bench.registry import NAVIGATION, PATH_FOLLOWING, AgentSpec, agent_specs
from agents.rl.policies import PolicyAgent, load_policy
from cuf_gym.envs.observation import LCU_PARTS

from .plan import Run, runs

__all__ = ["RESULTS_DIR", "TASK_SETS", "FrozenEntries", "ReplayedEntries", "evaluate", "task_keys"]

RESULTS_DIR = Path(__file__).resolve().parent / "results"
_BASE = 2**31
#: set -> (corridor seeds, noise levels, start indices); disjoint from training
#: (seeds < 2**31) and from the bench's held-out corridors (2**31 + k, k < 1000).
TASK_SETS: dict[str, tuple[tuple[int, ...], tuple[float, ...], tuple[int, ...]]] = {
    "validation": (tuple(_BASE + 1000 + k for k in range(6)), (0.1, 0.2, 0.4), (0, 1, 2)),
    "test": (tuple(_BASE + 2000 + k for k in range(5)), (0.1, 0.2, 0.4), (0, 1, 2)),
}
#: The classical references (bench registry names) of a set and of the env of the runs
#: evaluated: the path follower, and on the test set for the navigation runs the LCUF
#: planner agent and the follower driven forward to the goal.
REFERENCES = {
    ("validation", PATH_FOLLOWING): ("RobustFollower",),
    ("validation", NAVIGATION): ("RobustFollower",),
    ("test", PATH_FOLLOWING): ("RobustFollower",),
    ("test", NAVIGATION): ("PlanThenFollow[lcuf]", "RobustFollower[to_goal]"),
}
#: The variants also evaluated behind the shield (the questions of the report: the
#: shielded PPO trained through the shield or not, the shielded navigation policy, and
#: SAC, the off-policy baseline, against the shielded PPO).
SHIELDED = ("ppo", "ppo_shield", "nav_ppo", "sac")
#: The variants also evaluated with their LCU entries replayed from other episodes.
REPLAYED = ("ppo",)
_LCU_STRIDE = 10  # exact LCU at every 10th pose of an episode (the record's min_exact_lcu)


def task_keys(task_set: str, agent: str) -> list[EpisodeKey]:
    """The episodes of ``agent`` on every task of ``task_set``."""
    seeds, noises, indices = TASK_SETS[task_set]
    return [EpisodeKey(agent, f"corridor-{s}", cu, i) for s in seeds for cu in noises for i in indices]


class FrozenEntries(Agent):
    """``agent`` with the observation entries ``index`` replaced by ``values`` (an input
    ablation: a policy that reads those entries acts otherwise)."""

    def __init__(self, agent: PolicyAgent, index: NDArray[np.int_], values: NDArray[np.float32]) -> None:
        self.agent, self.index, self.values = agent, index, values

    def reset(self, seed: int | None = None) -> None:
        self.agent.reset(seed=seed)

    def act(self, observation: Any) -> NDArray[np.float32]:
        obs = np.array(observation, dtype=np.float32)
        obs[self.index] = self.values
        return self.agent.act(obs)


class ReplayedEntries(Agent):
    """``agent`` with the observation entries ``index`` replaced by those another episode
    showed: an episode reset with seed ``k`` (default 0) sees, at its step ``t``, the
    entries of step ``min(t, n - 1)`` of ``episodes[k % len(episodes)]`` (arrays ``(n,
    len(index))``, recorded on other corridors). A policy that uses the entries for where
    it is does worse with them; one that reads only their typical values does not."""

    def __init__(
        self, agent: PolicyAgent, index: NDArray[np.int_], episodes: list[NDArray[np.float32]]
    ) -> None:
        if not episodes:
            raise ValueError("episodes: at least one recorded episode is needed")
        self.agent, self.index, self.episodes = agent, index, episodes
        self._rows, self._t = episodes[0], 0

    def reset(self, seed: int | None = None) -> None:
        self.agent.reset(seed=seed)
        self._rows, self._t = self.episodes[(seed or 0) % len(self.episodes)], 0

    def act(self, observation: Any) -> NDArray[np.float32]:
        obs = np.array(observation, dtype=np.float32)
        obs[self.index] = self._rows[min(self._t, len(self._rows) - 1)]
        self._t += 1
        return self.agent.act(obs)


def _lcu_index(agent: PolicyAgent) -> NDArray[np.int_]:
    """Indices of the field's entries in the policy's observation."""
    env = gym.make(agent.env_id, **agent.env_kwargs)
    names = env.unwrapped.layout.names  # type: ignore[attr-defined]
    return np.array([i for i, n in enumerate(names) if n.split(".")[0] in LCU_PARTS], dtype=np.int_)


@functools.cache
def _policy(folder: Path) -> PolicyAgent:
    return load_policy(folder)


def _own_entries(folder: Path, index: NDArray[np.int_], steps: int = 2000) -> list[NDArray[np.float32]]:
    """The policy's entries ``index`` over its own episodes on training-distribution
    corridors (random corridors, starts and, navigating, goals; seeds 0, 1, ...), one array
    ``(n, len(index))`` per episode, about ``steps`` rows in all."""
    agent = _policy(folder)
    training = {"scenario": "random", "starts": "random"}
    if agent.env_id == NAVIGATION:
        training["goals"] = "random"
    env = gym.make(agent.env_id, **{**agent.env_kwargs, **training})
    seen: list[NDArray[np.float32]] = []
    episode = 0
    while sum(len(s) for s in seen) < steps:
        obs, _ = env.reset(seed=episode)
        agent.reset(seed=episode)
        rows, done = [obs], False
        while not done and len(rows) < steps:
            obs, _, terminated, truncated, _ = env.step(agent.act(obs))
            rows.append(obs)
            done = terminated or truncated
        seen.append(np.array(rows, dtype=np.float32)[:, index])
        episode += 1
    return seen


def _specs(run: Run, variants: bool) -> Iterator[AgentSpec]:
    """The agents of one run: as trained and, with ``variants``, shielded and (LCU
    policies) with the LCU entries frozen at their means and replayed from other
    episodes."""
    folder = run.folder
    agent = _policy(folder)
    name = f"{run.variant}/seed{run.seed}"
    base = {"env_id": agent.env_id, "env_kwargs": dict(agent.env_kwargs), "identity": {"run": name}}
    yield AgentSpec(name=name, make=lambda env: _policy(folder), **base)
    if not variants:
        return
    if run.variant in SHIELDED:
        yield AgentSpec(name=name + "+shield", make=lambda env: _policy(folder), shield=True, **base)
    index = _lcu_index(agent)
    if len(index):
        episodes = _own_entries(folder, index)
        frozen = FrozenEntries(_policy(folder), index, np.concatenate(episodes).mean(axis=0))
        replayed = ReplayedEntries(_policy(folder), index, episodes)
        yield AgentSpec(name=name + "[frozen_lcu]", make=lambda env: frozen, **base)
        if run.variant in REPLAYED:
            yield AgentSpec(name=name + "[other_lcu]", make=lambda env: replayed, **base)


def _priority(agent: str) -> int:
    """The order agents are evaluated in, so that an interrupted evaluation has the main
    questions answered first: RobustFollower and the runs as trained, then shielded, then
    the ablations, then the costlier goal-reaching references."""
    order = ("+shield", "[frozen_lcu]", "[to_goal]", "PlanThenFollow", "[other_lcu]")
    return next((i + 1 for i, tag in enumerate(order) if tag in agent), 0)


def _done(path: Path) -> set[tuple]:
    if not path.is_file():
        return set()
    keys = set()
    for line in path.read_text().splitlines():
        if line.strip():
            r = json.loads(line)
            keys.add((r["agent"], r["scenario"], r["cu_robot"], r["seed"]))
    return keys


def evaluate(task_set: str, variants: list[str] | None = None) -> Path:
    """Evaluate every finished run of ``variants`` (and the references) on ``task_set``;
    returns the results file. The validation set, which only chooses the run shipped per
    variant, sees each run as trained; the test set also its shielded and ablated
    copies."""
    if task_set not in TASK_SETS:
        raise ValueError(f"unknown task set {task_set!r}; known: {sorted(TASK_SETS)}")
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    out = RESULTS_DIR / f"{task_set}.jsonl"
    done = _done(out)
    registry = agent_specs()
    specs: dict[str, AgentSpec] = {}
    for run in runs(variants):
        if run.done:
            own = {s.name: s for s in _specs(run, variants=task_set == "test")}
            refs = REFERENCES[task_set, next(iter(own.values())).env_id]
            specs.update({name: registry[name] for name in refs} | own)
    todo = [
        k for name in sorted(specs, key=_priority) for k in task_keys(task_set, name) if tuple(k) not in done
    ]
    with out.open("a") as f:
        for key in tqdm(todo, desc=f"rl_study {task_set}", unit="episode"):
            record = run_record(key, {}, lcu_stride=_LCU_STRIDE, specs=specs)
            record.pop("trajectory")
            f.write(json.dumps(record) + "\n")
            f.flush()
    return out
