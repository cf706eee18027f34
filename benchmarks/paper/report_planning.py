"""Rows of the reproduction report for the seed's chapters 4 and 5: the CCUF planner
(Figs. 4.5-4.8), Table 5.1, the LCU estimate (Figs. 5.3-5.4), the estimated-LCUF planner
(Figs. 5.5-5.6) and the maximum field (Figs. 5.9-5.10). See :mod:`benchmarks.paper.report`."""

from __future__ import annotations

import math
from typing import Any

from benchmarks.paper.report_base import (
    NOT_MEASURED,
    Builder,
    duration,
    num,
    verdict,
    within_count,
    within_factor,
    within_fraction,
)

#: Planner rows of ``planners.json`` (passage90).
CCUF_ROWS = ("CCUF coarse", "CCUF fine")
LCUF_ROWS = ("LCUF (no init)", "LCUF (path guess)", "LCUF (CCUF guess)")
#: The seed's control sets in ``readoff.json``: first and second search of Figs. 4.7-4.8.
SEARCHES = (("seed", "first search", 28, 0.55), ("seed_fine", "second search", 35, 0.45))
HOURS = 3600.0


def passage_rows(pl: dict) -> dict[str, Any]:
    return pl["scenarios"]["passage90"]["rows"]


def chapter4(b: Builder) -> None:
    b.chapter = "4"
    b.section = "§4.3: CCUF-based planner on the 90-degree passage (Figs. 4.5-4.8, Props. 4.1-4.2)"
    for preset, label, steps, speed in SEARCHES:
        b.measure(
            f"Fig. 4.8: steps of the {label} (expansion depth)",
            f"{steps} steps",
            ["readoff"],
            "counts within +-2",
            lambda ro, p=preset, s=steps: (
                f"{num(ro['rows'][p]['lattice_steps'])} lattice steps (preset `{p}`)",
                verdict(within_count(ro["rows"][p]["lattice_steps"], s)),
            ),
            key=f"steps_{preset}",
            note="a lattice step = 8 periods of 0.5 s, a guess (readoff.py docstring)",
        )
        b.measure(
            f"Fig. 4.8: mean linear speed of the {label}",
            f"about {speed} unit/s",
            ["readoff"],
            "within 25 %",
            lambda ro, p=preset, v=speed: (
                f"{num(ro['rows'][p]['mean_speed'])} unit/s",
                verdict(within_fraction(ro["rows"][p]["mean_speed"], v)),
            ),
            key=f"speed_{preset}",
        )
    b.measure(
        "Fig. 4.8: the second search takes more steps (lower mean speed)",
        "35 > 28 steps",
        ["readoff"],
        "same order",
        lambda ro: (
            f"{num(ro['rows']['seed_fine']['lattice_steps'])} vs {num(ro['rows']['seed']['lattice_steps'])}",
            verdict(ro["rows"]["seed_fine"]["lattice_steps"] > ro["rows"]["seed"]["lattice_steps"]),
        ),
    )
    b.measure(
        "Figs. 4.7-4.8: a finer control set gives a smoother, less oscillating control",
        "second search smoother than the first",
        ["planners"],
        "sum of control changes: fine < coarse",
        lambda pl: (
            "sum abs(dv) + abs(dw): fine {} vs coarse {}".format(
                num(passage_rows(pl)["CCUF fine"]["control_variation"]),
                num(passage_rows(pl)["CCUF coarse"]["control_variation"]),
            ),
            verdict(
                passage_rows(pl)["CCUF fine"]["control_variation"]
                < passage_rows(pl)["CCUF coarse"]["control_variation"]
            ),
        ),
        key="ccuf_smooth",
        note="the project's `coarse` (6 controls) and `fine` (15) presets, not the seed's sets",
    )
    for preset, label, _, _ in SEARCHES:
        b.measure(
            f"Figs. 4.5-4.6: safe speed read off the path ({label} preset)",
            "below 0.4 unit/s",
            ["readoff"],
            "within 25 %",
            lambda ro, p=preset: (
                f"{num(ro['rows'][p]['max_speed'])} unit/s",
                verdict(within_fraction(ro["rows"][p]["max_speed"], 0.4)),
            ),
            key=f"readoff_speed_{preset}",
            note="0.4 unit/s is also the lowest speed of the seed's control sets",
        )
        b.measure(
            f"Figs. 4.5-4.6: tolerable control uncertainty = minimum CCU of the path ({label} preset)",
            "3.2 (320 %)",
            ["readoff"],
            "within 25 %",
            lambda ro, p=preset: (
                num(ro["rows"][p]["min_ccu"]),
                verdict(within_fraction(ro["rows"][p]["min_ccu"], 3.2)),
            ),
            key=f"readoff_cu_{preset}",
            note="the seed does not say which search Figs. 4.5-4.6 show (they span at least 50 steps)",
        )
        b.measure(
            f"Figs. 4.5-4.6: the steps at the minimum CCU move at the minimum speed ({label} preset)",
            "yes (steps 3-5, 8, 21-23, 33, 44, 49-50)",
            ["readoff"],
            "same yes/no",
            lambda ro, p=preset: (
                "yes" if ro["rows"][p]["min_ccu_periods_at_min_speed"] else "no",
                verdict(bool(ro["rows"][p]["min_ccu_periods_at_min_speed"])),
            ),
        )

    def lcu_below_ccu(pl: dict, fg: dict) -> tuple[str, str, str]:
        plans = [(f"passage90 {n}", r) for n, r in passage_rows(pl).items() if r.get("success")]
        plans += [
            (f"{p} {n} (from goal)", r)
            for p, rows in fg["rows"].items()
            for n, r in rows.items()
            if r.get("success")
        ]
        bad = [n for n, r in plans if r["min_lcu_exact"] > r["min_ccu"] + 1e-3]
        ours = f"holds for {len(plans) - len(bad)} of {len(plans)} plans"
        return (
            ours,
            verdict(not bad),
            ("exceeded on: " + ", ".join(bad[:6]) + (" ..." if len(bad) > 6 else "")),
        )

    b.measure(
        "Prop. 4.2: along a path the LCU is a lower bound of the CCU (compared at the path minima)",
        "LCU always lower than CCU",
        ["planners", "from_goal"],
        "min exact LCU <= min CCU + 0.001 on every plan",
        lcu_below_ccu,
        note="the per-period values are not in the JSON; the straight nominal can be safer than the "
        "planned arc",
    )
    b.unmeasured(
        "§4.3: the CCUF path is globally optimal",
        "global optimum (A*)",
        "A* is optimal on its lattice by construction; no finer search is compared",
    )


