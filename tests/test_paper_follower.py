"""Smoke test of ``benchmarks.paper.follower``: one short case, every output written."""

from __future__ import annotations

import json
from pathlib import Path

from benchmarks.paper import follower


def test_follower_benchmark_smoke(tmp_path: Path) -> None:
    json_path = tmp_path / "results.json"
    payload = follower.main(
        [
            "--cases",
            "sim2",
            "--max-time",
            "3",
            "--seed",
            "1",
            "--seeds",
            "2",
            "--out",
            str(tmp_path),
            "--json",
            str(json_path),
        ]
    )
    assert (tmp_path / "follower_sim2.png").stat().st_size > 10_000
    table = (tmp_path / "follower_table.md").read_text()
    assert "| sim2 | RobustFollower |" in table and "| sim2 | ConventionalFollower |" in table
    assert "| sim2 | SeedFollower |" in table
    saved = json.loads(json_path.read_text())
    assert saved["benchmark"] == "paper_follower" and "environment" in saved
    case = saved["cases"]["sim2"]
    assert set(payload["cases"]) == {"sim2"}
    assert case["seeds"] == [1, 2] and all(len(case[a]) == 2 for a in follower.AGENTS)
    assert all(run["time"] <= 3.0 + 1e-9 for run in case["RobustFollower"])
    assert not case["SeedFollower"][0]["params"]["verify_commands"]
    assert case["RobustFollower"][0]["params"]["verify_commands"]
    assert case["RobustFollower"][0]["params"]["V"] == follower.SEC63_V
    # a 3 s run reaches nothing: the target is missed, and the counts say why
    agg = case["aggregate"]["RobustFollower"]
    assert agg["n"] == 2 and agg["reached"] == 0 and agg["target"] is False
    assert case["setup"]["start_pose"] == [-17.0, 8.0, -0.2]
    # the seed's settling time (35 s) lies past this short run: no steady-state bounds
    run = case["RobustFollower"][0]
    assert run["steady_from"] == 35.0 and run["y_e_range"] is None


def test_cases_match_the_seed() -> None:
    cases = follower.build_cases()
    assert list(cases) == ["straight", "polynomial", "sim1", "sim2", "sim3", "sim4", "sim5"]
    poly = cases["polynomial"]
    assert poly.follower == {"l_c": 10.0, "k1": 20.0, "k2": 10.0} and poly.time_limit == 60.0
    assert cases["sim4"].cu_robot == 0.4 and cases["sim4"].follower == {"cu_robot": 0.4, "V": 0.7}
    assert cases["sim5"].follower == {"k2": 7.5, "k2_recov": 1.5, "V": 0.7}
