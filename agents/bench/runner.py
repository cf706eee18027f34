"""Run a :class:`~.config.BenchConfig` on all cores into a resumable JSON Lines file.

File format (``results.jsonl``): the first line is a header ``{"format":
"cuf_gym.bench", "version": 3, "fingerprint": ..., "config": ..., "environment": ...}``,
then one :func:`~.episode.run_record` per line in the order episodes finished; blank
lines are ignored. A rerun with the same config fingerprint skips the episode keys
already in the file (by key, whatever their order) and appends the rest; an incomplete
last line (an interrupted write: no newline, not JSON) is dropped with a warning and its
episode run again. A file with another fingerprint (another config, ``cuf_gym``
version, LCU field or env) or format version is refused (:class:`ResultsMismatch`),
never mixed in.

Every line is checked (:func:`read_results`): a record must have every field of
:data:`~.episode.RECORD_FIELDS` with its type and be an episode of the configuration
(its agent, scenario, ``cu_robot`` and seed), and no episode may appear twice. A file
that breaks a rule is refused (:class:`ResultsDamaged`, naming the file and the line);
``repair=True`` (``--repair``) keeps its valid records, each episode once (the first),
rewrites the file atomically and reports the lines it dropped.

One writer at a time: :func:`run` holds a lock on the output folder (``LOCK_NAME``, a
``filelock.FileLock``) while it reads and appends; a second run on the same folder is
refused at once (:class:`ResultsLocked`) rather than waiting. The lock is the operating
system's, so a killed run leaves none behind.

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

import contextlib
import functools
import json
import os
import pickle
import platform
import sys
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
from filelock import FileLock, Timeout
from tqdm import tqdm

from cuf_gym.executor import LocalExecutor, make_executor

from ..base import Agent
from .config import BenchConfig
from .episode import Cache, EpisodeKey, record_problem, run_record, scenario_group
from .registry import PATH_FOLLOWING, AgentSpec, agent_specs

__all__ = [
    "FORMAT",
    "LOCK_NAME",
    "RESULTS_NAME",
    "VERSION",
    "AgentFactory",
    "EpisodeError",
    "ResultsDamaged",
    "ResultsLocked",
    "ResultsMismatch",
    "RunResult",
    "environment",
    "episode_keys",
    "read_results",
    "run",
]

FORMAT = "cuf_gym.bench"
#: Format version of the results file (2: records carry ``start_kind``, starts keyed by
#: scenario, seed and ``cu_robot``; 3: and the navigation fields).
VERSION = 3
#: Name of the results file in the output folder.
RESULTS_NAME = "results.jsonl"
#: Name of the lock file a run holds in the output folder.
LOCK_NAME = RESULTS_NAME + ".lock"
_PACKAGES = ("cuf_gym", "numpy", "scipy", "numba", "pymunk", "gymnasium", "stable-baselines3", "torch")

#: A caller's agent: builds the agent for an env (``cuf_gym/PathFollowing-v1``).
AgentFactory = Callable[[gym.Env], Agent]


class ResultsMismatch(ValueError):
    """The results file was written by another configuration or version."""


class ResultsDamaged(ValueError):
    """A line of the results file is not a valid record of the configuration (or the
    file has no header); the message names the file and the line."""


class ResultsLocked(OSError):
    """Another run holds the output folder's lock."""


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
    :param records: every record of the file (earlier runs' and this run's), each
        episode once.
    :param ran: episodes run now; ``skipped``: already in the file.
    :param errors: episodes that raised (not in the file).
    :param dropped: with ``repair=True``, why each line left out of the file was
        (``"line N: ..."``; how many: its length).
    """

    path: Path
    header: dict[str, Any]
    records: list[dict[str, Any]]
    ran: int
    skipped: int
    errors: list[EpisodeError] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)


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


def _config_problem(record: dict[str, Any], config: BenchConfig) -> str | None:
    """Why a (well-formed) record is not an episode of ``config``, or ``None``."""
    if record["agent"] not in config.agents:
        return f"unknown agent {record['agent']!r} (this configuration runs {', '.join(config.agents)})"
    if record["scenario"] not in config.scenarios:
        runs = ", ".join(config.scenarios)
        return f"unknown scenario {record['scenario']!r} (this configuration runs {runs})"
    if float(record["cu_robot"]) not in config.cu_robots:
        return f"unknown cu_robot {record['cu_robot']!r} (this configuration runs {list(config.cu_robots)})"
    if not 0 <= record["seed"] < config.seeds:
        return f"seed {record['seed']} outside this configuration's 0 .. {config.seeds - 1}"
    if record["group"] != scenario_group(record["scenario"]):
        return f"group {record['group']!r} is not the group of scenario {record['scenario']!r}"
    return None


@dataclass
class _Scan:
    """What :func:`_scan` found in a results file."""

    header: dict[str, Any]
    #: The valid records, each episode once (its first line), in file order.
    records: list[dict[str, Any]]
    #: ``"line N: why"`` of every other non-blank line.
    problems: list[str]
    #: Bytes of the file up to its incomplete last line (the whole file when none).
    complete: int
    #: The incomplete last line's number, or 0.
    incomplete: int


def _parse(raw: bytes) -> tuple[Any, str | None]:
    """A line's JSON value, or why it has none."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        return None, f"not UTF-8 text (byte {exc.start} is {raw[exc.start : exc.start + 1]!r})"
    try:
        return json.loads(text), None
    except json.JSONDecodeError as exc:
        return None, f"not JSON ({exc.msg} at column {exc.colno})"


