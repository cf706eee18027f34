"""The ``cuf-gym`` command line.

Usage::

    cuf-gym demo [--scenario general] [--out cuf_gym_demo.png]
    cuf-gym templates [--robot FILE] [--coarse] [--backend local|ray [--address HOST:PORT]]
    cuf-gym bench ...    (agents.cli)
    cuf-gym train ...    (agents.cli)

``--backend`` picks who runs the work (:mod:`cuf_gym.executor`): ``local`` (default,
processes on this machine) or ``ray`` (a Ray cluster at ``--address``, or a local Ray
instance; the ``distributed`` extra).

Each subcommand is one ``_add_<name>(subparsers)`` function that declares its arguments
and sets ``func`` (called with the parsed namespace, returns the exit status); adding a
command means writing one such function and listing it in :data:`_COMMANDS`. Errors the
user can fix (unknown scenario, unreadable file, bad values) end with a one-line message
and exit status 2, not a traceback.

``bench`` and ``train`` run agents, so they live in the ``agents`` package
(:mod:`agents.cli`): this parser lists them (:data:`AGENT_COMMANDS`) and :func:`main` hands
their arguments to ``agents.cli.main``, importing ``agents`` only then: ``cuf_gym`` never
imports ``agents`` otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from . import __version__

__all__ = ["AGENT_COMMANDS", "UsageError", "add_backend_options", "build_parser", "main"]

#: Nominal speed [unit/s] and control period [s] of the demo (Table 6.1).
DEMO_V = 1.0
DEMO_T = 0.5


class UsageError(Exception):
    """A problem with the user's input, reported as ``cuf-gym: error: ...`` (status 2)."""


def add_backend_options(p: argparse.ArgumentParser, local: str) -> None:
    """``--backend`` and ``--address`` (:mod:`cuf_gym.executor`); ``local`` says what the
    local backend does for this command."""
    from .executor import BACKENDS, INSTALL_HINT

    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help=f"local (default: {local}) or ray (a Ray cluster; needs {INSTALL_HINT})",
    )
    p.add_argument(
        "--address",
        default=None,
        metavar="HOST:PORT",
        help="with --backend ray: the cluster's head node (default: start a local Ray instance)",
    )


def _executor(args: argparse.Namespace, workers: int | None):
    """The executor of ``--backend``/``--address``, or a :class:`UsageError`."""
    from .executor import MissingRay, make_executor

    try:
        return make_executor(args.backend, workers=workers, address=args.address)
    except (MissingRay, ValueError) as exc:
        raise UsageError(str(exc)) from exc


# ---------------------------------------------------------------------- demo
def _add_demo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="exact and estimated LCU along a scenario's reference path (a figure and a summary)",
        description=(
            "Load a scenario, compute the exact LCU and the template estimate along its reference "
            f"path every control period (ds = V T = {DEMO_V * DEMO_T} unit at V = {DEMO_V} unit/s, "
            f"T = {DEMO_T} s), save a figure (map with robot outlines, LCU along the path) and print "
            "a summary."
        ),
    )
    p.add_argument(
        "--scenario", default="general", help="shipped scenario name or .json file (default: general)"
    )
    p.add_argument(
        "--out", default="cuf_gym_demo.png", type=Path, help="output image (default: cuf_gym_demo.png)"
    )
    p.add_argument("--poses", type=int, default=6, help="robot outlines drawn along the path (default: 6)")
    p.set_defaults(func=_run_demo)


def _prepare_image_path(path: Path) -> None:
    """Reject, before any work, an output path that matplotlib cannot write as an image,
    and create its folder."""
    from matplotlib.backend_bases import FigureCanvasBase

    allowed = sorted(FigureCanvasBase.get_supported_filetypes())
    if path.suffix.lower().lstrip(".") not in allowed:
        raise UsageError(
            f"--out {str(path)!r}: not an image suffix ({path.suffix or 'none'}); "
            f"use one of {', '.join('.' + s for s in allowed)}"
        )
    if path.is_dir():
        raise UsageError(f"--out {str(path)!r} is a folder; give a file name such as {path / 'demo.png'}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {str(path)!r}: cannot create its folder: {exc}") from exc


