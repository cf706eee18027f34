"""The agents a benchmark can run, by name: :class:`AgentSpec` and :func:`agent_specs`.

Classical agents are always there. Learned policies join when the RL extra provides
them: every name of ``agents.rl.shipped_policy_names()`` becomes two entries, ``P`` (the
policy as loaded by ``agents.load_policy(P)``, on the env id and env keyword arguments it
was trained with, read from the loaded agent's ``env_id`` and ``env_kwargs``) and
``P+shield`` (the same on an env wrapped in ``cuf_gym.wrappers.SafetyShield``), and
``RobustFollower+shield`` is listed too. Without stable-baselines3 (the ``rl`` extra) the
registry lists no policies.
"""

from __future__ import annotations

import functools
import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from ..base import Agent
from ..conventional import ConventionalFollower
from ..planning.follow import PlanThenFollow
from ..planning.replanning import ReplanningFollower
from ..pure_pursuit import RegulatedPurePursuit
from ..rl.policies import PolicyAgent
from ..robust_follower import RobustFollower
from ..seed_follower import SeedFollower

__all__ = ["NAVIGATION", "PATH_FOLLOWING", "SHIELD_SUFFIX", "AgentSpec", "agent_specs", "shield_wrapper"]

PATH_FOLLOWING = "cuf_gym/PathFollowing-v0"
NAVIGATION = "cuf_gym/Navigation-v0"
#: Name suffix of an agent whose env is wrapped in the safety shield.
SHIELD_SUFFIX = "+shield"


@dataclass(frozen=True)
class AgentSpec:
    """How to build one benchmarked agent.

    :param name: the name in configs, results and tables.
    :param env_id: the Gymnasium id of its env.
    :param env_kwargs: env keyword arguments the agent needs (e.g. a policy's
        ``obs_mode``); they override the config's.
    :param make: builds the agent for an env (already shield-wrapped when ``shield``).
    :param shield: wrap the env in ``cuf_gym.wrappers.SafetyShield`` before ``make``.
    :param identity: JSON values that change when the agent does (a policy's ``meta``:
        training command, steps, seed, versions); part of the config fingerprint, so a
        retrained policy does not resume an older policy's results.
    """

    name: str
    env_id: str
    env_kwargs: dict[str, Any]
    make: Callable[[gym.Env], Agent] = field(compare=False)
    shield: bool = False
    identity: dict[str, Any] = field(default_factory=dict)


def shield_wrapper() -> Callable[[gym.Env], gym.Env]:
    """``cuf_gym.wrappers.SafetyShield`` (looked up at call time)."""
    from cuf_gym.wrappers import SafetyShield

    return SafetyShield


@functools.cache
def _policy(name: str) -> PolicyAgent:
    """The shipped policy ``name``, loaded once per process (episodes run one after the
    other in a process and every episode resets the agent, so one instance serves all)."""
    from agents import load_policy

    return load_policy(name)


def _make_policy(name: str, env: gym.Env) -> Agent:
    return _policy(name)


def _policy_names() -> tuple[str, ...]:
    """The shipped policies, or none without stable-baselines3 (the ``rl`` extra)."""
    from agents.rl import shipped_policy_names

    if importlib.util.find_spec("stable_baselines3") is None:
        return ()
    return tuple(shipped_policy_names())


@functools.cache
def agent_specs() -> dict[str, AgentSpec]:
    """Every benchmarkable agent by name (classical first, then policies and their
    shielded copies), built once per process."""
    specs = [
        AgentSpec("RobustFollower", PATH_FOLLOWING, {}, RobustFollower),
        AgentSpec("SeedFollower", PATH_FOLLOWING, {}, SeedFollower),
        AgentSpec("ConventionalFollower", PATH_FOLLOWING, {}, ConventionalFollower),
        AgentSpec("RegulatedPurePursuit", PATH_FOLLOWING, {}, RegulatedPurePursuit),
        AgentSpec("PlanThenFollow", NAVIGATION, {}, PlanThenFollow),
        AgentSpec("ReplanningFollower", NAVIGATION, {}, ReplanningFollower),
    ]
    specs.append(AgentSpec("RobustFollower" + SHIELD_SUFFIX, PATH_FOLLOWING, {}, RobustFollower, shield=True))
    for name in _policy_names():
        policy = _policy(name)
        make = functools.partial(_make_policy, name)
        env_id, env_kwargs = str(policy.env_id), dict(policy.env_kwargs)
        identity = dict(getattr(policy, "meta", {}))
        specs.append(AgentSpec(name, env_id, env_kwargs, make, identity=identity))
        specs.append(AgentSpec(name + SHIELD_SUFFIX, env_id, env_kwargs, make, True, identity))
    return {s.name: s for s in specs}
