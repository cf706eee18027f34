"""Time of one exact LCU / CCU query on ``general``.

Run::

    python -m benchmarks.perf_lcu [--n 400] [--seed 0]

Prints the median time of one ``exact_lcu`` query (forward, ``V = 1``, ``T = 0.5``) over
random free configurations of the ``general`` scenario, on one core, and the same for
``exact_ccu`` with random nominal wheel speeds. Target: <= 2 ms per query.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks._common import free_configurations, save_results
from cuf_gym import scenarios
from cuf_gym.lcu import exact_ccu, exact_lcu


def per_query_times(fn, qs: np.ndarray) -> np.ndarray:
    """Wall time [s] of ``fn(q)`` for each configuration, one query at a time."""
    out = np.empty(len(qs))
    for i, q in enumerate(qs):
        t0 = time.perf_counter()
        fn(i, q)
        out[i] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=400, help="configurations")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    sc = scenarios.load("general")
    rng = np.random.default_rng(args.seed)
    qs = free_configurations(sc, args.n, rng)
    wheels = rng.uniform(-1.0, 1.0, (args.n, 2))
    exact_lcu(sc.robot, sc.workspace, qs[:2])  # compile
    exact_ccu(sc.robot, sc.workspace, qs[:2], 1.0, 0.5)
    lcu_values = exact_lcu(sc.robot, sc.workspace, qs)
    t_lcu = per_query_times(lambda i, q: exact_lcu(sc.robot, sc.workspace, q), qs)
    t_ccu = per_query_times(lambda i, q: exact_ccu(sc.robot, sc.workspace, q, *wheels[i]), qs)
    results = {
        "n": args.n,
        "exact_lcu_median_ms": 1e3 * float(np.median(t_lcu)),
        "exact_lcu_p90_ms": 1e3 * float(np.percentile(t_lcu, 90)),
        "exact_ccu_median_ms": 1e3 * float(np.median(t_ccu)),
        "exact_ccu_p90_ms": 1e3 * float(np.percentile(t_ccu, 90)),
        "share_at_u_max": float(np.mean(lcu_values >= 10.0)),
        "target_ms": 2.0,
    }
    print(f"general: {args.n} random free configurations, one core")
    print(
        f"exact_lcu: median {results['exact_lcu_median_ms']:.3f} ms, p90 {results['exact_lcu_p90_ms']:.3f} ms"
        f" ({100 * results['share_at_u_max']:.0f} % of configurations at the u_max cap)"
    )
    print(
        f"exact_ccu: median {results['exact_ccu_median_ms']:.3f} ms, p90 {results['exact_ccu_p90_ms']:.3f} ms"
    )
    worst = max(results["exact_lcu_median_ms"], results["exact_ccu_median_ms"])
    print(f"target <= 2 ms: {'met' if worst <= 2 else 'MISSED'}")
    print("saved", save_results("perf_lcu", results))
    return results


if __name__ == "__main__":
    main()
