"""Accuracy of the estimated LCU field against the exact LCU.

Run::

    python -m benchmarks.field_accuracy [--n 2000] [--seed 0]

(a) The ``general`` reference path sampled every period (0.5 unit of arc length, heading
along the path), forward motion. (b) ``--n`` random free configurations, drawn in equal
shares from every shipped scenario and from ``random_corridor`` workspaces whose seeds
(10_000 + i) were never used while choosing the template grid, forward and backward
motion alternating; only configurations whose exact LCU lies in ``[0.05, u_max)`` count.
Prints mean and 95th-percentile relative error, the share of over-estimates and the worst
over-estimate, for linear interpolation and for the conservative option.
Targets: mean <= 3 %, 95th percentile <= 10 %.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchmarks._common import free_configurations, save_results
from cuf_gym import scenarios
from cuf_gym.lcu import LCUField, exact_lcu

LOW = 0.05


def error_stats(est: np.ndarray, ex: np.ndarray, u_max: float) -> dict:
    """Relative-error statistics over configurations with exact LCU in ``[LOW, u_max)``."""
    mask = (ex >= LOW) & (ex < u_max)
    rel = (est[mask] - ex[mask]) / ex[mask]
    over = rel > 1e-3
    return {
        "count": int(mask.sum()),
        "mean_rel_error": float(np.mean(np.abs(rel))),
        "p95_rel_error": float(np.percentile(np.abs(rel), 95)),
        "over_share": float(np.mean(over)),
        "worst_over_rel": float(rel.max()) if rel.size else 0.0,
        "worst_over_abs": float((est[mask] - ex[mask]).max()) if rel.size else 0.0,
    }


def report(label: str, stats: dict) -> None:
    print(
        f"  {label:<13} n={stats['count']:5d}  mean {100 * stats['mean_rel_error']:5.2f} %  "
        f"p95 {100 * stats['p95_rel_error']:5.2f} %  over-estimates {100 * stats['over_share']:4.1f} %  "
        f"worst over +{100 * stats['worst_over_rel']:.1f} % (+{stats['worst_over_abs']:.3f})"
    )


def sources(n_corridors: int) -> list[scenarios.Scenario]:
    shipped = [scenarios.load(name) for name in scenarios.names()]
    return shipped + [scenarios.random_corridor(10_000 + i) for i in range(n_corridors)]


def sample_counted(sc, n: int, rng: np.random.Generator, u_max: float):
    """``n`` configurations of ``sc`` with exact LCU in ``[LOW, u_max)``, their direction
    (+1/-1 alternating) and exact values."""
    qs, dirs, values = [], [], []
    have = 0
    while have < n:
        q = free_configurations(sc, 4 * n, rng)
        d = np.where(np.arange(len(q)) % 2 == 0, 1, -1)
        ex = np.empty(len(q))
        for sign in (1, -1):
            sel = d == sign
            ex[sel] = exact_lcu(sc.robot, sc.workspace, q[sel], float(sign), parallel=True)
        keep = (ex >= LOW) & (ex < u_max)
        qs.append(q[keep])
        dirs.append(d[keep])
        values.append(ex[keep])
        have += int(keep.sum())
    return np.concatenate(qs)[:n], np.concatenate(dirs)[:n], np.concatenate(values)[:n]


def estimate(field: LCUField, q: np.ndarray, d: np.ndarray) -> np.ndarray:
    out = np.empty(len(q))
    for sign in (1, -1):
        out[d == sign] = field(q[d == sign], direction=sign)
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="random configurations in (b)")
    parser.add_argument("--corridors", type=int, default=4, help="random corridors in (b)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    results: dict = {}

    sc = scenarios.load("general")
    path_q = sc.path.sample_every(0.5)
    ex = exact_lcu(sc.robot, sc.workspace, path_q, parallel=True)
    print(f"(a) general reference path, {len(path_q)} poses every 0.5 unit, forward")
    for conservative in (False, True):
        field = LCUField(sc.robot, sc.workspace, conservative=conservative)
        label = "conservative" if conservative else "interpolated"
        results[f"path_{label}"] = error_stats(field(path_q), ex, field.u_max)
        report(label, results[f"path_{label}"])

    rng = np.random.default_rng(args.seed)
    srcs = sources(args.corridors)
    share = int(np.ceil(args.n / len(srcs)))
    print(
        f"(b) {share * len(srcs)} random configurations with exact LCU in [{LOW}, u_max), "
        f"{share} from each of {len(srcs)} workspaces"
    )
    per_mode: dict[str, list] = {"interpolated": [], "conservative": []}
    for src in srcs:
        q, d, ex = sample_counted(src, share, rng, 10.0)
        for conservative in (False, True):
            label = "conservative" if conservative else "interpolated"
            est = estimate(LCUField(src.robot, src.workspace, conservative=conservative), q, d)
            per_mode[label].append((est, ex))
            results.setdefault(f"sources_{label}", {})[src.name] = error_stats(est, ex, 10.0)
    for label, pairs in per_mode.items():
        est = np.concatenate([p[0] for p in pairs])
        ex = np.concatenate([p[1] for p in pairs])
        results[f"random_{label}"] = error_stats(est, ex, 10.0)
        report(label, results[f"random_{label}"])
    print("  per workspace (interpolated):")
    for name, stats in results["sources_interpolated"].items():
        report(name, stats)
    ok = all(
        results[k]["mean_rel_error"] <= 0.03 and results[k]["p95_rel_error"] <= 0.10
        for k in ("path_interpolated", "random_interpolated")
    )
    print(f"targets (mean <= 3 %, p95 <= 10 %): {'met' if ok else 'MISSED'}")
    print("saved", save_results("field_accuracy", results))
    return results


if __name__ == "__main__":
    main()
