"""Speed of ``cuf_gym/PathFollowing-v0`` and the Pymunk-vs-exact collision check.

Run::

    . .venv/bin/activate
    python -m benchmarks.perf_env                 # ~1 min: speed + 10,000-step collision check
    python -m benchmarks.perf_env --profile       # also print a cProfile of the env step

Measures, in one process with fixed seeds, the steps per second of ``PathFollowing-v0``
on ``general`` with the default (LCU) observations, default noise and uniformly random
actions (reset on termination or truncation), three ways:

* ``gym.make`` with its default wrappers (TimeLimit, OrderEnforcing, PassiveEnvChecker);
* the unwrapped env (``env.unwrapped``), the same dynamics without wrapper overhead;
* a *bare Pymunk loop* of the same scene: the same rate-limited noisy commands, the same
  substep rule, pose updates and ``shape_query`` calls and the same resets (a new
  Space), but no observation, path projection, LCU, reward or info.

The ratio env / bare is the cost of everything the env adds over the physics floor.
Then it runs :func:`cuf_gym.envs.validation.compare_with_exact` over 10,000 random
periods near the walls of ``general`` (Pymunk must miss no exact swept collision).
Results go to ``benchmarks/results/perf_env.json`` with versions and platform
(:func:`benchmarks._common.environment`; the optional ``stable_baselines3`` is recorded
when installed, otherwise a note says it is not).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import math
import pstats
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pymunk

import cuf_gym  # noqa: F401  (registers the environments)
from benchmarks._common import environment
from cuf_gym import scenarios
from cuf_gym.envs.simulation import DEFAULT_MARGIN, n_substeps
from cuf_gym.envs.validation import compare_with_exact

ENV_ID = "cuf_gym/PathFollowing-v0"
RESULTS = Path(__file__).resolve().parent / "results" / "perf_env.json"


def env_loop(env: gym.Env, actions: np.ndarray, seed: int) -> tuple[float, int, float]:
    """Steps ``actions`` through ``env``; returns ``(steps/s, resets, substeps/step)``."""
    env.reset(seed=seed)
    resets = substeps = 0
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, info = env.step(a)
        substeps += info["n_substeps"]
        if term or trunc:
            env.reset()
            resets += 1
    dt = time.perf_counter() - t0
    return len(actions) / dt, resets, substeps / len(actions)


def bare_loop(actions: np.ndarray, seed: int, cu: float = 0.2, T: float = 0.5) -> tuple[float, int, float]:
    """The physics floor of :func:`env_loop` (module docstring), same return values."""
    sc = scenarios.load("general")
    robot, segs = sc.robot, sc.workspace.segments.tolist()
    verts = [tuple(v) for v in robot.vertices.tolist()]
    B, l_c = robot.wheelbase, robot.characteristic_length
    dv_max, dw_max = robot.a_max * T, robot.alpha_max * T
    limit = int(round((4.0 * sc.path.length / robot.v_max + 60.0) / T))
    rand = np.random.default_rng(seed).random

    def new_space():
        space = pymunk.Space()
        for p, q in segs:
            space.add(pymunk.Segment(space.static_body, tuple(p), tuple(q), DEFAULT_MARGIN))
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        shape = pymunk.Poly(body, verts)
        space.add(body, shape)
        body.position, body.angle = sc.start[:2], sc.start[2]
        space.reindex_shapes_for_body(body)
        return space, body, shape, sc.start, 0.0, 0.0, 0

    space, body, shape, (x, y, th), v_c, w_c, k_ep = new_space()
    resets = substeps = 0
    t0 = time.perf_counter()
    for a0, a1 in actions.tolist():
        a0, a1 = min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)
        v_c += min(max(a0 * robot.v_max - v_c, -dv_max), dv_max)
        w_c += min(max(a1 * robot.w_max - w_c, -dw_max), dw_max)
        vr = (v_c + 0.5 * B * w_c) * (1.0 + cu * (2.0 * rand() - 1.0))
        vl = (v_c - 0.5 * B * w_c) * (1.0 + cu * (2.0 * rand() - 1.0))
        v, w = 0.5 * (vr + vl), (vr - vl) / B
        n = n_substeps(abs(v), abs(w), l_c, T, DEFAULT_MARGIN)
        hit = False
        for k in range(1, n + 1):
            t = T * k / n
            half = 0.5 * w * t
            arg = math.pi * (half / math.pi) if half != 0.0 else math.pi * 1e-20
            chord = v * t * math.sin(arg) / arg
            body.position = (x + chord * math.cos(th + half), y + chord * math.sin(th + half))
            body.angle = th + 2.0 * half
            space.reindex_shapes_for_body(body)
            if space.shape_query(shape):
                hit = True
                break
        substeps += k
        x, y = body.position
        th = body.angle
        k_ep += 1
        if hit or k_ep >= limit:
            space, body, shape, (x, y, th), v_c, w_c, k_ep = new_space()
            resets += 1
    dt = time.perf_counter() - t0
    return len(actions) / dt, resets, substeps / len(actions)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=30_000, help="steps per timed run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per variant (median reported)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--collision-steps", type=int, default=10_000, help="0 skips the collision check")
    parser.add_argument("--profile", action="store_true", help="print a cProfile of the unwrapped env")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    actions = np.random.default_rng(args.seed).uniform(-1.0, 1.0, (args.steps, 2)).astype(np.float32)
    wrapped = gym.make(ENV_ID, scenario="general")
    unwrapped = gym.make(ENV_ID, scenario="general").unwrapped
    env_loop(unwrapped, actions[:2000], args.seed)  # warm-up: templates, JIT caches
    runs: dict[str, list[tuple[float, int, float]]] = {"gym_make": [], "unwrapped": [], "bare_pymunk": []}
    for _ in range(args.repeats):  # interleaved, so that load changes hit all variants
        runs["gym_make"].append(env_loop(wrapped, actions, args.seed))
        runs["unwrapped"].append(env_loop(unwrapped, actions, args.seed))
        runs["bare_pymunk"].append(bare_loop(actions, args.seed))
    speed = {k: statistics.median(r[0] for r in v) for k, v in runs.items()}
    result: dict = {
        "benchmark": "perf_env",
        "env_id": ENV_ID,
        "scenario": "general",
        "obs_mode": "full (with LCU)",
        "steps_per_run": args.steps,
        "repeats": args.repeats,
        "seed": args.seed,
        "steps_per_s": speed,
        "ratio_unwrapped_to_bare": speed["unwrapped"] / speed["bare_pymunk"],
        "ratio_gym_make_to_bare": speed["gym_make"] / speed["bare_pymunk"],
        "resets_per_run": runs["unwrapped"][0][1],
        "substeps_per_step": runs["unwrapped"][0][2],
        "bare_substeps_per_step": runs["bare_pymunk"][0][2],
        "margin": DEFAULT_MARGIN,
        "environment": environment(),
    }
    for k, v in speed.items():
        print(f"{k:>12}: {v:9.0f} steps/s  (runs: {', '.join(f'{r[0]:.0f}' for r in runs[k])})")
    print(
        f"ratio unwrapped / bare Pymunk: {result['ratio_unwrapped_to_bare']:.3f}; "
        f"gym.make / bare: {result['ratio_gym_make_to_bare']:.3f}"
    )
    print(f"resets per run: {result['resets_per_run']}, substeps per step: {result['substeps_per_step']:.2f}")

    if args.collision_steps > 0:
        sc = scenarios.load("general")
        t0 = time.perf_counter()
        check = compare_with_exact(sc.robot, sc.workspace, n=args.collision_steps, seed=args.seed)
        result["collision_check"] = {**check._asdict(), "seconds": time.perf_counter() - t0}
        print(f"collision check: {check}")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        env_loop(unwrapped, actions, args.seed)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(15)

    if result["environment"]["versions"]["stable_baselines3"] is None:
        print("note: stable_baselines3 is not installed (the 'rl' extra): its version is not recorded")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
