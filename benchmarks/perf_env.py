"""Speed of ``cuf_gym/PathFollowing-v1`` and the Pymunk-vs-exact collision check.

Run::

    . .venv/bin/activate
    python -m benchmarks.perf_env                 # ~1 min: speed + 10,000-step collision check
    python -m benchmarks.perf_env --profile       # also print a cProfile of the env step
    python -m benchmarks.perf_env --all           # also vector envs, PPO and RobustFollower.act
    python -m benchmarks.perf_env --all --steps 3000 --repeats 25   # on a busy machine

Measures, in one process with fixed seeds, the steps per second of ``PathFollowing-v1``
on ``general`` with the default (LCU) observations, default noise and uniformly random
actions (reset on termination or truncation), four ways:

* ``gym.make`` with its default wrappers (TimeLimit, OrderEnforcing, PassiveEnvChecker);
* the unwrapped env (``env.unwrapped``), the same dynamics without wrapper overhead;
* a *bare Pymunk loop* of the same scene: the same rate-limited noisy commands, the same
  substep rule, a pose update and ``shape_query`` at every substep (the env skips those
  that provably stay clear of the walls) and a reset to the start on a collision or the
  time limit, but no observation, path projection, LCU, reward or info. Each reset
  builds a new Space (the floor the env's target is set against,
  ``bare_pymunk``); ``bare_pymunk_one_space`` keeps one Space and only moves the robot
  back, as the env does (a reset costs about 0.5 ms of Space building, most of the
  first floor's time). Both ratios are printed.

The ratio env / bare is the cost of everything the env adds over the physics floor. Each
variant is timed by wall clock and by the process's CPU time (``time.process_time``); on a
shared machine the CPU-time ratio is the steadier of the two (other jobs' load changes
between the interleaved runs). Three ratios are printed: of the medians over
``--repeats``; of each variant's best run (the least disturbed, as ``timeit`` advises,
but the best runs of two variants may fall in different moments); and the *paired* one,
the median over repeats of the ratio within each repeat, whose runs lie side by side in
time. Where the machine's speed swings between runs (a shared machine), read the paired
ratio from many short repeats, e.g. ``--steps 3000 --repeats 25``.

``--vector`` (or ``--all``) also times ``gym.vector.SyncVectorEnv`` and ``AsyncVectorEnv``
(``spawn``) with 2 and 8 envs (env steps per second, all envs together, random actions,
autoreset), prints the ratio of ``SyncVectorEnv`` x 8 to one env's step rate with the full
``info`` and with the lean one (``info_keys=()``: the ``info`` a vector env merges is
empty; the target is >= 0.9) and, when ``stable_baselines3`` is installed, PPO training (``MlpPolicy``, one
env, ``n_steps=1024``, CPU, one torch thread by default: faster than two on 2 cores) in
timesteps per second including its updates.
``--follower`` (or ``--all``) times ``RobustFollower.act`` (the command check included) over
seeded episodes on ``general`` and ``passage90`` (named and random starts): median and 95th
percentile [us]; and the shipped ``ppo`` policy's ``act`` against SB3's ``predict``.
Then it runs :func:`cuf_gym.envs.validation.compare_with_exact` over 10,000 random
periods near the walls of ``general`` (the simulation must agree with the exact swept
test: no collision missed, none extra).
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
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pymunk

import cuf_gym  # noqa: F401  (registers the environments)
from benchmarks._common import environment, python_loop_us
from cuf_gym import scenarios
from cuf_gym.envs.simulation import BROAD_PHASE, n_substeps
from cuf_gym.envs.validation import compare_with_exact

ENV_ID = "cuf_gym/PathFollowing-v1"
RESULTS = Path(__file__).resolve().parent / "results" / "perf_env.json"


def env_loop(env: gym.Env, actions: np.ndarray, seed: int) -> tuple[float, int, float, float]:
    """Steps ``actions`` through ``env``; returns ``(steps/s, resets, substeps/step, steps
    per CPU second)``."""
    env.reset(seed=seed)
    resets = substeps = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for a in actions:
        _, _, term, trunc, info = env.step(a)
        substeps += info["n_substeps"]
        if term or trunc:
            env.reset()
            resets += 1
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    return len(actions) / dt, resets, substeps / len(actions), len(actions) / max(dc, 1e-9)


def bare_loop(
    actions: np.ndarray, seed: int, cu: float = 0.2, T: float = 0.5, one_space: bool = False
) -> tuple[float, int, float, float]:
    """The physics floor of :func:`env_loop` (module docstring), same return values; a new
    Space at every reset unless ``one_space``."""
    sc = scenarios.load("general")
    robot, segs = sc.robot, sc.workspace.segments.tolist()
    verts = [tuple(v) for v in robot.vertices.tolist()]
    B, l_c = robot.wheelbase, robot.characteristic_length
    dv_max, dw_max = robot.a_max * T, robot.alpha_max * T
    limit = int(round((4.0 * sc.path.length / robot.v_max + 60.0) / T))
    rand = np.random.default_rng(seed).random

    def build():
        space = pymunk.Space()
        for p, q in segs:
            space.add(pymunk.Segment(space.static_body, tuple(p), tuple(q), BROAD_PHASE))
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        shape = pymunk.Poly(body, verts)
        space.add(body, shape)
        return space, body, shape

    def to_start(space, body):
        body.position, body.angle = sc.start[:2], sc.start[2]
        space.reindex_shapes_for_body(body)
        return sc.start, 0.0, 0.0, 0

    space, body, shape = build()
    (x, y, th), v_c, w_c, k_ep = to_start(space, body)
    resets = substeps = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for a0, a1 in actions.tolist():
        a0, a1 = min(max(a0, -1.0), 1.0), min(max(a1, -1.0), 1.0)
        v_c += min(max(a0 * robot.v_max - v_c, -dv_max), dv_max)
        w_c += min(max(a1 * robot.w_max - w_c, -dw_max), dw_max)
        vr = (v_c + 0.5 * B * w_c) * (1.0 + cu * (2.0 * rand() - 1.0))
        vl = (v_c - 0.5 * B * w_c) * (1.0 + cu * (2.0 * rand() - 1.0))
        v, w = 0.5 * (vr + vl), (vr - vl) / B
        n = n_substeps(abs(v), abs(w), l_c, T, BROAD_PHASE)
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
            if not one_space:
                space, body, shape = build()
            (x, y, th), v_c, w_c, k_ep = to_start(space, body)
            resets += 1
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    return len(actions) / dt, resets, substeps / len(actions), len(actions) / max(dc, 1e-9)


def make_env() -> gym.Env:
    """``PathFollowing-v1`` on ``general`` (a module-level factory: a spawned vector-env
    worker imports this module, which registers the environments)."""
    return gym.make(ENV_ID, scenario="general")


def make_lean_env() -> gym.Env:
    """:func:`make_env` with an empty ``info`` (``info_keys=()``, the lean mode)."""
    return gym.make(ENV_ID, scenario="general", info_keys=())


def _single_rate(make: Callable[[], gym.Env], steps: int, seed: int) -> float:
    """Env steps per second of one env from ``make`` (random actions, reset at the end)."""
    env = make()
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (steps + 20, 2)).astype(np.float32)
    env.reset(seed=seed)
    t0 = 0.0
    for i, a in enumerate(actions):
        if i == 20:  # after the warm-up
            t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    env.close()
    return steps / (time.perf_counter() - t0)


def vector_throughput(steps: int, seed: int, repeats: int = 5) -> dict[str, float]:
    """Env steps per second (all envs together) of Sync/AsyncVectorEnv with 2 and 8 envs,
    and the ratio of ``SyncVectorEnv`` x 8 to one env (1: vectorizing costs nothing), with
    the full and the lean ``info``: the median over ``repeats`` of the ratio within each
    repeat (the two runs side by side in time, as the paired env / bare ratio)."""
    out: dict[str, float] = {}
    for label, make in (("", make_env), ("_lean", make_lean_env)):
        pairs = [
            (_single_rate(make, steps, seed), _vector_rate(make, "sync", 8, steps, seed))
            for _ in range(repeats)
        ]
        out[f"single{label}"] = statistics.median(one for one, _ in pairs)
        out[f"sync_8{label}"] = statistics.median(vec for _, vec in pairs)
        out[f"sync_8{label}_ratio"] = statistics.median(vec / one for one, vec in pairs)
        print(
            f"SyncVectorEnv x8 / one env{' (info_keys=())' if label else ''}: paired ratio "
            f"{out[f'sync_8{label}_ratio']:.2f} (median of {repeats}; {out[f'sync_8{label}']:.0f} / "
            f"{out[f'single{label}']:.0f} env steps/s)"
        )
    for kind in ("sync", "async"):
        for n in (2, 8):
            out[f"{kind}_{n}"] = _vector_rate(make_env, kind, n, steps, seed)
            print(f"{kind + 'VectorEnv':>16} x{n}: {out[f'{kind}_{n}']:9.0f} env steps/s")
    return out


def _vector_rate(make: Callable[[], gym.Env], kind: str, n: int, steps: int, seed: int) -> float:
    """Env steps per second (all envs together) of a ``kind`` vector env of ``n`` envs."""
    fns = [make] * n
    if kind == "sync":
        venv: gym.vector.VectorEnv = gym.vector.SyncVectorEnv(fns)
    else:
        venv = gym.vector.AsyncVectorEnv(fns, context="spawn")
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    iters = max(1, steps // n)
    actions = rng.uniform(-1.0, 1.0, (iters + 20, n, 2)).astype(np.float32)
    for a in actions[:20]:  # warm-up
        venv.step(a)
    t0 = time.perf_counter()
    for a in actions[20:]:
        venv.step(a)
    rate = iters * n / (time.perf_counter() - t0)
    venv.close()
    return rate


def ppo_throughput(steps: int, seed: int, threads: int = 1) -> float | None:
    """PPO training timesteps per second with ``threads`` torch threads (``None`` without
    stable_baselines3)."""
    try:
        import torch
        from stable_baselines3 import PPO
    except ImportError:
        print("PPO: stable_baselines3 is not installed (the 'rl' extra): skipped")
        return None
    torch.set_num_threads(threads)
    model = PPO("MlpPolicy", make_env(), n_steps=1024, batch_size=64, seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=1024)  # warm-up: torch, JIT caches
    done = model.num_timesteps
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    rate = (model.num_timesteps - done) / (time.perf_counter() - t0)
    print(
        f"{'PPO training':>19}: {rate:9.0f} timesteps/s "
        f"(n_steps=1024, 10 epochs, one env, {threads} torch thread(s))"
    )
    return rate


#: Follower episodes: (scenario, env kwargs, seed, reset options).
FOLLOWER_EPISODES = [
    ("general", {}, 0, {"start": "sim1"}),
    ("general", {}, 1, {"start": "sim2"}),
    ("general", {}, 2, {"start": "sim3"}),
    ("passage90", {}, 3, None),
    ("general", {"starts": "random"}, 4, None),
    ("general", {"starts": "random"}, 5, None),
    ("passage90", {"starts": "random"}, 6, None),
    ("passage90", {"starts": "random"}, 7, None),
]


def policy_act_timing(name: str = "ppo", calls: int = 2000, repeats: int = 3) -> dict[str, float] | None:
    """Median time [us] of one ``act`` of the shipped policy ``name`` (its actor's forward
    pass: PPO's mean, SAC's squashed mean) against SB3's ``predict`` on the same
    normalized observation, one torch thread, interleaved over ``repeats``; ``None``
    without stable_baselines3."""
    try:
        import torch

        from agents import load_policy
    except ImportError:
        return None
    torch.set_num_threads(1)
    agent = load_policy(name)
    obs = np.zeros(np.shape(agent.normalization.mean), dtype=np.float32)  # type: ignore[union-attr]
    norm = agent.normalization(obs)  # type: ignore[misc]
    ways = {"act": lambda: agent.act(obs), "predict": lambda: agent.model.predict(norm, deterministic=True)}
    times: dict[str, list[float]] = {k: [] for k in ways}
    for _ in range(repeats):
        for key, call in ways.items():
            call()
            t0 = time.perf_counter()
            for _ in range(calls):
                call()
            times[key].append(1e6 * (time.perf_counter() - t0) / calls)
    out = {key: statistics.median(v) for key, v in times.items()}
    print(
        f"policy {name!r}: act {out['act']:.0f} us, SB3 predict {out['predict']:.0f} us (median of {repeats})"
    )
    return out


def follower_timing(max_steps: int, rounds: int) -> dict[str, float]:
    """Median and p95 [us] of ``RobustFollower.act`` over :data:`FOLLOWER_EPISODES`."""
    from agents import RobustFollower, run_episode

    times: list[float] = []
    for r in range(rounds + 1):  # round 0 warms up
        for name, kwargs, seed, options in FOLLOWER_EPISODES:
            env = gym.make(ENV_ID, scenario=name, **kwargs)
            ep = run_episode(env, RobustFollower(env), seed=seed, options=options, max_steps=max_steps)
            if r > 0:
                times += (1e6 * ep.act_seconds).tolist()
    arr = np.array(times)
    res = {"median_us": float(np.median(arr)), "p95_us": float(np.percentile(arr, 95)), "calls": len(arr)}
    print(
        f"RobustFollower.act: median {res['median_us']:.1f} us, p95 {res['p95_us']:.1f} us "
        f"({len(arr)} calls; target median <= 25 us)"
    )
    return res


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=30_000, help="steps per timed run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per variant (median reported)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--collision-steps", type=int, default=10_000, help="0 skips the collision check")
    parser.add_argument("--profile", action="store_true", help="print a cProfile of the unwrapped env")
    parser.add_argument("--vector", action="store_true", help="also time vector envs and PPO")
    parser.add_argument("--vector-steps", type=int, default=4000, help="env steps per vector-env variant")
    parser.add_argument("--ppo-steps", type=int, default=4096, help="PPO timesteps timed")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads of the PPO run")
    parser.add_argument("--follower", action="store_true", help="also time RobustFollower.act")
    parser.add_argument("--follower-steps", type=int, default=300, help="steps per follower episode")
    parser.add_argument("--follower-rounds", type=int, default=2, help="timed rounds of the episodes")
    parser.add_argument("--all", action="store_true", help="--vector and --follower")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)

    print(f"machine speed: sum(range(10000)) in {python_loop_us():.0f} us (about 100 at full speed)")
    actions = np.random.default_rng(args.seed).uniform(-1.0, 1.0, (args.steps, 2)).astype(np.float32)
    wrapped = gym.make(ENV_ID, scenario="general")
    unwrapped = gym.make(ENV_ID, scenario="general").unwrapped
    env_loop(unwrapped, actions[:2000], args.seed)  # warm-up: templates, JIT caches
    runs: dict[str, list[tuple[float, int, float, float]]] = {
        k: [] for k in ("gym_make", "unwrapped", "bare_pymunk", "bare_pymunk_one_space")
    }
    for _ in range(args.repeats):  # interleaved, so that load changes hit all variants
        runs["gym_make"].append(env_loop(wrapped, actions, args.seed))
        runs["unwrapped"].append(env_loop(unwrapped, actions, args.seed))
        runs["bare_pymunk"].append(bare_loop(actions, args.seed))
        runs["bare_pymunk_one_space"].append(bare_loop(actions, args.seed, one_space=True))
    speed = {k: statistics.median(r[0] for r in v) for k, v in runs.items()}
    cpu = {k: statistics.median(r[3] for r in v) for k, v in runs.items()}
    best = {k: max(r[3] for r in v) for k, v in runs.items()}  # the least disturbed run
    # each repeat's env / bare ratio (runs side by side in time), median over repeats
    paired = {
        k: statistics.median(e[3] / b[3] for e, b in zip(runs[k], runs["bare_pymunk"], strict=True))
        for k in ("unwrapped", "gym_make")
    }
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
        "steps_per_cpu_s": cpu,
        "ratio_unwrapped_to_bare_cpu": cpu["unwrapped"] / cpu["bare_pymunk"],
        "ratio_gym_make_to_bare_cpu": cpu["gym_make"] / cpu["bare_pymunk"],
        "ratio_unwrapped_to_one_space_bare_cpu": cpu["unwrapped"] / cpu["bare_pymunk_one_space"],
        "best_steps_per_cpu_s": best,
        "ratio_unwrapped_to_bare_best_cpu": best["unwrapped"] / best["bare_pymunk"],
        "ratio_gym_make_to_bare_best_cpu": best["gym_make"] / best["bare_pymunk"],
        "ratio_unwrapped_to_bare_paired_cpu": paired["unwrapped"],
        "ratio_gym_make_to_bare_paired_cpu": paired["gym_make"],
        "resets_per_run": runs["unwrapped"][0][1],
        "substeps_per_step": runs["unwrapped"][0][2],
        "bare_substeps_per_step": runs["bare_pymunk"][0][2],
        "broad_phase_radius": BROAD_PHASE,
        "environment": environment(),
    }
    for k, v in speed.items():
        print(
            f"{k:>21}: {v:9.0f} steps/s  (runs: {', '.join(f'{r[0]:.0f}' for r in runs[k])}); "
            f"{cpu[k]:.0f} steps per CPU s"
        )
    print(
        f"ratio unwrapped / bare Pymunk: {result['ratio_unwrapped_to_bare']:.3f}; "
        f"gym.make / bare: {result['ratio_gym_make_to_bare']:.3f}"
    )
    print(
        f"ratio by CPU time: unwrapped / bare {result['ratio_unwrapped_to_bare_cpu']:.3f}; "
        f"gym.make / bare {result['ratio_gym_make_to_bare_cpu']:.3f} (target >= 0.5)"
    )
    print(
        f"ratio of the best runs by CPU time (best of {args.repeats}): unwrapped / bare "
        f"{result['ratio_unwrapped_to_bare_best_cpu']:.3f}; gym.make / bare "
        f"{result['ratio_gym_make_to_bare_best_cpu']:.3f}"
    )
    print(
        f"paired ratio by CPU time (median over the {args.repeats} repeats of each repeat's "
        f"ratio): unwrapped / bare {paired['unwrapped']:.3f}; gym.make / bare {paired['gym_make']:.3f}"
    )
    print(
        f"ratio by CPU time to the one-Space bare loop: unwrapped / bare "
        f"{result['ratio_unwrapped_to_one_space_bare_cpu']:.3f}"
    )
    print(f"resets per run: {result['resets_per_run']}, substeps per step: {result['substeps_per_step']:.2f}")
    loop_us = result["environment"]["python_loop_us"]
    print(f"machine speed after the timing: sum(range(10000)) in {loop_us:.0f} us")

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

    if args.vector or args.all:
        result["vector_env_steps_per_s"] = vector_throughput(args.vector_steps, args.seed, args.repeats)
        result["ppo_timesteps_per_s"] = ppo_throughput(args.ppo_steps, args.seed, args.torch_threads)
    if args.follower or args.all:
        result["robust_follower_act"] = follower_timing(args.follower_steps, args.follower_rounds)
        result["policy_act_us"] = {name: policy_act_timing(name) for name in ("ppo", "sac")}

    if result["environment"]["versions"]["stable_baselines3"] is None:
        print("note: stable_baselines3 is not installed (the 'rl' extra): its version is not recorded")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
