"""The statistics of the study (Agarwal et al., "Deep RL at the Edge of the Statistical
Precipice", NeurIPS 2021), on score matrices of shape ``(runs, tasks)``: interquartile mean,
stratified bootstrap confidence intervals (runs resampled with replacement within each task),
performance profiles and the probability of improvement. The same estimators as ``rliable``,
written with numpy and scipy so the study needs no extra package."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy import stats

__all__ = ["iqm", "performance_profile", "probability_of_improvement", "stratified_bootstrap_ci"]

Scores = NDArray[np.float64]


def iqm(scores: Scores) -> float:
    """Interquartile mean of all entries: the mean of the middle 50 % (trimmed 25 % each
    side, fractional at the cut as ``scipy.stats.trim_mean``)."""
    return float(stats.trim_mean(np.asarray(scores, dtype=np.float64).ravel(), 0.25))


def stratified_bootstrap_ci(
    statistic: Callable[..., float],
    *matrices: Scores,
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
    paired: bool = False,
) -> tuple[float, float, float]:
    """``statistic(*matrices)`` and its percentile interval from a stratified bootstrap: in each
    replicate, every task's column of every matrix is resampled over its runs with
    replacement (runs are the independent unit; tasks are strata). With ``paired`` the
    matrices hold the same runs in the same rows (a policy and its ablation) and share the
    resampled rows. Returns ``(point, low, high)``."""
    rng = np.random.default_rng(seed)
    mats = [np.asarray(m, dtype=np.float64) for m in matrices]
    if paired and len({m.shape for m in mats}) != 1:
        raise ValueError(f"paired matrices must have one shape, got {[m.shape for m in mats]}")
    point = statistic(*mats)
    values = np.empty(reps)
    for r in range(reps):
        res = []
        shared = rng.integers(0, mats[0].shape[0], size=mats[0].shape) if paired else None
        for m in mats:
            idx = shared if shared is not None else rng.integers(0, m.shape[0], size=m.shape)
            res.append(np.take_along_axis(m, idx, axis=0))
        values[r] = statistic(*res)
    lo, hi = np.quantile(values, [(1 - level) / 2, (1 + level) / 2])
    return float(point), float(lo), float(hi)


def probability_of_improvement(x: Scores, y: Scores) -> float:
    """``P(X > Y)``: the mean over tasks of the Mann-Whitney statistic of the runs of ``x``
    against those of ``y`` on that task (ties count one half); matrices ``(runs, tasks)``
    with the same tasks."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y must share their tasks, got {x.shape} and {y.shape}")
    per_task = []
    for j in range(x.shape[1]):
        gt = (x[:, j, None] > y[None, :, j]).mean()
        eq = (x[:, j, None] == y[None, :, j]).mean()
        per_task.append(gt + 0.5 * eq)
    return float(np.mean(per_task))


def performance_profile(scores: Scores, taus: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fraction of the (run, task) scores above each threshold of ``taus``."""
    flat = np.asarray(scores, dtype=np.float64).ravel()
    return np.array([(flat > t).mean() for t in taus])
