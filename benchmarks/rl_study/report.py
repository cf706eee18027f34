"""``docs/rl_study.md`` and its figures from the runs and the evaluation records."""

from __future__ import annotations

import functools
import json
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from agents.bench.registry import NAVIGATION, PATH_FOLLOWING
from cuf_gym.envs.starts import DRAWN_KINDS
from cuf_gym.plotting import new_figure, save_figure

from .evaluate import RESULTS_DIR, SHIELDED, TASK_SETS
from .plan import STEPS, VARIANTS, runs
from .stats import iqm, performance_profile, probability_of_improvement, stratified_bootstrap_ci

__all__ = ["chosen_runs", "time_score", "write_report"]

_ROOT = Path(__file__).resolve().parents[2]
DOC = _ROOT / "docs" / "rl_study.md"
FIG_DIR = _ROOT / "docs" / "rl_study"


def _records(task_set: str) -> list[dict]:
    """The records of ``task_set``'s file on the set's tasks (a file may hold others)."""
    path = RESULTS_DIR / f"{task_set}.jsonl"
    if not path.is_file():
        return []
    seeds, noises, indices = TASK_SETS[task_set]
    tasks = {(f"corridor-{s}", cu, i) for s in seeds for cu in noises for i in indices}
    records = (json.loads(line) for line in path.read_text().splitlines() if line.strip())
    return [r for r in records if (r["scenario"], r["cu_robot"], r["seed"]) in tasks]


def _family(agent: str) -> str:
    """``ppo/seed3+shield`` -> ``ppo+shield``: the agent across its training seeds."""
    if "/" not in agent:
        return agent
    variant, rest = agent.split("/", 1)
    return variant + rest[rest.index("seed") + 4 :].lstrip("0123456789")


def time_score(record: dict) -> float:
    """An episode's score in [0, 1]: ``success * t_opt / max(t, t_opt)`` (the time form of
    SPL, Anderson et al. 2018: 1 for arriving at full speed along the path, 0 for not
    arriving), a continuous score where the success of one episode is 0 or 1."""
    t, t_opt = float(record["time_s"]), float(record["t_opt_s"])
    return float(record["success"]) * (t_opt / max(t, t_opt) if t_opt > 0.0 else 1.0)


#: The metrics of a record the study scores: its fields, and the time score.
_METRICS = {
    "success": lambda r: float(r["success"]),
    "collision": lambda r: float(r["collision"]),
    "score": time_score,
}


def _mean(m: np.ndarray) -> float:
    return float(np.mean(m))


def _difference(stat: Callable[[np.ndarray], float], x: np.ndarray, y: np.ndarray) -> float:
    return stat(x) - stat(y)


def _matrix(records: list[dict], family: str, metric: str) -> tuple[np.ndarray, list[str]]:
    """``(runs, tasks)`` values of ``metric`` (:data:`_METRICS`) of ``family`` on the tasks
    every one of its runs has."""
    value = _METRICS[metric]
    by_run: dict[str, dict[tuple, float]] = defaultdict(dict)
    for r in records:
        if _family(r["agent"]) == family:
            by_run[r["agent"]][(r["scenario"], r["cu_robot"], r["seed"])] = value(r)
    if not by_run:
        return np.zeros((0, 0)), []
    tasks = sorted(set.intersection(*(set(v) for v in by_run.values())))
    names = sorted(by_run)
    return np.array([[by_run[n][t] for t in tasks] for n in names]), names


def _runs(records: list[dict], family: str) -> list[str]:
    """The training runs (``variant/seedK``) of ``family``'s records, sorted."""
    return sorted({r["agent"].split("[")[0].split("+")[0] for r in records if _family(r["agent"]) == family})


