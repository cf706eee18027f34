"""The goal-reaching agents on held-out corridors from random starts: the planners, the
navigation policies and the robust follower on the corridor's own path.

Run::

    python -m benchmarks.navigation_bench [--corridors 3] [--cu 0.1 0.2 0.4] [--seeds 3]
        [--agents NAME ...] [--out PATH] [--figures DIR]

Every cell ``(corridor, cu_robot, seed)`` is an episode of ``cuf-gym bench``
(:func:`agents.bench.episode.run_record`: the start of :func:`~agents.bench.episode.start_for`,
near the path, near a wall or backward as the seed cycles, a start of its own per noise
level; corridors ``random_corridor(seed)`` with seeds from ``2**31``, held out from
training), aiming at the scenario's goal. The agents (default: every one of these in the
bench registry, :func:`goal_agents`):

* ``PlanThenFollow[lcuf]``, ``PlanThenFollow[ccuf]``, ``PlanThenFollow[ccuf+lcuf]`` (the
  CCUF plan refined by LCUF) and ``ReplanningFollower[lcuf]`` on ``Navigation-v1``;
* the shipped navigation policies, plain and behind the shield;
* ``RobustFollower[to_goal]`` on ``PathFollowing-v1`` from the same start along the
  scenario's reference path, forward to its end (the goal), for reference.

Per episode the record holds the outcome (success, collision, timeout), the episode time
[s], the planning time (wall time of the agent's first step, which plans; the first
episode of a process also loads kernels and templates there) [s], the first plan's
success, its certified margins (``min_ccu``, Proposition 4.1, and ``min_lcu_exact``,
Proposition 4.2, the minimum exact LCU along it), and the lengths [unit] of the driven path,
of the plan and of the shortest collision-free path from the start to the goal
(:mod:`agents.bench.navigation`). It prints a table per agent and
``cu_robot`` with Wilson 95 % intervals, writes the records to ``--out`` (default
``benchmarks/results/navigation_bench.json``) and, in ``--figures`` (default
``docs/bench/navigation``), ``success_time_vs_cu.png`` (success and time to the goal against
``cu_robot`` per agent) and ``paths_corridor-<seed>.png`` of the corridor with the most
failures (planned and driven paths, the robot's footprint where an episode failed);
``--replot FILE`` draws them again from a results file.

The CCUF planner's 10 s budget is wall time, so on a loaded machine it plans from fewer
starts (a failed plan falls back to the scenario's path); LCUF's result depends on its
iteration counts only.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

import cuf_gym  # noqa: F401  (registers the envs)
from agents.bench.config import CORRIDOR_PREFIX, FIRST_HELD_OUT_SEED
from agents.bench.episode import EpisodeKey, load_scenario, run_record
from agents.bench.registry import NAVIGATION, SHIELD_SUFFIX, agent_specs
from agents.bench.report import bootstrap_ci, wilson_ci
from benchmarks._common import RESULTS_DIR, environment
from cuf_gym import plotting


def goal_agents() -> tuple[str, ...]:
    """The bench registry's goal-reaching agents: the planner agents, the shipped navigation
    policies (plain and shielded) and the path follower driven to the goal."""
    return tuple(name for name, spec in agent_specs().items() if spec.env_id == NAVIGATION or spec.forward)


FIGURES_DIR = Path(__file__).resolve().parent.parent / "docs" / "bench" / "navigation"
#: Every how many true poses (and plan poses) a record keeps one.
STRIDE = 4
_DPI = 110


def _colors(agents: list[str]) -> dict[str, str]:
    """A colour per agent, shared by a policy and its shielded copy (``P+shield``): one of
    matplotlib's ten default colours per distinct agent without the suffix."""
    bases = list(dict.fromkeys(a.removesuffix(SHIELD_SUFFIX) for a in agents))
    return {a: f"C{bases.index(a.removesuffix(SHIELD_SUFFIX)) % 10}" for a in agents}


Record = dict[str, Any]


def run_cell(agent_name: str, label: str, cu_robot: float, seed: int) -> Record:
    """One episode of ``agent_name`` on corridor ``label`` at ``cu_robot`` from the start of
    ``seed``: the bench's record (:func:`agents.bench.episode.run_record`, exact LCU at
    every :data:`STRIDE`-th pose) with its navigation fields."""
    return run_record(EpisodeKey(agent_name, label, cu_robot, seed), {}, lcu_stride=STRIDE)


def _median(values: Sequence[float | None], digits: int) -> str:
    x = [float(v) for v in values if v is not None and math.isfinite(v)]
    return f"{np.median(x):.{digits}f}" if x else "-"


def _rate(k: int, n: int) -> str:
    if not n:
        return "-"
    lo, hi = wilson_ci(k, n)
    return f"{k}/{n} {k / n:.0%} [{lo:.0%}, {hi:.0%}]"


