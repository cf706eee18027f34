"""From the records of a run: ``summary.md``, the headline table and the plots.

Statistics per agent x scenario group (:data:`~.episode.GROUP_MAPS`,
:data:`~.episode.GROUP_CORRIDORS`) x ``cu_robot``, and pooled over everything per agent
(the headline table). Rates carry Wilson 95 % intervals (:func:`wilson_ci`), means a
percentile bootstrap 95 % interval (:func:`bootstrap_ci`). ``time`` is the mean over the
successful episodes only (a timeout's time is the limit, a collision's is short: neither
is a time to the goal; BARN scores them 0). Extremes (max ``|y_e|``, min clearance, min
exact LCU) are over every episode of the row.

Plots (matplotlib, headless, through :mod:`cuf_gym.plotting`): ``rates_vs_cu.png``
(success and collision rate versus ``cu_robot`` per agent, all scenarios pooled, with
the Wilson intervals) and ``trajectories_<scenario>.png`` (the true trajectories of every
agent on the map).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from cuf_gym import plotting

from .episode import GROUP_CORRIDORS, GROUP_MAPS, load_scenario
from .registry import SHIELD_SUFFIX

__all__ = [
    "SUMMARY_NAME",
    "Report",
    "bootstrap_ci",
    "headline_table",
    "wilson_ci",
    "write_report",
]

#: Name of the summary in the output folder.
SUMMARY_NAME = "summary.md"
_CONFIDENCE = 0.95
_RESAMPLES = 2000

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
        ("act [us/step]", lambda rows: f"{np.mean(_vals(rows, 'act_us')):.0f}"),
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


def headline_table(records: list[Record]) -> str:
    """A Markdown table, one row per agent, over every episode of ``records``."""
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


# ---------------------------------------------------------------------- figures
def _styles(agents: list[str]) -> dict[str, tuple[str, str]]:
    """Colour and line style per agent: a shielded copy (``P+shield``) has its policy's
    colour, dashed."""
    from matplotlib import colormaps, colors

    bases = list(dict.fromkeys(a.removesuffix(SHIELD_SUFFIX) for a in agents))
    palette = (
        [f"C{i}" for i in range(10)]
        if len(bases) <= 10
        else [str(colors.to_hex(colormaps["tab20"](i))) for i in range(20)]
    )
    color = {b: palette[i % len(palette)] for i, b in enumerate(bases)}
    return {
        a: (color[a.removesuffix(SHIELD_SUFFIX)], "--" if a.endswith(SHIELD_SUFFIX) else "-") for a in agents
    }


def _rates_figure(records: list[Record], path: Path) -> Path:
    agents = _agents(records)
    styles = _styles(agents)
    cus = sorted({float(r["cu_robot"]) for r in records})
    fig, axes = plotting.new_figure(1, 2, figsize=(12.0, 4.5))
    width = 0.02 * (max(cus) - min(cus) or 1.0)
    for ax, key in zip(axes, ("success", "collision"), strict=True):
        for i, agent in enumerate(agents):
            xs, ps, lo, hi = [], [], [], []
            for cu in cus:
                rows = [r for r in records if r["agent"] == agent and float(r["cu_robot"]) == cu]
                if not rows:
                    continue
                k, n = sum(bool(r[key]) for r in rows), len(rows)
                a, b = wilson_ci(k, n)
                xs.append(cu + (i - (len(agents) - 1) / 2) * width)
                ps.append(k / n)
                lo.append(k / n - a)
                hi.append(b - k / n)
            color, ls = styles[agent]
            ax.errorbar(xs, ps, yerr=[lo, hi], marker="o", capsize=3, label=agent, color=color, ls=ls)
        ax.set_xlabel("cu_robot (wheel-speed noise, fraction)")
        ax.set_ylabel(f"{key} rate")
        ax.set_ylim(-0.05, 1.05)
        ax.set_xticks(cus)
        ax.set_title(f"{key} rate (95 % Wilson intervals)")
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return plotting.save_figure(fig, path)


def _trajectory_figure(records: list[Record], scenario: str, path: Path) -> Path:
    sc = load_scenario(scenario)
    x0, y0, x1, y1 = sc.workspace.bounds
    fig, ax = plotting.new_figure(figsize=(9.0, min(max(7.0 * (y1 - y0) / (x1 - x0), 3.5), 10.0) + 1.0))
    plotting.draw_workspace(ax, sc.workspace)
    plotting.draw_path(ax, sc.path, color="0.55")
    for agent, (color, ls) in _styles(_agents(records)).items():
        for i, r in enumerate(r for r in records if r["agent"] == agent):
            xy = np.asarray(r["trajectory"])[:, :2]
            ax.plot(xy[:, 0], xy[:, 1], ls, color=color, lw=0.9, alpha=0.7, label=None if i else agent)
            end = "x" if r["collision"] else ("o" if r["success"] else "s")
            ax.plot(*xy[-1], end, color=color, ms=6, mfc="none")
    ax.set_xlabel("x [unit]")
    ax.set_ylabel("y [unit]")
    ax.set_title(f"{scenario}: true trajectories (end: o reached, x collision, square timeout)")
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return plotting.save_figure(fig, path)


def write_report(records: list[Record], out: Path, header: dict[str, Any] | None = None) -> Report:
    """Write ``summary.md`` and the figures into ``out`` (see the module docstring).

    :param records: the run's records (:func:`agents.bench.runner.read_results`).
    :param header: the results file's header (its fingerprint and versions are quoted).
    """
    if not records:
        raise ValueError("no records to report")
    out = Path(out)
    figures = [_rates_figure(records, out / "rates_vs_cu.png")]
    scenarios = list(dict.fromkeys(r["scenario"] for r in records))
    for scenario in scenarios:
        rows = [r for r in records if r["scenario"] == scenario]
        figures.append(_trajectory_figure(rows, scenario, out / f"trajectories_{scenario}.png"))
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
        "(mean over episodes). Distances in unit; clearance, |y_e| and exact LCU "
        "from the true poses (min/max over the row's episodes). shield: interventions per episode, "
        "their mean change and the shield's median time per step.",
        "",
        "## Headline (every episode)",
        "",
        headline_table(records),
        "",
        *_cell_tables(records),
        "## Figures",
        "",
        *(f"![{p.stem}]({p.name})" for p in figures),
        "",
    ]
    summary = out / SUMMARY_NAME
    summary.write_text("\n".join(lines))
    return Report(summary, tuple(figures))
