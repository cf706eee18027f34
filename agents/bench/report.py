"""From the records of a run: ``summary.md``, the headline table and the plots.

Statistics per agent x scenario group (:data:`~.episode.GROUP_MAPS`,
:data:`~.episode.GROUP_CORRIDORS`) x ``cu_robot``, per agent x start kind, and pooled
over everything per agent (the headline table). Rates carry Wilson 95 % intervals
(:func:`wilson_ci`), means a percentile bootstrap 95 % interval (:func:`bootstrap_ci`);
both count every episode as one independent trial, which holds because every episode of
an agent starts from a start of its own (one per scenario, seed and ``cu_robot``). An
episode that appears twice is refused, never counted twice. ``time`` is the mean over the
successful episodes only (a timeout's time is the limit, a collision's is short: neither
is a time to the goal; BARN scores them 0). Extremes (max ``|y_e|``, min clearance, min
exact LCU) are over every episode of the row.

Figures (:mod:`.figures`, small multiples by agent family): ``success_vs_time.png``
(success rate against mean time to the goal per agent, all scenarios pooled, with the
Wilson intervals, collisions marked) and ``trajectories_<scenario>.png`` (the true
trajectories of every agent on the map, footprints at the starts and failures; the
scenario label made safe as a file name by :func:`file_label`).
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from cuf_gym.envs.starts import DRAWN_KINDS

from .episode import GROUP_CORRIDORS, GROUP_MAPS, EpisodeKey
from .figures import outcomes_figure, trajectory_figure

__all__ = [
    "SUMMARY_NAME",
    "Report",
    "bootstrap_ci",
    "file_label",
    "headline_table",
    "wilson_ci",
    "write_report",
]

#: Name of the summary in the output folder.
SUMMARY_NAME = "summary.md"
_CONFIDENCE = 0.95
_RESAMPLES = 2000
#: Characters a :func:`file_label` keeps; any run of others becomes ``_``.
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+|\.{2,}")
#: Longest label part of a file name (its hash suffix comes on top).
_LABEL_CHARS = 80

Record = dict[str, Any]


@dataclass(frozen=True)
class Report:
    """Files written by :func:`write_report`: the summary and the figures."""

    summary: Path
    figures: tuple[Path, ...]


def wilson_ci(k: int, n: int) -> tuple[float, float]:
    """Wilson 95 % interval of a rate of ``k`` successes in ``n >= 1`` trials."""
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=_CONFIDENCE, method="wilson")
    return float(ci.low), float(ci.high)


def bootstrap_ci(values: Sequence[float]) -> tuple[float, float]:
    """Percentile-bootstrap 95 % interval of the mean (2000 resamples, a fixed generator on
    the sorted values, so the interval does not depend on the order episodes finished in);
    the value itself for fewer than 2 values or a constant."""
    x = np.sort(np.asarray(values, dtype=np.float64))
    if len(x) < 2 or np.ptp(x) == 0.0:
        m = float(x.mean()) if len(x) else math.nan
        return m, m
    res = stats.bootstrap(
        (x,),
        np.mean,
        n_resamples=_RESAMPLES,
        confidence_level=_CONFIDENCE,
        method="percentile",
        random_state=np.random.default_rng(0),
    )
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


# ---------------------------------------------------------------------- cells
def _rate(rows: list[Record], key: str) -> str:
    k, n = sum(bool(r[key]) for r in rows), len(rows)
    lo, hi = wilson_ci(k, n)
    return f"{k / n:.0%} [{lo:.0%}, {hi:.0%}]"


def _mean(values: list[float], digits: int = 2) -> str:
    if not values:
        return "-"
    lo, hi = bootstrap_ci(values)
    return f"{np.mean(values):.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _shield(rows: list[Record]) -> str:
    counts = [r["shield_interventions"] for r in rows if r["shield_interventions"] is not None]
    if not counts:
        return "-"
    changes = [r["shield_mean_change"] for r in rows if r["shield_mean_change"] is not None]
    change = f", change {np.mean(changes):.3g}" if changes else ""
    us = np.mean([r["shield_us"] for r in rows if r["shield_us"] is not None])
    return f"{np.mean(counts):.1f}/ep{change}, {us:.0f} us/step"


def _vals(rows: list[Record], key: str) -> list[float]:
    return [float(r[key]) for r in rows]


def _columns() -> list[tuple[str, Callable[[list[Record]], str]]]:
    """Table columns after the row labels: header and how to compute the cell."""
    return [
        ("n", lambda rows: str(len(rows))),
        ("success", lambda rows: _rate(rows, "success")),
        ("collision", lambda rows: _rate(rows, "collision")),
        ("timeout", lambda rows: _rate(rows, "timeout")),
        ("time [s] (successes)", lambda rows: _mean([r["time_s"] for r in rows if r["success"]], 1)),
        ("BARN", lambda rows: _mean(_vals(rows, "barn"), 3)),
        ("effort", lambda rows: _mean(_vals(rows, "effort"))),
        ("mean abs y_e", lambda rows: f"{np.mean(_vals(rows, 'mean_abs_y_e')):.2f}"),
        ("max abs y_e", lambda rows: f"{max(_vals(rows, 'max_abs_y_e')):.2f}"),
        ("min clearance", lambda rows: f"{min(_vals(rows, 'min_clearance')):.2f}"),
        ("min exact LCU", lambda rows: f"{min(_vals(rows, 'min_exact_lcu')):.3f}"),
        ("act [us/step]", lambda rows: f"{np.median(_vals(rows, 'act_us')):.0f}"),
        ("shield", _shield),
    ]


def _table(groups: Iterable[tuple[tuple[str, ...], list[Record]]], labels: Sequence[str]) -> str:
    cols = _columns()
    head = [*labels, *(name for name, _ in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, rows in groups:
        lines.append("| " + " | ".join([*label, *(cell(rows) for _, cell in cols)]) + " |")
    return "\n".join(lines)


def _agents(records: list[Record]) -> list[str]:
    return list(dict.fromkeys(r["agent"] for r in records))


def _check_unique(records: list[Record]) -> None:
    """Raise ``ValueError`` naming the first episode that appears twice in ``records``."""
    seen: set[EpisodeKey] = set()
    for r in records:
        key = EpisodeKey(r["agent"], r["scenario"], float(r["cu_robot"]), int(r["seed"]))
        if key in seen:
            raise ValueError(f"records: episode {tuple(key)} appears twice (a report counts each once)")
        seen.add(key)


def file_label(label: str) -> str:
    """``label`` (a scenario or agent name) as a part of a file name in one folder: letters,
    digits, ``_``, ``+``, ``-`` and single dots kept, any run of other characters (path
    separators, ``..``) replaced by ``_``, no leading dot, at most 80 characters; a label
    that changed gets 8 hex digits of its SHA-256, so two labels never share a name."""
    safe = _UNSAFE.sub("_", label).lstrip(".")[:_LABEL_CHARS]
    if safe and safe == label:
        return safe
    return f"{safe}-{hashlib.sha256(label.encode()).hexdigest()[:8]}"


def headline_table(records: list[Record]) -> str:
    """A Markdown table, one row per agent, over every episode of ``records`` (each
    episode once: ``ValueError`` for one that appears twice)."""
    _check_unique(records)
    return _table((((a,), [r for r in records if r["agent"] == a]) for a in _agents(records)), ["agent"])


def _cell_tables(records: list[Record]) -> list[str]:
    out = []
    cus = sorted({float(r["cu_robot"]) for r in records})
    for group in (GROUP_MAPS, GROUP_CORRIDORS):
        rows = [r for r in records if r["group"] == group]
        if not rows:
            continue
        scen = ", ".join(dict.fromkeys(r["scenario"] for r in rows))
        cells = (
            ((a, f"{cu:g}"), sel)
            for a in _agents(rows)
            for cu in cus
            if (sel := [r for r in rows if r["agent"] == a and float(r["cu_robot"]) == cu])
        )
        out += [f"## {group} ({scen})", "", _table(cells, ["agent", "cu_robot"]), ""]
    return out


def _kind_table(records: list[Record]) -> list[str]:
    """The section of results per agent x start kind (every scenario and ``cu_robot``)."""
    kinds = [k for k in DRAWN_KINDS if any(r["start_kind"] == k for r in records)]
    cells = (
        ((a, k), sel)
        for a in _agents(records)
        for k in kinds
        if (sel := [r for r in records if r["agent"] == a and r["start_kind"] == k])
    )
    return ["## By start kind (every scenario and cu_robot)", "", _table(cells, ["agent", "start kind"]), ""]


def _median(values: Iterable[float | None], digits: int) -> str:
    x = [float(v) for v in values if v is not None]
    return f"{np.median(x):.{digits}f}" if x else "-"


def _goal_columns() -> list[tuple[str, Callable[[list[Record]], str]]]:
    """The navigation table's columns after the agent: outcomes, then the first plan."""

    def given_plan(rows: list[Record]) -> str:
        planned = [r for r in rows if r["plan_success"]]
        return "-" if not planned else f"{sum(r['success'] for r in planned)}/{len(planned)}"

    def plans(rows: list[Record]) -> str:
        tried = [r for r in rows if r["plan_success"] is not None]
        return "-" if not tried else f"{sum(r['plan_success'] for r in tried)}/{len(tried)}"

    def longer(rows: list[Record]) -> str:
        ratios = [
            r["path_length"] / r["reference_length"] for r in rows if r["success"] and r["reference_length"]
        ]
        return _median(ratios, 2)

    return [
        *_columns()[:5],
        ("plans", plans),
        ("success given plan", given_plan),
        ("planning [s] (median)", lambda rows: _median((r["planning_s"] for r in rows), 1)),
        ("plan min CCU (median)", lambda rows: _median((r["plan_min_ccu"] for r in rows), 2)),
        ("plan min exact LCU (median)", lambda rows: _median((r["plan_min_lcu_exact"] for r in rows), 3)),
        ("driven min exact LCU", lambda rows: f"{min(_vals(rows, 'min_exact_lcu')):.3f}"),
        ("driven / shortest (median, successes)", longer),
    ]