def summary_rows(records: list[Record]) -> list[dict[str, str]]:
    """The table's rows: per agent, each ``cu_robot`` level, then all levels pooled."""
    rows = []
    for agent in dict.fromkeys(r["agent"] for r in records):
        mine = [r for r in records if r["agent"] == agent]
        levels = sorted({r["cu_robot"] for r in mine})
        for cu in [*levels, None]:
            sel = [r for r in mine if cu is None or r["cu_robot"] == cu]
            planned = [r for r in sel if r["plan_success"]]
            ok = [r for r in sel if r["success"]]
            rows.append(
                {
                    "agent": agent,
                    "cu_robot": "all" if cu is None else f"{cu:g}",
                    "success": _rate(len(ok), len(sel)),
                    "success given plan": _rate(sum(r["success"] for r in planned), len(planned))
                    if sel[0]["plan_success"] is not None
                    else "-",
                    "plans": _rate(len(planned), len(sel)) if sel[0]["plan_success"] is not None else "-",
                    "collision": str(sum(r["collision"] for r in sel)),
                    "timeout": str(sum(r["timeout"] for r in sel)),
                    "time [s]": _mean_ci([r["time_s"] for r in ok]),
                    "planning [s]": _median([r["planning_s"] for r in sel], 1),
                    "min CCU": _median([r["plan_min_ccu"] for r in sel], 2),
                    "min exact LCU": _median([r["plan_min_lcu_exact"] for r in sel], 3),
                    "driven / shortest": _median([_ratio(r, "path_length") for r in ok], 2),
                    "plan / shortest": _median([_ratio(r, "plan_length") for r in planned], 2),
                }
            )
    return rows


def _ratio(record: Record, key: str) -> float | None:
    """``record[key]`` over the record's shortest-path length (None without one)."""
    ref = record["reference_length"]
    return None if ref is None or record[key] is None else record[key] / ref


def _mean_ci(values: list[float]) -> str:
    if not values:
        return "-"
    lo, hi = bootstrap_ci(values)
    return f"{np.mean(values):.0f} [{lo:.0f}, {hi:.0f}]"


def table(rows: list[dict[str, str]]) -> str:
    """``rows`` as a Markdown table."""
    head = list(rows[0])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(row[h] for h in head) + " |" for row in rows]
    return "\n".join(lines)


def rates_figure(records: list[Record], path: Path) -> Path:
    """Success rate (Wilson 95 % interval) and mean time to the goal (successes) against
    ``cu_robot`` per agent."""
    fig, (ax_s, ax_t) = plotting.new_figure(1, 2, figsize=(10.0, 4.0))
    agents = list(dict.fromkeys(r["agent"] for r in records))
    levels = sorted({r["cu_robot"] for r in records})
    colors = _colors(agents)
    for i, agent in enumerate(agents):
        dx = 0.006 * (i - (len(agents) - 1) / 2)
        rates, lows, highs, times = [], [], [], []
        for cu in levels:
            sel = [r for r in records if r["agent"] == agent and r["cu_robot"] == cu]
            k = sum(r["success"] for r in sel)
            lo, hi = wilson_ci(k, len(sel))
            rates.append(k / len(sel))
            lows.append(k / len(sel) - lo)
            highs.append(hi - k / len(sel))
            t = [r["time_s"] for r in sel if r["success"]]
            times.append(float(np.mean(t)) if t else math.nan)
        x = np.asarray(levels) + dx
        fmt = "s--" if agent.endswith(SHIELD_SUFFIX) else "o-"
        ax_s.errorbar(x, rates, yerr=[lows, highs], fmt=fmt, color=colors[agent], capsize=3, label=agent)
        ax_t.plot(x, times, fmt, color=colors[agent], label=agent)
    ax_s.set_ylim(-0.02, 1.05)
    ax_s.yaxis.set_major_formatter("{x:.0%}")
    ax_s.set_ylabel("success (95 % interval)")
    ax_t.set_ylabel("mean time to the goal [s] (successes)")
    for ax in (ax_s, ax_t):
        ax.set_xlabel("cu_robot")
        ax.set_xticks(levels)
        ax.grid(alpha=0.3)
    ax_s.legend(fontsize="x-small", loc="lower left")
    n = len({(r["scenario"], r["cu_robot"], r["seed"]) for r in records}) // max(1, len(levels))
    fig.suptitle(
        f"held-out corridors, random starts (their own per level): {n} episodes per agent and cu_robot",
        fontsize="small",
    )
    return plotting.save_figure(fig, path, dpi=_DPI)


