"""Table 5.1 of the seed: the CCUF and LCUF planners against a clearance-unaware baseline,
with figures like Fig. 4.7-4.8 (CCUF, coarse and fine control sets) and 5.5-5.6 (LCUF).

Run::

    python -m benchmarks.paper.planners [--scenarios passage90 general] [--parallel]

For each scenario it plans from ``scenario.start`` to ``scenario.goal`` with

* ``baseline``: the CCUF lattice (coarse set) with no risk term and no margin
  (``w_risk = 0``, ``margin = 0``): shortest time, clearance-unaware;
* ``CCUF coarse`` / ``CCUF fine``: :class:`agents.CCUFPlanner` with the coarse
  (6 controls) and fine (15 controls) presets, default parameters (``w_risk = 1``,
  ``margin = 0.2``, cell 1.5 unit, heading pi/16, 4 periods per edge, 10 s budget);
* ``CCUF bottleneck``: the coarse set in bottleneck mode (max-min CCU);
* ``LCUF (no init)``: :class:`agents.LCUFPlanner` from the start and goal alone (its
  clearance-aware geodesic guess, restarts), default parameters (iteration budgets; the
  10 s time budget only caps);
* ``LCUF (path guess)``: the same initialized from the scenario's reference path (the
  passage's centre line);
* ``LCUF (CCUF guess)``: the same initialized from the ``CCUF coarse`` plan (its wall
  time excludes that plan's);
* ``... x20``: the same LCUF runs with 20x the time and iteration budgets, for the
  "within 5 %" target.

Every row reports wall time [s] (one core unless ``--parallel``: then the CCU batches
use both cores), steps, length, minimum exact LCU (Prop. 4.2) and CCU (Prop. 4.1), the
minimum estimated LCU, smoothness (sum |dv| + |dw|, sum |d kappa|), the goal error and
whether the sweep verified the path. Kernels are compiled and the field templates loaded
before timing (a warm-up plan). Writes ``benchmarks/results/planners.json``
(``planners_parallel.json`` with ``--parallel``) and the
figures under ``benchmarks/paper/figures/``; prints the table. Runtime: about 1 min per
scenario on one core.

Targets (passage90): CCUF <= 10 s, LCUF <= 2 s, LCUF's minimum exact LCU
within 5 % of the x20 run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from agents.planning import CCUFPlanner, LCUFPlanner, Plan
from benchmarks._common import save_results
from cuf_gym import plotting, scenarios
from cuf_gym.lcu import LCUField

FIGURES = Path(__file__).resolve().parent / "figures"
COLORS = {
    "baseline": "tab:gray",
    "CCUF coarse": "tab:red",
    "CCUF fine": "tab:purple",
    "CCUF bottleneck": "tab:brown",
    "LCUF (no init)": "tab:orange",
    "LCUF (path guess)": "tab:blue",
    "LCUF (CCUF guess)": "tab:green",
}
COLUMNS = [
    ("planner", "{:<26}"),
    ("success", "{!s:>5}"),
    ("wall_time_s", "{:>7.2f}"),
    ("steps", "{:>5d}"),
    ("length", "{:>6.1f}"),
    ("min_lcu_exact", "{:>7.3f}"),
    ("min_lcu_estimated", "{:>7.3f}"),
    ("min_ccu", "{:>7.3f}"),
    ("control_variation", "{:>7.2f}"),
    ("curvature_variation", "{:>7.2f}"),
    ("goal_distance", "{:>6.2f}"),
    ("collision_free", "{!s:>5}"),
]
HEADERS = [
    "planner",
    "ok",
    "time s",
    "steps",
    "length",
    "LCU ex",
    "LCU est",
    "CCU",
    "sum|du|",
    "sum|dk|",
    "goal d",
    "swept",
]


def run_scenario(name: str, parallel: bool, large: float) -> tuple[dict[str, Plan], dict]:
    sc = scenarios.load(name)
    robot, ws = sc.robot, sc.workspace
    t = time.perf_counter()
    field = LCUField(robot, ws)
    field_time = time.perf_counter() - t
    # warm-up: compiled kernels and caches, outside the timings
    CCUFPlanner(robot, ws, field=field, time_budget=0.3).plan(sc.start, sc.goal)
    LCUFPlanner(robot, ws, field=field, time_budget=0.1, max_iterations=2).plan(
        sc.start, sc.goal, init=sc.path
    )

    plans: dict[str, Plan] = {}

    def ccuf(**kw) -> Plan:
        return CCUFPlanner(robot, ws, field=field, parallel=parallel, **kw).plan(sc.start, sc.goal)

    plans["baseline"] = ccuf(w_risk=0.0, margin=0.0)
    plans["CCUF coarse"] = ccuf(controls="coarse")
    plans["CCUF fine"] = ccuf(controls="fine")
    plans["CCUF bottleneck"] = ccuf(controls="coarse", mode="bottleneck", w_risk=0.0)
    lcuf = LCUFPlanner(robot, ws, field=field, parallel=parallel)
    p = lcuf.params
    big = LCUFPlanner(
        robot,
        ws,
        field=field,
        parallel=parallel,
        time_budget=large * p.time_budget,
        max_iterations=int(large * p.max_iterations),
        track_iterations=int(large * p.track_iterations),
    )
    guesses = {"no init": None, "path guess": sc.path}
    if plans["CCUF coarse"].success:
        guesses["CCUF guess"] = plans["CCUF coarse"]
    comparisons = {}
    for label, init in guesses.items():
        key = f"LCUF ({label})"
        plans[key] = lcuf.plan(sc.start, sc.goal, init=init)
        plans[f"{key} x{large:g}"] = ref = big.plan(sc.start, sc.goal, init=init)
        got, best = plans[key].min_lcu_exact, ref.min_lcu_exact
        comparisons[key] = {
            "min_lcu_exact": got,
            "min_lcu_exact_large_budget": best,
            "ratio": got / best if best > 0 else float("nan"),
            "within_5_percent": bool(got >= 0.95 * best),
            "iterations": plans[key].stats.get("iterations"),
            "iterations_large_budget": ref.stats.get("iterations"),
        }
    info = {"field_build_s": field_time, "lcuf_vs_large_budget": comparisons}
    return plans, info


def print_table(name: str, plans: dict[str, Plan]) -> None:
    print(f"\n== {name}")
    print(" ".join(f"{h:>{8 if i else 26}}" if i else f"{h:<26}" for i, h in enumerate(HEADERS)))
    for plan_name, plan in plans.items():
        row = plan.summary() | {"planner": plan_name}
        cells = []
        for (key, fmt), head in zip(COLUMNS, HEADERS, strict=True):
            text = fmt.format(row[key])
            cells.append(text if key == "planner" else f"{text.strip():>{max(8, len(head))}}")
        print(" ".join(cells))
        if not plan.success:
            print(f"   -> {plan.reason}")


def figures(name: str, plans: dict[str, Plan], large: float) -> list[str]:
    sc = scenarios.load(name)
    out = []
    groups = {
        "fig4_7_8": ["CCUF coarse", "CCUF fine"],
        "fig5_5_6": ["LCUF (no init)", "LCUF (path guess)", "LCUF (CCUF guess)"],
    }
    for tag, names in groups.items():
        names = [n for n in names if n in plans and plans[n].steps]
        if not names:
            continue
        fig, axes = plotting.new_figure(2, len(names), figsize=(6.5 * len(names), 9))
        axes = np.asarray(axes).reshape(2, len(names))
        for col, n in enumerate(names):
            plan = plans[n]
            ax = axes[0, col]
            plan.plot(ax, robot=sc.robot, workspace=sc.workspace, every=8, color=COLORS.get(n, "tab:red"))
            ax.set_title(f"{n}: min exact LCU {plan.min_lcu_exact:.2f}, min CCU {plan.min_ccu:.2f}")
            ax2 = axes[1, col]
            tt = np.arange(plan.steps) * plan.T
            ax2.step(tt, plan.controls[:, 0], where="post", label="v [unit/s]")
            ax2.step(tt, plan.controls[:, 1], where="post", label="w [rad/s]")
            ax2.set_xlabel("time t [s]")
            ax2.set_title("controls (one per period T = 0.5 s)")
            ax2.grid(True, alpha=0.3)
            ax2.legend(fontsize="small")
        path = FIGURES / f"{tag}_{name}.png"
        plotting.save_figure(fig, path)
        out.append(str(path))
    # all planners: path overlay and exact LCU along the path
    fig, (ax, ax2) = plotting.new_figure(1, 2, figsize=(14, 5.5))
    plotting.draw_workspace(ax, sc.workspace)
    for n, plan in plans.items():
        if n.endswith(f" x{large:g}") or not plan.steps:
            continue
        c = COLORS.get(n, "k")
        ax.plot(plan.poses[:, 0], plan.poses[:, 1], "-", color=c, lw=1.4, label=n)
        ax2.plot(np.arange(plan.steps + 1) * plan.T, plan.lcu_exact, "-", color=c, lw=1.2, label=n)
    ax.plot(*np.array(sc.goal)[:2], "kx", ms=8, mew=2)
    ax.legend(fontsize="small")
    ax.set_title(f"{name}: planned paths (axle centre)")
    ax2.set_xlabel("time t [s]")
    ax2.set_ylabel("exact LCU (V = 1, T = 0.5)")
    ax2.set_ylim(bottom=0)
    ax2.grid(True, alpha=0.3)
    ax2.set_title("exact LCU along each path (Prop. 4.2 margin = minimum)")
    path = FIGURES / f"planners_{name}_lcu.png"
    plotting.save_figure(fig, path)
    out.append(str(path))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", nargs="+", default=["passage90", "general"])
    parser.add_argument("--parallel", action="store_true", help="CCU batches on all cores")
    parser.add_argument("--large", type=float, default=20.0, help="budget factor of the reference LCUF run")
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args(argv)
    results: dict = {
        "command": "python -m benchmarks.paper.planners " + " ".join(argv or sys.argv[1:]),
        "parallel": args.parallel,
        "scenarios": {},
    }
    for name in args.scenarios:
        plans, info = run_scenario(name, args.parallel, args.large)
        print_table(name, plans)
        rows = {n: p.summary() | {"stats": p.stats} for n, p in plans.items()}
        entry = {"rows": rows, **info}
        lcuf_rows = info["lcuf_vs_large_budget"]
        if name == "passage90":
            entry["targets"] = {
                "ccuf_coarse_le_10s": plans["CCUF coarse"].wall_time <= 10.0 and plans["CCUF coarse"].success,
                "ccuf_fine_le_10s": plans["CCUF fine"].wall_time <= 10.0 and plans["CCUF fine"].success,
                "lcuf_le_2s": all(plans[k].wall_time <= 2.0 and plans[k].success for k in lcuf_rows),
                "lcuf_within_5_percent": all(c["within_5_percent"] for c in lcuf_rows.values()),
            }
            print("targets:", entry["targets"])
        for key, c in info["lcuf_vs_large_budget"].items():
            print(
                f"{key}: min exact LCU {c['min_lcu_exact']:.3f} vs {c['min_lcu_exact_large_budget']:.3f} "
                f"with x{args.large:g} budget (ratio {c['ratio']:.3f})"
            )
        if not args.no_figures:
            entry["figures"] = figures(name, plans, args.large)
            print("figures:", ", ".join(entry["figures"]))
        results["scenarios"][name] = entry
    name = "planners_parallel" if args.parallel else "planners"
    print("results:", save_results(name, results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
