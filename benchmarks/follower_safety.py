"""Safety of the path followers over many seeded episodes.

Run::

    python -m benchmarks.follower_safety [--episodes 200] [--workers 2]

For ``general`` and ``passage90``, at ``cu_robot`` 0.2 and 0.4 (the env's wheel-speed
noise and the follower's assumed bound), ``--episodes`` episodes per agent. Starts are
drawn from the episode seed, alternately near the path (lateral offset up to 2 units,
heading error up to 0.2 rad) and near the walls (exact forward LCU in [0.1, 0.35]).
Prints, per scenario, noise level and agent: collisions, completion rate, mean time of
the completed episodes, mean ``|y_e|``; and the median control-cycle time of
``RobustFollower.act``. Target: zero collisions for RobustFollower, median cycle <= 50 us.
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from benchmarks._common import save_results

AGENTS = ("RobustFollower", "ConventionalFollower", "RegulatedPurePursuit")


def draw_start(scenario, rng: np.random.Generator, near_wall: bool) -> tuple[float, float, float]:
    """A collision-free start near the path or near the walls (see the module docstring)."""
    from cuf_gym.geometry import clearance
    from cuf_gym.lcu import exact_lcu

    path = scenario.path
    for _ in range(10_000):
        s = rng.uniform(0.0, 0.5 * path.length)
        x, y, th = path.pose(s)
        offset = rng.uniform(-7.0, 7.0) if near_wall else rng.uniform(-2.0, 2.0)
        dth = rng.uniform(-0.5, 0.5) if near_wall else rng.uniform(-0.2, 0.2)
        q = (x - offset * math.sin(th), y + offset * math.cos(th), th + dth)
        if clearance(scenario.robot, scenario.workspace, q) <= 0.3:
            continue
        lcu = exact_lcu(scenario.robot, scenario.workspace, q)
        if (0.1 <= lcu <= 0.35) if near_wall else lcu >= 0.1:
            return q
    raise RuntimeError(f"no start found in {scenario.name}")


def run_block(job: tuple[str, float, str, list[int]]) -> list[dict]:
    """Episodes of one (scenario, cu, agent) for the given seeds (a worker process)."""
    import gymnasium as gym

    import agents
    import cuf_gym  # noqa: F401  (registers the environments)

    name, cu, agent_name, seeds = job
    env = gym.make("cuf_gym/PathFollowing-v0", scenario=name, cu_robot=cu)
    agent_cls = getattr(agents, agent_name)
    agent = agent_cls(env)  # RobustFollower takes the env's cu_robot
    out = []
    for seed in seeds:
        start = draw_start(env.unwrapped.scenario, np.random.default_rng(seed), near_wall=seed % 2 == 1)
        ep = agents.run_episode(env, agent, seed=seed, options={"start": start})
        out.append(
            {
                "seed": seed,
                "near_wall": seed % 2 == 1,
                "collided": ep.collided,
                "reached": ep.reached,
                "time": ep.steps * env.unwrapped.T,
                "mean_abs_ye": float(np.mean(np.abs(ep.series("y_e")))) if ep.steps else 0.0,
                "act_us": (1e6 * ep.act_seconds).tolist() if agent_name == "RobustFollower" else [],
            }
        )
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenarios", nargs="+", default=["general", "passage90"])
    parser.add_argument("--cu", nargs="+", type=float, default=[0.2, 0.4])
    parser.add_argument("--agents", nargs="+", default=list(AGENTS))
    args = parser.parse_args(argv)
    chunk = max(1, args.episodes // (2 * args.workers))
    jobs = []
    for name in args.scenarios:
        for cu in args.cu:
            for agent in args.agents:
                seeds = list(range(args.episodes))
                jobs += [(name, cu, agent, seeds[i : i + chunk]) for i in range(0, len(seeds), chunk)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        blocks = list(pool.map(run_block, jobs))
    wall = time.perf_counter() - t0
    rows: dict[tuple, list[dict]] = {}
    for (name, cu, agent, _), block in zip(jobs, blocks, strict=True):
        rows.setdefault((name, cu, agent), []).extend(block)
    results: dict = {"episodes_per_cell": args.episodes, "wall_s": wall, "cells": []}
    print(f"{'scenario':<10} {'cu':>4} {'agent':<22} {'coll':>5} {'done %':>7} {'time s':>7} {'|y_e|':>6}")
    act = []
    for (name, cu, agent), eps in rows.items():
        done = [e for e in eps if e["reached"]]
        cell = {
            "scenario": name,
            "cu_robot": cu,
            "agent": agent,
            "episodes": len(eps),
            "collisions": sum(e["collided"] for e in eps),
            "collisions_near_wall_starts": sum(e["collided"] and e["near_wall"] for e in eps),
            "completion_rate": len(done) / len(eps),
            "mean_time_s": float(np.mean([e["time"] for e in done])) if done else math.nan,
            "mean_abs_ye": float(np.mean([e["mean_abs_ye"] for e in eps])),
        }
        results["cells"].append(cell)
        act += [t for e in eps for t in e["act_us"]]
        print(
            f"{name:<10} {cu:>4.1f} {agent:<22} {cell['collisions']:>5d} "
            f"{100 * cell['completion_rate']:>6.1f} {cell['mean_time_s']:>7.1f} {cell['mean_abs_ye']:>6.2f}"
        )
    if act:
        results["robust_follower_act_median_us"] = float(np.median(act))
        results["robust_follower_act_p95_us"] = float(np.percentile(act, 95))
        print(
            f"RobustFollower control cycle: median {results['robust_follower_act_median_us']:.1f} us, "
            f"p95 {results['robust_follower_act_p95_us']:.1f} us (target median <= 50 us)"
        )
    robust = [c for c in results["cells"] if c["agent"] == "RobustFollower"]
    if robust:
        total = sum(c["collisions"] for c in robust)
        print(f"RobustFollower collisions: {total} (target 0): {'met' if total == 0 else 'MISSED'}")
    print(f"wall time {wall:.0f} s; saved", save_results("follower_safety", results))
    return results


if __name__ == "__main__":
    main()