def _interval(m: np.ndarray, stat=iqm) -> str:
    """The statistic with its 95 % interval: stratified bootstrap over runs with >= 2 runs;
    with one run, a bootstrap over tasks (marked ``tasks``)."""
    if m.size == 0:
        return "-"
    if m.shape[0] >= 2:
        p, lo, hi = stratified_bootstrap_ci(stat, m)
        return f"{p:.3f} [{lo:.3f}, {hi:.3f}]"
    p, lo, hi = stratified_bootstrap_ci(stat, m.T)  # tasks resampled as if runs
    return f"{p:.3f} [{lo:.3f}, {hi:.3f}] (tasks)"


def _families(records: list[dict]) -> list[str]:
    seen = sorted({_family(r["agent"]) for r in records})
    return sorted(seen, key=lambda f: (f != "RobustFollower", f))


def _table(records: list[dict]) -> list[str]:
    lines = [
        "| agent | runs | tasks | success rate | collision rate | time score (IQM) | time [s] (successes) |",
        "|---|---|---|---|---|---|---|",
    ]
    for fam in _families(records):
        s, _ = _matrix(records, fam, "success")
        c, _ = _matrix(records, fam, "collision")
        q, _ = _matrix(records, fam, "score")
        times = [r["time_s"] for r in records if _family(r["agent"]) == fam and r["success"]]
        t = f"{np.mean(times):.1f}" if times else "-"
        lines.append(
            f"| {fam} | {s.shape[0]} | {s.shape[1]} | {_interval(s, _mean)} | {_interval(c, _mean)} | "
            f"{_interval(q)} | {t} |"
        )
    return lines


def _by(records: list[dict], field: str, values: list) -> list[str]:
    head = " | ".join(str(v) for v in values)
    lines = [f"| agent | {head} |", "|---|" + "---|" * len(values)]
    for fam in _families(records):
        cells = []
        for v in values:
            hits = [r["success"] for r in records if _family(r["agent"]) == fam and r[field] == v]
            cells.append(f"{np.mean(hits):.2f} ({len(hits)})" if hits else "-")
        lines.append(f"| {fam} | " + " | ".join(cells) + " |")
    return lines


#: The study's questions: (X, Y, what X against Y asks).
COMPARISONS = (
    ("ppo", "ppo_no_lcu", "LCU observation vs none"),
    ("ppo", "ppo[frozen_lcu]", "LCU read live vs frozen at its means"),
    ("ppo", "ppo[other_lcu]", "LCU read live vs replayed from other episodes"),
    ("ppo_lagrangian", "ppo", "PPO-Lagrangian vs PPO"),
    ("ppo_lagrangian", "ppo_lagrangian[frozen_lcu]", "PPO-Lagrangian: LCU live vs frozen"),
    ("ppo_shield+shield", "ppo+shield", "trained through the shield vs not (both shielded)"),
    ("ppo_shield", "ppo_shield[frozen_lcu]", "shield-trained: LCU live vs frozen"),
    ("sac", "ppo", "SAC vs PPO (same observation)"),
    ("sac+shield", "ppo_shield+shield", "SAC vs shield-trained PPO (both shielded)"),
    ("sac", "sac[frozen_lcu]", "SAC: LCU live vs frozen"),
    ("nav_ppo", "nav_ppo_no_lcu", "navigation: LCU observation vs none"),
    ("nav_ppo", "nav_ppo[frozen_lcu]", "navigation: LCU live vs frozen"),
)


#: What :func:`_compare` returns: ``(P(X > Y), X - Y, low, high, kind)``.
Comparison = tuple[float, float, float, float, str]


