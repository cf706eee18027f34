"""``python -m benchmarks.rl_study {train,evaluate,report}`` (see the package docstring)."""

from __future__ import annotations

import argparse
import sys

from .plan import VARIANTS


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.rl_study", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train the missing runs")
    t.add_argument("--variants", nargs="+", choices=sorted(VARIANTS), help="default: all")
    t.add_argument("--seed", type=int, help="only this seed")
    t.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    t.add_argument("--commit", action="store_true", help="git-commit each run's folder as it finishes")
    args = p.parse_args(argv)
    if args.command == "train":
        from .train_runs import train_missing

        return 1 if train_missing(args.variants, args.seed, args.jobs, args.commit) else 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