def table51(b: Builder) -> None:
    b.chapter = "5"
    b.section = "Table 5.1: LCUF vs CCUF planner"
    b.unmeasured(
        "Computation time of the LCUF planner with the exact LCU",
        "96 h (1.7 GHz PC)",
        "the project's LCUF planner uses the estimated field only (chapter 3's exact-LCU planner is "
        "not in the seed text we have)",
        kind="timing",
    )

    def ccuf_time(pl: dict, ro: dict) -> tuple[str, str, str]:
        rows = passage_rows(pl)
        times = {n: rows[n]["wall_time_s"] for n in CCUF_ROWS}
        times |= {f"seed set `{p}`": ro["rows"][p]["wall_time_s"] for p, *_ in SEARCHES if p in ro["rows"]}
        text = ", ".join(f"{n}: {duration(t)}" for n, t in times.items())
        worst = max(times.values())
        return (
            text,
            verdict(within_factor(worst, 38 * HOURS)),
            f"ours at least {num(38 * HOURS / worst)}x faster",
        )

    b.measure(
        "Computation time of the CCUF planner",
        "38 h",
        ["planners", "readoff"],
        "times within 1.5x",
        ccuf_time,
        kind="timing",
    )
    b.unmeasured(
        "Optimality of the path",
        "both global optimal",
        "CCUF: A* on its lattice; LCUF: a local optimizer with restarts (planners.json compares it with "
        "a larger budget, not with the global optimum)",
    )

    def smoother(metric: str):
        def fn(pl: dict) -> tuple[str, str]:
            rows = passage_rows(pl)
            lcuf = max(rows[n][metric] for n in LCUF_ROWS if n in rows)
            ccuf = min(rows[n][metric] for n in CCUF_ROWS)
            return f"LCUF at most {num(lcuf)} vs CCUF at least {num(ccuf)}", verdict(lcuf < ccuf)

        return fn

    b.measure(
        "Quality of the path",
        "LCUF smoother, CCUF less smooth",
        ["planners"],
        "sum of curvature changes: every LCUF plan < every CCUF plan",
        smoother("curvature_variation"),
        key="path_smooth",
    )
    b.measure(
        "Quality of the control",
        "LCUF piecewise continuous, CCUF coarse and oscillating",
        ["planners"],
        "sum abs(dv) + abs(dw): every LCUF plan < every CCUF plan",
        smoother("control_variation"),
        key="control_smooth",
    )
    b.unmeasured(
        "Accuracy of the CU",
        "LCUF exact on straight paths only, CCUF exact on arcs too",
        "definitional (the CCU is the exact margin of the planned arc, the LCU that of the straight "
        "nominal); both are computed exactly here",
    )