def _navigation_table(records: list[Record]) -> list[str]:
    """The section of the goal-reaching agents (those whose records have a shortest-path
    reference: the navigation agents and the path follower driven to the goal)."""
    goal = [
        a
        for a in _agents(records)
        if any(r["agent"] == a and r["reference_length"] is not None for r in records)
    ]
    if not goal:
        return []
    cols = _goal_columns()
    head = ["agent", *(name for name, _ in cols)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in goal:
        rows = [r for r in records if r["agent"] == a]
        lines.append("| " + " | ".join([a, *(cell(rows) for _, cell in cols)]) + " |")
    return [
        "## Navigation (to the scenario's goal)",
        "",
        "The goal-reaching agents on the same starts, each driving to the scenario's goal (the path "
        "follower forward along the path to its end). plans: first plans that succeeded; success given "
        "plan: episodes whose first plan succeeded that reached the goal; plan min CCU and exact LCU: "
        "the plan's certified margins (Propositions 4.1 and 4.2); driven / shortest: the driven path's "
        "length over the shortest collision-free path's (a configuration-space grid).",
        "",
        *lines,
        "",
    ]


def write_report(records: list[Record], out: Path, header: dict[str, Any] | None = None) -> Report:
    """Write ``summary.md`` and the figures into ``out`` (see the module docstring).

    :param records: the run's records (:func:`agents.bench.runner.read_results`), each
        episode once.
    :param header: the results file's header (its fingerprint and versions are quoted).
    :raises ValueError: no records, or an episode twice.
    """
    if not records:
        raise ValueError("no records to report")
    _check_unique(records)
    out = Path(out)
    figures = [outcomes_figure(records, out / "success_vs_time.png")]
    scenarios = list(dict.fromkeys(r["scenario"] for r in records))
    for scenario in scenarios:
        rows = [r for r in records if r["scenario"] == scenario]
        figures.append(trajectory_figure(rows, scenario, out / f"trajectories_{file_label(scenario)}.png"))
    lines = ["# cuf-gym bench", ""]
    if header is not None:
        versions = ", ".join(f"{k} {v}" for k, v in header["environment"]["versions"].items() if v)
        stride = header["config"].get("lcu_stride", 1)
        sampled = "every pose" if stride == 1 else f"every {stride}th pose and the last"
        lines += [
            f"Configuration fingerprint `{header['fingerprint']}`; {versions}. Exact LCU at {sampled}.",
            "",
        ]
    lines += [
        f"{len(records)} episodes; agents {', '.join(_agents(records))}; scenarios {', '.join(scenarios)}.",
        "Rates: Wilson 95 % intervals; means: percentile-bootstrap 95 % intervals. "
        "time: mean over the successful episodes. BARN: success x t_opt / clip(t, 2 t_opt, 8 t_opt). "
        "effort: mean (v/v_max)^2 + (w/w_max)^2. act: the agent's median compute time per step "
        "(median over episodes: an episode of a few steps has a planning step as its median). "
        "Distances in unit; clearance, |y_e| and exact LCU "
        "from the true poses (min/max over the row's episodes). shield: interventions per episode, "
        "their mean change and the shield's median time per step.",
        "Starts: one per scenario, seed and cu_robot (the same for every agent), its kind cycling "
        "with the seed through near the path, near a wall and backward; so every episode of an agent "
        "is an independent start, and the intervals count episodes as independent trials.",
        "",
        "## Headline (every episode)",
        "",
        headline_table(records),
        "",
        *_navigation_table(records),
        *_cell_tables(records),
        *_kind_table(records),
        "## Figures",
        "",
        *(f"![{p.stem}]({p.name})" for p in figures),
        "",
    ]
    summary = out / SUMMARY_NAME
    summary.write_text("\n".join(lines))
    return Report(summary, tuple(figures))
