"""What the study trains and where: the variants, their seeds and the runs' folders."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from agents.rl.config import TrainConfig

__all__ = ["RUNS_DIR", "STEPS", "VARIANTS", "Run", "runs"]

#: Folder of the runs (committed: a sweep resumes from what is there).
RUNS_DIR = Path(__file__).resolve().parent / "runs"
#: Environment steps of each PPO run (the learning curves show the plateau, see the report).
STEPS = 200_000

_BASE = TrainConfig(
    env="PathFollowing-v1", steps=STEPS, eval_every=20_000, eval_episodes=10, checkpoints=False
)
#: variant -> (its training configuration, its seeds)
VARIANTS: dict[str, tuple[TrainConfig, tuple[int, ...]]] = {
    "ppo": (replace(_BASE, obs_mode="policy"), (0, 1, 2, 3, 4)),
    "ppo_no_lcu": (replace(_BASE, obs_mode="policy_no_lcu"), (0, 1, 2, 3, 4)),
    "ppo_lagrangian": (replace(_BASE, algo="ppo_lagrangian", obs_mode="policy"), (0, 1, 2, 3, 4)),
    "ppo_shield": (replace(_BASE, obs_mode="policy", shield=True), (0, 1, 2, 3, 4)),
    "nav_ppo": (replace(_BASE, env="Navigation-v1", obs_mode="policy"), (0, 1, 2)),
    "nav_ppo_no_lcu": (replace(_BASE, env="Navigation-v1", obs_mode="policy_no_lcu"), (0, 1, 2)),
    "sac": (
        replace(_BASE, algo="sac", obs_mode="policy", reward_scale=0.1, n_envs=1, eval_every=20_000),
        (0, 1, 2),
    ),
}


class Run:
    """One training run: a variant and a seed, and its folder."""

    def __init__(self, variant: str, seed: int) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"unknown variant {variant!r}; known: {sorted(VARIANTS)}")
        self.variant = variant
        self.seed = int(seed)
        self.config = replace(VARIANTS[variant][0], seed=self.seed)
        self.folder = RUNS_DIR / variant / f"seed{self.seed}"

    @property
    def done(self) -> bool:
        """Whether the run's policy folder is complete (its ``meta.json`` is written last)."""
        return (self.folder / "meta.json").is_file()

    def __repr__(self) -> str:
        return f"Run({self.variant!r}, {self.seed})"


def runs(variants: list[str] | None = None) -> list[Run]:
    """Every run of ``variants`` (default all), seed-major: the first seed of every variant
    comes first, so an interrupted sweep has every variant; SAC's runs, ten times the cost
    of PPO's, last."""
    names = list(VARIANTS) if variants is None else variants
    longest = max(len(VARIANTS[v][1]) for v in names)
    order = [Run(v, VARIANTS[v][1][k]) for k in range(longest) for v in names if k < len(VARIANTS[v][1])]
    return sorted(order, key=lambda r: r.config.algo == "sac")
