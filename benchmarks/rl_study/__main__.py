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
    e = sub.add_parser("evaluate", help="evaluate the finished runs on a task set")
    e.add_argument("task_set", choices=["validation", "test"])
    e.add_argument("--variants", nargs="+", choices=sorted(VARIANTS), help="default: all")
    sub.add_parser("report", help="write docs/rl_study.md and its figures")
    sub.add_parser("ship", help="copy each variant's run chosen on validation to agents/rl/policies")
    args = p.parse_args(argv)
    if args.command == "train":
        from .train_runs import train_missing

        return 1 if train_missing(args.variants, args.seed, args.jobs, args.commit) else 0
    if args.command == "evaluate":
        from .evaluate import evaluate

        print(evaluate(args.task_set, args.variants))
        return 0
    if args.command == "ship":
        from .ship import ship

        print("\n".join(str(p) for p in ship()))
        return 0
    from .report import write_report

    print(write_report())
    return 0


if __name__ == "__main__":
    sys.exit(main())