def section52(b: Builder) -> None:
    b.section = "§5.2: estimation of the LCU (templates)"

    def grid() -> tuple[str, str, str]:
        from cuf_gym.lcu.templates import TemplateGrid, TemplateSpec

        g = TemplateGrid()
        tol = TemplateSpec.__dataclass_fields__["tol"].default
        n = g.n_theta
        ours = f"{g.dx} unit in x, {g.dy} in y, pi/{n // 2} in theta; exact LCU to {tol}"
        same = g.dx == 1.0 and g.dy == 1.0 and n == 64
        return ours, verdict(same), "a choice: finer in x and y, same in theta (cuf_gym.lcu.templates)"

    b.measure(
        "Template grid and exact-LCU resolution",
        "1 unit in x and y, pi/32 in theta; exact LCU in steps of 0.05",
        [],
        "equal",
        grid,
    )
    b.measure(
        "Fig. 5.3: maximum over heading of one segment's template, window x in [-30, 30], y in [0, 12]",
        "rises from the line to about 9 (colour bar 1-9, contours 0.90-7.27)",
        ["field"],
        "top within 25 %",
        lambda fd: (
            "{} to {}".format(*(num(v) for v in _fig53_range(fd))),
            verdict(within_fraction(_fig53_range(fd)[1], 9.0)),
            "10 is the cap u_max",
        ),
        key="fig53",
    )
    b.measure(
        "Fig. 5.4(b): mean error of the estimated vs the exact LCU along a path in `general`",
        "7 to 8 %",
        ["field"],
        "at most 8 % (the seed: error less than 7 to 8 %)",
        lambda fd: (
            f"{num(100 * fd['figures']['fig5_4']['rel_error_mean'])} % (p95 "
            f"{num(100 * fd['figures']['fig5_4']['rel_error_p95'])} %)",
            verdict(fd["figures"]["fig5_4"]["rel_error_mean"] <= 0.08),
        ),
        key="fig54_error",
        note="the seed's exact LCU was quantized to 0.05; ours is exact to 0.001",
    )
    b.measure(
        "§5.2 mean error on random free configurations (not the seed's test), default robot",
        "7 to 8 % (along its path)",
        ["accuracy"],
        "at most 8 %",
        lambda fa: (
            f"{num(100 * fa['random_interpolated']['mean_rel_error'])} % (p95 "
            f"{num(100 * fa['random_interpolated']['p95_rel_error'])} %)",
            verdict(fa["random_interpolated"]["mean_rel_error"] <= 0.08),
        ),
    )
    b.measure(
        "§5.2 mean error on random free configurations of random corridors, other robots",
        "7 to 8 % (along its path)",
        ["templates"],
        "at most 8 % for every robot",
        lambda tp: (
            ", ".join(f"{r}: {num(100 * tp[r]['full']['mean_rel_error'])} %" for r in _robots(tp)),
            verdict(all(tp[r]["full"]["mean_rel_error"] <= 0.08 for r in _robots(tp))),
        ),
    )
    b.measure(
        "Fig. 5.4(b): range of the exact LCU along the path",
        "0.3 to 1.0",
        ["field"],
        "both ends within 25 %",
        lambda fd: (
            f"{num(fd['figures']['fig5_4']['exact_min'])} to {num(fd['figures']['fig5_4']['exact_max'])}",
            verdict(
                within_fraction(fd["figures"]["fig5_4"]["exact_min"], 0.3)
                and within_fraction(fd["figures"]["fig5_4"]["exact_max"], 1.0)
            ),
        ),
        key="fig54_range",
        note="field magnitude: a larger LCU means more room around the robot than in the seed's workspace",
    )
    b.measure(
        "Fig. 5.4(b): duration of the drive along the path",
        "150 s",
        ["field"],
        "times within 1.5x",
        lambda fd: (
            f"{num(fd['figures']['fig5_4']['duration_s'])} s ({num(fd['figures']['fig5_4']['path_length'])} "
            "unit at V = 1 unit/s)",
            verdict(within_factor(fd["figures"]["fig5_4"]["duration_s"], 150.0)),
            "the seed's speed along that path is not given; its robot drives right to left, ours left to "
            "right",
        ),
    )


