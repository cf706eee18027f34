"""Env step and ``RobustFollower.act`` time of this tree against another git revision,
measured back to back.

Run::

    python -m benchmarks.perf_against REV [--pairs 16] [--steps 4000]

Checks ``REV`` out into a temporary git worktree and runs the same timing child in both
trees in alternation, ``--pairs`` times (revision first, then this tree), each a fresh
process with this environment's interpreter: ``--steps`` steps of
``cuf_gym/PathFollowing-v0`` on ``general`` (``cu_robot`` 0.2, seeded uniform actions,
unwrapped, after 300 warm-up steps; CPU time per step) and the median time of 1,300
``RobustFollower.act`` calls on the same env. It prints each side's best run (the least
disturbed) and the median of the per-pair ratios (this tree / revision). On a shared
machine read both: the best runs are steadier, the paired ratio cancels slow drifts. The
child uses the public API alone (``gym.make``, ``RobustFollower``, ``agent.reset``), so
any revision that has it can be compared.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import numpy as np, gymnasium as gym
import cuf_gym
from agents import RobustFollower
steps = int(sys.argv[1])
env = gym.make("cuf_gym/PathFollowing-v0", scenario="general", cu_robot=0.2).unwrapped
rng = np.random.default_rng(0)
env.reset(seed=0)
for _ in range(300):
    _, _, te, tr, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    if te or tr:
        env.reset(seed=1)
rng = np.random.default_rng(1)
env.reset(seed=2)
seed = 3
t0 = time.process_time()
for _ in range(steps):
    _, _, te, tr, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    if te or tr:
        env.reset(seed=seed)
        seed += 1
step_us = (time.process_time() - t0) / steps * 1e6
env2 = gym.make("cuf_gym/PathFollowing-v0", scenario="general", cu_robot=0.2)
agent = RobustFollower(env2)
obs, _ = env2.reset(seed=0)
agent.reset(seed=0)
times = []
for k in range(1500):
    t = time.perf_counter()
    action = agent.act(obs)
    times.append(time.perf_counter() - t)
    obs, _, te, tr, _ = env2.step(action)
    if te or tr:
        obs, _ = env2.reset(seed=k)
        agent.reset(seed=k)
print(json.dumps({"step_us": step_us, "act_us": float(np.median(times[200:])) * 1e6}))
"""


def _time(tree: Path, steps: int) -> dict[str, float]:
    """One run of the timing child in ``tree``: ``{"step_us": ..., "act_us": ...}``."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(steps)],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.perf_against", description=__doc__.split("\n")[0]
    )
    parser.add_argument("rev", help="the git revision to compare with")
    parser.add_argument("--pairs", type=int, default=16, help="alternating runs of each tree")
    parser.add_argument("--steps", type=int, default=4000, help="env steps per run")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        other = Path(tmp) / "rev"
        subprocess.run(
            ["git", "-C", str(_ROOT), "worktree", "add", "--detach", str(other), args.rev],
            check=True,
            capture_output=True,
        )
        try:
            _time(other, 100), _time(_ROOT, 100)  # compile both trees' kernels into their caches
            runs: dict[str, list[dict[str, float]]] = {"rev": [], "here": []}
            for i in range(args.pairs):
                runs["rev"].append(_time(other, args.steps))
                runs["here"].append(_time(_ROOT, args.steps))
                print(
                    f"pair {i + 1}/{args.pairs}: rev {runs['rev'][-1]}, here {runs['here'][-1]}", flush=True
                )
        finally:
            subprocess.run(
                ["git", "-C", str(_ROOT), "worktree", "remove", "--force", str(other)], check=False
            )
    out: dict = {"rev": args.rev, "pairs": args.pairs, "steps": args.steps}
    for key in ("step_us", "act_us"):
        best = {side: min(r[key] for r in rs) for side, rs in runs.items()}
        ratios = [h[key] / r[key] for r, h in zip(runs["rev"], runs["here"], strict=True)]
        out[key] = {
            "best_rev": best["rev"],
            "best_here": best["here"],
            "best_ratio": best["here"] / best["rev"],
            "paired_median_ratio": statistics.median(ratios),
        }
        print(
            f"{key}: best {best['here']:.1f} here against {best['rev']:.1f} at {args.rev} "
            f"(ratio {best['here'] / best['rev']:.3f}); paired median ratio {statistics.median(ratios):.3f}"
        )
    return out


if __name__ == "__main__":
    main()
