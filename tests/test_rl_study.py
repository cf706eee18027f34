"""The RL study's statistics and input ablations, on hand-made values."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from benchmarks.rl_study.evaluate import FrozenEntries, ReplayedEntries
from benchmarks.rl_study.report import _family, _lcu_worth, _verdict
from benchmarks.rl_study.stats import (
    iqm,
    performance_profile,
    probability_of_improvement,
    stratified_bootstrap_ci,
)


class _Echo:
    """A stand-in policy: its action is the observation it was given."""

    def reset(self, seed: int | None = None) -> None:
        self.seed = seed

    def act(self, observation: Any) -> np.ndarray:
        return np.asarray(observation)


def test_iqm_and_profile_hand_values():
    assert iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm(np.array([[0.0, 0.0], [1.0, 100.0]])) == pytest.approx(0.5)  # outliers trimmed
    taus = np.array([0.0, 0.5, 1.0])
    profile = performance_profile(np.array([[0.2, 0.6], [1.0, 0.0]]), taus)
    np.testing.assert_allclose(profile, [0.75, 0.5, 0.0])


def test_probability_of_improvement_hand_values():
    ones, zeros = np.ones((3, 4)), np.zeros((2, 4))
    assert probability_of_improvement(ones, zeros) == 1.0
    assert probability_of_improvement(zeros, ones) == 0.0
    assert probability_of_improvement(ones, ones) == 0.5
    x = np.array([[1.0, 0.0]])  # task 0: better, task 1: worse
    assert probability_of_improvement(x, np.array([[0.0, 1.0]])) == 0.5
    with pytest.raises(ValueError, match="share their tasks"):
        probability_of_improvement(ones, np.zeros((2, 3)))


def test_paired_bootstrap_keeps_a_constant_difference_exact():
    rng = np.random.default_rng(1)
    a = rng.uniform(size=(5, 20))
    b = a - 0.1  # the same runs, each 0.1 lower: the ablation of a policy
    diff = lambda x, y: float(np.mean(x) - np.mean(y))  # noqa: E731
    point, lo, hi = stratified_bootstrap_ci(diff, a, b, paired=True)
    assert point == pytest.approx(0.1) and lo == pytest.approx(0.1) and hi == pytest.approx(0.1)
    _, lo_u, hi_u = stratified_bootstrap_ci(diff, a, b)  # as independent runs: a real interval
    assert lo_u < 0.1 - 0.01 and hi_u > 0.1 + 0.01
    with pytest.raises(ValueError, match="one shape"):
        stratified_bootstrap_ci(diff, a, b[:3], paired=True)


def test_frozen_and_replayed_entries_replace_only_their_index():
    index = np.array([1, 3])
    frozen = FrozenEntries(_Echo(), index, np.array([7.0, 8.0], dtype=np.float32))  # type: ignore[arg-type]
    np.testing.assert_array_equal(frozen.act(np.zeros(4)), [0.0, 7.0, 0.0, 8.0])
    episodes = [np.array([[1.0, 2.0], [3.0, 4.0]], np.float32), np.array([[9.0, 9.0]], np.float32)]
    replayed = ReplayedEntries(_Echo(), index, episodes)  # type: ignore[arg-type]
    replayed.reset(seed=2)  # episode 2 % 2 = 0, step by step, then its last row
    seen = [replayed.act(np.full(4, -1.0)) for _ in range(3)]
    np.testing.assert_array_equal(seen[0], [-1.0, 1.0, -1.0, 2.0])
    np.testing.assert_array_equal(seen[1], [-1.0, 3.0, -1.0, 4.0])
    np.testing.assert_array_equal(seen[2], seen[1])
    replayed.reset(seed=1)
    np.testing.assert_array_equal(replayed.act(np.zeros(4)), [0.0, 9.0, 0.0, 9.0])
    with pytest.raises(ValueError, match="at least one"):
        ReplayedEntries(_Echo(), index, [])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "agent, family",
    [
        ("ppo/seed3", "ppo"),
        ("ppo/seed12+shield", "ppo+shield"),
        ("ppo_shield/seed0[frozen_lcu]", "ppo_shield[frozen_lcu]"),
        ("nav_ppo_no_lcu/seed2", "nav_ppo_no_lcu"),
        ("RobustFollower", "RobustFollower"),
    ],
)
def test_family_strips_the_training_seed(agent: str, family: str):
    assert _family(agent) == family


def test_verdict_says_which_way_or_not_resolved():
    assert _verdict(0.1, 0.05, 0.15).startswith("better by +0.100")
    assert _verdict(-0.1, -0.15, -0.05).startswith("worse by -0.100")
    assert _verdict(0.02, -0.01, 0.05).startswith("not resolved")


def _record(agent: str, corridor: int, success: bool, kind: str = "path") -> dict[str, Any]:
    return {
        "agent": agent, "scenario": f"corridor-{corridor}", "cu_robot": 0.2, "seed": 0, "start_kind": kind,
        "success": success, "collision": not success, "time_s": 50.0, "t_opt_s": 40.0,
    }  # fmt: skip


def test_lcu_worth_states_a_difference_every_seed_agrees_on():
    """Two runs each on 4 tasks: the LCU policy always arrives, the one without it never."""
    records = [
        _record(f"{variant}/seed{k}", c, variant == "ppo")
        for variant in ("ppo", "ppo_no_lcu")
        for k in (0, 1)
        for c in range(4)
    ]
    (line,) = _lcu_worth(records)
    assert line.startswith("- path following, with the LCU input against PPO trained without it")
    assert "all starts: better by +1.000 [+1.000, +1.000]" in line
    assert "near-wall" not in line  # no near-wall starts among the records