def _fig53_range(fd: dict) -> tuple[float, float]:
    stats = next(v for k, v in fd["figures"]["fig5_3"].items() if k.startswith("(a)"))
    return stats["min"], stats["max"]


def _robots(tp: dict) -> list[str]:
    return [k for k, v in tp.items() if isinstance(v, dict) and "full" in v]


def section53(b: Builder) -> None:
    b.section = "§5.3: estimated-LCUF planner (90-degree passage, Figs. 5.5-5.6)"

    def problem(sc: dict) -> tuple[str, str]:
        s, g = sc["start"], sc["goal"]
        want = ((-25, 11, -math.pi / 4), (25, 11, math.pi / 4))
        same = all(
            abs(a - w) < 1e-3 for p, q in zip((s, g), want, strict=True) for a, w in zip(p, q, strict=True)
        )
        return f"start ({', '.join(num(v) for v in s)}), goal ({', '.join(num(v) for v in g)})", verdict(same)

    b.measure(
        "Start and goal (the same problem in chapters 3-5)",
        "start (-25, 11, -pi/4), goal (25, 11, pi/4)",
        ["passage90"],
        "equal to 0.001",
        problem,
    )

    def end_pose(pl: dict) -> tuple[str, str]:
        r = passage_rows(pl)["LCUF (path guess)"]
        ok = r["goal_distance"] <= 1.25 * 1.19 and r["goal_heading_error"] <= 0.1
        return (
            f"{num(r['goal_distance'])} unit and {num(r['goal_heading_error'])} rad from the goal "
            "(LCUF, path guess)"
        ), verdict(ok)

    b.measure(
        "End of the optimal path",
        "(24.01, 10.34, pi/3.97): 1.19 unit and 0.006 rad from the goal",
        ["planners"],
        "distance at most 1.25 x 1.19 unit, heading within 0.1 rad",
        end_pose,
    )
    b.measure(
        "Fig. 5.6(a): minimum estimated LCU of the initial guess",
        "1.0",
        ["planners"],
        "within 25 %",
        lambda pl: (
            num(passage_rows(pl)["LCUF (path guess)"]["stats"]["initial_min_lcu_estimated"])
            + " (the passage's centre line)",
            verdict(
                within_fraction(
                    passage_rows(pl)["LCUF (path guess)"]["stats"]["initial_min_lcu_estimated"], 1.0
                )
            ),
            "the seed's guess is a control history (Fig. 5.5(a)), not given numerically",
        ),
        key="fig56_init",
    )
    b.unmeasured(
        "Fig. 5.6(b): minimum estimated LCU after 1 hour of search",
        "1.5",
        "no intermediate snapshot (ours ends in seconds)",
    )

    def final(pl: dict) -> tuple[str, str]:
        rows = passage_rows(pl)
        vals = {n: rows[n]["min_lcu_estimated"] for n in LCUF_ROWS if n in rows and rows[n]["success"]}
        ok = within_fraction(vals["LCUF (path guess)"], 2.1)
        return ", ".join(f"{n}: {num(v)}" for n, v in vals.items()), verdict(ok)

    b.measure(
        "Fig. 5.6(c): minimum estimated LCU of the optimal path",
        "2.1",
        ["planners"],
        "path-guess run within 25 %",
        final,
        key="fig56_final",
    )
    b.measure(
        "Minimum exact LCU of the optimal path (Prop. 4.2 margin)",
        "2.1 estimated (an improvement over chapter 3's 1.5)",
        ["planners"],
        "path-guess run within 25 % of 2.1",
        lambda pl: (
            num(passage_rows(pl)["LCUF (path guess)"]["min_lcu_exact"]),
            verdict(within_fraction(passage_rows(pl)["LCUF (path guess)"]["min_lcu_exact"], 2.1)),
        ),
    )
    b.unmeasured(
        "Minimum LCU of chapter 3's exact-LCU planner",
        "1.5",
        "chapter 3 is not in the seed text we have; no exact-LCU planner here",
    )

    def lcuf_time(pl: dict) -> tuple[str, str, str]:
        rows = passage_rows(pl)
        times = {n: rows[n]["wall_time_s"] for n in LCUF_ROWS if n in rows}
        worst = max(times.values())
        return (
            ", ".join(f"{n}: {duration(t)}" for n, t in times.items()),
            verdict(within_factor(worst, 6.44 * HOURS)),
            f"ours at least {num(6.44 * HOURS / worst)}x faster",
        )

    b.measure(
        "Run time of the estimated-LCUF planner",
        "6.44 h (1 GHz PC; 4.83 h at 1.7 GHz)",
        ["planners"],
        "times within 1.5x",
        lcuf_time,
        kind="timing",
    )

    def speedup(pf: dict) -> tuple[str, str, str]:
        return (
            "not measured",
            NOT_MEASURED,
            f"per query the estimate is {num(pf['speedup_single_vs_exact'])}x faster than the exact "
            "LCU (perf_field.json), a different quantity",
        )

    b.measure(
        "Planner speed-up from the estimated LCU",
        "19.87x (96 h vs 4.83 h)",
        ["perf_field"],
        "-",
        speedup,
        kind="timing",
        note="the project has no exact-LCU planner to time against",
    )
    b.unmeasured(
        "The estimate's smoother cost removes the 0.05 dead-band of the exact LCU",
        "better optimum (2.1 vs 1.5) in less time",
        "no exact-LCU planner to compare",
    )

    b.section = "§5.3: the maximum estimated LCUF (global optimality)"
    b.measure(
        "Fig. 5.9: peak of the maximum estimated LCUF over heading in `general`",
        "about 1.1 (contours 0.37, 0.74, 1.11; colour bar 0.4-1.1)",
        ["field"],
        "within 25 %",
        lambda fd: (
            f"{num(fd['figures']['fig5_9']['max'])} (median where positive "
            f"{num(fd['figures']['fig5_9']['median_where_positive'])})",
            verdict(within_fraction(fd["figures"]["fig5_9"]["max"], 1.1)),
        ),
        key="fig59",
        note="field magnitude of the reconstructed workspace",
    )
    b.unmeasured(
        "Fig. 5.10: the epsilon-tube: maximum estimated LCU along y at fixed x, theta in [-pi/2, pi/2]",
        "thick arrows locate the tube",
        "no such figure in the project",
        key="fig510",
    )


