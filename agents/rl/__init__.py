"""Reinforcement learning with stable-baselines3 (extra ``rl``): the training
configuration (:mod:`.config`), training (:mod:`.train`, ``cuf-gym train``) and the
shipped policies (:mod:`.policies`, :func:`load_policy`)."""

from .config import TrainConfig
from .policies import PolicyAgent, load_policy, policy_is_current, shipped_policy_names

__all__ = ["PolicyAgent", "TrainConfig", "load_policy", "policy_is_current", "shipped_policy_names"]
