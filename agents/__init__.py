"""Agents for cuf_gym environments: the seed's robust follower, classical baselines and
stable-baselines3 policies, all behind one interface (:class:`agents.base.Agent`)."""

from . import _kernel_cache  # noqa: F401  (first: the kernels' cache stamp covers agents)
from .base import Agent, ClassicalAgent
from .conventional import ConventionalFollower, ConventionalFollowerParams
from .planning import CCUFPlanner, LCUFPlanner, Plan
from .pure_pursuit import RegulatedPurePursuit, RegulatedPurePursuitParams
from .rl.policies import load_policy
from .robust_follower import Mode, RobustFollower, RobustFollowerParams
from .rollout import Episode, run_episode
from .sb3_policy import SB3Agent
from .seed_follower import SeedFollower

__all__ = [
    "Agent",
    "CCUFPlanner",
    "ClassicalAgent",
    "ConventionalFollower",
    "ConventionalFollowerParams",
    "Episode",
    "LCUFPlanner",
    "Mode",
    "Plan",
    "RegulatedPurePursuit",
    "RegulatedPurePursuitParams",
    "RobustFollower",
    "RobustFollowerParams",
    "SB3Agent",
    "SeedFollower",
    "load_policy",
    "run_episode",
]
