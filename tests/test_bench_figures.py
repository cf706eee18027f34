"""The benchmark's figures (agents.bench.figures): agents grouped by family, footprints
drawn at every start and at the end of every failed episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agents.bench import figures
from agents.bench.registry import NAVIGATION, PATH_FOLLOWING

POLICIES = frozenset({"ppo", "sac"})


def _record(agent: str, *, env_id: str = PATH_FOLLOWING, outcome: str = "success", seed: int = 0) -> dict:
    """A record of an episode on ``straight`` from the start ``(seed, 0, 0)``, ending at
    ``(seed + 10, 1, 0.1)``."""
    start = [float(seed), 0.0, 0.0]
    return {
        "agent": agent,
        "env_id": env_id,
        "scenario": "straight",
        "start": start,
        "success": outcome == "success",
        "collision": outcome == "collision",
        "time_s": 12.0 + seed,
        "trajectory": [start, [seed + 5.0, 0.5, 0.05], [seed + 10.0, 1.0, 0.1]],
    }


RECORDS = [
    _record("RobustFollower"),
    _record("sac+shield", seed=1),
    _record("PlanThenFollow", env_id=NAVIGATION, seed=2),
    _record("ppo", outcome="collision", seed=3),
    _record("RobustFollower+shield", outcome="timeout", seed=4),
    _record("ppo+shield", seed=5),
    _record("sac", seed=6),
]


def test_families_group_policies_with_their_shielded_copies() -> None:
    assert figures.families(RECORDS, POLICIES) == {
        figures.CLASSICAL: ["RobustFollower", "RobustFollower+shield"],
        figures.PLANNERS: ["PlanThenFollow"],
        "sac": ["sac+shield", "sac"],
        "ppo": ["ppo", "ppo+shield"],
    }
    assert list(figures.families(RECORDS[:1], POLICIES)) == [figures.CLASSICAL]


def test_trajectory_footprints_at_starts_and_failures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn: list[np.ndarray] = []
    draw_robot = figures.plotting.draw_robot

    def record(ax, robot, q, **style):
        drawn.append(np.asarray(q, dtype=np.float64).reshape(-1, 3))
        return draw_robot(ax, robot, q, **style)

    monkeypatch.setattr(figures.plotting, "draw_robot", record)
    path = figures.trajectory_figure(RECORDS, "straight", tmp_path / "t.png", POLICIES)
    assert path.is_file()
    poses = {tuple(q) for qs in drawn for q in qs.tolist()}
    starts = {tuple(r["start"]) for r in RECORDS}
    failed = {tuple(r["trajectory"][-1]) for r in RECORDS if not r["success"]}
    reached = {tuple(r["trajectory"][-1]) for r in RECORDS if r["success"]}
    assert starts | failed <= poses and not reached & poses


def test_outcomes_figure_is_written(tmp_path: Path) -> None:
    assert figures.outcomes_figure(RECORDS, tmp_path / "o.png", POLICIES).stat().st_size > 10_000
