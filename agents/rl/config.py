"""Hyper-parameters of the project's RL training, in one place.

The envs are trained on ``scenario="random"`` corridors (corridor seeds in ``[0, 2**31 -
1)``, drawn from the reset seeds) with ``starts="random"`` (near the path, near walls,
backward runs) and ``obs_mode="policy"`` (no map-frame pose); the shipped maps
(``general``, ``passage90``) and the benchmark's held-out corridors (seeds ``>= 2**31``)
are never trained on. The wheel-speed noise ``cu_robot`` is drawn in ``cu_range`` at
every reset, so one policy serves the benchmark's noise levels.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

from cuf_gym.envs.observation import PRESETS

__all__ = ["ALGOS", "ENV_IDS", "TrainConfig", "default_hyperparameters"]

#: Algorithms ``cuf-gym train`` knows (stable-baselines3 class names, lower case).
ALGOS = ("ppo", "ppo_lagrangian", "sac")
#: Short env names accepted by ``--env`` and their registered ids.
ENV_IDS = {
    name: f"cuf_gym/{name}"
    for name in ("PathFollowing-v1", "Navigation-v1", "PathFollowing-v0", "Navigation-v0")
}


def default_hyperparameters(algo: str) -> dict[str, Any]:
    """stable-baselines3 keyword arguments of ``algo`` (``"ppo"``, ``"ppo_lagrangian"``:
    PPO's, or ``"sac"``)."""
    if algo in ("ppo", "ppo_lagrangian"):
        return {
            "n_steps": 512,
            "batch_size": 256,
            "n_epochs": 10,
            "gamma": 0.995,
            "gae_lambda": 0.95,
            "learning_rate": 3e-4,
            "clip_range": 0.2,
            "ent_coef": 0.0,
            "policy_kwargs": {"net_arch": [128, 128]},
        }
    if algo == "sac":
        return {
            "buffer_size": 200_000,
            "learning_starts": 10_000,
            "batch_size": 256,
            "gamma": 0.995,
            "learning_rate": 3e-4,
            "train_freq": 1,
            "gradient_steps": -1,  # one gradient step per transition, whatever n_envs
            "policy_kwargs": {"net_arch": [128, 128]},
        }
    raise ValueError(f"unknown algorithm {algo!r}; known: {ALGOS}")


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    :param algo: ``"ppo"``, ``"ppo_lagrangian"`` (PPO on the Lagrangian of the episodic
        ``info["cost"]``, :mod:`agents.rl.lagrangian`) or ``"sac"``.
    :param env: ``"PathFollowing-v1"``, ``"Navigation-v1"`` (or their ``-v0``).
    :param steps: environment steps in total (all envs together).
    :param seed: seed of the model, the envs and the evaluation.
    :param n_envs: parallel envs (one process; the env step is cheap).
    :param obs_mode: observation preset (``"policy"`` or ``"policy_no_lcu"``).
    :param shield: train through :class:`cuf_gym.wrappers.SafetyShield`.
    :param shield_penalty: the shield's reward penalty per unit of action change.
    :param cu_range: ``cu_robot`` drawn uniformly in this range at every reset.
    :param eval_every: environment steps between evaluations, at most ``steps`` (the
        policy folder holds at least one evaluation).
    :param eval_episodes: episodes per evaluation (fixed training-range corridors).
    :param hyperparameters: overrides of :func:`default_hyperparameters`.
    :param normalize_reward: scale rewards by the running std of the return
        (``VecNormalize``); ``None``: yes for PPO, no for SAC (whose entropy bonus would
        then swamp rewards scaled down by a return std in the hundreds, so SAC stays
        random).
    :param reward_scale: a constant factor on the rewards (SAC's reward scale; 1 for PPO,
        whose rewards are normalized).
    :param normalize_obs: normalize observations by their running statistics
        (``VecNormalize``). Off by default: the v1 policy presets are bounded in ``[-1, 1]``,
        and ``VecNormalize``'s clip at 10 standard deviations cut their low-variance entries.
    :param cost_limit: ``ppo_lagrangian``'s episodic cost limit.
    :param lagrange_lr: ``ppo_lagrangian``'s multiplier step per rollout.
    :param checkpoints: save a checkpoint at every evaluation (``checkpoints/``).
    """

    algo: Literal["ppo", "ppo_lagrangian", "sac"] = "ppo"
    env: str = "PathFollowing-v1"
    steps: int = 500_000
    seed: int = 0
    n_envs: int = 8
    obs_mode: str = "policy"
    shield: bool = False
    shield_penalty: float = 0.5
    cu_range: tuple[float, float] = (0.1, 0.4)
    eval_every: int = 25_000
    eval_episodes: int = 10
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    normalize_reward: bool | None = None
    reward_scale: float = 1.0
    normalize_obs: bool = False
    cost_limit: float = 0.5
    lagrange_lr: float = 0.05
    checkpoints: bool = True

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"unknown algorithm {self.algo!r}; known: {ALGOS}")
        if self.env not in ENV_IDS:
            raise ValueError(f"unknown env {self.env!r}; known: {sorted(ENV_IDS)}")
        if self.steps <= 0 or self.n_envs <= 0 or self.eval_every <= 0 or self.eval_episodes <= 0:
            raise ValueError("steps, n_envs, eval_every and eval_episodes must be positive")
        if self.steps < self.eval_every:
            raise ValueError(
                f"steps ({self.steps}) < eval_every ({self.eval_every}): no evaluation would run; "
                "give --eval-every at most --steps"
            )
        if self.obs_mode not in PRESETS:
            raise ValueError(f"unknown obs_mode {self.obs_mode!r}: use one of {sorted(PRESETS)}")
        lo, hi = self.cu_range
        if not 0.0 <= lo <= hi:
            raise ValueError(f"cu_range must be (lo, hi) with 0 <= lo <= hi, got {self.cu_range}")

    @property
    def env_id(self) -> str:
        """The registered Gymnasium id."""
        return ENV_IDS[self.env]

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``gym.make`` for training (the evaluation agent's env takes
        the same ``obs_mode``); a Navigation env also draws its goals (``goals="random"``)."""
        kwargs: dict[str, Any] = {"scenario": "random", "starts": "random", "obs_mode": self.obs_mode}
        if self.env.startswith("Navigation"):
            kwargs["goals"] = "random"
        return kwargs

    @property
    def reward_normalized(self) -> bool:
        """Whether training rewards are normalized (see ``normalize_reward``)."""
        return self.algo != "sac" if self.normalize_reward is None else self.normalize_reward

    def model_kwargs(self) -> dict[str, Any]:
        """The algorithm's keyword arguments: defaults, then :attr:`hyperparameters`."""
        return {**default_hyperparameters(self.algo), **self.hyperparameters}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (for the policy's metadata)."""
        d = asdict(self)
        d["cu_range"] = list(self.cu_range)
        return d
