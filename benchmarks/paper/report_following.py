"""Rows of the reproduction report for the seed's chapter 6: the robust path-following
law (§6.1, Figs. 6.2-6.3), the gradient of the field (Fig. 6.7) and the simulations of
§6.3 (Figs. 6.8-6.12, Table 6.1). See :mod:`benchmarks.paper.report`.

Every §6.3 number is compared for two followers of ``paper_follower.json``: the verified
follower (:class:`agents.RobustFollower`) and the seed's algorithm alone
(:class:`agents.SeedFollower`); where both give the same text one row says so. Over the
noise seeds a row matches when at least half of them (the median seed) are within the
tolerance.

Why the seed's algorithm alone collides in sims 2-5 is worked out one change at a time in
``docs/seed_diagnosis.md`` (``python -m benchmarks.paper.seed_diagnosis``, which writes
``seed_diagnosis.json``): :func:`diagnosis_cause` states that cause in one line, with the
numbers of that file, for the summary and for each sim 2-5 row of the seed's algorithm
that is not reproduced or differs."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

from benchmarks.paper.report_base import (
    DIFF,
    ENTRY_ERRORS,
    MATCH,
    NOT_REPRODUCED,
    Builder,
    Row,
    Source,
    display_path,
    interval,
    majority,
    median,
    num,
    span,
    verdict,
    widened,
    within_count,
    within_factor,
    within_fraction,
)

AGENTS = (("RobustFollower", "verified follower"), ("SeedFollower", "seed's algorithm alone"))
Episodes = list[dict[str, Any]]
#: ``fn(episodes, follower_json) -> (ours, verdict[, note])`` for one follower.
EpisodeMeasure = Callable[[Episodes, dict], tuple[str, str] | tuple[str, str, str]]

#: What the seed reports for each §6.3 simulation (the text of §6.3 and Figs. 6.8-6.12).
SIMS: dict[str, dict[str, Any]] = {
    "sim1": {
        "start": (-25.0, 5.0, -0.02),
        "time": 75.0,
        "recoveries": 0,
        "y_e": (-0.4, 0.5),
        "theta_e": (-0.035, 0.018),
        "settle": None,
        "first": None,
        "what": "start near the path, forward",
    },
    "sim2": {
        "start": (-17.0, 8.0, -0.2),
        "time": 75.0,
        "recoveries": 3,
        "starts": (4, 25, 34),
        "y_e": (-2.0, 2.0),
        "theta_e": (-0.12, 0.12),
        "settle": 35.0,
        "first": 4.0,
        "what": "start near the top wall, forward",
    },
    "sim3": {
        "start": (9.0, -3.0, 0.25),
        "time": 145.0,
        "recoveries": 2,
        "starts": (1, 65),
        "y_e": (-1.0, 1.0),
        "theta_e": (-0.17, 0.17),
        "settle": 87.0,
        "first": 1.0,
        "what": "start near the bottom wall, backward",
    },
    "sim4": {
        "start": (-17.0, 8.0, -0.2),
        "time": 165.0,
        "recoveries": 3,
        "y_e": (-2.5, 2.5),
        "theta_e": (-0.26, 0.26),
        "settle": 20.0,
        "first": None,
        "what": "sim 2 with CU_robot = 0.4",
    },
    "sim5": {
        "start": (-17.0, 8.0, -0.2),
        "time": 70.0,
        "recoveries": 1,
        "y_e": (-2.0, 2.0),
        "theta_e": (-0.12, 0.12),
        "settle": 27.0,
        "first": None,
        "what": "sim 2 with k2 = 7.5, k2_recov = 1.5",
    },
}
#: Table 6.1 (keys of the follower's params) and the robot limits (keys of the scenario's robot).
TABLE61 = {
    "k1": 10.0,
    "k2": 5.0,
    "l_c": 14.32,
    "k1_recov": 2.0,
    "k2_recov": 1.0,
    "k3": 0.33,
    "cu_robot": 0.2,
    "lcu_min": 0.2,
    "lcu_max": 1.0,
    "safety_factor": 1.5,
}
LIMITS = {"wheelbase": 3.0, "v_max": 1.0, "a_max": 0.2, "w_max": 1.0, "alpha_max": 0.2}
#: The page on why the seed's algorithm alone collides in sims 2-5, by its repository path.
DIAGNOSIS_DOC = "docs/seed_diagnosis.md"
DIAGNOSIS_LINK = f"[{DIAGNOSIS_DOC}]({DIAGNOSIS_DOC})"
#: Variants of ``seed_diagnosis.json`` that only move the walls near the starts or scale the field up.
MOVED_START = ("walls+1", "walls+2", "walls+3", "scale1.5")


def diagnosis_totals(dj: dict, key: str, which: str = "aggregate") -> dict[str, Any]:
    """Sums over sims 2-5 of one variant of ``seed_diagnosis.json`` (``which``: ``"aggregate"``
    for the tuning noise seeds, ``"held_out_aggregate"``); a sim that could not run is left out."""
    aggs = [a for a in dj["variants"][key][which].values() if "error" not in a]
    if not aggs:
        raise ValueError(f"no runs of variant {key!r}")
    return {
        "runs": sum(a["n"] for a in aggs),
        "collided": sum(a["collided"] for a in aggs),
        "reached": sum(a["reached"] for a in aggs),
        "turning": sum(a["collision_modes"].get("turning", 0) for a in aggs),
        "turns": sorted(t for a in aggs for t in a["collision_turns"]),
        "first": [t for a in aggs for t in a["first_recovery"]],
    }


def _diagnosis_numbers(dj: dict) -> dict[str, str]:
    """The numbers the one-line cause quotes, as text."""
    base, win = diagnosis_totals(dj, "baseline"), diagnosis_totals(dj, "window")
    held = diagnosis_totals(dj, "window", "held_out_aggregate")
    moved = [diagnosis_totals(dj, k) for k in MOVED_START]
    lcus = sorted(dj["start_readings"][s]["lcu"] for s in ("sim2", "sim3"))
    if not base["turns"]:
        raise ValueError("no collision in a Step 2 turn in the baseline")
    late = all(t > 0 for m in moved for t in m["first"])
    coll = [m["collided"] for m in moved]
    return {
        "lcu": " and ".join(num(x) for x in lcus),
        "lcu_span": span(lcus[0], lcus[-1]),
        "lcu_min": num(TABLE61["lcu_min"]),
        "turn": span(base["turns"][0], base["turns"][-1], 2),
        "base": f"{base['turning']} of {base['runs']}",
        "win": f"{win['collided']} of {win['runs']} collide and {win['reached']} of {win['runs']} arrive",
        "win_short": f"{win['collided']}/{win['runs']} collide, {win['reached']}/{win['runs']} arrive",
        "held": f"{held['collided']} collide, {held['reached']} of {held['runs']} arrive",
        "moved": ("only ends the recovery at t = 0" if late else "only changes when recovery starts")
        + f" ({span(min(coll), max(coll))} of {moved[0]['runs']} still collide)",
    }


def diagnosis_cause(src: Source, short: bool = False) -> str:
    """Why the seed's algorithm alone collides in sims 2-5, in one line with a link to
    :data:`DIAGNOSIS_DOC`, from ``seed_diagnosis.json`` (``src``); ``short`` for a row's note.
    A missing, unreadable or partial file is said so, with the command that writes it."""
    lead = f"cause: see {DIAGNOSIS_LINK}" if short else f"the cause is worked out in {DIAGNOSIS_LINK}"
    if src.data is None:
        why = "file missing" if src.status == "missing" else src.status
        where = f"`{display_path(src.path)}` {why} (run `{src.spec.command}`)"
        return f"{lead}; {where}" if short else f"{lead}, not summarized here: {where}."
    try:
        n = _diagnosis_numbers(src.data)
    except ENTRY_ERRORS:
        return f"{lead}; `{src.spec.filename}` lacks entries" + ("" if short else " the summary reads.")
    if short:
        return (
            f"cause ({DIAGNOSIS_LINK}): recovery from t = 0 (start LCU {n['lcu_span']} < LCU_min), then "
            f"Step 2's in-place turn toward a `theta_m` {n['turn']} rad away hits a wall; `theta_m` within "
            f"pi/2 of the path tangent: {n['win_short']}"
        )
    return (
        f"the cause ({DIAGNOSIS_LINK}): both starts read an LCU below LCU_min = {n['lcu_min']} "
        f"({n['lcu']}), so recovery starts at t = 0, and Step 2 turns the robot in place toward a "
        f"`theta_m` searched over all headings, {n['turn']} rad away (almost behind it), until it hits "
        f"a wall ({n['base']} runs collide in that turn); with `theta_m` within pi/2 of the path "
        f"tangent, as the verified follower searches it, {n['win']} (held-out noise seeds: "
        f"{n['held']}), while moving the near walls out or scaling the field x 1.5 {n['moved']}."
    )


def annotate_seed_rows(b: Builder, rows: list[Row]) -> None:
    """Give each row of the seed's algorithm alone that is not reproduced or differs the
    diagnosed cause (:func:`diagnosis_cause`) as a note, ``diagnosis`` among its sources."""
    src = b.sources["diagnosis"]
    for r in rows:
        if r.item.endswith(f"({AGENTS[1][1]})") and r.verdict in (NOT_REPRODUCED, DIFF):
            r.note = "; ".join(t for t in (r.note, diagnosis_cause(src, short=True)) if t)
            r.sources = (*r.sources, "diagnosis")


def episodes(fo: dict, case: str, agent: str) -> Episodes:
    eps = fo["cases"][case][agent]
    if not eps:
        raise ValueError(f"no episodes of {agent} in {case}")
    return list(eps)


def pair(
    b: Builder,
    case: str,
    item: str,
    seed: str,
    tolerance: str,
    fn: EpisodeMeasure,
    *,
    key: str | None = None,
    note: str = "",
    kind: str = "number",
) -> list[Row]:
    """One row per follower of :data:`AGENTS` for ``case`` (one row when both agree)."""
    results = []
    for agent, label in AGENTS:

        def measure(fo: dict, a: str = agent) -> tuple[str, str] | tuple[str, str, str]:
            return fn(episodes(fo, case, a), fo)

        results.append((label, agent, b.evaluate(["follower"], measure)))
    (_, _, first), (_, _, second) = results
    if first[:2] == second[:2]:
        ours, v, extra = first
        n = "; ".join(t for t in (note, extra) if t)
        return [
            b.add(
                Row(
                    b.section,
                    f"{item} (both followers)",
                    seed,
                    ours,
                    tolerance,
                    v,
                    ("follower",),
                    n,
                    kind,
                    key,
                )
            )
        ]
    rows = []
    for label, agent, (ours, v, extra) in results:
        n = "; ".join(t for t in (note, extra) if t)
        k = None if key is None else (key if agent == "RobustFollower" else f"{key}_seed")
        rows.append(
            b.add(Row(b.section, f"{item} ({label})", seed, ours, tolerance, v, ("follower",), n, kind, k))
        )
    return rows


# ---------------------------------------------------------------------- measures of episodes
def _outcome_text(eps: Episodes) -> str:
    n, r, c = len(eps), sum(e["reached"] for e in eps), sum(e["collided"] for e in eps)
    text = f"{r}/{n} reach the end, {c}/{n} collide"
    if c:
        t = [e["time"] for e in eps if e["collided"]]
        text += f" (at t = {span(min(t), max(t))} s)"
    if n - r - c:
        text += f", {n - r - c} stop at the time limit"
    return text


def outcome(eps: Episodes, _: dict) -> tuple[str, str]:
    n, r, c = len(eps), sum(e["reached"] for e in eps), sum(e["collided"] for e in eps)
    v = MATCH if r == n and c == 0 else NOT_REPRODUCED if r == 0 else DIFF
    return _outcome_text(eps), v


def arrival(seed_t: float) -> EpisodeMeasure:
    def fn(eps: Episodes, _: dict) -> tuple[str, str]:
        if not any(e["reached"] for e in eps):
            return f"never reaches the end ({_outcome_text(eps)})", NOT_REPRODUCED
        times = [e["time"] if e["reached"] else math.inf for e in eps]
        done = [t for t in times if math.isfinite(t)]
        k = sum(within_factor(t, seed_t) for t in done)
        text = (
            f"median {num(median(times))} s (arrivals {span(min(done), max(done))} s, "
            f"{len(done)}/{len(eps)} arrive); {k}/{len(eps)} within 1.5x"
        )
        return text, verdict(majority(k, len(eps)))

    return fn


def recoveries(seed_n: int, starts: tuple[int, ...] | None = None) -> EpisodeMeasure:
    def fn(eps: Episodes, _: dict) -> tuple[str, str, str]:
        done = [e for e in eps if e["reached"]]
        counts = [e["recoveries"] for e in (done or eps)]
        spans = [s[0] for s in eps[0].get("recovery_spans") or []]
        note = (
            f"recoveries of the first noise seed start at t = {', '.join(num(s) for s in spans)} s"
            if spans
            else ""
        )
        if not done:
            return (
                f"no run reaches the end ({span(min(counts), max(counts))} "
                f"recover{'y' if max(counts) == 1 else 'ies'} before it stops)",
                NOT_REPRODUCED,
                note,
            )
        k = sum(within_count(c, seed_n) for c in counts)
        text = (
            f"median {num(median(counts))} [{min(counts)}, {max(counts)}] over the {len(done)}/{len(eps)} "
            f"that arrive; {k}/{len(eps)} within +-2"
        )
        return text, verdict(majority(k, len(eps))), note

    return fn


def first_recovery(seed_t: float) -> EpisodeMeasure:
    def fn(eps: Episodes, _: dict) -> tuple[str, str]:
        firsts = [e["recovery_spans"][0][0] for e in eps if e.get("recovery_spans")]
        if not firsts:
            return "no recovery", DIFF
        k = sum(within_factor(t, seed_t) or abs(t - seed_t) <= 1.0 for t in firsts)
        text = (
            f"t = {num(median(firsts))} s (median of the {len(firsts)}/{len(eps)} runs that recover, "
            f"{span(min(firsts), max(firsts))} s); {k}/{len(eps)} within"
        )
        return text, verdict(majority(k, len(eps)))

    return fn


def error_range(key: str, lo: float, hi: float, fixed: bool) -> EpisodeMeasure:
    """Steady-state range of ``key`` inside the seed's ``[lo, hi]`` widened by 25 %."""
    wlo, whi = widened(lo, hi)

    def fn(eps: Episodes, _: dict) -> tuple[str, str]:
        usable = [e for e in eps if e.get(key) is not None and not e["collided"]]
        if not usable:
            return f"no steady state ({_outcome_text(eps)})", NOT_REPRODUCED
        union = (min(e[key][0] for e in usable), max(e[key][1] for e in usable))
        k = sum(wlo - 1e-12 <= e[key][0] and e[key][1] <= whi + 1e-12 for e in usable)
        text = (
            f"{interval(union)} (union of {len(usable)} runs); {k}/{len(eps)} within [{num(wlo)}, {num(whi)}]"
        )
        if not fixed and not any(e["reached"] for e in eps):
            return text + f"; {_outcome_text(eps)}", NOT_REPRODUCED
        return text, verdict(majority(k, len(eps)))

    return fn


