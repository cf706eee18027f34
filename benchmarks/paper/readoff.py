"""Figs. 4.5-4.8 of the seed: the CCUF planner with the seed's two control sets, and the
safe speed and tolerable control uncertainty read off its paths.

Run::

    python -m benchmarks.paper.readoff [--scenario passage90] [--parallel] [--no-figures]

Plans from ``scenario.start`` to ``scenario.goal`` with :class:`agents.CCUFPlanner` and
the presets ``"seed"`` (first search) and ``"seed_fine"`` (second search,
:meth:`agents.planning.ControlSet.seed`), in bottleneck mode (the largest minimum CCU; a
cost-mode search with the default ``ccu_cap`` of 2 keeps the top speed everywhere, while
the seed's paths slow to 0.4 unit/s where the walls are close), ``ccu_cap`` 6 (above the
seed's 3.2), 8 periods of 0.5 s per lattice step. The seed counts "steps" of expansion
depth (Fig. 4.8's axis); its 28 steps at 0.55 unit/s and 35 at 0.45 cover 15.4 and 15.75
times a step's duration, the passage90 path (64 unit) when a step lasts 4 s: a guess,
like the bottleneck mode (the seed's cost (4.2) is not among our sources).

For each plan :func:`agents.planning.read_off` with the path's minimum CCU as the
required uncertainty gives the safe speed of every step and the speed at which the whole
path tolerates that uncertainty (the seed: "linear velocity below 0.4 unit/second ...
uncertainty ... less than 3.2 or 320 %"). Prints them beside the seed's numbers, writes
``benchmarks/results/readoff.json`` and ``benchmarks/paper/figures/fig4_5_6_readoff_<scenario>.png``
(path; speeds; tolerable CU per period). Runtime: about 30 s on one core.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from agents.planning import CCUFPlanner, Plan, ReadOff, read_off, tolerable_cu_at
from benchmarks._common import save_results
from cuf_gym import plotting, scenarios
from cuf_gym.lcu import LCUField

FIGURES = Path(__file__).resolve().parent / "figures"
#: Periods per lattice step (one "step" of the seed's expansion depth, see the docstring).
STEPS_PER_EDGE = 8
PARAMS = {
    "steps_per_edge": STEPS_PER_EDGE,
    "mode": "bottleneck",
    "ccu_cap": 6.0,
    "bottleneck_quantum": 0.1,
    "time_budget": 60.0,
}
#: The seed's numbers: Figs. 4.7-4.8 (steps, mean speed) of its two searches, and the
#: read-off of Figs. 4.5-4.6 (a path of at least 50 steps; the text does not name its search).
SEED = {
    "seed": {"steps": 28, "mean_speed": 0.55},
    "seed_fine": {"steps": 35, "mean_speed": 0.45},
    "readoff": {"max_speed": 0.4, "min_ccu": 3.2, "binding_steps_at_min_speed": True},
}
LABELS = {"seed": "first search (seed)", "seed_fine": "second search (seed_fine)"}


def evaluate(plan: Plan, ro: ReadOff, v_min: float, tolerable_at_v_min: np.ndarray) -> dict:
    """The numbers of one plan beside the seed's."""
    binding = np.flatnonzero(plan.ccu_exact <= plan.min_ccu + 1e-3)  # the periods at the minimum CCU
    return {
        "success": plan.success,
        "reason": plan.reason,
        "wall_time_s": plan.wall_time,
        "periods": plan.steps,
        "lattice_steps": plan.steps / STEPS_PER_EDGE,
        "mean_speed": float(np.mean(ro.speed)),
        "min_ccu": ro.min_tolerable_cu,
        "max_speed": ro.max_speed,
        "binding_step": ro.binding_step,
        "min_ccu_periods": binding.tolist(),
        "min_ccu_periods_at_min_speed": bool(np.all(np.isclose(ro.speed[binding], v_min))),
        "min_ccu_at_min_speed": float(tolerable_at_v_min.min()),
        "share_at_min_speed": float(np.mean(np.isclose(ro.speed, v_min))),
    }


