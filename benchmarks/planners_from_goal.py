"""CCUF and LCUF from the start and goal alone: passage90, general and held-out
random corridors, and LCUF's warm-start replanning on passage90.

Run::

    python -m benchmarks.planners_from_goal [--corridors 20] [--replans 10] [--out PATH]

For every problem (``scenario.start`` to ``scenario.goal``; corridors
``cuf_gym.scenarios.random_corridor(seed)`` with seeds ``2**31, 2**31 + 1, ...``, held out
from training) it plans with

* ``CCUF``: :class:`agents.CCUFPlanner`, default parameters (coarse set, ``w_risk = 1``,
  margin 0.2, 10 s budget);
* ``LCUF``: :class:`agents.LCUFPlanner`, default parameters, no ``init`` (the clearance-
  aware geodesic guess, restarts when an attempt fails);
* ``baseline``: the clearance-unaware lattice planner, :class:`agents.CCUFPlanner` with
  ``w_risk = 0`` and ``margin = 0`` (shortest time on the same lattice, any collision-free
  edge allowed);
* ``OMPL`` (where the optional ``ompl`` bindings import): :class:`agents.planning.OMPLPlanner`,
  RRT* on Reeds-Shepp curves, path length objective, ``--ompl-time`` seconds (wall clock);

and prints success, wall and CPU time [s] (both include the exact evaluation of the plan;
the machine may be shared, so the CPU time is the steadier figure), length [unit],
minimum exact LCU (Prop. 4.2) and CCU (Prop. 4.1), then the summary against the targets
(LCUF succeeds wherever CCUF does, median minimum exact LCU at least CCUF's, <= 2 s per
plan). Replanning: ``--replans`` warm starts (:meth:`LCUFPlanner.replan`, the previous
plan shifted by one period, from its next pose perturbed by a few hundredths), target
<= 0.5 s each. Kernels are compiled and templates loaded before timing. Writes
``benchmarks/results/planners_from_goal.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.planning import CCUFPlanner, LCUFPlanner, OMPLPlanner, Plan
from agents.planning.ompl_planner import ompl_available
from benchmarks._common import save_results
from cuf_gym import scenarios
from cuf_gym.lcu import LCUField
from cuf_gym.scenarios import Scenario

HELD_OUT = 2**31


def problems(n_corridors: int) -> list[Scenario]:
    return [scenarios.load("passage90"), scenarios.load("general")] + [
        scenarios.random_corridor(HELD_OUT + i) for i in range(n_corridors)
    ]


def timed(fn) -> tuple[Plan, float, float]:
    """The plan, its wall time and the process CPU time [s]."""
    c0, t0 = time.process_time(), time.perf_counter()
    plan = fn()
    return plan, time.perf_counter() - t0, time.process_time() - c0


def row(plan: Plan, wall: float, cpu: float) -> dict:
    return {
        "success": plan.success,
        "reason": plan.reason,
        "wall_s": wall,
        "cpu_s": cpu,
        "length": plan.length,
        "min_lcu_exact": plan.min_lcu_exact,
        "min_ccu": plan.min_ccu,
        "steps": plan.steps,
        "guess": plan.stats.get("guess"),
        "attempts": [a["guess"] for a in plan.stats.get("attempts", [])],
    }


def run_problem(sc: Scenario, ompl_time: float) -> dict[str, dict]:
    field = LCUField(sc.robot, sc.workspace)
    # warm-up: compiled kernels (the first CCU, sweep and field queries of a map)
    CCUFPlanner(sc.robot, sc.workspace, field=field, max_expansions=2).plan(sc.start, sc.goal)
    LCUFPlanner(sc.robot, sc.workspace, field=field, max_iterations=1, track_iterations=1, restarts=0).plan(
        sc.start, sc.goal
    )
    ccuf = CCUFPlanner(sc.robot, sc.workspace, field=field)
    lcuf = LCUFPlanner(sc.robot, sc.workspace, field=field)
    baseline = CCUFPlanner(sc.robot, sc.workspace, field=field, w_risk=0.0, margin=0.0)
    out = {
        "CCUF": row(*timed(lambda: ccuf.plan(sc.start, sc.goal))),
        "LCUF": row(*timed(lambda: lcuf.plan(sc.start, sc.goal))),
        "baseline": row(*timed(lambda: baseline.plan(sc.start, sc.goal))),
    }
    if ompl_time > 0 and ompl_available():
        ompl = OMPLPlanner(sc.robot, sc.workspace, field=field, planning_time=ompl_time)
        out["OMPL"] = row(*timed(lambda: ompl.plan(sc.start, sc.goal)))
    return out


def replanning(n: int) -> dict:
    sc = scenarios.load("passage90")
    planner = LCUFPlanner(sc.robot, sc.workspace)
    plan = planner.plan(sc.start, sc.goal)
    planner.replan(plan)  # warm-up
    rng = np.random.default_rng(0)
    walls, cpus, ok = [], [], []
    for _ in range(n):
        start = plan.poses[1] + rng.normal(0.0, [0.03, 0.03, 0.005])
        plan, wall, cpu = timed(lambda plan=plan, start=start: planner.replan(plan, start))
        walls.append(wall)
        cpus.append(cpu)
        ok.append(plan.success and "replan_fallback" not in plan.stats)
    return {
        "replans": n,
        "warm_success": int(sum(ok)),
        "wall_s_median": float(np.median(walls)),
        "wall_s_max": float(np.max(walls)),
        "cpu_s_median": float(np.median(cpus)),
        "min_lcu_estimated_last": plan.min_lcu_estimated,
    }


def summarize(rows: dict[str, dict[str, dict]]) -> dict:
    names = list(rows)
    c_ok = np.array([rows[n]["CCUF"]["success"] for n in names])
    l_ok = np.array([rows[n]["LCUF"]["success"] for n in names])

    def med(planner: str, key: str, ok: np.ndarray) -> float:
        vals = [rows[n][planner][key] for n, o in zip(names, ok, strict=True) if o]
        return float(np.median(vals)) if vals else float("nan")

    out: dict[str, Any] = {
        "problems": len(names),
        "ccuf_success": int(c_ok.sum()),
        "lcuf_success": int(l_ok.sum()),
        "lcuf_success_where_ccuf_succeeds": int((l_ok & c_ok).sum()),
    }
    b_ok = np.array([rows[n]["baseline"]["success"] for n in names])
    out["baseline_success"] = int(b_ok.sum())
    pairs = [("CCUF", c_ok), ("LCUF", l_ok), ("baseline", b_ok)]
    if all("OMPL" in rows[n] for n in names):
        o_ok = np.array([rows[n]["OMPL"]["success"] for n in names])
        out["ompl_success"] = int(o_ok.sum())
        pairs.append(("OMPL", o_ok))
    for planner, ok in pairs:
        p = planner.lower()
        out |= {
            f"{p}_median_min_lcu_exact": med(planner, "min_lcu_exact", ok),
            f"{p}_median_min_ccu": med(planner, "min_ccu", ok),
            f"{p}_median_length": med(planner, "length", ok),
            f"{p}_median_wall_s": float(np.median([rows[n][planner]["wall_s"] for n in names])),
            f"{p}_max_wall_s": float(np.max([rows[n][planner]["wall_s"] for n in names])),
            f"{p}_median_cpu_s": float(np.median([rows[n][planner]["cpu_s"] for n in names])),
            f"{p}_max_cpu_s": float(np.max([rows[n][planner]["cpu_s"] for n in names])),
        }
    out["targets"] = {
        "lcuf_succeeds_wherever_ccuf_does": bool(np.all(l_ok[c_ok])),
        "lcuf_median_min_lcu_ge_ccuf": out["lcuf_median_min_lcu_exact"] >= out["ccuf_median_min_lcu_exact"],
        "lcuf_le_2s_wall_each": out["lcuf_max_wall_s"] <= 2.0,
        "lcuf_le_2s_cpu_each": out["lcuf_max_cpu_s"] <= 2.0,
    }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--corridors", type=int, default=20, help="held-out random corridors")
    parser.add_argument("--replans", type=int, default=10, help="warm-start replans on passage90")
    parser.add_argument(
        "--ompl-time", type=float, default=2.0, help="OMPL's planning time [s] (0: no OMPL row)"
    )
    parser.add_argument("--out", type=Path, default=None, help="results JSON (default benchmarks/results/)")
    args = parser.parse_args(argv)
    rows: dict[str, dict[str, dict]] = {}
    head = ("problem", "planner", "ok", "wall s", "cpu s", "length", "LCU", "CCU")
    print("{:<22} {:<7} {:>5} {:>7} {:>6} {:>7} {:>6} {:>6}".format(*head))
    for sc in problems(args.corridors):
        rows[sc.name] = run_problem(sc, args.ompl_time)
        for planner, r in rows[sc.name].items():
            print(
                f"{sc.name:<22} {planner:<7} {r['success']!s:>5} {r['wall_s']:>7.2f} {r['cpu_s']:>6.2f} "
                f"{r['length']:>7.1f} {r['min_lcu_exact']:>6.3f} {r['min_ccu']:>6.3f}"
                + ("" if r["success"] else f"  ({r['reason']})"),
                flush=True,
            )
    summary = summarize(rows)
    print(json.dumps(summary, indent=1))
    results: dict = {
        "command": "python -m benchmarks.planners_from_goal " + " ".join(argv or sys.argv[1:]),
        "rows": rows,
        "summary": summary,
    }
    if args.replans:
        rep = replanning(args.replans)
        rep["target_le_0_5s"] = rep["wall_s_max"] <= 0.5
        results["replanning"] = rep
        print("replanning (passage90, warm start):", json.dumps(rep))
    if args.out is None:
        print("results:", save_results("planners_from_goal", results))
    else:
        args.out.write_text(json.dumps(results, indent=2))
        print("results:", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
