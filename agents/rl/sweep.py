"""Seed and hyper-parameter sweeps of :func:`.train.train` (``cuf-gym train --seeds ...``).

A sweep is a list of :class:`SweepPoint`: one stable-baselines3 training job each, with
its own folder ``out/<point name>`` (``seed-0``, ``seed-1_learning_rate-0.0001``, ...)
holding what :func:`~.train.train` writes (``model.zip``, ``normalize.json``,
``meta.json``, ``evaluations.npz``, ``checkpoints/``), so every point loads with
``agents.load_policy(folder)``. The jobs run on an executor of :mod:`cuf_gym.executor`:
one after another in this process or in local processes (``backend="local"``), or one
Ray task each (``backend="ray"``) on a cluster. A job trains in a temporary folder of
its worker and returns the files, which this process writes (``meta.json`` last), so
the folders land on the machine that runs the sweep, with no shared file system, and a
folder is complete or absent. A point whose folder holds its ``meta.json`` (for the same
configuration) is skipped, so an interrupted sweep resumes; a folder that holds another
configuration's run is refused. A job whose
worker dies is trained again from the start (a bounded number of times); a job that
raises is reported in :attr:`SweepResult.errors` and the others go on.

Why SB3 jobs as Ray tasks and not RLlib or Ray Tune: the shipped policies, their loader
and the benchmark are stable-baselines3 (an RLlib policy would be another format and
another set of hyper-parameters to tune); a job is one process with one torch thread
(the env step is cheap beside the networks), so one job per CPU is the right grain and
plain tasks give it, with the same executor, progress bar and resume rule as the
benchmark; Tune's schedulers would need SB3's learning loop to report to them, which a
grid of seeds and values does not need.
"""

from __future__ import annotations

import functools
import itertools
import json
import re
import shlex
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from cuf_gym.executor import make_executor

from .config import TrainConfig

__all__ = ["SweepPoint", "SweepResult", "run_sweep", "sweep_points"]


@dataclass(frozen=True)
class SweepPoint:
    """One training job of a sweep: its folder name and its configuration."""

    name: str
    config: TrainConfig


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: the folders trained now, those skipped (already
    trained), and the points that raised (name: formatted error)."""

    out: Path
    trained: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)


def _label(value: Any) -> str:
    """``value`` for a folder name: its JSON's words and numbers joined by ``-``
    (``{"net_arch": [64, 64]}``: ``net_arch-64-64``)."""
    text = value if isinstance(value, str) else json.dumps(value)
    return "-".join(re.findall(r"-?[A-Za-z0-9_.+]+", text)) or "none"


def sweep_points(
    base: TrainConfig, seeds: Sequence[int], grid: Mapping[str, Sequence[Any]] | None = None
) -> list[SweepPoint]:
    """Every combination of ``seeds`` and the hyper-parameter values of ``grid``
    (stable-baselines3 keyword arguments, overriding ``base.hyperparameters``), named
    ``seed-<s>`` and ``_<name>-<value>`` for each entry of ``grid`` in its order.

    >>> [p.name for p in sweep_points(TrainConfig(), [0, 1], {"learning_rate": [1e-4, 3e-4]})]
    ['seed-0_learning_rate-0.0001', 'seed-0_learning_rate-0.0003',
     'seed-1_learning_rate-0.0001', 'seed-1_learning_rate-0.0003']
    """
    grid = dict(grid or {})
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds has duplicates: {list(seeds)}")
    points = []
    for seed in seeds:
        for values in itertools.product(*grid.values()):
            overrides = dict(zip(grid, values, strict=True))
            name = "_".join([f"seed-{int(seed)}", *(f"{k}-{_label(v)}" for k, v in overrides.items())])
            hp = {**base.hyperparameters, **overrides}
            points.append(SweepPoint(name, replace(base, seed=int(seed), hyperparameters=hp)))
    return points


def _trained(folder: Path, config: TrainConfig) -> bool:
    """Whether ``folder`` holds a finished run of ``config`` (its ``meta.json``); raises
    ``ValueError`` if it holds another configuration's."""
    meta = folder / "meta.json"
    if not meta.is_file():
        return False
    recorded = json.loads(meta.read_text()).get("config")
    if recorded != json.loads(json.dumps(config.to_dict())):
        raise ValueError(f"{folder} holds a run of another configuration: use another --out")
    return True


def _train_point(command: str, point: SweepPoint) -> dict[str, bytes]:
    """One job (in a worker, maybe on another machine): train ``point`` in a temporary
    folder and return its files (relative path: content) for the driver to write."""
    from .train import train

    note = f"{command}  # point {point.name}"
    with tempfile.TemporaryDirectory(prefix="cuf_gym_train.") as tmp:
        folder = train(point.config, Path(tmp), progress_bar=False, command=note)
        return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _write_run(folder: Path, files: dict[str, bytes]) -> None:
    """Write a job's files into ``folder``, ``meta.json`` last (it marks the run done)."""
    for name in sorted(files, key=lambda n: n == "meta.json"):
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(files[name])


def run_sweep(
    points: Sequence[SweepPoint],
    out: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    command: str | None = None,
) -> SweepResult:
    """Train every point not yet trained into ``out/<point name>``.

    :param backend: ``"local"`` or ``"ray"`` (:func:`cuf_gym.executor.make_executor`).
    :param workers: local processes (default all cores; 1: one after another in this
        process) or Ray tasks in flight (default: the cluster's CPUs).
    :param address: the Ray cluster (default: a local Ray instance).
    :param progress: a progress bar over the jobs.
    :param command: the command line recorded in each ``meta.json`` (default ``sys.argv``).
    :raises ValueError: duplicate point names, a folder of another configuration, or a
        bad backend or ``workers``.
    :raises cuf_gym.executor.MissingRay: ``backend="ray"`` without ``ray`` installed.
    """
    names = [p.name for p in points]
    if len(set(names)) != len(names):
        raise ValueError(f"sweep points with the same name: {names}")
    out = Path(out)
    executor = make_executor(backend, workers=workers, address=address)
    result = SweepResult(out)
    todo = []
    for p in points:
        if _trained(out / p.name, p.config):
            result.skipped.append(out / p.name)
        else:
            todo.append(p)
    if not todo:
        return result
    out.mkdir(parents=True, exist_ok=True)
    if command is None:
        command = " ".join([Path(sys.argv[0]).name] + [shlex.quote(a) for a in sys.argv[1:]])
    bar = tqdm(total=len(todo), desc="cuf-gym train", unit="run", disable=not progress)
    with executor, bar:
        for outcome in executor.imap(functools.partial(_train_point, command), todo):
            if outcome.value is None:
                result.errors[outcome.item.name] = str(outcome.error)
            else:
                _write_run(out / outcome.item.name, outcome.value)
                result.trained.append(out / outcome.item.name)
            bar.update()
    return result
