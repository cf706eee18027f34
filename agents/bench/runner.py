"""Run a :class:`~.config.BenchConfig` on all cores into a resumable JSON Lines file.

File format (``results.jsonl``): the first line is a header ``{"format":
"cuf_gym.bench", "version": 1, "fingerprint": ..., "config": ..., "environment": ...}``,
then one :func:`~.episode.run_record` per line in the order episodes finished. A rerun
with the same config fingerprint skips the keys already in the file and appends the
rest; a truncated last line (an interrupted write) is dropped with a warning and its
episode run again. A file with another fingerprint (another config or ``cuf_gym``
version) is refused (:class:`ResultsMismatch`), never mixed in.

Episodes run on an executor of :mod:`cuf_gym.executor`: worker processes on this
machine (``backend="local"``, ``spawn``; in place with ``workers=1``) or Ray tasks on a
cluster (``backend="ray"``); each worker keeps its envs and agents per agent, scenario
and ``cu_robot``. The results file is the same whichever backend wrote it (its header
does not name the backend), so a run started on one resumes on the other. An episode
that raises is reported in :attr:`RunResult.errors` and not written, so a rerun tries it
again; the others are kept. An episode whose worker process dies is rerun (a bounded
number of times, then reported as an error); finished episodes are never lost or run
twice.
"""

from __future__ import annotations

import functools
import json
import platform
import sys
import warnings
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from tqdm import tqdm

from cuf_gym.executor import make_executor

from .config import BenchConfig
from .episode import Cache, EpisodeKey, run_record
from .registry import agent_specs

__all__ = [
    "FORMAT",
    "RESULTS_NAME",
    "EpisodeError",
    "ResultsMismatch",
    "RunResult",
    "environment",
    "episode_keys",
    "read_results",
    "run",
]

FORMAT = "cuf_gym.bench"
VERSION = 1
#: Name of the results file in the output folder.
RESULTS_NAME = "results.jsonl"
_PACKAGES = ("cuf_gym", "numpy", "scipy", "numba", "pymunk", "gymnasium", "stable-baselines3", "torch")


class ResultsMismatch(ValueError):
    """The results file was written by another configuration or version."""


@dataclass(frozen=True)
class EpisodeError:
    """An episode that raised: its key and the formatted exception."""

    key: EpisodeKey
    error: str


@dataclass
class RunResult:
    """What :func:`run` did.

    :param path: the results file.
    :param header: its header line.
    :param records: every record of the file (earlier runs' and this run's).
    :param ran: episodes run now; ``skipped``: already in the file.
    :param errors: episodes that raised (not in the file).
    """

    path: Path
    header: dict[str, Any]
    records: list[dict[str, Any]]
    ran: int
    skipped: int
    errors: list[EpisodeError] = field(default_factory=list)


def environment() -> dict[str, Any]:
    """Python, platform and package versions, recorded in the header."""
    versions: dict[str, str | None] = {}
    for pkg in _PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    return {"python": sys.version.split()[0], "platform": platform.platform(), "versions": versions}


def episode_keys(config: BenchConfig) -> list[EpisodeKey]:
    """Every cell of ``config``, agent-major (so a worker reuses its envs)."""
    return [
        EpisodeKey(agent, scenario, cu, seed)
        for agent in config.agents
        for scenario in config.scenarios
        for cu in config.cu_robots
        for seed in range(config.seeds)
    ]


def _key(record: dict[str, Any]) -> EpisodeKey:
    return EpisodeKey(record["agent"], record["scenario"], float(record["cu_robot"]), int(record["seed"]))