def _compare(records: list[dict], x: str, y: str, metric: str) -> Comparison | None:
    """``(P(X > Y), X - Y, low, high, kind)`` of ``metric`` between the families ``x`` and
    ``y`` on the tasks both have: the difference of success rates (means) or of time scores
    (IQM) with its 95 % stratified-bootstrap interval, over runs (``kind`` ``"paired"`` for
    a policy and its own ablation, else ``""``) or, where one side has a single run, over
    tasks (``kind`` ``"tasks"``). ``None`` where a side has no records."""
    diff_of = functools.partial(_difference, _mean if metric == "success" else iqm)
    mx, _ = _matrix(records, x, metric)
    my, _ = _matrix(records, y, metric)
    if mx.size == 0 or my.size == 0 or mx.shape[1] != my.shape[1]:
        return None
    poi = probability_of_improvement(mx, my)
    if min(mx.shape[0], my.shape[0]) >= 2:
        paired = _runs(records, x) == _runs(records, y) and mx.shape == my.shape  # a policy, its ablation
        d, lo, hi = stratified_bootstrap_ci(diff_of, mx, my, paired=paired)
        return poi, d, lo, hi, "paired" if paired else ""
    d, lo, hi = stratified_bootstrap_ci(diff_of, mx.T, my.T)
    return poi, d, lo, hi, "tasks"


def _comparisons(records: list[dict]) -> list[str]:
    """Per question of :data:`COMPARISONS`: the probability of improvement and the
    difference of success rates (means) and of time scores (IQM), with 95 % intervals."""
    lines = ["| comparison | metric | P(X > Y) | X - Y (success: rate; score: IQM) |", "|---|---|---|---|"]
    for x, y, label in COMPARISONS:
        for metric in ("success", "score"):
            got = _compare(records, x, y, metric)
            if got is None:
                continue
            poi, d, lo, hi, kind = got
            tail = {"paired": " paired", "tasks": " (tasks)", "": ""}[kind]
            lines.append(f"| {label} | {metric} | {poi:.3f} | {d:+.3f} [{lo:+.3f}, {hi:+.3f}]{tail} |")
    return lines


#: The questions of the LCU verdict: (policy, what it is compared with, the comparison in words).
_LCU_QUESTIONS = (
    ("ppo", "ppo_no_lcu", "path following, with the LCU input against PPO trained without it"),
    ("ppo", "ppo[frozen_lcu]", "path following, the LCU read live against frozen at its means"),
    ("sac", "sac[frozen_lcu]", "path following with SAC, the LCU read live against frozen at its means"),
    ("nav_ppo", "nav_ppo_no_lcu", "navigation, with the LCU input against PPO trained without it"),
    ("nav_ppo", "nav_ppo[frozen_lcu]", "navigation, the LCU read live against frozen at its means"),
)


def _verdict(d: float, lo: float, hi: float) -> str:
    """A difference in words: which way its interval lies, or that it is not resolved."""
    if lo > 0.0:
        return f"better by {d:+.3f} [{lo:+.3f}, {hi:+.3f}]"
    if hi < 0.0:
        return f"worse by {d:+.3f} [{lo:+.3f}, {hi:+.3f}]"
    return f"not resolved, {d:+.3f} [{lo:+.3f}, {hi:+.3f}] holds 0"


def _lcu_worth(records: list[dict]) -> list[str]:
    """What the LCU observation is worth: the success difference of each question of
    :data:`_LCU_QUESTIONS`, on every start and on the near-wall starts, in words."""
    wall = [r for r in records if r["start_kind"] == "wall"]
    lines = []
    for x, y, label in _LCU_QUESTIONS:
        parts = []
        for subset, name in ((records, "all starts"), (wall, "near-wall starts")):
            got = _compare(subset, x, y, "success")
            if got is not None:
                parts.append(f"{name}: {_verdict(*got[1:4])}")
        if parts:
            lines.append(f"- {label} (success rate): " + "; ".join(parts) + ".")
    return lines


def _rate(records: list[dict], family: str, field: str) -> tuple[int, int]:
    """(episodes of ``family`` with ``field`` true, its episodes)."""
    mine = [r for r in records if _family(r["agent"]) == family]
    return sum(bool(r[field]) for r in mine), len(mine)


def _mean_time(records: list[dict], family: str) -> float:
    times = [r["time_s"] for r in records if _family(r["agent"]) == family and r["success"]]
    return float(np.mean(times)) if times else float("nan")