def figure(name: str, runs: dict[str, tuple[Plan, ReadOff, np.ndarray]]) -> Path:
    sc = scenarios.load(name)
    fig, axes = plotting.new_figure(3, len(runs), figsize=(6.5 * len(runs), 12))
    axes = np.asarray(axes).reshape(3, len(runs))
    for col, (preset, (plan, ro, at_max)) in enumerate(runs.items()):
        depth = np.arange(plan.steps + 1) / STEPS_PER_EDGE  # expansion depth (lattice steps)
        ax = axes[0, col]
        plan.plot(ax, robot=sc.robot, workspace=sc.workspace, every=STEPS_PER_EDGE)
        ax.set_title(f"{LABELS[preset]}: min CCU {plan.min_ccu:.2f}, safe speed {ro.max_speed:.3f}")
        ax = axes[1, col]
        ax.axhline(
            ro.max_speed,
            color="tab:green",
            lw=3,
            alpha=0.4,
            label=f"safe speed on the path {ro.max_speed:.3f}",
        )
        ax.stairs(plan.controls[:, 0], depth, baseline=None, label="planned v [unit/s]", color="tab:red")
        ax.stairs(plan.controls[:, 1], depth, baseline=None, label="planned w [rad/s]", color="tab:blue")
        ax.stairs(ro.safe_speed, depth, baseline=None, label="safe speed of each period", color="k", ls="--")
        ax.set_xlabel("expansion depth (lattice steps of 8 periods of 0.5 s)")
        ax.set_title("controls and safe speed (Fig. 4.6 analogue)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        ax = axes[2, col]
        ax.stairs(
            at_max,
            depth,
            baseline=None,
            label=f"tolerable CU at {ro.max_speed:.3f} unit/s",
            color="tab:green",
        )
        ax.stairs(
            plan.ccu_exact, depth, baseline=None, label="tolerable CU at the planned speed", color="tab:red"
        )
        ax.axhline(plan.min_ccu, color="k", lw=1, ls=":", label=f"min CCU {plan.min_ccu:.2f}")
        ax.set_xlabel("expansion depth (lattice steps of 8 periods of 0.5 s)")
        ax.set_ylabel("control uncertainty (fraction of the wheel speeds)")
        ax.set_title("tolerable control uncertainty per period (Fig. 4.5 analogue)")
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    return plotting.save_figure(fig, FIGURES / f"fig4_5_6_readoff_{name}.png")


def print_table(rows: dict[str, dict]) -> None:
    def cell(value) -> str:
        if isinstance(value, bool):
            return "yes" if value else "no"
        return f"{value:.3g}" if isinstance(value, float) else str(value)

    read = SEED["readoff"]
    lines = [
        ("lattice steps", "steps", "lattice_steps", None),
        ("mean speed [unit/s]", "mean_speed", "mean_speed", None),
        ("tolerable CU (min CCU)", None, "min_ccu", "min_ccu"),
        ("safe speed on the path [unit/s]", None, "max_speed", "max_speed"),
        ("min-CCU periods at v = 0.4", None, "min_ccu_periods_at_min_speed", "binding_steps_at_min_speed"),
        ("min CCU at 0.4 unit/s", None, "min_ccu_at_min_speed", None),
        ("share of periods at 0.4", None, "share_at_min_speed", None),
        ("wall time [s]", None, "wall_time_s", None),
    ]
    short = {"seed": "1st", "seed_fine": "2nd"}
    head = f"{'':<34}" + "".join(f"{short[p] + h:>14}" for p in rows for h in (" (seed)", " (here)"))
    print(head + f"{'Fig 4.5-6 seed':>16}")
    for label, seed_key, key, read_key in lines:
        out = f"{label:<34}"
        for preset, row in rows.items():
            seed_value = SEED[preset].get(seed_key, "") if seed_key else ""
            out += f"{cell(seed_value):>14}{cell(row[key]):>14}"
        out += f"{cell(read[read_key]) if read_key else '':>16}"
        print(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="passage90")
    parser.add_argument("--parallel", action="store_true", help="CCU batches on all cores")
    parser.add_argument("--no-figures", action="store_true")
    args = parser.parse_args(argv)
    sc = scenarios.load(args.scenario)
    field = LCUField(sc.robot, sc.workspace)
    CCUFPlanner(sc.robot, sc.workspace, field=field, time_budget=0.3).plan(sc.start, sc.goal)  # warm-up
    runs: dict[str, tuple[Plan, ReadOff, np.ndarray]] = {}
    rows: dict[str, dict] = {}
    for preset in ("seed", "seed_fine"):
        planner = CCUFPlanner(
            sc.robot, sc.workspace, field=field, controls=preset, parallel=args.parallel, **PARAMS
        )  # type: ignore[arg-type]
        plan = planner.plan(sc.start, sc.goal)
        if not plan.success:
            print(f"{preset}: no plan ({plan.reason})")
            continue
        t = time.perf_counter()
        ro = read_off(plan, sc.robot, sc.workspace, parallel=args.parallel)
        read_time = time.perf_counter() - t
        v_min = float(planner.params.controls.array()[:, 0].min())  # type: ignore[union-attr]
        at_v_min = tolerable_cu_at(plan, sc.robot, sc.workspace, v_min, parallel=args.parallel)
        at_max = tolerable_cu_at(plan, sc.robot, sc.workspace, ro.max_speed, parallel=args.parallel)
        runs[preset] = (plan, ro, at_max)
        rows[preset] = evaluate(plan, ro, v_min, at_v_min) | {
            "read_off_time_s": read_time,
            "min_ccu_at_max_speed": float(at_max.min()),
        }
    print(f"== {args.scenario}: CCUF with the seed's control sets ({PARAMS})")
    print_table(rows)
    for preset, row in rows.items():
        print(
            f"{preset}: read-off {row['read_off_time_s']:.2f} s; at the safe speed {row['max_speed']:.3f} "
            f"every period keeps CCU >= {row['min_ccu_at_max_speed']:.3f} (required {row['min_ccu']:.3f})"
        )
    results: dict = {
        "command": "python -m benchmarks.paper.readoff " + " ".join(argv or sys.argv[1:]),
        "scenario": args.scenario,
        "params": PARAMS,
        "seed": SEED,
        "rows": rows,
    }
    if not args.no_figures and runs:
        results["figure"] = str(figure(args.scenario, runs))
        print("figure:", results["figure"])
    print("results:", save_results("readoff", results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
