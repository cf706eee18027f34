"""The agents a benchmark can run, by name: :class:`AgentSpec` and :func:`agent_specs`.

Classical agents are always there. Learned policies join when the RL extra provides
them: every name of ``agents.rl.shipped_policy_names()`` becomes two entries, ``P`` (the
policy as loaded by ``agents.load_policy(P)``, on the env id and env keyword arguments it
was trained with, read from the loaded agent's ``env_id`` and ``env_kwargs``) and
``P+shield`` (the same on an env wrapped in ``cuf_gym.wrappers.SafetyShield``), and
``RobustFollower+shield`` is listed too. Without stable-baselines3 (the ``rl`` extra) the
registry lists no policies.

The policies' names are listed from the shipped folders' names, and a policy is loaded
only when its entry's env id, env keyword arguments, identity or agent are first used,
so a run of classical agents opens no policy file. Loading never unpickles unless the
environment variable :data:`TRUST_CODE_ENV` is ``"1"`` (``cuf-gym bench --trust-code``:
the benchmark's worker processes inherit it), which lets policies that predate the data
format load through stable-baselines3's unpickling load.
"""

from __future__ import annotations

import functools
import importlib.util
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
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

__all__ = [
    "NAVIGATION",
    "PATH_FOLLOWING",
    "SHIELD_SUFFIX",
    "TO_GOAL",
    "TRUST_CODE_ENV",
    "AgentSpec",
    "agent_specs",
    "policy_specs",
    "shield_wrapper",
]

PATH_FOLLOWING = "cuf_gym/PathFollowing-v1"
NAVIGATION = "cuf_gym/Navigation-v1"
#: The path follower driving forward to the path's end, the goal-reaching agents' reference.
TO_GOAL = "RobustFollower[to_goal]"
#: Name suffix of an agent whose env is wrapped in the safety shield.
SHIELD_SUFFIX = "+shield"
#: Environment variable that, set to ``"1"``, lets the registry load policies with
#: ``trust_code=True`` (:func:`agents.load_policy`): a policy zip is code.
TRUST_CODE_ENV = "CUF_GYM_TRUST_POLICY_CODE"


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
    :param forward: follow the path forward to its end (the scenario's goal) from every
        start, whatever the start's direction: a path follower as the reference of the
        goal-reaching agents.
    """

    name: str
    env_id: str
    env_kwargs: dict[str, Any]
    make: Callable[[gym.Env], Agent] = field(compare=False)
    shield: bool = False
    identity: dict[str, Any] = field(default_factory=dict)
    forward: bool = False


def shield_wrapper() -> Callable[[gym.Env], gym.Env]:
    """``cuf_gym.wrappers.SafetyShield`` (looked up at call time)."""
    from cuf_gym.wrappers import SafetyShield

    return SafetyShield


@functools.cache
def _policy(name: str) -> PolicyAgent:
    """The shipped policy ``name``, loaded once per process (episodes run one after the
    other in a process and every episode resets the agent, so one instance serves all)."""
    from agents import load_policy

    if os.environ.get(TRUST_CODE_ENV) == "1":
        return load_policy(name, trust_code=True)
    return load_policy(name)


def _make_policy(name: str, env: gym.Env) -> Agent:
    return _policy(name)


def _policy_names() -> tuple[str, ...]:
    """The shipped policies, or none without stable-baselines3 (the ``rl`` extra)."""
    from agents.rl import shipped_policy_names

    if importlib.util.find_spec("stable_baselines3") is None:
        return ()
    return tuple(shipped_policy_names())


class _PolicySpec(AgentSpec):
    """The entry of the policy ``policy`` (a shipped name or a folder), or of its shielded
    copy, named ``name`` (default ``policy``): its env id, env keyword arguments and identity
    are read from the policy, loaded when one of them (or ``make``) is first used, so that
    listing or copying the registry opens no policy file."""

    #: The policy's shipped name or folder, as :func:`agents.load_policy` takes it.
    policy: str

    def __init__(self, policy: str, shield: bool, name: str | None = None) -> None:
        name = policy if name is None else name
        object.__setattr__(self, "name", name + SHIELD_SUFFIX if shield else name)
        object.__setattr__(self, "make", functools.partial(_make_policy, policy))
        object.__setattr__(self, "shield", shield)
        object.__setattr__(self, "policy", policy)

    @property  # type: ignore[override]
    def env_id(self) -> str:
        return str(_policy(self.policy).env_id)

    @property  # type: ignore[override]
    def env_kwargs(self) -> dict[str, Any]:
        return dict(_policy(self.policy).env_kwargs)

    @property  # type: ignore[override]
    def identity(self) -> dict[str, Any]:
        return dict(getattr(_policy(self.policy), "meta", {}))


def policy_specs(folder: str | os.PathLike[str]) -> dict[str, AgentSpec]:
    """The entries of the policy in ``folder`` (any folder ``cuf-gym train`` wrote) and of
    its shielded copy, named by the folder as given (``runs/mine`` and
    ``runs/mine+shield``): pass them as ``agents`` to :func:`agents.bench.run`.

    :raises ValueError: ``folder`` holds no policy (no ``meta.json``), or the policy does not
        load (its message says why: another format, a changed env, a missing extra).
    """
    path = Path(folder)
    if not (path / "meta.json").is_file():
        raise ValueError(f"policy folder {str(folder)!r}: no policy there (cuf-gym train writes meta.json)")
    name = path.as_posix().rstrip("/")
    _policy(str(path))  # load now: a bad folder fails here, with the loader's message
    return {s.name: s for s in (_PolicySpec(str(path), False, name), _PolicySpec(str(path), True, name))}


@functools.cache
def agent_specs() -> dict[str, AgentSpec]:
    """Every benchmarkable agent by name (classical first, then policies and their
    shielded copies), built once per process; a policy is loaded when its entry is first
    used (:class:`_PolicySpec`)."""
    specs = [
        AgentSpec("RobustFollower", PATH_FOLLOWING, {}, RobustFollower),
        AgentSpec("SeedFollower", PATH_FOLLOWING, {}, SeedFollower),
        AgentSpec("ConventionalFollower", PATH_FOLLOWING, {}, ConventionalFollower),
        AgentSpec("RegulatedPurePursuit", PATH_FOLLOWING, {}, RegulatedPurePursuit),
        AgentSpec("RobustFollower" + SHIELD_SUFFIX, PATH_FOLLOWING, {}, RobustFollower, shield=True),
        # the goal-reaching agents: the planner agents by planner (PlanThenFollow's
        # planner argument), and the path follower driving to the goal for reference
        *(
            AgentSpec(f"PlanThenFollow[{p}]", NAVIGATION, {}, functools.partial(PlanThenFollow, planner=p))
            for p in ("lcuf", "ccuf", "ccuf+lcuf")
        ),
        AgentSpec(
            "ReplanningFollower[lcuf]", NAVIGATION, {}, functools.partial(ReplanningFollower, planner="lcuf")
        ),
        AgentSpec(TO_GOAL, PATH_FOLLOWING, {}, RobustFollower, forward=True),
    ]
    for name in _policy_names():
        specs += [_PolicySpec(name, shield=False), _PolicySpec(name, shield=True)]
    return {s.name: s for s in specs}
