"""A stable-baselines3 policy as an :class:`agents.base.Agent` (extra ``rl``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .base import Agent

__all__ = ["ObsNormalization", "SB3Agent"]


@dataclass(frozen=True)
class ObsNormalization:
    """The observation normalization of SB3's ``VecNormalize``: ``clip((obs - mean) /
    sqrt(var + epsilon), -clip_obs, clip_obs)``; a policy trained behind it needs it at
    run time.

    :param mean: per-entry mean. :param var: per-entry variance.
    :param clip_obs: clipping bound. :param epsilon: added to the variance.
    """

    mean: NDArray[np.float64]
    var: NDArray[np.float64]
    clip_obs: float = 10.0
    epsilon: float = 1e-8

    @classmethod
    def from_vec_normalize(cls, vec_normalize: Any) -> ObsNormalization:
        """The statistics of a ``VecNormalize`` (flat observations)."""
        rms = vec_normalize.obs_rms
        clip, eps = float(vec_normalize.clip_obs), float(vec_normalize.epsilon)
        return cls(np.asarray(rms.mean), np.asarray(rms.var), clip, eps)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``normalize.json`` of a policy folder)."""
        mean, var = self.mean.tolist(), self.var.tolist()
        return {"mean": mean, "var": var, "clip_obs": self.clip_obs, "epsilon": self.epsilon}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObsNormalization:
        """The inverse of :meth:`to_dict` (``KeyError`` on a missing entry)."""
        mean, var = np.asarray(data["mean"], dtype=np.float64), np.asarray(data["var"], dtype=np.float64)
        if mean.shape != var.shape or mean.ndim != 1:
            raise ValueError(f"mean and var must be vectors of one length, got {mean.shape} and {var.shape}")
        return cls(mean, var, float(data["clip_obs"]), float(data["epsilon"]))

    def __call__(self, observation: Any) -> NDArray[np.float32]:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape != np.shape(self.mean):
            raise ValueError(
                f"observation of shape {obs.shape}, the normalization expects {np.shape(self.mean)}"
            )
        scaled = (obs - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)


class SB3Agent(Agent):
    """Wraps a trained SB3 model so that it runs through :func:`agents.rollout.run_episode`
    like the classical agents.

    :param model: any SB3 ``BaseAlgorithm`` (PPO, SAC, ...).
    :param deterministic: act with the policy's mode instead of sampling.
    :param normalization: the ``VecNormalize`` statistics the model was trained with
        (:meth:`ObsNormalization.from_vec_normalize`); ``None`` for a model trained on
        raw observations.
    """

    name = "SB3"

    def __init__(self, model: Any, deterministic: bool = True, normalization: ObsNormalization | None = None):
        self.model = model
        self.deterministic = deterministic
        self.normalization = normalization
        self.name = f"SB3-{type(model).__name__}"
        self._mean = _deterministic_action(model) if deterministic else None

    @classmethod
    def load(
        cls, path: str | Path, algo: str = "PPO", *, trust_code: bool = False, **kwargs: Any
    ) -> SB3Agent:
        """Load a model saved by SB3's ``model.save(path)``; ``algo`` names its class
        (stable-baselines3's, or sb3-contrib's where installed).

        A policy zip is code: SB3 unpickles its ``data`` entry, which can run anything, so
        this needs ``trust_code=True``, for files you trust. A policy folder written by
        ``cuf-gym train`` loads as data instead (:func:`agents.load_policy`).

        :raises ValueError: without ``trust_code``, or an unknown ``algo``.
        """
        from .rl.policy_format import algorithm_class

        if not trust_code:
            raise ValueError(
                f"SB3Agent.load({str(path)!r}) unpickles the zip (a policy zip is code): pass "
                "trust_code=True for a file you trust, or load a cuf-gym train folder with agents.load_policy"
            )
        return cls(algorithm_class(algo).load(path, device="cpu"), **kwargs)

    def act(self, observation: Any) -> NDArray[np.float32]:
        obs = observation if self.normalization is None else self.normalization(observation)
        if self._mean is not None:
            return self._mean(obs)
        action, _ = self.model.predict(obs, deterministic=self.deterministic)
        return np.asarray(action, dtype=np.float32)


def _deterministic_action(model: Any) -> Callable[[Any], NDArray[np.float32]] | None:
    """The deterministic action of ``model``'s actor as one forward pass, the arithmetic of
    SB3's ``predict(obs, deterministic=True)`` without its checks and conversions (a third
    to two thirds of its time per call), for a flat ``Box`` policy of the two kinds the
    project trains: an on-policy actor-critic with a diagonal Gaussian (PPO: the mean,
    clipped to the action bounds) and SAC's squashed Gaussian (``tanh`` of the mean,
    rescaled to the bounds); ``None`` for any other policy, which then acts through
    ``predict``."""
    import torch as th
    from gymnasium import spaces

    policy = getattr(model, "policy", model)
    if not (isinstance(policy.observation_space, spaces.Box) and isinstance(policy.action_space, spaces.Box)):
        return None
    heads = _actor_head(policy)
    if heads is None:
        return None
    forward, to_bounds = heads
    policy.set_training_mode(False)
    shape = policy.observation_space.shape

    def action(observation: Any) -> NDArray[np.float32]:
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape != shape:
            raise ValueError(f"observation of shape {obs.shape}, the policy takes {shape}")
        with th.no_grad():
            out = forward(th.from_numpy(obs).reshape(1, -1))
        return np.asarray(to_bounds(out.numpy()[0]), dtype=np.float32)

    return action


def _actor_head(policy: Any) -> tuple[Callable[[Any], Any], Callable[[NDArray], NDArray]] | None:
    """``(observations -> the actor's deterministic output, that output -> an action)``
    (batches of torch tensors, then one NumPy row) of a PPO-style or a SAC policy with a
    flatten extractor and no state-dependent exploration; ``None`` for any other."""
    import torch as th
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from stable_baselines3.sac.policies import SACPolicy

    low, high = policy.action_space.low, policy.action_space.high
    if (
        isinstance(policy, ActorCriticPolicy)
        and isinstance(policy.action_dist, DiagGaussianDistribution)
        and isinstance(policy.pi_features_extractor, FlattenExtractor)
        and not policy.squash_output
    ):

        def ppo(obs: Any) -> Any:
            features = policy.extract_features(obs, policy.pi_features_extractor)
            assert isinstance(features, th.Tensor)  # one extractor for the actor: one tensor
            return policy.action_net(policy.mlp_extractor.forward_actor(features))

        return ppo, lambda a: np.clip(a, low, high)
    if (
        isinstance(policy, SACPolicy)
        and isinstance(policy.actor.features_extractor, FlattenExtractor)
        and not policy.actor.use_sde
    ):
        actor = policy.actor

        def sac(obs: Any) -> Any:
            features = actor.extract_features(obs, actor.features_extractor)
            return th.tanh(actor.mu(actor.latent_pi(features)))

        return sac, policy.unscale_action
    return None
