"""Train the study's missing runs, ``jobs`` at a time, each in its own process; with
``commit``, commit each run's folder as it finishes (so that a sweep interrupted on one
machine resumes on another from what is committed)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from .plan import Run, runs

__all__ = ["train_missing", "train_one"]

_ROOT = Path(__file__).resolve().parents[2]


def train_one(run: Run) -> Path:
    """Train ``run`` into its folder (atomically: :func:`agents.rl.train.train`)."""
    from agents.rl.train import train

    command = f"python -m benchmarks.rl_study train --variants {run.variant} --seed {run.seed}"
    return train(run.config, run.folder, progress_bar=False, command=command)


def _commit(run: Run) -> None:
    """Commit the run's folder alone (retrying while another git command holds the index)."""
    rel = run.folder.relative_to(_ROOT)
    for _ in range(30):
        add = subprocess.run(["git", "add", "--", str(rel)], cwd=_ROOT, capture_output=True, text=True)
        if add.returncode == 0:
            msg = f"RL study: {run.variant} seed {run.seed} trained"
            body = f"{run.config.steps} steps of {run.config.env} ({run.config.obs_mode})."
            done = subprocess.run(
                ["git", "commit", "-q", "-m", msg, "-m", body, "--", str(rel)],
                cwd=_ROOT, capture_output=True, text=True,
            )  # fmt: skip
            if done.returncode == 0:
                return
        time.sleep(2.0)
    print(f"could not commit {rel}: {add.stderr or done.stderr}", file=sys.stderr)


def train_missing(variants: list[str] | None, seed: int | None, jobs: int, commit: bool) -> int:
    """Train every missing run of ``variants`` (and ``seed``, if given), ``jobs`` at a time;
    returns the number of runs that failed."""
    todo = [r for r in runs(variants) if not r.done and (seed is None or r.seed == seed)]
    print(f"{len(todo)} runs to train: {todo}", flush=True)
    running: list[tuple[Run, subprocess.Popen]] = []
    failed = 0
    while todo or running:
        while todo and len(running) < jobs:
            run = todo.pop(0)
            code = f"from benchmarks.rl_study.train_runs import train_one; from benchmarks.rl_study.plan import Run; train_one(Run({run.variant!r}, {run.seed}))"  # noqa: E501
            running.append((run, subprocess.Popen([sys.executable, "-c", code], cwd=_ROOT)))
            print(f"{time.strftime('%H:%M:%S')} started {run}", flush=True)
        time.sleep(5.0)
        for run, proc in list(running):
            if proc.poll() is None:
                continue
            running.remove((run, proc))
            ok = proc.returncode == 0 and run.done
            failed += not ok
            print(f"{time.strftime('%H:%M:%S')} {'finished' if ok else 'FAILED'} {run}", flush=True)
            if ok and commit:
                _commit(run)
    return failed
