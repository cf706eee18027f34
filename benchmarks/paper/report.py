"""The reproduction report: every number and figure of the seed's chapters 4-6 beside the
project's value, with the tolerance used and a verdict.

Run::

    python -m benchmarks.paper.report [--out REPRODUCTION.md] [--run [NAME ...]]
        [--results DIR] [--figures DIR] [--scenarios DIR]

Writes ``REPRODUCTION.md`` at the repository root (``--out`` elsewhere) and prints its
summary. It reads the JSON files the benchmark scripts wrote (listed in the report's
"Sources" table with the command that writes each) and reruns nothing by default: a
missing file or entry becomes a ``not measured`` row naming the command that makes it.
``--run`` first reruns the cheap scripts (``field_figures`` ~10 s, ``readoff`` ~30 s,
``follower`` ~1 min; name ``planners`` to add ``benchmarks.paper.planners --scenarios
passage90 --large 5``, ~1-2 min, ``seed_diagnosis`` for ``docs/seed_diagnosis.md`` and its
JSON, ~30 s). Runtime: under a second without ``--run``.

Verdicts (see :mod:`benchmarks.paper.report_base`): ``matches`` (within the row's
tolerance), ``differs``, ``not reproduced`` (the experiment runs but what the seed reports
does not happen, e.g. no run reaches the end), ``not measured``. Over noise seeds a row
matches when at least half of them (the median seed) are within the tolerance. The
seed's values are its text's (chapters 4-6 of the dissertation; its figures are
described, not shown); the rows are built in :mod:`benchmarks.paper.report_planning`
(chapters 4-5) and :mod:`benchmarks.paper.report_following` (chapter 6).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from collections import Counter
from datetime import UTC, datetime
from pathlib import Path

from benchmarks.paper import report_following, report_planning
from benchmarks.paper.report_base import (
    DIFF,
    NOT_MEASURED,
    ROOT,
    VERDICTS,
    Builder,
    Row,
    Source,
    display_path,
    load_sources,
    median,
    num,
    resolve_figures,
    span,
)

COMMAND = "python -m benchmarks.paper.report"
CHAPTERS = {
    "4": "Chapter 4: CCUF-based motion planning",
    "5": "Chapter 5: planner comparison, LCU estimation, estimated-LCUF planner",
    "6": "Chapter 6: robust path following",
}
#: ``--run`` names: module, arguments, whether a bare ``--run`` includes it.
RUNNABLE = {
    "field_figures": ("benchmarks.paper.field_figures", [], True),
    "readoff": ("benchmarks.paper.readoff", [], True),
    "follower": ("benchmarks.paper.follower", [], True),
    "planners": ("benchmarks.paper.planners", ["--scenarios", "passage90", "--large", "5"], False),
    "seed_diagnosis": ("benchmarks.paper.seed_diagnosis", [], False),
}


def build_rows(sources: dict[str, Source], figure_dir: Path) -> list[Row]:
    """Every row, numbered ``<chapter>.<n>``, figure rows resolved."""
    b = Builder(sources)
    report_planning.build(b)
    report_following.build(b)
    count: Counter[str] = Counter()
    for r in b.rows:
        count[r.chapter] += 1
        r.id = f"{r.chapter}.{count[r.chapter]}"
    resolve_figures(b.rows, figure_dir)
    return b.rows


def counts(rows: list[Row], figures: bool) -> Counter[str]:
    """Verdict counts of the figure rows or of the other rows."""
    return Counter(r.verdict for r in rows if (r.kind == "figure") == figures)


def count_line(label: str, c: Counter[str]) -> str:
    total = sum(c.values())
    return f"**{label} ({total} rows):** " + ", ".join(f"{c[v]} {v}" for v in VERDICTS) + "."


def _sim_reasons(fo: dict) -> list[str]:
    parts = []
    for sim, spec in report_following.SIMS.items():
        if sim == "sim1":
            continue
        eps = fo["cases"][sim]["RobustFollower"]
        t = median([e["time"] if e["reached"] else math.inf for e in eps])
        took = f"{num(t)} s" if math.isfinite(t) else "no arrival"
        parts.append(
            f"{sim} {took} vs {num(spec['time'])} s ({sum(e['reached'] for e in eps)}/{len(eps)} arrive)"
        )
    met = [c for c, v in fo["cases"].items() if v["aggregate"]["RobustFollower"].get("target")]
    conv = fo["cases"]["sim2"]["ConventionalFollower"]
    out = [
        "**The reconstructed `general` workspace** (the seed gives no wall coordinates) makes the §6.3 "
        "recoveries slow: the verified follower never collides but takes (median) "
        + "; ".join(parts)
        + f". The target for sims 1-5 holds for: {', '.join(met) or 'none'}. The conventional follower, "
        f"which the seed says would collide in sim 2, reaches the end in {sum(e['reached'] for e in conv)}/"
        f"{len(conv)} runs."
    ]
    firsts = [
        e["recovery_spans"][0][0]
        for s in ("sim2", "sim3")
        for e in fo["cases"][s]["RobustFollower"]
        if e.get("recovery_spans")
    ]
    if firsts and max(firsts) == 0:
        out.append(
            "**The chapter-6 starts lie below LCU_min = 0.2** in the reconstruction: every sim 2 and sim "
            "3 run "
            "recovers at t = 0, where the seed's first recoveries come at about 4 s and 1 s."
        )
    return out


def _seed_reason(fo: dict | None, diagnosis: Source) -> str:
    """The seed's algorithm alone in sims 2-5: its collisions (``paper_follower.json``) and
    their diagnosed cause (:func:`report_following.diagnosis_cause`)."""
    head = "**The seed's algorithm alone** "
    try:
        alone = [e for s in ("sim2", "sim3", "sim4", "sim5") for e in (fo or {})["cases"][s]["SeedFollower"]]
        head += (
            f"collides in {sum(e['collided'] for e in alone)} of its {len(alone)} sim 2-5 runs, within "
            f"{num(max(e['time'] for e in alone))} s; "
        )
    except (KeyError, TypeError, ValueError):
        head += "in sims 2-5 (`paper_follower.json` missing or partial): "
    return head + report_following.diagnosis_cause(diagnosis)


def _field_reason(fd: dict) -> str:
    f54, f59 = fd["figures"]["fig5_4"], fd["figures"]["fig5_9"]
    return (
        f"**Field magnitude:** the maximum estimated field of `general` peaks at {num(f59['max'])} (seed "
        "Fig. "
        f"5.9: about 1.1) and the exact LCU along its path spans {span(f54['exact_min'], f54['exact_max'])} "
        "(seed Fig. 5.4(b): 0.3-1.0): the reconstructed workspace leaves the robot more room. The estimate "
        f"itself is closer to the exact LCU than the seed's ({num(100 * f54['rel_error_mean'])} % mean error "
        "along that path vs 7-8 %)."
    )


def reasons(rows: list[Row], sources: dict[str, Source]) -> list[str]:
    """The main reasons behind the verdicts, from the data where it says them."""
    out = []
    fo, fd = sources["follower"].data, sources["field"].data
    try:
        out += _sim_reasons(fo) if fo else []
    except (KeyError, TypeError, IndexError, ValueError):
        out.append("`paper_follower.json` lacks entries the summary reads; see the chapter-6 rows.")
    out.append(_seed_reason(fo, sources["diagnosis"]))
    try:
        out += [_field_reason(fd)] if fd else []
    except (KeyError, TypeError, ValueError):
        out.append("`field_figures.json` lacks entries the summary reads; see the chapter-5 rows.")
    out.append(
        "**Choices:** V = 0.7 unit/s for the §6.3 runs is chosen to give sim 1's \"almost constant 0.7 "
        'unit/s" (the seed never states V); the §6.1 polynomial path is a guess (y = x^2 / 9, fitted to '
        "seed Fig. 6.3(a)'s axes x in [-15, 15], y in [0, 25] and its 60-s run); the CCUF lattice "
        "step of the seed's control sets (8 periods) is a guess."
    )
    timing = [r for r in rows if r.kind == "timing"]
    out.append(
        f"**Run times:** {len(timing)} rows are the seed's run times (hours per plan on 2004 PCs, 0.086 "
        "s per "
        f"control cycle); {sum(r.verdict == DIFF for r in timing)} of them differ because ours take "
        "seconds per "
        "plan and a fraction of a millisecond per cycle, which is no failure to reproduce."
    )
    nm = [r for r in rows if r.verdict == NOT_MEASURED and r.kind != "figure"]
    used = {k for r in rows for k in r.sources}
    missing = [s for s in sources.values() if s.data is None and s.spec.key in used]
    text = (
        f"**Not measured ({len(nm)} number rows):** chapter 3's exact-LCU planner and the seed's 1-hour "
        "snapshot have no counterpart here, the paper JSONs do not record command histories or initial "
        "errors, and some claims are definitional."
    )
    if missing:
        text += " Missing inputs: " + ", ".join(
            f"`{display_path(s.path)}` (`{s.spec.command}`)" for s in missing
        )
        text += "."
    out.append(text)
    return out


def cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render(rows: list[Row], sources: dict[str, Source], out: Path) -> str:
    alone = [r for r in rows if r.item.endswith("(seed's algorithm alone)")]
    others = [r for r in rows if all(r is not a for a in alone)]
    lines = [
        "# Reproduction report: the seed's chapters 4-6",
        "",
        f"Written by `{COMMAND}` on {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} from the JSON "
        "files listed under [Sources](#sources). The seed is Kanarat's 2004 dissertation (chapters 4-6 "
        "of its extracted text); its figures are not available as images, so each is named and "
        "described beside the project's figure.",
        "",
        "## Summary",
        "",
        count_line("Numbers", counts(rows, figures=False)),
        "",
        "- " + count_line("of which the seed's algorithm alone, §6.3", counts(alone, figures=False)),
        "- " + count_line("of which all other numbers", counts(others, figures=False)),
        "",
        count_line("Figures", counts(rows, figures=True)),
        "",
        "Main reasons:",
        "",
        *(f"- {r}" for r in reasons(rows, sources)),
        "",
        f"**How to regenerate:** `{COMMAND}` (reads the JSON files, reruns nothing; `{COMMAND} --run` "
        "first reruns "
        "the cheap paper scripts `field_figures`, `readoff` and `follower`, `--run planners` the planner "
        "table on "
        "passage90, `--run seed_diagnosis` the diagnosis of the seed's algorithm alone). Each row names "
        "its source; the [Sources](#sources) table gives the command that writes it.",
        "",
        "**Verdicts:** *matches* = within the row's tolerance; *differs* = outside it; *not reproduced* "
        "= the "
        "experiment runs but what the seed reports does not happen (e.g. no run reaches the end, so "
        "there is no "
        "arrival time); *not measured* = the project has no such number (or its file is missing). Runs "
        "over noise "
        "seeds match when at least half of the seeds (the median seed) are within the tolerance. A "
        "figure row takes "
        "the worst verdict of the rows it names.",
        "",
    ]
    for chapter, title in CHAPTERS.items():
        lines += [f"## {title}", ""]
        section = None
        for r in (r for r in rows if r.chapter == chapter):
            if r.section != section:
                section = r.section
                lines += ["", f"### {section}", ""]
                if r.kind == "figure":
                    lines += [
                        "| # | Seed's figure | What it shows (seed) | Project's figure | Verdict | "
                        "Judged by |",
                        "|---|---|---|---|---|---|",
                    ]
                else:
                    lines += [
                        "| # | Quantity | Seed | Ours | Tolerance | Verdict | Source | Note |",
                        "|---|---|---|---|---|---|---|---|",
                    ]
            if r.kind == "figure":
                lines.append(
                    f"| {r.id} | {cell(r.item)} | {cell(r.seed)} | {cell(r.ours)} | **{r.verdict}** | "
                    f"{cell(r.tolerance)} |"
                )
            else:
                src = ", ".join(f"`{k}`" for k in r.sources) or "-"
                item = r.item + (" *(run time)*" if r.kind == "timing" else "")
                lines.append(
                    f"| {r.id} | {cell(item)} | {cell(r.seed)} | {cell(r.ours)} | {cell(r.tolerance)} | "
                    f"**{r.verdict}** | {src} | {cell(r.note)} |"
                )
        lines.append("")
    lines += [
        "## Sources",
        "",
        "| Key | File | Written by | Status | Modified | Command recorded in the file | Holds |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in sources.values():
        status = "ok" if s.data is not None else f"**{s.status.upper()}**"
        lines.append(
            f"| `{s.spec.key}` | `{display_path(s.path)}` | `{s.spec.command}` | {status} | {s.written} | "
            f"{'`' + s.recorded_command + '`' if s.recorded_command else '-'} | {cell(s.spec.what)} |"
        )
    lines.append("")
    return "\n".join(lines)


def run_scripts(names: list[str]) -> None:
    """Rerun the named benchmark scripts from the repository root (failures reported, not raised)."""
    for name in names:
        module, args, _ = RUNNABLE[name]
        if not (ROOT / Path(*module.split("."))).with_suffix(".py").is_file():
            print(f"--run {name}: {module} not found, skipped")
            continue
        print(f"--run {name}: python -m {module} {' '.join(args)}", flush=True)
        rc = subprocess.run([sys.executable, "-m", module, *args], cwd=ROOT, check=False).returncode
        if rc:
            print(f"--run {name}: exit status {rc}; the report uses whatever JSON is there")


def main(argv: list[str] | None = None) -> dict[str, int]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "REPRODUCTION.md", help="the report to write")
    parser.add_argument(
        "--results", type=Path, default=ROOT / "benchmarks" / "results", help="benchmark JSONs"
    )
    parser.add_argument(
        "--figures",
        type=Path,
        default=ROOT / "benchmarks" / "paper" / "figures",
        help="paper figures and field_figures.json",
    )
    parser.add_argument(
        "--scenarios", type=Path, default=ROOT / "cuf_gym" / "scenarios" / "data", help="scenario files"
    )
    parser.add_argument(
        "--run",
        nargs="*",
        choices=sorted(RUNNABLE),
        default=None,
        help="rerun these scripts first (bare --run: field_figures, readoff, follower)",
    )
    args = parser.parse_args(argv)
    if args.run is not None:
        run_scripts(args.run or [n for n, (_, _, cheap) in RUNNABLE.items() if cheap])
    sources = load_sources({"results": args.results, "figures": args.figures, "scenarios": args.scenarios})
    rows = build_rows(sources, args.figures)
    args.out.write_text(render(rows, sources, args.out))
    numbers, figures = counts(rows, figures=False), counts(rows, figures=True)
    print(count_line("Numbers", numbers).replace("**", ""))
    print(count_line("Figures", figures).replace("**", ""))
    for s in sources.values():
        if s.data is None:
            print(f"{s.status}: {display_path(s.path)} (run `{s.spec.command}`)")
    print("wrote", args.out)
    return {f"numbers {v}": numbers[v] for v in VERDICTS} | {f"figures {v}": figures[v] for v in VERDICTS}


if __name__ == "__main__":
    main()
