"""``benchmarks.paper.report`` on small synthetic inputs: the summary's counts equal the
verdicts of the rows (parsed back from the Markdown), every row has a seed value, an ours
value and a verdict, missing or partial inputs become flagged rows, and no image links
outside the repository."""

from __future__ import annotations

import json
import re
from pathlib import Path

from benchmarks.paper import report
from benchmarks.paper.report_base import ROOT, VERDICTS

SCENARIOS = ROOT / "cuf_gym" / "scenarios" / "data"
SUMMARY = re.compile(
    r"\*\*(Numbers|Figures) \((\d+) rows\):\*\* (\d+) matches, (\d+) differs, (\d+) not reproduced, "
    r"(\d+) not measured\."
)


def episode(agent: str, reached: bool, time: float, recoveries: int = 0, collided: bool = False) -> dict:
    spans = [[0.0, 5.0]] + [[20.0 * k, 20.0 * k + 3] for k in range(1, recoveries)] if recoveries else []
    return {
        "agent": agent,
        "time": time,
        "reached": reached,
        "collided": collided,
        "y_e_range": None if collided else [-0.2, 0.3],
        "theta_e_range": None if collided else [-0.05, 0.05],
        "within_seed_bounds_from": None if collided else 30.0,
        "mean_speed": 0.0 if collided else 0.68,
        "act_ms_mean": 0.1,
        "recoveries": recoveries,
        "recovery_spans": spans,
        "recovery_time": 5.0 * recoveries,
        "params": {"k1": 10.0, "k2": 5.0, "l_c": 14.32, "k1_recov": 2.0, "k2_recov": 1.0, "k3": 0.33,
                   "cu_robot": 0.2, "lcu_min": 0.2, "lcu_max": 1.0, "safety_factor": 1.5, "V": 0.7},
    }  # fmt: skip


def follower_json() -> dict:
    """Two noise seeds per case: the verified follower arrives in 80 and 90 s with 3
    recoveries, the seed's algorithm alone collides at 1 s in sims 2-5."""
    cases = {}
    for case in ("straight", "polynomial", "sim1", "sim2", "sim3", "sim4", "sim5"):
        fixed = case in ("straight", "polynomial")
        start = {"sim1": [-25.0, 5.0, -0.02], "sim3": [9.0, -3.0, 0.25]}.get(case, [-17.0, 8.0, -0.2])
        overrides = {"k2": 7.5, "k2_recov": 1.5, "V": 0.7} if case == "sim5" else {"V": 0.7}
        robust = [episode("RobustFollower", not fixed, t, 0 if case == "sim1" else 3) for t in (80.0, 90.0)]
        if case in ("sim1",) or fixed:
            alone = [episode("SeedFollower", not fixed, t) for t in (70.0, 72.0)]
        else:
            alone = [episode("SeedFollower", False, 1.0, 1, collided=True) for _ in range(2)]
        conv = [episode("ConventionalFollower", not fixed, 64.0) for _ in range(2)]
        cases[case] = {
            "RobustFollower": robust,
            "SeedFollower": alone,
            "ConventionalFollower": conv,
            "aggregate": {"RobustFollower": {"target": case == "sim1"}},
            "gains": "k2 = 10 by (6.16) from (Dy, Dtheta) = (1, 0.1), k1 = 10, l_c = 10",
            "setup": {
                "start_pose": start,
                "cu_robot": 0.4 if case == "sim4" else 0.2,
                "follower_overrides": overrides,
            },
        }
    return {"benchmark": "paper_follower", "cases": cases}


def field_json() -> dict:
    return {
        "figures": {
            "fig5_3": {"(a) free side": {"min": 0.0, "max": 9.5}},
            "fig5_4": {"rel_error_mean": 0.002, "rel_error_p95": 0.01, "exact_min": 0.32, "exact_max": 1.1,
                       "duration_s": 140.0, "path_length": 140.0},
            "fig5_9": {"max": 2.0, "median_where_positive": 1.4},
            "fig6_7": {"toward_path_fraction": 0.95, "n_arrows": 100},
        }
    }  # fmt: skip