def settling(seed_ts: float) -> EpisodeMeasure:
    def fn(eps: Episodes, _: dict) -> tuple[str, str]:
        if not any(e["reached"] for e in eps):
            return f"never reaches the end ({_outcome_text(eps)})", NOT_REPRODUCED
        vals = [e.get("within_seed_bounds_from") for e in eps]
        times = [math.inf if v is None else v for v in vals]
        k = sum(t <= 1.5 * seed_ts for t in times)
        return (
            f"median t = {num(median(times))} s ({sum(v is None for v in vals)} runs end outside); "
            f"{k}/{len(eps)} by 1.5 x {num(seed_ts)} s"
        ), verdict(majority(k, len(eps)))

    return fn


def mean_speed(seed_v: float) -> EpisodeMeasure:
    def fn(eps: Episodes, _: dict) -> tuple[str, str]:
        usable = [e for e in eps if not e["collided"]]
        if not usable:
            return f"no complete run ({_outcome_text(eps)})", NOT_REPRODUCED
        v = [e["mean_speed"] for e in usable]
        k = sum(within_fraction(x, seed_v) for x in v)
        return (
            f"median {num(median(v))} unit/s [{num(min(v))}, {num(max(v))}]; {k}/{len(eps)} within 25 %",
            verdict(majority(k, len(eps))),
        )

    return fn