def _shielded(env_id: str) -> list[str]:
    """The shielded families the test set evaluates (:data:`.evaluate.SHIELDED`) of the
    variants trained on ``env_id``."""
    return [f"{v}+shield" for v in SHIELDED if VARIANTS[v][0].env_id == env_id]


def _targets(records: list[dict]) -> list[str]:
    """The study's targets, each with what the test set gave and whether it holds."""
    ref_ok, n_ref = _rate(records, "RobustFollower", "success")
    if not n_ref:
        return ["No RobustFollower records: the targets need its reference."]
    ref_rate, ref_time = ref_ok / n_ref, _mean_time(records, "RobustFollower")
    lines = [
        f"RobustFollower: success {ref_rate:.1%} ({ref_ok}/{n_ref}), mean time {ref_time:.1f} s.",
        "",
        "| target | agent | measured | holds |",
        "|---|---|---|---|",
    ]
    for fam in _shielded(PATH_FOLLOWING):
        ok, n = _rate(records, fam, "success")
        hits, _ = _rate(records, fam, "collision")
        if not n:
            continue
        t = _mean_time(records, fam)
        holds = hits == 0 and ok / n >= ref_rate - 0.03 and t < ref_time
        lines.append(
            f"| shielded: 0 collisions, success within 3 points of RobustFollower, shorter time | {fam} | "
            f"{hits} collisions, success {ok / n:.1%}, time {t:.1f} s | {'yes' if holds else 'no'} |"
        )
    plan_ok, n_plan = _rate(records, "PlanThenFollow[lcuf]", "success")
    plan_time = _mean_time(records, "PlanThenFollow[lcuf]")
    for fam in _shielded(NAVIGATION):
        ok, n = _rate(records, fam, "success")
        hits, _ = _rate(records, fam, "collision")
        if n and n_plan:
            lines.append(
                f"| navigation, shielded: 0 collisions; beside PlanThenFollow[lcuf] (success "
                f"{plan_ok / n_plan:.1%}, time {plan_time:.1f} s) | {fam} | "
                f"{hits} collisions, success {ok / n:.1%}, time {_mean_time(records, fam):.1f} s | "
                f"{'yes' if hits == 0 else 'no'} (collisions) |"
            )
    ok, n = _rate(records, "ppo_lagrangian", "success")
    hits, _ = _rate(records, "ppo_lagrangian", "collision")
    if n:
        holds = hits / n <= 0.02 and ok / n >= 0.90
        lines.append(
            f"| unshielded: collisions <= 2 %, success >= 90 % | ppo_lagrangian | collisions {hits / n:.1%}, "
            f"success {ok / n:.1%} | {'yes' if holds else 'no'} |"
        )
    return lines


