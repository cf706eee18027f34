"""Ship the run of each variant chosen on the validation set (:func:`.report.chosen_runs`):
its folder is copied to ``agents/rl/policies/<variant>`` with :data:`CHECK_NAME`, its
recorded outcomes on :data:`CHECK_TASKS` (validation episodes), which a test reruns so a
policy that no longer does what it did is noticed."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from agents.rl.policies import POLICY_DIR

from .evaluate import RESULTS_DIR, TASK_SETS
from .plan import RUNS_DIR
from .report import chosen_runs

__all__ = ["CHECK_NAME", "CHECK_TASKS", "ship"]

#: The file of a shipped policy's recorded check episodes.
CHECK_NAME = "check.json"
#: ``(scenario, cu_robot, start index)`` of the check episodes: the first validation
#: corridor at ``cu_robot`` 0.2, from each start kind.
CHECK_TASKS = tuple((f"corridor-{TASK_SETS['validation'][0][0]}", 0.2, k) for k in (0, 1, 2))


def ship() -> list[Path]:
    """Copy each variant's chosen run into ``agents/rl/policies/<variant>`` (replacing
    what is there) with its :data:`CHECK_NAME`; returns the folders written.

    :raises ValueError: there are no validation records, or a check episode of a chosen run
        has none.
    """
    path = RESULTS_DIR / "validation.jsonl"
    records = (
        [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []
    )
    if not records:
        raise ValueError(
            f"no validation records in {path}: run python -m benchmarks.rl_study evaluate validation"
        )
    written = []
    for variant, run in chosen_runs(records).items():
        mine = {(r["scenario"], r["cu_robot"], r["seed"]): r for r in records if r["agent"] == run}
        missing = [t for t in CHECK_TASKS if t not in mine]
        if missing:
            raise ValueError(f"{run} has no validation record of the check episodes {missing}")
        episodes = [
            {
                "scenario": t[0],
                "cu_robot": t[1],
                "seed": t[2],
                **{k: mine[t][k] for k in ("success", "steps")},
            }
            for t in CHECK_TASKS
        ]
        src, dst = RUNS_DIR / run, POLICY_DIR / variant
        tmp = dst.with_name(f".{variant}.shipping")
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.copytree(src, tmp)
        (tmp / CHECK_NAME).write_text(json.dumps({"run": run, "episodes": episodes}, indent=1) + "\n")
        shutil.rmtree(dst, ignore_errors=True)
        tmp.rename(dst)
        written.append(dst)
    return written