def _per_recovery(eps: Episodes) -> float:
    done = [e for e in eps if e["reached"] and e["recoveries"]]
    if not done:
        raise ValueError("no completed run with a recovery")
    return median([e["recovery_time"] / e["recoveries"] for e in done])


def _median_time(eps: Episodes) -> float:
    return median([e["time"] if e["reached"] else math.inf for e in eps])


# ---------------------------------------------------------------------- sections
def section61(b: Builder) -> None:
    b.chapter = "6"
    b.section = "§6.1: robust path-following law (6.6), walls far away"

    def k2(fo: dict) -> tuple[str, str]:
        m = re.search(r"k2 = ([0-9.]+)", fo["cases"]["straight"]["gains"])
        value = float(m.group(1)) if m else float("nan")
        return f"{num(value)} ({fo['cases']['straight']['gains']})", verdict(abs(value - 10.0) < 0.05)

    b.measure(
        "Straight path: k2 from (6.16) with (Dy, Dtheta) = (1, 0.1), l_c = 10, k1 = 10",
        "10",
        ["follower"],
        "equal to 0.05",
        k2,
    )

    def gains(fo: dict) -> tuple[str, str]:
        text = fo["cases"]["polynomial"]["gains"]
        found = {k: float(m.group(1)) for k in ("k1", "k2") if (m := re.search(rf"{k} = ([0-9.]+)", text))}
        return text, verdict(found == {"k1": 20.0, "k2": 10.0})

    b.measure(
        "Polynomial path: gains (k1 raised for convergence, k2 kept)",
        "k1 = 20, k2 = 10",
        ["follower"],
        "equal",
        gains,
    )
    for case, fig, bounds, dur in (
        ("straight", "6.2", ((-0.3, 0.3), (-0.13, 0.13)), 50),
        ("polynomial", "6.3", ((-1.3, 1.3), (-0.23, 0.23)), 60),
    ):
        (ylo, yhi), (tlo, thi) = bounds
        pair(
            b,
            case,
            f"Fig. {fig}(b), {case} path: steady-state y_e [unit]",
            f"within {interval((ylo, yhi))}",
            "range inside the seed's widened by 25 % of its largest magnitude; median seed",
            error_range("y_e_range", ylo, yhi, fixed=True),
            key=f"{case}_y",
            note=f"ours: t >= 0.6 x {dur} s (the seed does not say from when)",
        )
        pair(
            b,
            case,
            f"Fig. {fig}(b), {case} path: steady-state theta_e [rad]",
            f"within {interval((tlo, thi))}",
            "range inside the seed's widened by 25 %; median seed",
            error_range("theta_e_range", tlo, thi, fixed=True),
            key=f"{case}_theta",
        )
    pair(
        b,
        "straight",
        "Fig. 6.2(c): mean speed over the 50 s",
        "0.8 unit/s (implied: ramp 0 -> 1 at 0.1 unit/s^2, 1 unit/s, ramp to 0 at 50 s)",
        "within 25 %; median seed",
        mean_speed(0.8),
        key="straight_v",
    )
    b.unmeasured(
        "Fig. 6.2(c): w_e negative for the first 5 s, then around zero",
        "5 s",
        "the JSON does not record the command history",
    )

    def span(sc: dict) -> tuple[str, str, str]:
        pts = sc["path"]["points"]
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        ok = within_fraction(max(xs) - min(xs), 30.0) and within_fraction(max(ys) - min(ys), 25.0)
        return (
            f"x in {interval((min(xs), max(xs)))}, y in {interval((min(ys), max(ys)))}",
            verdict(ok),
            "the seed names no polynomial; ours, y = x^2 / 9, is the simplest one that fills these axes "
            "with a 60-s run (scenario description)",
        )

    b.measure(
        "Fig. 6.3(a): extent of the polynomial path (figure axes)",
        "x in [-15, 15], y in [0, 25]",
        ["polynomial"],
        "x and y spans within 25 %",
        span,
        key="poly_span",
    )