def _check_header(path: Path, number: int, value: Any, fingerprint: str | None) -> dict[str, Any]:
    """The header line ``value`` (line ``number``); raises unless it is a header of this
    format version (and of ``fingerprint`` when given)."""
    if not (isinstance(value, dict) and value.get("format") == FORMAT):
        raise ResultsDamaged(f"{path} is not a cuf_gym bench results file (line {number} is no header)")
    if not (isinstance(value.get("fingerprint"), str) and isinstance(value.get("config"), dict)):
        raise ResultsDamaged(f"{path}: line {number}: the header has no fingerprint or config")
    if value.get("version") != VERSION:
        raise ResultsMismatch(
            f"{path} is a results file of format version {value.get('version')!r}, this cuf_gym writes "
            f"version {VERSION}: pass --fresh to overwrite it or --out for another folder"
        )
    if fingerprint is not None and value["fingerprint"] != fingerprint:
        raise ResultsMismatch(
            f"{path} holds results of configuration {value['fingerprint']}, this run is {fingerprint} "
            "(another configuration, cuf_gym version, LCU field or env): pass --fresh to overwrite it "
            "or --out for another folder"
        )
    return value


def _scan(path: Path, config: BenchConfig | None, fingerprint: str | None) -> _Scan:
    """Every line of ``path`` checked: the header (:func:`_check_header`), then each
    record (:func:`~.episode.record_problem`, membership of ``config`` when given, one
    line per episode). Blank lines are skipped; the bytes after the last newline are an
    incomplete last line when they are not JSON."""
    data = path.read_bytes()
    lines = data.split(b"\n")
    complete, incomplete = len(data), 0
    header: dict[str, Any] | None = None
    records: list[dict[str, Any]] = []
    problems: list[str] = []
    first: dict[EpisodeKey, int] = {}
    for number, raw in enumerate(lines, 1):
        if not raw.strip():
            continue
        value, problem = _parse(raw)
        if problem is not None and number == len(lines):  # no newline after it: cut short
            complete, incomplete = len(data) - len(raw), number
            break
        if header is None:
            if problem is not None:
                raise ResultsDamaged(f"{path}: line {number}: {problem}, where the header should be")
            header = _check_header(path, number, value, fingerprint)
            continue
        problem = problem or record_problem(value)
        if problem is None and config is not None:
            problem = _config_problem(value, config)
        if problem is None:
            key = _key(value)
            if key in first:
                problem = f"episode {tuple(key)} again (first on line {first[key]})"
            else:
                first[key] = number
                records.append(value)
        if problem is not None:
            problems.append(f"line {number}: {problem}")
    if header is None:
        raise ResultsDamaged(f"{path} is not a cuf_gym bench results file (no header line)")
    return _Scan(header, records, problems, complete, incomplete)


def _refuse(path: Path, problems: list[str]) -> ResultsDamaged:
    more = f" ({len(problems) - 1} more such lines)" if len(problems) > 1 else ""
    return ResultsDamaged(
        f"{path}: {problems[0]}{more}; --repair (repair=True) keeps the valid records, --fresh starts anew"
    )