def write_inputs(tmp_path: Path) -> tuple[Path, Path]:
    results, figures = tmp_path / "results", tmp_path / "figures"
    results.mkdir()
    figures.mkdir()
    (results / "paper_follower.json").write_text(json.dumps(follower_json()))
    (results / "readoff.json").write_text(json.dumps({"rows": {}}))  # partial: no preset rows
    (figures / "field_figures.json").write_text(json.dumps(field_json()))
    (figures / "follower_sim2.png").write_bytes(b"\x89PNG\r\n")
    return results, figures


def parse(markdown: str) -> tuple[dict[str, list[int]], list[list[str]], list[list[str]]]:
    """Summary counts and the (number, figure) table rows, each a list of cells."""
    summary = {m[0]: [int(x) for x in m[1:]] for m in SUMMARY.findall(markdown)}
    numbers: list[list[str]] = []
    figures: list[list[str]] = []
    header = ""
    for line in markdown.splitlines():
        if line.startswith("| # |"):
            header = line
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if cells and re.fullmatch(r"\d\.\d+", cells[0]):
            (figures if "Seed's figure" in header else numbers).append(cells)
    return summary, numbers, figures


def test_report_structure_on_synthetic_inputs(tmp_path: Path) -> None:
    results, figures = write_inputs(tmp_path)
    out = tmp_path / "R.md"
    args = ["--out", str(out), "--results", str(results), "--figures", str(figures)]
    got = report.main([*args, "--scenarios", str(SCENARIOS)])
    text = out.read_text()
    summary, numbers, figs = parse(text)
    assert set(summary) == {"Numbers", "Figures"}
    for label, rows, verdict_col in (("Numbers", numbers, 5), ("Figures", figs, 4)):
        total, *per_verdict = summary[label]
        assert total == len(rows) > 0
        seen = [row[verdict_col].strip("*") for row in rows]
        assert set(seen) <= set(VERDICTS)
        assert per_verdict == [seen.count(v) for v in VERDICTS]
        assert per_verdict == [got[f"{label.lower()} {v}"] for v in VERDICTS]
    for row in numbers:
        _, item, seed, ours, _, verdict, *_ = row
        assert item and seed and ours
        assert verdict.strip("*") != "not measured" or "not measured" in ours
    # missing and partial inputs are flagged, with the command that writes them
    assert "`planners.json` file missing (run `python -m benchmarks.paper.planners`)" in text
    assert "`readoff.json` lacks the entry" in text
    assert "| `planners` | `planners.json` | `python -m benchmarks.paper.planners` | **MISSING** |" in text

    # the synthetic numbers give the verdicts worked out by hand (rows in sim order 1-5)
    def verdicts(item: str) -> list[str]:
        return [row[5].strip("*") for row in numbers if row[1] == item]

    assert verdicts("Time to the path end (verified follower)")[0] == "matches"  # sim 1: 85 s vs 75 s
    assert verdicts("Time to the path end (verified follower)")[2] == "differs"  # sim 3: 80, 90 < 145 / 1.5
    assert verdicts("Time to the path end (seed's algorithm alone)") == ["matches"] + ["not reproduced"] * 4
    assert verdicts("Recoveries (verified follower)") == ["matches"] * 4  # sims 2-5: 3 vs 3, 2, 3, 1
    # figures outside the repository are named, never linked
    assert "`follower_sim2.png`" in text
    assert re.findall(r"!\[[^\]]*\]\(([^)]*)\)", text) == []


def test_report_links_stay_inside_the_repository(tmp_path: Path) -> None:
    results, _ = write_inputs(tmp_path)
    out = tmp_path / "R.md"
    report.main(["--out", str(out), "--results", str(results)])  # the real figure folder
    links = re.findall(r"!\[[^\]]*\]\(([^)]*)\)", out.read_text())
    assert links, "the shipped figures are linked"
    for link in links:
        assert not link.startswith(("/", "http", "..")) and (ROOT / link).is_file(), link
