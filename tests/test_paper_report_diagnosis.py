"""The reproduction report and ``seed_diagnosis.json``: the summary and every sim 2-5 row
of the seed's algorithm alone that is not reproduced state the diagnosed cause with the
file's numbers and a link to ``docs/seed_diagnosis.md``; without the file (or with a
partial one) the report still runs and says so."""

from __future__ import annotations

import json
import re
from pathlib import Path

from benchmarks.paper import report
from benchmarks.paper.report_base import ROOT
from tests.test_paper_report import SCENARIOS, parse, write_inputs

LINK = "[docs/seed_diagnosis.md](docs/seed_diagnosis.md)"
SIMS = ("sim2", "sim3", "sim4", "sim5")


def aggregate(collided: int, reached: int, turn: float, first: float) -> dict:
    return {
        "n": 5,
        "collided": collided,
        "reached": reached,
        "collision_modes": {"turning": collided} if collided else {},
        "collision_turns": [turn] * collided,
        "first_recovery": [first] * 5,
    }


def diagnosis_json() -> dict:
    """Numbers unlike the shipped file's: the baseline collides in turns of 2.61 (sims 2, 4,
    5) and 2.77 rad (sim 3); the window variant collides once and 17 of 20 arrive (held out:
    0 and 18); walls and field variants collide 2, 3, 2 and 4 times, first recovery at 30 s."""

    def variant(per_sim: dict[str, dict], held: dict[str, dict] | None = None) -> dict:
        return {"aggregate": per_sim, "held_out_aggregate": held or per_sim}

    baseline = {s: aggregate(5, 0, 2.77 if s == "sim3" else 2.61, 0.0) for s in SIMS}
    window = {s: aggregate(int(s == "sim2"), r, 0.2, 0.0) for s, r in zip(SIMS, (4, 3, 5, 5), strict=True)}
    window_held = {s: aggregate(0, r, 0.2, 0.0) for s, r in zip(SIMS, (5, 5, 4, 4), strict=True)}
    variants = {"baseline": variant(baseline), "window": variant(window, window_held)}
    for key, coll in (("walls+1", 2), ("walls+2", 3), ("walls+3", 2), ("scale1.5", 4)):
        per_sim = {
            s: aggregate(coll if s == "sim2" else 0, 5 - (coll if s == "sim2" else 0), 3.1, 30.0)
            for s in SIMS
        }
        variants[key] = variant(per_sim)
    variants["walls+3"]["aggregate"]["sim3"] = {"error": "not run"}  # a sim that could not run is left out
    return {
        "benchmark": "seed_diagnosis",
        "start_readings": {"sim2": {"lcu": 0.171}, "sim3": {"lcu": 0.12}},
        "variants": variants,
    }  # fmt: skip


def run_report(tmp_path: Path, diagnosis: dict | None) -> tuple[str, dict]:
    results, figures = write_inputs(tmp_path)
    if diagnosis is not None:
        (results / "seed_diagnosis.json").write_text(json.dumps(diagnosis))
    out = tmp_path / "R.md"
    got = report.main(
        [
            "--out",
            str(out),
            "--results",
            str(results),
            "--figures",
            str(figures),
            "--scenarios",
            str(SCENARIOS),
        ]
    )
    return out.read_text(), got


def seed_bullet(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.startswith("- **The seed's algorithm alone**")]
    assert len(lines) == 1, lines
    return lines[0]


def seed_rows(numbers: list[list[str]], text: str) -> dict[str, list[list[str]]]:
    """The rows of the seed's algorithm alone by simulation (from the section headings)."""
    by_sim: dict[str, list[list[str]]] = {}
    sim = None
    for line in text.splitlines():
        if m := re.match(r"### §6\.3 sim (\d):", line):
            sim = f"sim{m[1]}"
        elif line.startswith("### "):
            sim = None
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if sim and cells in numbers and cells[1].endswith("(seed's algorithm alone)"):
            by_sim.setdefault(sim, []).append(cells)
    return by_sim


def test_diagnosis_cause_from_the_json(tmp_path: Path) -> None:
    text, _ = run_report(tmp_path, diagnosis_json())
    bullet = seed_bullet(text)
    assert "collides in 8 of its 8 sim 2-5 runs, within 1 s" in bullet  # paper_follower.json
    assert f"the cause ({LINK})" in bullet
    assert "both starts read an LCU below LCU_min = 0.2 (0.12 and 0.171)" in bullet
    assert "2.6-2.8 rad away (almost behind it)" in bullet
    assert "(20 of 20 runs collide in that turn)" in bullet
    assert "1 of 20 collide and 17 of 20 arrive (held-out noise seeds: 0 collide, 18 of 20 arrive)" in bullet
    assert "only ends the recovery at t = 0 (2-4 of 20 still collide)" in bullet
    # each sim 2-5 row of the seed's algorithm that is not reproduced carries the cause; sim 1's do not
    _, numbers, _ = parse(text)
    rows = seed_rows(numbers, text)
    assert set(rows) == {"sim1", *SIMS}
    note = "`theta_m` within pi/2 of the path tangent: 1/20 collide, 17/20 arrive"
    for sim in SIMS:
        failed = [r for r in rows[sim] if r[5].strip("*") in ("not reproduced", "differs")]
        assert failed, sim
        for r in failed:
            assert LINK in r[7] and note in r[7] and "start LCU 0.12-0.171 < LCU_min" in r[7], r
            assert r[6] == "`follower`, `diagnosis`"
    assert all(LINK not in r[7] for r in rows["sim1"])
    assert re.search(
        r"\| `diagnosis` \| `seed_diagnosis.json` \| `python -m benchmarks.paper.seed_diagnosis` \| ok \|",
        text,
    )
    # every link of the report that is not an image or an anchor stays inside the repository
    links = re.findall(r"(?<!!)\[[^\]]*\]\(([^)#][^)]*)\)", text)
    assert "docs/seed_diagnosis.md" in links
    for link in links:
        assert not link.startswith(("/", "http", "..")) and (ROOT / link).is_file(), link


def test_report_runs_without_the_diagnosis(tmp_path: Path) -> None:
    text, got = run_report(tmp_path, None)
    bullet = seed_bullet(text)
    assert "collides in 8 of its 8 sim 2-5 runs" in bullet
    assert (
        f"the cause is worked out in {LINK}, not summarized here: `seed_diagnosis.json` file missing "
        "(run `python -m benchmarks.paper.seed_diagnosis`)." in bullet
    )
    assert (
        "| `diagnosis` | `seed_diagnosis.json` | `python -m benchmarks.paper.seed_diagnosis` | **MISSING** |"
        in text
    )
    _, numbers, _ = parse(text)
    for sim in SIMS:
        for r in seed_rows(numbers, text)[sim]:
            if r[5].strip("*") == "not reproduced":
                assert f"cause: see {LINK}; `seed_diagnosis.json` file missing" in r[7], r
    # the diagnosis only explains: the verdicts are those of the report with it
    (tmp_path / "with").mkdir()
    _, with_it = run_report(tmp_path / "with", diagnosis_json())
    assert got == with_it


def test_partial_diagnosis_is_flagged(tmp_path: Path) -> None:
    text, _ = run_report(tmp_path, {"benchmark": "seed_diagnosis", "variants": {}})
    assert f"the cause is worked out in {LINK}; `seed_diagnosis.json` lacks entries the summary reads." in (
        seed_bullet(text)
    )