def paths_figure(records: list[Record], label: str, path: Path) -> Path:
    """One panel per agent on corridor ``label``: planned paths (dashed), driven paths
    (solid), the robot's footprint at every start (grey) and where an episode failed."""
    sc = load_scenario(label)
    agents = list(dict.fromkeys(r["agent"] for r in records))
    cols = min(3, len(agents))
    rows = math.ceil(len(agents) / cols)
    x0, y0, x1, y1 = sc.workspace.bounds
    width = 4.2 * min(max((x1 - x0) / (y1 - y0), 0.5), 2.0)
    fig, axes = plotting.new_figure(rows, cols, figsize=(width * cols, 4.6 * rows), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[len(agents) :]:
        ax.set_visible(False)
    colors = _colors(agents)
    for ax, agent in zip(flat, agents, strict=False):
        color = colors[agent]
        mine = [r for r in records if r["agent"] == agent and r["scenario"] == label]
        plotting.draw_workspace(ax, sc.workspace)
        plotting.draw_path(ax, sc.path, color="0.7", label=None, lw=1.0)
        starts = np.array([r["start"] for r in mine], dtype=np.float64).reshape(-1, 3)
        plotting.draw_robot(ax, sc.robot, starts, heading=False, color="0.5", linewidths=0.6)
        failed = 0
        for r in mine:
            if r["plan_xy"]:
                xy = np.asarray(r["plan_xy"])
                ax.plot(xy[:, 0], xy[:, 1], "--", color="k", lw=0.8, alpha=0.7)
            poses = np.asarray(r["trajectory"], dtype=np.float64)
            ax.plot(poses[:, 0], poses[:, 1], "-", color=color, lw=1.0, alpha=0.8)
            if not r["success"]:
                failed += 1
                plotting.draw_robot(ax, sc.robot, poses[-1], heading=True, color="tab:red", linewidths=1.0)
        ax.set_title(f"{agent}: {len(mine) - failed}/{len(mine)} reached", fontsize="x-small")
        ax.set_xlabel("x [unit]")
        ax.set_ylabel("y [unit]")
    fig.suptitle(
        f"{label}: planned (dashed) and driven (solid) paths;\ngrey: starts, red: the robot where an "
        "episode failed",
        fontsize="small",
    )
    return plotting.save_figure(fig, path, dpi=_DPI)


def worst_corridor(records: list[Record]) -> str:
    """The corridor with the most failed episodes (the first one on a tie)."""
    labels = list(dict.fromkeys(r["scenario"] for r in records))
    return max(labels, key=lambda label: sum(not r["success"] for r in records if r["scenario"] == label))


def write_figures(records: list[Record], out: Path) -> list[Path]:
    """:func:`rates_figure` and :func:`paths_figure` of :func:`worst_corridor` in ``out``."""
    label = worst_corridor(records)
    return [
        rates_figure(records, out / "success_time_vs_cu.png"),
        paths_figure(records, label, out / f"paths_{label}.png"),
    ]


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--corridors", type=int, default=3, help="held-out corridors, seeds from 2**31")
    ap.add_argument("--cu", type=float, nargs="+", default=[0.1, 0.2, 0.4], help="cu_robot levels")
    ap.add_argument("--seeds", type=int, default=3, help="starts per corridor and level (kinds cycle)")
    ap.add_argument("--agents", nargs="+", default=None, help="default: every goal-reaching agent")
    ap.add_argument("--out", type=Path, default=RESULTS_DIR / "navigation_bench.json")
    ap.add_argument("--figures", type=Path, default=FIGURES_DIR)
    ap.add_argument("--replot", type=Path, help="draw the table and figures of a results file, run nothing")
    args = ap.parse_args(argv)
    if args.replot is not None:
        result: dict[str, Any] = json.loads(args.replot.read_text())
        print(table(summary_rows(result["records"])))
        print("wrote", ", ".join(str(f) for f in write_figures(result["records"], args.figures)))
        return result
    if args.corridors < 1 or args.seeds < 1:
        ap.error("--corridors and --seeds must be >= 1")
    known = goal_agents()
    args.agents = list(known) if args.agents is None else args.agents
    if unknown := [a for a in args.agents if a not in known]:
        ap.error(f"not goal-reaching agents: {unknown}; known: {', '.join(known)}")
    labels = [f"{CORRIDOR_PREFIX}{FIRST_HELD_OUT_SEED + k}" for k in range(args.corridors)]
    cells = [(label, float(cu), seed) for label in labels for cu in args.cu for seed in range(args.seeds)]
    records = []
    for label, cu, seed in cells:
        for agent in args.agents:
            r = run_cell(agent, label, cu, seed)
            records.append(r)
            plan = "-" if r["plan_success"] is None else ("plan" if r["plan_success"] else "no plan")
            end = "reached" if r["success"] else "collision" if r["collision"] else "timeout"
            print(
                f"{agent:26s} {label} cu={cu:g} seed={seed} {r['start_kind']:8s} {plan:7s} {end:9s} "
                f"t={r['time_s']:.0f} s wall={r['wall_s']:.0f} s",
                flush=True,
            )
    rows = summary_rows(records)
    print(table(rows))
    figures = write_figures(records, args.figures)
    result = {
        "benchmark": "navigation_bench",
        "config": {"corridors": labels, "cu_robot": args.cu, "seeds": args.seeds, "agents": args.agents},
        "summary": rows,
        "records": records,
        "environment": environment(),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out} and {', '.join(str(f) for f in figures)}")
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
