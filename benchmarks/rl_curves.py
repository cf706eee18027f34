"""Learning curves of the shipped RL policies.

Run::

    python -m benchmarks.rl_curves [--out benchmarks/figures/rl_learning_curves.png]

For every shipped policy (``agents.rl.shipped_policy_names()``), reads the evaluations
its training wrote (``evaluations.npz``: SB3's ``EvalCallback`` every 25,000 steps, 10
episodes on training-range random corridors with random starts, ``cu_robot`` in
0.1-0.4) and plots the mean return and the success rate against environment steps;
prints the last evaluation of each.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from agents.rl.policies import POLICY_DIR, shipped_policy_names
from cuf_gym import plotting

OUT = Path(__file__).resolve().parent / "figures" / "rl_learning_curves.png"


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    fig, (ax_ret, ax_ok) = plotting.new_figure(1, 2, figsize=(12.0, 4.2))
    for name in shipped_policy_names():
        path = POLICY_DIR / name / "evaluations.npz"
        if not path.is_file():
            print(f"{name}: no evaluations.npz")
            continue
        data = np.load(path)
        steps, returns = data["timesteps"], data["results"].mean(axis=1)
        success = data["successes"].mean(axis=1) if "successes" in data else np.full(len(steps), np.nan)
        ax_ret.plot(steps, returns, marker=".", label=name)
        ax_ok.plot(steps, 100 * success, marker=".", label=name)
        last = f"mean return {returns[-1]:.1f}, success {success[-1]:.0%}"
        print(f"{name}: {steps[-1]} steps, last evaluation {last}")
    ax_ret.set_xlabel("environment steps")
    ax_ret.set_ylabel("mean return (10 episodes)")
    ax_ok.set_xlabel("environment steps")
    ax_ok.set_ylabel("success rate [%]")
    ax_ok.set_ylim(-5, 105)
    for ax in (ax_ret, ax_ok):
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("training on random corridors, random starts, cu_robot in [0.1, 0.4]", fontsize="medium")
    out = plotting.save_figure(fig, args.out)
    print("figure:", out)
    return out


if __name__ == "__main__":
    main()