def figures4(b: Builder) -> None:
    b.chapter = "4"
    b.section = "Figures of chapter 4"
    b.figure(
        "Fig. 4.5-4.6: CCU and optimal control along the CCUF path",
        "the CCU per step stays at or above the path's minimum (3.2) wherever the speed is at its minimum "
        "0.4 unit/s",
        ["fig4_5_6_readoff_passage90.png"],
        [f"readoff_speed_{p}" for p, *_ in SEARCHES] + [f"readoff_cu_{p}" for p, *_ in SEARCHES],
    )
    b.figure(
        "Fig. 4.7 (a)-(b): CCUF optimal paths of the first and second search",
        "two paths through the 90-degree passage; the second (finer controls) is less curvy",
        ["fig4_7_8_passage90.png", "fig4_7_8_general.png"],
        ["ccuf_smooth"],
    )
    b.figure(
        "Fig. 4.8 (a)-(b): optimal controls v (red) and w (blue) vs expansion depth",
        "28 steps at about 0.55 unit/s; 35 steps at about 0.45, less oscillating",
        ["fig4_7_8_passage90.png"],
        [f"steps_{p}" for p, *_ in SEARCHES] + [f"speed_{p}" for p, *_ in SEARCHES] + ["ccuf_smooth"],
    )


def figures5(b: Builder) -> None:
    b.chapter = "5"
    b.section = "Figures of chapter 5"
    b.figure("Fig. 5.1-5.2: robot and line frames; the three sub-templates", "schematic", [])
    b.figure(
        "Fig. 5.3: LCUF template of a line (max over heading)",
        "contours rising away from the segment, flat above its middle, asymmetric (robot shape)",
        ["fig5_3_line_template.png"],
        ["fig53"],
    )
    b.figure(
        "Fig. 5.4 (a)-(b): robot along a path in the general workspace; exact vs estimated LCU over 150 s",
        "(a) workspace x in [-30, 40], y in [-20, 30], robot right to left; (b) exact LCU (piecewise "
        "constant, "
        "steps of 0.05) and estimate in 0.3-1.0, mean error 7-8 %",
        ["fig5_4_general_path.png"],
        ["fig54_error", "fig54_range"],
    )
    b.figure(
        "Fig. 5.5 (a)-(f): controls and paths at t = 0, 1 h and 6.44 h of search",
        "initial guess, intermediate and final path through the passage; the final path cuts the corner "
        "symmetrically",
        ["fig5_5_6_passage90.png", "fig5_5_6_general.png", "planners_passage90_lcu.png"],
        ["fig56_init", "fig56_final", "path_smooth", "control_smooth"],
    )
    b.figure(
        "Fig. 5.6 (a)-(c): estimated LCU along the evolving path",
        "minimum 1.0, 1.5, 2.1",
        ["fig5_5_6_passage90.png", "planners_passage90_lcu.png"],
        ["fig56_init", "fig56_final"],
    )
    b.figure("Fig. 5.7-5.8: position vector; combining two line fields; the epsilon-tube", "schematic", [])
    b.figure(
        "Fig. 5.9: maximum estimated LCUF of the general workspace",
        "contours of the maximum over heading, peak near 1.1, x in [-20, 40], y in [-8, 12]",
        ["fig5_9_general_max_field.png"],
        ["fig59"],
    )
    b.figure("Fig. 5.10: the epsilon-tube of Fig. 5.9", "quiver plot of the maximum along y", [], ["fig510"])


def build(b: Builder) -> None:
    """All rows of chapters 4 and 5."""
    chapter4(b)
    figures4(b)
    table51(b)
    section52(b)
    section53(b)
    figures5(b)