def _run_demo(args: argparse.Namespace) -> int:
    from . import plotting, scenarios
    from .lcu import LCUField

    if args.poses < 0:
        raise UsageError(f"--poses must be >= 0, got {args.poses}")
    _prepare_image_path(args.out)
    t0 = time.perf_counter()
    try:
        sc = scenarios.load(args.scenario)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    field = LCUField(sc.robot, sc.workspace, DEMO_V, DEMO_T)
    res = plotting.lcu_along_path(
        sc.robot, sc.workspace, sc.path, DEMO_V * DEMO_T, field=field, V=DEMO_V, T=DEMO_T
    )
    estimated = res.estimated
    assert estimated is not None  # a field was given
    t = res.s / DEMO_V
    err = plotting.relative_error(res.exact, estimated)

    fig, (ax_map, ax_lcu) = plotting.new_figure(1, 2, figsize=(13.0, 4.8), width_ratios=[1.25, 1.0])
    plotting.draw_workspace(ax_map, sc.workspace)
    plotting.draw_path(ax_map, sc.path)
    if args.poses:
        idx = np.linspace(0, len(res.poses) - 1, args.poses).round().astype(int)
        plotting.draw_robot(ax_map, sc.robot, res.poses[idx], label="robot")
    i_min = int(np.argmin(res.exact))
    ax_map.plot(*res.poses[i_min, :2], "*", color="magenta", ms=14, zorder=8, label="min exact LCU")
    ax_map.set_xlabel("x [unit]")
    ax_map.set_ylabel("y [unit]")
    ax_map.set_title(f"scenario {sc.name!r}")
    ax_map.legend(loc="upper left", fontsize="small")
    plotting.plot_lcu_along_path(ax_lcu, t, res.exact, estimated)
    ax_lcu.axvline(t[i_min], color="magenta", lw=0.8, ls=":")
    ax_lcu.set_title(
        f"LCU along the path (V = {DEMO_V} unit/s, T = {DEMO_T} s)\n"
        f"relative error mean {np.nanmean(err):.1%}, p95 {np.nanpercentile(err, 95):.1%}",
        fontsize="medium",
    )
    try:
        out = plotting.save_figure(fig, args.out)
    except OSError as exc:
        raise UsageError(f"cannot write {args.out}: {exc}") from exc

    x, y, th = res.poses[i_min]
    print(
        f"scenario {sc.name}: path length {sc.path.length:.2f} unit, "
        f"{len(res.s)} poses every {DEMO_V * DEMO_T} unit"
    )
    print(
        f"exact LCU: min {res.exact.min():.3f} at s = {res.s[i_min]:.1f} unit "
        f"(x = {x:.2f}, y = {y:.2f}, theta = {th:.3f} rad), median {np.median(res.exact):.3f}"
    )
    print(
        f"estimated LCU: min {estimated.min():.3f}, median {np.median(estimated):.3f}; "
        f"relative error mean {np.nanmean(err):.1%}, 95th percentile {np.nanpercentile(err, 95):.1%}"
    )
    print(f"figure: {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


# ---------------------------------------------------------------------- templates
def _add_templates(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "templates",
        help="build (or find) the LCU field templates of a robot",
        description=(
            "Build the estimated field's templates (docs/definitions.md, Estimated field) for the robot "
            "in FILE (a robot mapping with 'vertices' and 'wheelbase', or a scenario file with a 'robot') "
            "into the template cache, on all cores (or as Ray tasks, --backend ray) with a progress bar; "
            "nothing to do if they are shipped or cached already. Prints the cache key and the file."
        ),
    )
    p.add_argument("--robot", type=Path, help="robot or scenario .json (default robot if none)")
    p.add_argument("--V", type=float, default=1.0, help="nominal speed [unit/s] (default: 1)")
    p.add_argument("--T", type=float, default=0.5, help="control period [s] (default: 0.5)")
    p.add_argument("--u-max", type=float, default=10.0, help="cap of the LCU values (default: 10)")
    p.add_argument("--cache", type=Path, default=None, help="cache folder (default: the user cache)")
    p.add_argument("--coarse", action="store_true", help="the quick coarse templates only")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_backend_options(p, "in this process, on all cores; ray: one task per chunk of rows")
    p.set_defaults(func=_run_templates)


def _run_templates(args: argparse.Namespace) -> int:
    import json

    from .geometry.robot import Robot
    from .lcu import templates as tpl

    robot = Robot.default()
    if args.robot is not None:
        try:
            data = json.loads(args.robot.read_text())
            robot = Robot.from_dict(data["robot"] if isinstance(data, dict) and "robot" in data else data)
        except (OSError, ValueError, TypeError, KeyError) as exc:
            msg = f"--robot {str(args.robot)!r}: not a readable robot or scenario file ({exc})"
            raise UsageError(msg) from exc
    try:
        spec = tpl.TemplateSpec(robot, args.V, args.T, u_max=args.u_max)
        if args.coarse:
            spec = tpl.coarse_spec(spec)
        directory = Path(args.cache) if args.cache is not None else tpl.cache_dir()
        shipped = (tpl._SHIPPED_DIR / f"{spec.key}.npz").is_file()
        start = time.perf_counter()
        with _executor(args, 1 if args.backend == "local" else None) as executor:
            tpl.load_templates(
                spec, cache=directory, progress=not args.no_progress, reuse=False, executor=executor
            )
    except (ValueError, ConnectionError) as exc:
        raise UsageError(str(exc)) from exc
    where = tpl._SHIPPED_DIR if shipped else directory
    print(f"templates {spec.key}: {where / (spec.key + '.npz')} ({time.perf_counter() - start:.1f} s)")
    return 0


#: Subcommands of :mod:`agents.cli` and their help lines; their arguments are parsed there.
AGENT_COMMANDS = {
    "bench": "benchmark the agents and policies (episodes, summary.md, plots)",
    "train": "train stable-baselines3 policies on random corridors (extra rl), one or a sweep",
}


def _add_agent_commands(sub: argparse._SubParsersAction) -> None:
    """List :data:`AGENT_COMMANDS`, without their arguments (``--help`` included): :func:`main`
    passes what follows the command to ``agents.cli``."""
    for name, text in AGENT_COMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)


#: Functions that each add one subcommand (see the module docstring).
_COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_demo,
    _add_agent_commands,
    _add_templates,
)


# ---------------------------------------------------------------------- main
def _run_agent_command(command: str, argv: list[str]) -> int:
    """``cuf-gym <command> argv...`` by :func:`agents.cli.main` (imported now)."""
    try:
        from agents.cli import main as agents_main
    except ImportError as exc:
        print(
            f"cuf-gym: error: {command} needs the agents package, installed with cuf_gym ({exc})",
            file=sys.stderr,
        )
        return 2
    return agents_main([command, *argv])


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`_COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="cuf-gym",
        description="Control-uncertainty fields (LCU/LCUF) for differential-drive robots.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``cuf-gym`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status.

    ``--help`` and argument errors raise ``SystemExit`` as in :mod:`argparse`.
    """
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if args.command in AGENT_COMMANDS:
        return _run_agent_command(args.command, rest)
    if rest:
        parser.parse_args(argv)  # argparse's error for the unknown arguments (exits)
    try:
        return int(args.func(args))
    except UsageError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