def section62(b: Builder) -> None:
    b.section = "§6.2: LCUF-based following (safe speed, recovery, gradient)"
    b.unmeasured(
        "(6.24): the LCU doubles when the speed halves",
        "on average, from many experiments",
        "no JSON of the paper scripts records it",
    )
    b.measure(
        "Fig. 6.7: every gradient arrow of the maximum field points toward the (optimal) path",
        "every arrow; dots = zero gradient",
        ["field"],
        "at least 90 % of the arrows",
        lambda fd: (
            f"{num(100 * fd['figures']['fig6_7']['toward_path_fraction'])} % of "
            f"{fd['figures']['fig6_7']['n_arrows']} arrows",
            verdict(fd["figures"]["fig6_7"]["toward_path_fraction"] >= 0.9),
            "toward the orthogonal projection on the reference path, which is not the field's ridge",
        ),
        key="fig67",
    )
    b.unmeasured(
        "Fig. 6.5, Conditions 6.1-6.2: unique orthogonal projection of the workspace on the path",
        "required for the gradient to lead to the path",
        "`cuf_gym.projection` checks it, but no paper JSON records the result",
        key="fig65",
    )


def section63(b: Builder) -> None:
    b.section = "§6.3: setup (Table 6.1)"

    def table(fo: dict, sc: dict) -> tuple[str, str, str]:
        params = [e["params"] for a, _ in AGENTS for e in fo["cases"]["sim2"][a]]
        bad = sorted({k for p in params for k, v in TABLE61.items() if abs(p[k] - v) > 1e-9})
        robot = sc["robot"]
        bad += [k for k, v in LIMITS.items() if abs(robot[k] - v) > 1e-9]
        lc = max(math.hypot(*p) for p in robot["vertices"])
        bad += [] if abs(lc - 14.32) < 0.005 else ["l_c of the polygon"]
        ours = "all equal" if not bad else "differ: " + ", ".join(bad)
        sim5 = fo["cases"]["sim5"]["setup"]["follower_overrides"]
        extra = (
            f"l_c = the polygon's farthest vertex, {num(lc, 4)} unit; sim 4 uses cu_robot = "
            f"{fo['cases']['sim4']['setup']['cu_robot']}, sim 5 "
            + ", ".join(f"{k} = {v}" for k, v in sim5.items() if k != "V")
            + "; V = 0.7 unit/s (not in the seed, chosen for sim 1's speed); T = 0.5 s is not recorded "
            "in the follower JSON"
        )
        return ours, verdict(not bad), extra

    b.measure(
        "Table 6.1: k1, k2, l_c, B, k1_recov, k2_recov, k3, CU_robot, LCU_min, LCU_max, SF, v and w limits "
        "and accelerations",
        "10, 5, 14.32, 3, 2, 1, 0.33, 0.2, 0.2, 1.0, 1.5, [-1, 1], 0.2, [-1, 1], 0.2",
        ["follower", "general"],
        "equal",
        table,
    )

    for sim, spec in SIMS.items():
        if sim in ("sim4", "sim5"):
            continue

        def start(fo: dict, s: str = sim, want: tuple = spec["start"]) -> tuple[str, str]:
            got = fo["cases"][s]["setup"]["start_pose"]
            return f"({', '.join(num(v) for v in got)})", verdict(
                all(abs(g - w) < 0.01 for g, w in zip(got, want, strict=True))
            )

        b.measure(
            f"Start of {sim} ({spec['what']})",
            f"({', '.join(num(v) for v in spec['start'])})",
            ["follower"],
            "equal to 0.01",
            start,
        )
    b.unmeasured(
        "Figs. 6.9-6.12(b): initial errors (y_e, theta_e) of sims 2-5",
        "y_e about 4-5 unit, theta_e -15 to 5 deg (figure axes)",
        "the JSON does not record the initial errors",
    )

    for sim, spec in SIMS.items():
        b.section = f"§6.3 {sim[:3]} {sim[3:]}: {spec['what']}"
        first_row = len(b.rows)
        pair(
            b,
            sim,
            "Outcome",
            "reaches the path end, no collision",
            "every noise seed",
            outcome,
            key=f"{sim}_out",
        )
        pair(
            b,
            sim,
            "Time to the path end",
            f"{num(spec['time'])} s",
            "times within 1.5x; median seed",
            arrival(spec["time"]),
            key=f"{sim}_time",
        )
        seed_rec = f"{spec['recoveries']}" + (
            f" (at about {', '.join(map(str, spec['starts']))} s)" if spec.get("starts") else ""
        )
        pair(
            b,
            sim,
            "Recoveries",
            seed_rec,
            "counts within +-2; median seed",
            recoveries(spec["recoveries"]),
            key=f"{sim}_rec",
        )
        if spec["first"] is not None:
            pair(
                b,
                sim,
                "First recovery",
                f"t = {num(spec['first'])} s",
                "within 1.5x or +-1 s; median seed",
                first_recovery(spec["first"]),
                key=f"{sim}_first",
                note="a start below LCU_min = 0.2 recovers at t = 0",
            )
        since = f"after t = {num(spec['settle'])} s" if spec["settle"] else "steady state"
        pair(
            b,
            sim,
            f"y_e [unit], {since}",
            f"within {interval(spec['y_e'])}",
            "range inside the seed's widened by 25 %; median seed",
            error_range("y_e_range", spec["y_e"][0], spec["y_e"][1], fixed=False),
            key=f"{sim}_y",
        )
        pair(
            b,
            sim,
            f"theta_e [rad], {since}",
            f"within {interval(spec['theta_e'])}",
            "range inside the seed's widened by 25 %; median seed",
            error_range("theta_e_range", spec["theta_e"][0], spec["theta_e"][1], fixed=False),
            key=f"{sim}_theta",
        )
        if spec["settle"]:
            pair(
                b,
                sim,
                "Time from which both errors stay within the seed's bounds",
                f"{num(spec['settle'])} s",
                "at most 1.5x; median seed",
                settling(spec["settle"]),
                key=f"{sim}_settle",
            )
        extra_rows(b, sim)
        if sim != "sim1":  # the diagnosis covers sims 2-5
            annotate_seed_rows(b, b.rows[first_row:])