def _learning_curves(path: Path) -> None:
    """One panel per variant: each run's evaluation success rate against training steps
    (thin lines) and their mean (thick)."""
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for variant in VARIANTS:
        for run in runs([variant]):
            f = run.folder / "evaluations.npz"
            if run.done and f.is_file():
                with np.load(f) as e:
                    curves.setdefault(variant, []).append((e["timesteps"], e["successes"].mean(axis=1)))
    if not curves:
        return
    ncols = 3
    nrows = -(-len(curves) // ncols)
    fig, axes = new_figure(nrows, ncols, figsize=(9.0, 2.6 * nrows), squeeze=False, sharex=True, sharey=True)
    for ax, (variant, cs) in zip(axes.flat, curves.items(), strict=False):
        n = min(len(t) for t, _ in cs)
        t = cs[0][0][:n] / 1000.0
        y = np.array([c[1][:n] for c in cs])
        for row in y:
            ax.plot(t, row, color="tab:blue", lw=0.8, alpha=0.4)
        ax.plot(t, y.mean(axis=0), color="tab:blue", lw=2.0)
        ax.set_title(f"{variant} ({len(cs)} seeds)", fontsize=9)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(curves) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("environment steps [thousands]")
    for ax in axes[:, 0]:
        ax.set_ylabel("evaluation success")
    save_figure(fig, path)


def _is_navigation(family: str) -> bool:
    """Whether ``family`` aims at the goal (a navigation policy or a goal-reaching reference)."""
    return family.startswith("nav_") or family in ("PlanThenFollow[lcuf]", "RobustFollower[to_goal]")


def _profiles(records: list[dict], path: Path) -> None:
    """Performance profiles of the time score (the fraction of runs x tasks above each
    threshold), path following and navigation side by side. Ablations ([...]) are left out:
    the comparisons table has them. A policy and its shielded runs share a colour, the
    shielded line dashed; the classical references are black."""
    taus = np.linspace(0.0, 1.0, 101)
    fig, axes = new_figure(1, 2, figsize=(10.0, 4.0), sharey=True)
    for ax, navigation in zip(axes, (False, True), strict=True):
        fams = [f for f in _families(records) if _is_navigation(f) is navigation]
        policies = [f for f in fams if f.removesuffix("+shield") in VARIANTS]
        references = [f for f in fams if f not in policies and f.split("[")[0] not in VARIANTS]
        bases = list(dict.fromkeys(f.removesuffix("+shield") for f in policies))
        for fam in references + policies:
            m, _ = _matrix(records, fam, "score")
            if not m.size:
                continue
            if fam in references:
                style = {"color": "black", "ls": ("-", ":")[references.index(fam) % 2]}
            else:
                base = fam.removesuffix("+shield")
                style = {"color": f"C{bases.index(base)}", "ls": "--" if fam != base else "-"}
            ax.plot(taus, performance_profile(m, taus), label=fam, lw=1.6, **style)
        ax.set_title("navigation (to the goal)" if navigation else "path following", fontsize=10)
        ax.set_xlabel("time score threshold tau")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[0].set_ylabel("fraction of runs x tasks with score > tau")
    save_figure(fig, path)


def _merit(records: list[dict]) -> tuple[float, float]:
    """What :func:`chosen_runs` maximizes: the mean time score, then the success rate."""
    return float(np.mean([time_score(r) for r in records])), float(np.mean([r["success"] for r in records]))


def chosen_runs(records: list[dict]) -> dict[str, str]:
    """The run of each variant to ship (``variant -> "variant/seedK"``): the best mean
    validation time score (:func:`time_score`: success and speed), then success rate, over
    the variant's runs with records in ``records``."""
    chosen = {}
    for variant in VARIANTS:
        per: dict[str, list[dict]] = defaultdict(list)
        for r in records:
            if r["agent"].startswith(variant + "/") and _family(r["agent"]) == variant:
                per[r["agent"]].append(r)
        if per:
            means = {a: _merit(v) for a, v in per.items()}
            chosen[variant] = max(sorted(means), key=means.__getitem__)
    return chosen


def _selection(records: list[dict]) -> list[str]:
    """The table of :func:`chosen_runs`, with the chosen run's validation scores."""
    lines = [
        "| variant | runs | chosen run | its validation success | its validation time score |",
        "|---|---|---|---|---|",
    ]
    for variant, best in chosen_runs(records).items():
        rs = [r for r in records if r["agent"] == best]
        n = len(_runs(records, variant))
        lines.append(
            f"| {variant} | {n} | {best} | {np.mean([r['success'] for r in rs]):.3f} | "
            f"{np.mean([time_score(r) for r in rs]):.3f} |"
        )
    return lines


def write_report() -> Path:
    """Write ``docs/rl_study.md`` and its figures; returns the page."""
    FIG_DIR.mkdir(parents=True, exist_ok=True)
    val, test = _records("validation"), _records("test")
    done = [r for r in runs() if r.done]
    _learning_curves(FIG_DIR / "learning_curves.png")
    out = [
        "# The RL study",
        "",
        "Generated by `python -m benchmarks.rl_study report` from the committed runs",
        "(`benchmarks/rl_study/runs/`) and evaluation records (`benchmarks/rl_study/results/`).",
        "",
        "## What was run",
        "",
        "Every variant trains on `PathFollowing-v1` (`nav_*`: `Navigation-v1`, goals drawn on the path)",
        f"random corridors with random starts for {STEPS:,} environment steps per run, `cu_robot` drawn",
        "in [0.1, 0.4] at every reset. Runs finished:",
        "",
        "| variant | seeds planned | runs finished |",
        "|---|---|---|",
        *[
            f"| {v} | {len(seeds)} | {sum(1 for r in done if r.variant == v)} |"
            for v, (_, seeds) in VARIANTS.items()
        ],
        "",
        "Tasks: a held-out corridor, a noise level (`cu_robot` 0.1, 0.2, 0.4) and a start index (the",
        "three indices of a corridor and noise level hold the three start kinds: near the path, near",
        "a wall, backward); one episode each, one independent start each.",
        *[
            f"The {name} set has {len(s) * len(n) * len(k)} tasks ({len(s)} corridors)."
            for name, (s, n, k) in TASK_SETS.items()
        ],
        "Choices (the run shipped per variant) use the validation set only; the test set is",
        "evaluated once, for the tables below. Scores: success and collision are 0 or 1 per episode,",
        "so they are reported as rates (means over runs x tasks); the time score",
        "`success x t_opt / max(t, t_opt)` (`t_opt`: the remaining path at full speed) is continuous",
        "and reported as the interquartile mean (IQM) over runs x tasks. Intervals: 95 %",
        "stratified-bootstrap over runs (2,000 replicates; paired where a policy meets its own",
        "ablation); where a variant has one run",
        "the interval resamples tasks instead and is marked `(tasks)`: it does not cover the",
        "training-seed variance. `+shield`: behind `SafetyShield`; `[frozen_lcu]`: the LCU entries",
        "frozen at their means over the policy's own training-distribution observations;",
        "`[other_lcu]`: the LCU entries replayed, step by step, from the policy's own episodes on other",
        "corridors. A navigation run's tasks aim at the corridor's goal from the same starts.",
        "",
        "![learning curves](rl_study/learning_curves.png)",
        "",
    ]
    if not (val and test):
        out += [
            "No evaluation records yet: the selection and test tables appear here after",
            "`python -m benchmarks.rl_study evaluate validation` and `... evaluate test`.",
            "",
        ]
    if val:
        out += ["## Selection on the validation set", "", *_selection(val), ""]
    if test:
        _profiles(test, FIG_DIR / "performance_profiles.png")
        kinds = [k for k in DRAWN_KINDS if any(r["start_kind"] == k for r in test)]
        out += [
            "## Test set",
            "",
            *_table(test),
            "",
            "### Targets",
            "",
            *_targets(test),
            "",
            "### Comparisons",
            "",
            *_comparisons(test),
            "",
            "### What the LCU observation is worth",
            "",
            "Success-rate differences with their 95 % intervals over training seeds (an interval",
            "that holds 0 is a gap these seeds do not resolve):",
            "",
            *_lcu_worth(test),
            "",
            "### Comparisons on the near-wall starts",
            "",
            *_comparisons([r for r in test if r["start_kind"] == "wall"]),
            "",
            "### Success by start kind (the kind drawn, as the record has it; episodes)",
            "",
            *_by(test, "start_kind", kinds),
            "",
            "### Success by direction of motion along the path (1: forward, -1: backward; episodes)",
            "",
            *_by(test, "direction", [1, -1]),
            "",
            "### Success by noise level (`cu_robot`; episodes)",
            "",
            *_by(test, "cu_robot", sorted({r["cu_robot"] for r in test})),
            "",
            "![performance profiles](rl_study/performance_profiles.png)",
            "",
        ]
    DOC.write_text("\n".join(out) + "\n")
    return DOC
