"""Speed of the estimated LCU field on ``general``.

Run::

    python -m benchmarks.perf_field [--batch 1000000] [--seed 0]

Prints the batched throughput of ``LCUField`` (configurations per second, one core), the
median time of one single-pose query, of ``features`` (the environments' fused call) and
of ``max_over_theta``, and the speed-up over ``exact_lcu`` measured in the same run.
Targets: >= 500,000 configurations/s batched, <= 50 us per single query.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from benchmarks._common import free_configurations, median_time, save_results
from cuf_gym import scenarios
from cuf_gym.lcu import LCUField, exact_lcu


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    sc = scenarios.load("general")
    rng = np.random.default_rng(args.seed)
    field = LCUField(sc.robot, sc.workspace)
    xmin, ymin, xmax, ymax = sc.workspace.bounds
    batch = rng.uniform([xmin, ymin, -np.pi], [xmax, ymax, np.pi], (args.batch, 3))
    field(batch[:10])  # compile
    t0 = time.perf_counter()
    field(batch)
    batched = time.perf_counter() - t0
    free = free_configurations(sc, 300, rng)
    q = free[0]
    single = median_time(lambda: field(q), 2000)
    features = median_time(lambda: field.features(q), 2000)
    max_theta = median_time(lambda: field.max_over_theta(q[:2]), 500)
    exact_lcu(sc.robot, sc.workspace, free[:2])  # compile
    exact_times = []
    for p in free:
        t0 = time.perf_counter()
        exact_lcu(sc.robot, sc.workspace, p)
        exact_times.append(time.perf_counter() - t0)
    exact = float(np.median(exact_times))
    results = {
        "segments": len(sc.workspace),
        "batched_configs_per_s": args.batch / batched,
        "single_query_us": 1e6 * single,
        "features_us": 1e6 * features,
        "max_over_theta_us": 1e6 * max_theta,
        "exact_lcu_single_us": 1e6 * exact,
        "speedup_single_vs_exact": exact / single,
        "speedup_batched_vs_exact": exact * args.batch / batched,
    }
    print(f"general ({results['segments']} segments), one core")
    print(f"batched: {results['batched_configs_per_s']:,.0f} configurations/s (target >= 500,000)")
    print(f"single query: {results['single_query_us']:.1f} us (target <= 50 us)")
    print(f"features (fwd+bwd LCU, gradient, max over theta): {results['features_us']:.1f} us")
    print(f"max_over_theta: {results['max_over_theta_us']:.1f} us")
    print(
        f"exact_lcu single query: {results['exact_lcu_single_us']:.1f} us -> estimate is "
        f"{results['speedup_single_vs_exact']:.0f}x faster per call, "
        f"{results['speedup_batched_vs_exact']:.0f}x per configuration batched"
    )
    print("saved", save_results("perf_field", results))
    return results


if __name__ == "__main__":
    main()