def read_results(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The header and records of a results file. A last line without its newline or not
    valid JSON (an interrupted write) is dropped from the file with a warning; another
    bad line raises ``ValueError``."""
    data = path.read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()  # b"" when the file ends with a newline
    parsed: list[dict[str, Any]] = []
    for i, line in enumerate(lines):
        try:
            parsed.append(json.loads(line))
        except json.JSONDecodeError:
            if i < len(lines) - 1 or tail:
                raise ValueError(f"{path}: line {i + 1} is not JSON; the file is damaged") from None
            tail = line
            lines.pop()
    if tail:
        warnings.warn(
            f"{path}: dropped an incomplete last line ({len(tail)} bytes); its episode runs again",
            stacklevel=2,
        )
        with path.open("r+b") as f:
            f.truncate(sum(len(line) + 1 for line in lines))
    if not parsed or parsed[0].get("format") != FORMAT:
        raise ValueError(f"{path} is not a cuf_gym bench results file (no header line)")
    return parsed[0], parsed[1:]


def _header(config: BenchConfig) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "version": VERSION,
        "fingerprint": config.fingerprint(),
        "config": config.to_dict(),
        "environment": environment(),
    }


def _open_results(
    path: Path, config: BenchConfig, fresh: bool
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The header and records of ``path`` (created with a header and no records when
    absent or ``fresh``); raises :class:`ResultsMismatch` for another fingerprint."""
    if path.exists() and not fresh:
        header, records = read_results(path)
        if header.get("fingerprint") != config.fingerprint():
            raise ResultsMismatch(
                f"{path} holds results of configuration {header.get('fingerprint')}, this run is "
                f"{config.fingerprint()}: pass --fresh to overwrite it or --out for another folder"
            )
        return header, records
    header = _header(config)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(header) + "\n")
    return header, []


#: Envs and agents of the episodes a worker process ran, reused by its next ones.
_WORKER_CACHE: Cache = {}


def _work(config: BenchConfig, key: EpisodeKey) -> dict[str, Any]:
    """One episode's record, in a worker process (its envs and agents kept)."""
    return run_record(key, config.env_kwargs, _WORKER_CACHE, config.lcu_stride)


def run(
    config: BenchConfig,
    out: Path,
    *,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    fresh: bool = False,
    progress: bool = True,
) -> RunResult:
    """Run every episode of ``config`` not yet in ``out / results.jsonl``.

    The file, its header and the records are the same whichever backend ran them (a
    run started on one resumes on the other); records differ only in
    :data:`~.episode.TIMING_FIELDS`.

    :param out: the output folder (created).
    :param workers: processes (default ``os.cpu_count()``; 1 runs in this process), or
        with ``backend="ray"`` Ray tasks in flight (default: the cluster's CPUs).
    :param backend: ``"local"`` (processes on this machine) or ``"ray"``
        (:mod:`cuf_gym.executor`).
    :param address: the Ray cluster (default: a local Ray instance).
    :param fresh: start the file anew instead of resuming it.
    :param progress: show a tqdm progress bar (stderr).
    :raises ResultsMismatch: the file holds another configuration's results.
    :raises ValueError: an agent of ``config`` is not registered, ``workers < 1``, or an
        unknown backend.
    :raises cuf_gym.executor.MissingRay: ``backend="ray"`` without ``ray`` installed.
    """
    unknown = sorted(set(config.agents) - set(agent_specs()))
    if unknown:
        raise ValueError(f"unknown agents {unknown}; known: {sorted(agent_specs())}")
    executor = make_executor(backend, workers=workers, address=address)  # checks them, starts nothing
    path = Path(out) / RESULTS_NAME
    header, records = _open_results(path, config, fresh)
    done = {_key(r) for r in records}
    todo = [k for k in episode_keys(config) if k not in done]
    result = RunResult(path, header, records, 0, len(done))
    if not todo:
        return result
    bar = tqdm(total=len(todo), desc="cuf-gym bench", unit="episode", disable=not progress)
    with executor, bar, path.open("a") as f:
        for outcome in executor.imap(functools.partial(_work, config), todo):
            key, record = outcome.item, outcome.value
            if record is None:
                result.errors.append(EpisodeError(key, str(outcome.error)))
            else:
                f.write(json.dumps(record) + "\n")
                f.flush()
                result.records.append(record)
                result.ran += 1
            bar.update()
    return result
