"""Shared helpers of the benchmark scripts: free-configuration sampling, timing, results."""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import sys
import time
import timeit
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np

from cuf_gym.geometry import collides
from cuf_gym.scenarios import Scenario

RESULTS_DIR = Path(__file__).resolve().parent / "results"
#: The modules whose versions :func:`environment` records (``None`` where not importable).
PACKAGES = ("cuf_gym", "numpy", "numba", "pymunk", "gymnasium", "matplotlib", "stable_baselines3", "torch")


def free_configurations(
    scenario: Scenario, n: int, rng: np.random.Generator, margin: float = 0.0
) -> np.ndarray:
    """``n`` collision-free configurations ``(n, 3)`` drawn uniformly over the workspace's
    bounding box (grown by ``margin``) and all headings."""
    xmin, ymin, xmax, ymax = scenario.workspace.bounds
    found: list[np.ndarray] = []
    count = 0
    while count < n:
        q = rng.uniform(
            [xmin - margin, ymin - margin, -np.pi], [xmax + margin, ymax + margin, np.pi], (4 * n, 3)
        )
        q = q[~collides(scenario.robot, scenario.workspace, q)]
        found.append(q)
        count += len(q)
    return np.concatenate(found)[:n]


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn`` (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def python_loop_us() -> float:
    """Time [us] of a pure-Python loop, ``sum(range(10000))`` (best of 10 runs of 200):
    how fast the shared machine runs at the moment (about 100 us at full speed on the
    2-core AMD EPYC of the README's figures, 250 us when loaded)."""
    best = min(timeit.repeat("sum(range(10000))", number=200, repeat=10))
    return best / 200 * 1e6


def environment() -> dict:
    """Versions and platform, recorded with every result. A package is looked up without
    importing it (``torch`` alone would take seconds); one that cannot be imported, such
    as the optional ``stable_baselines3`` on the base install, is recorded as ``None``."""
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg) if importlib.util.find_spec(pkg) else None
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python_loop_us": python_loop_us(),
        "versions": versions,
    }


def save_results(name: str, results: dict) -> Path:
    """Write ``results`` with the environment to ``benchmarks/results/<name>.json``."""
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f"{name}.json"
    path.write_text(json.dumps({"benchmark": name, **results, "environment": environment()}, indent=2))
    return path