def extra_rows(b: Builder, sim: str) -> None:
    """The claims of one simulation beyond the common rows."""
    if sim == "sim1":
        pair(
            b,
            sim,
            "Mean linear speed",
            "almost constant 0.7 unit/s",
            "within 25 %; median seed",
            mean_speed(0.7),
            key="sim1_v",
            note="V = 0.7 was chosen for this",
        )
        pair(
            b,
            sim,
            "Compute time of one control cycle",
            "0.086 s (1 GHz PC)",
            "times within 1.5x",
            lambda eps, _: (
                f"{num(median([e['act_ms_mean'] for e in eps]))} ms (median of the means)",
                verdict(within_factor(median([e["act_ms_mean"] for e in eps]) / 1000, 0.086)),
            ),
            kind="timing",
            note="real time either way (T = 0.5 s)",
        )
    if sim == "sim2":
        b.measure(
            "A conventional follower (6.6 at constant speed) would collide",
            "collides",
            ["follower"],
            "most noise seeds collide",
            lambda fo: (
                _outcome_text(episodes(fo, "sim2", "ConventionalFollower")),
                MATCH
                if majority(sum(e["collided"] for e in episodes(fo, "sim2", "ConventionalFollower")), 5)
                else NOT_REPRODUCED,
            ),
            key="sim2_conv",
        )
    if sim == "sim3":

        def share(eps: Episodes, _: dict) -> tuple[str, str]:
            done = [e for e in eps if e["reached"]]
            if not done:
                return f"never reaches the end ({_outcome_text(eps)})", NOT_REPRODUCED
            s = [e["recovery_time"] / e["time"] for e in done]
            return f"median {num(median(s))}", verdict(within_fraction(median(s), 1 / 3))

        pair(b, sim, "Share of the time in recovery", "almost a third", "within 25 % of 1/3", share)

        def twice(eps: Episodes, fo: dict) -> tuple[str, str]:
            a = eps[0]["agent"]
            t2, t3 = _median_time(episodes(fo, "sim2", a)), _median_time(eps)
            if not (math.isfinite(t2) and math.isfinite(t3)):
                return f"median times sim 3 {num(t3)}, sim 2 {num(t2)}", NOT_REPRODUCED
            return f"{num(t3 / t2)} ({num(t3)} s vs {num(t2)} s)", verdict(within_factor(t3 / t2, 145 / 75))

        pair(
            b,
            sim,
            "Time of sim 3 relative to sim 2",
            "almost twice (145 s vs 75 s)",
            "ratio within 1.5x of 1.93",
            twice,
        )
    if sim == "sim4":

        def longer(eps: Episodes, fo: dict) -> tuple[str, str]:
            a = eps[0]["agent"]
            try:
                d2, d4 = _per_recovery(episodes(fo, "sim2", a)), _per_recovery(eps)
            except ValueError:
                return f"no completed runs with recoveries ({_outcome_text(eps)})", NOT_REPRODUCED
            return f"{num(d4)} s vs {num(d2)} s per recovery (medians)", verdict(d4 >= 1.25 * d2)

        pair(b, sim, "Each recovery takes much longer than in sim 2", "much longer", "at least 1.25x", longer)
    if sim == "sim5":

        def fewer(eps: Episodes, fo: dict) -> tuple[str, str]:
            a = eps[0]["agent"]
            r2 = [e["recoveries"] for e in episodes(fo, "sim2", a) if e["reached"]]
            r5 = [e["recoveries"] for e in eps if e["reached"]]
            if not (r2 and r5):
                return f"no completed runs to compare ({_outcome_text(eps)})", NOT_REPRODUCED
            return f"median {num(median(r5))} vs {num(median(r2))}", verdict(median(r5) < median(r2))

        pair(b, sim, "Fewer recoveries than sim 2", "1 vs 3", "median lower", fewer)