def read_results(
    path: Path, config: BenchConfig | None = None
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The header and records of a results file, every line checked (see the module
    docstring; blank lines are skipped). An incomplete last line is left out with a
    warning (the file is not changed).

    :param config: also check that every record is an episode of this configuration
        (its fingerprint is not checked here: :func:`run` does).
    :raises ResultsDamaged: no header, or a line that is not a valid record (of
        ``config``), or an episode twice; the message names the file and the line.
    :raises ResultsMismatch: the header is of another format version.
    """
    path = Path(path)
    scan = _scan(path, config, None)
    if scan.problems:
        raise _refuse(path, scan.problems)
    if scan.incomplete:
        _warn_incomplete(path, scan)
    return scan.header, scan.records


def _warn_incomplete(path: Path, scan: _Scan) -> None:
    warnings.warn(
        f"{path}: dropped an incomplete last line (line {scan.incomplete}); its episode runs again",
        stacklevel=3,
    )


def _header(config: BenchConfig, fingerprint: str) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "version": VERSION,
        "fingerprint": fingerprint,
        "config": config.to_dict(),
        "environment": environment(),
    }


def _replace_file(path: Path, lines: list[dict[str, Any]]) -> None:
    """Write ``lines`` (JSON values, one a line) to ``path`` atomically: a temporary file
    beside it, synced, then renamed over it."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w") as f:
        f.writelines(json.dumps(line) + "\n" for line in lines)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _open_results(
    path: Path, config: BenchConfig, fingerprint: str, fresh: bool, repair: bool
) -> tuple[dict[str, Any], list[dict[str, Any]], list[str]]:
    """The header and records of ``path`` (created with a header and no records when
    absent or ``fresh``) and the lines ``repair`` dropped; the file is left ready to
    append to (an incomplete last line cut off, with a warning)."""
    if not path.exists() or fresh:
        header = _header(config, fingerprint)
        _replace_file(path, [header])
        return header, [], []
    scan = _scan(path, config, fingerprint)
    if scan.problems and not repair:
        raise _refuse(path, scan.problems)
    if repair and (scan.problems or scan.incomplete):
        dropped = scan.problems + ([f"line {scan.incomplete}: incomplete"] if scan.incomplete else [])
        _replace_file(path, [scan.header, *scan.records])
        return scan.header, scan.records, dropped
    if scan.incomplete:
        _warn_incomplete(path, scan)
    _cut(path, scan.complete)
    return scan.header, scan.records, []


def _cut(path: Path, size: int) -> None:
    """Cut ``path`` to its first ``size`` bytes (``>= 1``) and end it with a newline, so
    the next record starts a line of its own."""
    with path.open("r+b") as f:
        f.truncate(size)
        f.seek(size - 1)
        if f.read(1) != b"\n":
            f.write(b"\n")


