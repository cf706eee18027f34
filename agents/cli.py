"""The ``cuf-gym bench`` and ``cuf-gym train`` commands (the ``agents`` side of the
command line).

``cuf_gym.cli`` keeps the commands of the ``cuf_gym`` layer (``demo``, ``templates``) and
hands these two to :func:`main` when they are invoked, importing this module only then,
so ``cuf_gym`` never imports ``agents`` otherwise. Usage::

    cuf-gym bench [--full] [--out bench_results] [--workers N] [--fresh | --repair] [--agents ...]
                  [--trust-code] [--backend local|ray [--address HOST:PORT]]
    cuf-gym train --out DIR [--force] [--algo ppo] [--seed S | --seeds S ...] [--hp NAME=V1,V2 ...]
                  [--backend local|ray [--address HOST:PORT]] [--workers N]

Each command is one ``_add_<name>(subparsers)`` function, as in ``cuf_gym.cli``; errors
the user can fix end with a one-line message and exit status 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cuf_gym import __version__
from cuf_gym.cli import UsageError, add_backend_options

__all__ = ["COMMANDS", "build_parser", "main"]


# ---------------------------------------------------------------------- bench
def _add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench",
        help="benchmark the agents and policies (episodes, summary.md, plots)",
        description=(
            "Run every agent x scenario x cu_robot x seed episode (agents.bench), appending each "
            "to DIR/results.jsonl as it finishes (an interrupted run resumes), then write "
            "DIR/summary.md with 95 % intervals and the plots, and print the headline table. "
            "Default: shipped maps and 2 held-out corridors, cu_robot 0.1/0.2/0.4, 2 seeds. "
            "One run writes into DIR at a time: a second is refused."
        ),
    )
    p.add_argument("--full", action="store_true", help="the whole sweep (10 corridors, 10 seeds)")
    p.add_argument("--out", type=Path, default=Path("bench_results"), help="output folder (bench_results/)")
    p.add_argument(
        "--workers", type=int, default=None, help="processes (default: all cores), or Ray tasks at a time"
    )
    p.add_argument("--fresh", action="store_true", help="discard DIR/results.jsonl instead of resuming")
    p.add_argument(
        "--repair",
        action="store_true",
        help="keep the valid records of a damaged DIR/results.jsonl (each episode once), drop the rest",
    )
    p.add_argument("--agents", nargs="+", metavar="NAME", help="only these agents")
    p.add_argument(
        "--policy",
        nargs="+",
        type=Path,
        default=[],
        metavar="DIR",
        help="also benchmark these policies (folders cuf-gym train wrote), each plain and shielded, named by "
        "the folder as given",
    )
    p.add_argument("--scenarios", nargs="+", metavar="NAME", help="only these (map names, corridor-<seed>)")
    p.add_argument("--seeds", type=int, default=None, help="episodes per cell")
    p.add_argument(
        "--trust-code",
        action="store_true",
        help="let policies that predate the data format load by unpickling their model.zip (a policy zip "
        "is code: only for files you trust)",
    )
    add_backend_options(p, "processes on this machine")
    p.set_defaults(func=_run_bench)


def _run_bench(args: argparse.Namespace) -> int:
    from cuf_gym.executor import MissingRay

    from .bench import config, registry, report, runner

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.seeds is not None and args.seeds < 1:
        raise UsageError(f"--seeds must be >= 1, got {args.seeds}")
    t0 = time.perf_counter()
    trusted = os.environ.get(registry.TRUST_CODE_ENV)
    if args.trust_code:
        os.environ[registry.TRUST_CODE_ENV] = "1"  # read by the registry here and in the workers
    try:
        preset = config.BenchConfig.full() if args.full else config.BenchConfig.default()
        cfg = preset.select(args.agents, args.scenarios, args.seeds)
        own = {name: spec for folder in args.policy for name, spec in registry.policy_specs(folder).items()}
        result = runner.run(
            cfg,
            args.out,
            workers=args.workers,
            backend=args.backend,
            address=args.address,
            fresh=args.fresh,
            repair=args.repair,
            agents=own,
        )
        t_run = time.perf_counter() - t0
        rep = report.write_report(result.records, args.out, result.header)
    except (ValueError, OSError, MissingRay) as exc:
        raise UsageError(str(exc)) from exc
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished episodes are in {args.out}; rerun to resume", file=sys.stderr)
        return 130
    finally:
        if trusted is None:
            os.environ.pop(registry.TRUST_CODE_ENV, None)
        else:
            os.environ[registry.TRUST_CODE_ENV] = trusted
    print(report.headline_table(result.records))
    print(
        f"{result.ran} episodes run, {result.skipped} already in {result.path} "
        f"({t_run:.0f} s; configuration {result.header['fingerprint']})"
    )
    if result.dropped:
        print(f"repair dropped {len(result.dropped)} lines of {result.path}: {'; '.join(result.dropped)}")
    print(f"summary: {rep.summary}; figures: {', '.join(str(f) for f in rep.figures)}")
    if result.errors:
        log = args.out / "errors.log"
        log.write_text("\n".join(f"{e.key}\n{e.error}" for e in result.errors))
        print(f"{len(result.errors)} episodes raised (not recorded; a rerun tries them again): see {log}")
        for e in result.errors:
            print(f"  {tuple(e.key)}: {e.error.strip().splitlines()[-1]}")
        return 1
    return 0


# ---------------------------------------------------------------------- train
def _add_train(sub: argparse._SubParsersAction) -> None:
    from .rl.config import ALGOS

    p = sub.add_parser(
        "train",
        help="train stable-baselines3 policies on random corridors (extra rl), one or a sweep",
        description=(
            "Train PPO or SAC on scenario='random' corridors with random starts and cu_robot drawn in "
            "--cu-range at every reset (the shipped maps and the benchmark's held-out corridors are never "
            "trained on); write model.zip, normalize.json, meta.json and evaluations.npz into --out. "
            "Hyper-parameters: agents/rl/config.py. A sweep (--seeds, --hp, or --backend ray) trains one "
            "policy per seed and hyper-parameter value into --out/seed-S[_NAME-V...], on local processes "
            "or as Ray tasks, and skips the folders already trained (an interrupted sweep resumes)."
        ),
    )
    p.add_argument("--algo", choices=ALGOS, default="ppo")
    p.add_argument("--env", default="PathFollowing-v1", help="PathFollowing-v1, Navigation-v1, or a v0")
    p.add_argument("--steps", type=int, default=500_000, help="environment steps (default: 500000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", type=int, nargs="+", metavar="S", help="a sweep over these seeds")
    p.add_argument(
        "--hp",
        action="append",
        default=[],
        metavar="NAME=V1,V2",
        help="a sweep over these values of a stable-baselines3 hyper-parameter (JSON values, or one "
        "JSON list; repeatable)",
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--force", action="store_true", help="one run: replace an --out that holds files")
    p.add_argument("--n-envs", type=int, default=8, help="parallel envs (default: 8)")
    p.add_argument("--obs-mode", default="policy", help="policy (default) or policy_no_lcu")
    p.add_argument("--shield", action="store_true", help="train through the SafetyShield wrapper")
    p.add_argument("--cu-range", type=float, nargs=2, default=(0.1, 0.4), metavar=("LO", "HI"))
    p.add_argument("--eval-every", type=int, default=25_000, help="steps between evaluations")
    p.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--workers", type=int, default=None, help="sweep: processes (default: all cores), Ray tasks in flight"
    )
    add_backend_options(p, "one run in this process; a sweep on local processes")
    p.set_defaults(func=_run_train)


def _hyperparameter_grid(specs: list[str]) -> dict[str, list]:
    """``--hp NAME=V1,V2`` options as ``{NAME: [V1, V2]}``: each value JSON (else a
    string), or the whole list one JSON list (``NAME=[{"a": 1, "b": 2}, ...]``)."""
    import json

    grid: dict[str, list] = {}
    for spec in specs:
        name, sep, values = spec.partition("=")
        if not sep or not name or not values:
            raise UsageError(f"--hp {spec!r}: expected NAME=V1,V2,... or NAME=[JSON values]")
        if name in grid:
            raise UsageError(f"--hp {name} given twice")
        try:
            parsed = json.loads(values) if values.startswith("[") else None
        except ValueError as exc:
            raise UsageError(f"--hp {spec!r}: not a JSON list ({exc})") from exc
        if not isinstance(parsed, list):
            parsed = []
            for text in values.split(","):
                try:
                    parsed.append(json.loads(text))
                except ValueError:
                    parsed.append(text)
        grid[name] = parsed
    return grid


def _run_train(args: argparse.Namespace) -> int:
    try:
        from .rl.config import TrainConfig
        from .rl.train import train
    except ImportError as exc:
        raise UsageError(f'training needs the rl extra: pip install "cuf_gym[rl]" ({exc})') from exc
    from cuf_gym.executor import MissingRay

    grid = _hyperparameter_grid(args.hp)
    sweep = bool(args.seeds or grid) or args.backend != "local"
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if sweep and args.tensorboard is not None:
        raise UsageError("--tensorboard is for one run, not a sweep")
    if sweep and args.force:
        raise UsageError("--force is for one run; a sweep resumes in --out (use another --out to start anew)")
    try:
        config = TrainConfig(
            algo=args.algo,
            env=args.env,
            steps=args.steps,
            seed=args.seed,
            n_envs=args.n_envs,
            obs_mode=args.obs_mode,
            shield=args.shield,
            cu_range=tuple(args.cu_range),
            eval_every=args.eval_every,
        )
        if sweep:
            return _train_sweep(args, config, grid)
        progress = not args.no_progress
        out = train(config, args.out, force=args.force, progress_bar=progress, tensorboard=args.tensorboard)
    except (ValueError, MissingRay, ConnectionError) as exc:
        raise UsageError(str(exc)) from exc
    except OSError as exc:
        raise UsageError(f"cannot write {args.out}: {exc}") from exc
    print(f"policy written to {out} (load it with agents.load_policy({str(out)!r}))")
    return 0


def _train_sweep(args: argparse.Namespace, config: Any, grid: dict[str, list]) -> int:
    """``cuf-gym train`` with ``--seeds``, ``--hp`` or ``--backend ray``."""
    from .rl.sweep import run_sweep, sweep_points

    points = sweep_points(config, args.seeds or [args.seed], grid)
    t0 = time.perf_counter()
    result = run_sweep(
        points,
        args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.no_progress,
    )
    print(
        f"{len(result.trained)} policies trained, {len(result.skipped)} already in {args.out} "
        f"({time.perf_counter() - t0:.0f} s); load one with agents.load_policy(FOLDER)"
    )
    for folder in sorted(result.trained + result.skipped):
        print(f"  {folder}")
    if result.errors:
        print(f"{len(result.errors)} runs raised (a rerun tries them again):")
        for name, error in result.errors.items():
            print(f"  {name}: {error.strip().splitlines()[-1]}")
        return 1
    return 0


#: Functions that each add one subcommand, by command name.
COMMANDS: dict[str, Callable[[argparse._SubParsersAction], None]] = {"bench": _add_bench, "train": _add_train}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of :data:`COMMANDS` (``prog`` ``cuf-gym``, as they are invoked)."""
    parser = argparse.ArgumentParser(prog="cuf-gym", description="Benchmark and train agents of cuf_gym.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in COMMANDS.values():
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cuf-gym bench ...`` or ``cuf-gym train ...`` with ``argv`` (the command
    first; default ``sys.argv[1:]``); returns the exit status.

    ``--help`` and argument errors raise ``SystemExit`` as in :mod:`argparse`.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
