"""The local executor's workers do not outlive the bench: when the main process of a
``cuf-gym bench`` on 2 worker processes is killed (``SIGKILL``, no clean-up), its workers
and the ``multiprocessing`` resource tracker are gone within seconds."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.bench import runner

ROOT = Path(__file__).resolve().parents[1]
#: A long bench on 2 worker processes, its folder the first argument.
_LONG_BENCH = """
import sys
from agents.bench import runner
from agents.bench.config import BenchConfig

config = BenchConfig(agents=("ConventionalFollower",), maps=("straight",), corridor_seeds=(),
                     cu_robots=(0.1,), seeds=100_000, env_kwargs={"time_limit": 10.0})
runner.run(config, sys.argv[1], workers=2, progress=False)
"""


def _parents() -> dict[int, int]:
    """Parent pid of every live (not zombie) process, from ``/proc``."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone meanwhile
            continue
        if fields[0] != "Z":
            parents[int(entry.name)] = int(fields[1])
    return parents


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid``."""
    parents, found, todo = _parents(), set(), [pid]
    while todo:
        parent = todo.pop()
        children = {c for c, p in parents.items() if p == parent}
        todo.extend(children - found)
        found |= children
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads processes from /proc")
def test_a_killed_bench_leaves_no_workers_behind(tmp_path):
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:  # a file, not a pipe nobody reads (a full pipe would stall it)
        main = subprocess.Popen(
            [sys.executable, "-c", _LONG_BENCH, str(tmp_path)],
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
            stdout=subprocess.DEVNULL,
            stderr=err,
        )
    try:
        deadline = time.monotonic() + 600
        results = tmp_path / runner.RESULTS_NAME
        while not (results.exists() and results.read_bytes().count(b"\n") >= 3):  # workers at work
            assert main.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "the bench never got going"
            time.sleep(0.2)
        family = _descendants(main.pid)
        assert len(family) >= 2  # the two workers (and the resource tracker)
    finally:
        main.kill()  # SIGKILL: no clean-up in the main process
        main.wait()
    deadline = time.monotonic() + 10.0
    while (left := family & set(_parents())) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not left, f"processes {sorted(left)} outlived the bench's main process"