def figures6(b: Builder) -> None:
    b.section = "Figures of chapter 6"
    b.figure("Fig. 6.1: path-following frame and errors", "schematic", [])
    b.figure(
        "Fig. 6.2 (a)-(c): straight path from (y_e, theta_e) = (10, pi/2), 50 s",
        "(a) trajectory converging to the line; (b) y_e from 10 to 0, theta_e from 90 deg; (c) v ramps "
        "to 1 and "
        "back to 0, w_e",
        ["follower_straight.png"],
        ["straight_y", "straight_theta", "straight_v"],
    )
    b.figure(
        "Fig. 6.3 (a)-(c): polynomial path from (10, pi/2), 60 s",
        "(a) robot joins a polynomial in x in [-15, 15], y in [0, 25]; (b) errors; (c) larger w_e than "
        "on the "
        "line",
        ["follower_polynomial.png"],
        ["polynomial_y", "polynomial_theta", "poly_span"],
    )
    b.figure(
        "Fig. 6.4-6.6: recovery process; unique / non-unique projection; ideal gradient field",
        "schematic",
        [],
        ["fig65"],
    )
    b.figure(
        "Fig. 6.7: gradient vector field of the maximum estimated LCUF of Fig. 5.9",
        "arrows toward the path everywhere, dots at zero gradient",
        ["fig6_7_general_gradient.png"],
        ["fig67"],
    )
    descriptions = {
        "sim1": (
            "Fig. 6.8 (a)-(d)",
            "(a) robot every 10 s, left to right, x in [-30, 40], y in [-20, 30]; (b) y_e in "
            "[-0.4, 0.5], theta_e within 2 deg; (c) v about 0.7; (d) estimated LCU 0.2-1.6, above 0.2",
        ),
        "sim2": (
            "Fig. 6.9 (a)-(d)",
            "(a) from near the top wall, 3 recoveries marked; (b) y_e from about 4-5 to 0, "
            "theta_e -15 to 5 deg; (c) v reverses in recoveries; (d) LCU below 0.2 at about 4, 25, 34 s, "
            "a dip at "
            "44 s that does not trigger one",
        ),
        "sim3": (
            "Fig. 6.10 (a)-(d)",
            "(a) backward from near the bottom wall, 2 recoveries (1 s, 65 s), 145 s; "
            "(b) y_e -4 to 1, theta_e -10 to 30 deg; (c) v mostly negative",
        ),
        "sim4": (
            "Fig. 6.11 (a)-(d)",
            "sim 2 with CU_robot = 0.4: 3 longer recoveries, 165 s; y_e within 5, theta_e within 20 deg",
        ),
        "sim5": (
            "Fig. 6.12 (a)-(d)",
            "sim 2 with k2 = 7.5, k2_recov = 1.5: one recovery, 70 s; v in -0.2 to 0.8",
        ),
    }
    for sim, (fig, text) in descriptions.items():
        keys = [f"{sim}_{q}" for q in ("out", "time", "rec", "first", "y", "theta", "settle")]
        b.figure(f"{fig}: {sim[:3]} {sim[3:]}", text, [f"follower_{sim}.png"], keys)


def build(b: Builder) -> None:
    """All rows of chapter 6."""
    section61(b)
    section62(b)
    section63(b)
    figures6(b)