@contextlib.contextmanager
def _writer_lock(out: Path) -> Iterator[None]:
    """Hold the lock of the output folder ``out``, or raise :class:`ResultsLocked` at once."""
    lock_path = out / LOCK_NAME
    lock = FileLock(str(lock_path), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise ResultsLocked(
            f"another cuf-gym bench is writing into {out} (it holds the lock {lock_path}); "
            "wait for it to finish or use another --out"
        ) from None
    try:
        yield
    finally:
        lock.release()


def _qualified(obj: object) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', type(obj).__qualname__)}"


def _own_specs(agents: Mapping[str, AgentFactory | AgentSpec] | None) -> dict[str, AgentSpec]:
    """The caller's agents as specs: a factory runs on ``cuf_gym/PathFollowing-v1`` with
    the config's env keyword arguments, its identity the factory's qualified name."""
    if agents is None:
        return {}
    shipped = agent_specs()
    own: dict[str, AgentSpec] = {}
    for name, make in agents.items():
        if not (isinstance(name, str) and name.strip() and name.isprintable()):
            raise ValueError(f"agents: a name must be a printable, non-blank string, got {name!r}")
        if name in shipped:
            raise ValueError(f"agents: {name!r} is the name of a shipped agent; give yours another")
        if isinstance(make, AgentSpec):
            own[name] = make if make.name == name else replace(make, name=name)
        elif callable(make):
            own[name] = AgentSpec(name, PATH_FOLLOWING, {}, make, identity={"factory": _qualified(make)})
        else:
            raise TypeError(f"agents[{name!r}] must be a callable env -> Agent or an AgentSpec, got {make!r}")
    return own


def _check_pickles(own: Mapping[str, AgentSpec]) -> None:
    """Raise ``ValueError`` for a factory of ``own`` that worker processes cannot receive."""
    for name, spec in own.items():
        try:
            pickle.dumps(spec.make)
        except (pickle.PicklingError, AttributeError, TypeError) as exc:
            raise ValueError(
                f"agents[{name!r}]: the factory does not pickle ({exc}), so worker processes cannot run "
                "it: make it a module-level function or class, or pass workers=1"
            ) from None


@dataclass(frozen=True)
class _Job:
    """What a worker needs besides the key: the config and the caller's agents (the
    registry's are rebuilt in each worker)."""

    config: BenchConfig
    own: Mapping[str, AgentSpec]


#: Envs and agents of the episodes a worker process ran, reused by its next ones.
_WORKER_CACHE: Cache = {}


def _work(job: _Job, key: EpisodeKey) -> dict[str, Any]:
    """One episode's record, in a worker process (its envs and agents kept)."""
    specs = {**agent_specs(), **job.own} if job.own else None
    return run_record(key, job.config.env_kwargs, _WORKER_CACHE, job.config.lcu_stride, specs)


def run(
    config: BenchConfig,
    out: Path,
    *,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    fresh: bool = False,
    repair: bool = False,
    agents: Mapping[str, AgentFactory | AgentSpec] | None = None,
    progress: bool = True,
) -> RunResult:
    """Run every episode of ``config`` not yet in ``out / results.jsonl``.

    The file, its header and the records are the same whichever backend ran them (a
    run started on one resumes on the other); records differ only in
    :data:`~.episode.TIMING_FIELDS`.

    Your own agent runs beside the shipped ones, on the same episodes (the same starts
    and seeds), when you pass its factory (a callable ``env -> Agent``; it runs on
    ``cuf_gym/PathFollowing-v1``; an :class:`~.registry.AgentSpec` picks another env,
    keyword arguments or the shield)::

        from agents.bench import BenchConfig, run, write_report
        from my_package import MyFollower  # an agents.base.Agent, built from the env

        config = BenchConfig.default(agents=("RobustFollower",))
        result = run(config, "bench_mine", agents={"MyFollower": MyFollower})
        write_report(result.records, "bench_mine", result.header)

    With worker processes (``workers`` > 1, local backend) the factory must pickle: a
    module-level function or class. Its name and qualified name enter the fingerprint;
    pass ``fresh=True`` after changing its code.

    :param out: the output folder (created).
    :param workers: processes (default ``os.cpu_count()``; 1 runs in this process), or
        with ``backend="ray"`` Ray tasks in flight (default: the cluster's CPUs).
    :param backend: ``"local"`` (processes on this machine) or ``"ray"``
        (:mod:`cuf_gym.executor`).
    :param address: the Ray cluster (default: a local Ray instance).
    :param fresh: start the file anew instead of resuming it.
    :param repair: keep the valid records of a damaged file (each episode once), rewrite
        it and resume; :attr:`RunResult.dropped` says which lines went.
    :param agents: your agents by name, run after ``config.agents``.
    :param progress: show a tqdm progress bar (stderr).
    :raises ResultsMismatch: the file holds another configuration's results.
    :raises ResultsDamaged: a line of the file is not a valid record (without ``repair``).
    :raises ResultsLocked: another run is writing into ``out``.
    :raises ValueError: an agent of ``config`` is not registered, one of ``agents`` is
        named like a shipped one or does not pickle for worker processes, ``workers < 1``,
        an unknown backend, or both ``fresh`` and ``repair``.
    :raises TypeError: a value of ``agents`` is neither a callable nor an ``AgentSpec``.
    :raises cuf_gym.executor.MissingRay: ``backend="ray"`` without ``ray`` installed.
    """
    if fresh and repair:
        raise ValueError("fresh and repair exclude each other: fresh discards the file, repair keeps it")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with _writer_lock(out):  # first, so that a second writer is refused at once
        own = _own_specs(agents)
        config = replace(config, agents=config.agents + tuple(a for a in own if a not in config.agents))
        specs = {**agent_specs(), **own}
        unknown = [a for a in config.agents if a not in specs]
        if unknown:
            raise ValueError(f"unknown agents {unknown}; known: {sorted(specs)}")
        executor = make_executor(backend, workers=workers, address=address)  # checks them, starts nothing
        if isinstance(executor, LocalExecutor) and executor.workers > 1:
            _check_pickles(own)
        path = out / RESULTS_NAME
        header, records, dropped = _open_results(path, config, config.fingerprint(specs), fresh, repair)
        done = {_key(r) for r in records}
        todo = [k for k in episode_keys(config) if k not in done]
        result = RunResult(path, header, records, 0, len(done), dropped=dropped)
        if not todo:
            return result
        bar = tqdm(total=len(todo), desc="cuf-gym bench", unit="episode", disable=not progress)
        with executor, bar, path.open("a") as f:
            for outcome in executor.imap(functools.partial(_work, _Job(config, own)), todo):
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
