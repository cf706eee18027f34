"""Episodes per second of a small fixed benchmark sweep, local backend against Ray, 1
against 2 workers.

Run (from the repository root; the Ray rows need the ``distributed`` extra)::

    python -m benchmarks.perf_sweep [--seeds 3] [--workers 1 2] [--backends local ray]

The sweep: ``ConventionalFollower`` and ``RegulatedPurePursuit`` on ``passage90`` and the
held-out corridor ``corridor-2147483648`` at ``cu_robot`` 0.2 and 0.4, ``--seeds`` seeds
(3: 24 episodes), the exact LCU at every pose. Each backend and worker count runs the
whole sweep into a fresh folder with :func:`agents.bench.runner.run`, timed from call
to return: that includes starting the workers (local: ``spawn`` processes that import
the package and load Numba's cached kernels; 1 worker runs in this process, whose
imports are already done, but it loads the kernels too; Ray: its workers do the same on
their first task). Ray's figures leave out ``ray.init`` of the local instance
(``num_cpus`` = workers, started and stopped around each run), printed apart. ``work``
is the sum of the episodes' own wall times (``wall_s``) per worker: the time the sweep
would take without the start-up; the difference is the fixed cost that a longer sweep
spreads over more episodes. Results in ``benchmarks/results/perf_sweep.json``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from agents.bench.config import FIRST_HELD_OUT_SEED, BenchConfig
from agents.bench.runner import run
from benchmarks._common import save_results


def sweep(seeds: int) -> BenchConfig:
    """The fixed sweep (2 agents x 2 scenarios x 2 noise levels x ``seeds``)."""
    return BenchConfig(
        agents=("ConventionalFollower", "RegulatedPurePursuit"),
        maps=("passage90",),
        corridor_seeds=(FIRST_HELD_OUT_SEED,),
        cu_robots=(0.2, 0.4),
        seeds=seeds,
    )


def measure(config: BenchConfig, backend: str, workers: int, out: Path) -> dict:
    """One run of ``config``: wall time, episodes/s, and the start-up-free work time."""
    init_s = None
    if backend == "ray":
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=workers, include_dashboard=False, logging_level="warning")
        init_s = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        res = run(config, out, workers=workers, backend=backend, progress=False)
        wall = time.perf_counter() - t0
    finally:
        if backend == "ray":
            ray.shutdown()
    if res.errors:
        raise RuntimeError(f"{backend} x{workers}: {len(res.errors)} episodes raised: {res.errors[0].error}")
    work = sum(r["wall_s"] for r in res.records) / workers
    return {
        "backend": backend,
        "workers": workers,
        "episodes": res.ran,
        "wall_s": wall,
        "episodes_per_s": res.ran / wall,
        "work_s": work,
        "episodes_per_s_without_startup": res.ran / work,
        "ray_init_s": init_s,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="seeds per cell (3: 24 episodes)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--backends", nargs="+", choices=("local", "ray"), default=["local", "ray"])
    args = parser.parse_args(argv)
    config = sweep(args.seeds)
    print(
        f"{config.n_episodes} episodes ({', '.join(config.agents)}; {', '.join(config.scenarios)}); "
        f"{os.cpu_count()} CPUs, 1-min load average {os.getloadavg()[0]:.1f}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for backend in args.backends:
            for workers in args.workers:
                row = measure(config, backend, workers, Path(tmp) / f"{backend}-{workers}")
                rows.append(row)
                init = f"; ray.init {row['ray_init_s']:.1f} s apart" if row["ray_init_s"] is not None else ""
                print(
                    f"{backend:<5} {workers} worker{'s' if workers > 1 else ' '}: "
                    f"{row['episodes_per_s']:5.2f} episodes/s ({row['wall_s']:5.1f} s wall; "
                    f"work {row['work_s']:4.1f} s per worker = {row['episodes_per_s_without_startup']:5.2f} "
                    f"episodes/s without start-up{init})"
                )
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    results = {"episodes": config.n_episodes, "fingerprint": config.fingerprint(), "runs": rows}
    print("saved", save_results("perf_sweep", results))
    return results


if __name__ == "__main__":
    main()
