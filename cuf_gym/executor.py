"""Run one function over many items, on this machine's processes or on a Ray cluster.

The benchmark runner (``cuf-gym bench``), RL seed sweeps (``cuf-gym train --seeds``) and
the template build (``cuf-gym templates``) hand their work to an :class:`Executor`:
``executor.imap(fn, items)`` calls ``fn(item)`` for every item and yields an
:class:`Outcome` per item **as it finishes** (so a progress bar advances), whichever
backend runs it:

- ``"local"`` (:class:`LocalExecutor`): ``workers=1`` calls ``fn`` in this process;
  more run it in a ``ProcessPoolExecutor`` of ``spawn`` processes (Numba's threads do not
  survive ``fork``), each set up once by ``initializer``.
- ``"ray"`` (:class:`RayExecutor`, the ``distributed`` extra, ``pip install
  "cuf_gym[distributed]"``): one Ray task per item (one CPU each) on the cluster at
  ``address``, or on a local Ray instance when no address is given (and none is
  running); ``ray.wait`` hands the results back as they finish.

``fn`` and the items must pickle (``fn`` a module-level function or a
``functools.partial`` of one). An exception raised by ``fn`` is reported in its outcome
(:attr:`Outcome.error`, the formatted traceback) and not retried: it is the item's
result, the same on either backend. A **worker process that dies** (killed, out of
memory, a segfault in a kernel) is not an error of the item: the item runs again, up to
``retries`` more times, and only then is reported as an error, so a deterministic crash
does not loop forever. Ray reruns just the dead worker's task (``max_retries``). A
``ProcessPoolExecutor`` cannot tell which of its processes died and fails every pending
future (``BrokenProcessPool``): the local backend then reruns the items that were in
flight each in a fresh one-process pool of its own (so a crash is pinned on its item),
and goes on with the rest on a fresh pool. It keeps at most ``workers`` items in flight,
so a crash costs at most the items that were running.

A local worker process does not outlive the process that started it: a daemon thread
polls its parent (every :data:`PARENT_POLL_S`) and ends the worker when the parent is
gone, so a parent killed with ``SIGKILL`` (which runs no clean-up) leaves no orphan
workers, nor (once they are gone) a ``multiprocessing`` resource tracker.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import threading
import time
import traceback
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from types import ModuleType, TracebackType
from typing import Any, Generic, TypeVar

__all__ = [
    "BACKENDS",
    "INSTALL_HINT",
    "DEFAULT_RETRIES",
    "Executor",
    "LocalExecutor",
    "MissingRay",
    "Outcome",
    "PARENT_POLL_S",
    "RayExecutor",
    "make_executor",
    "single_thread",
]

T = TypeVar("T")
R = TypeVar("R")

#: The backends of :func:`make_executor` (``--backend``).
BACKENDS = ("local", "ray")
#: How to install the Ray backend.
INSTALL_HINT = 'pip install "cuf_gym[distributed]"'
#: Reruns of an item whose worker process died, before it is reported as an error.
DEFAULT_RETRIES = 2
#: How often [s] a local worker process checks that its parent is alive.
PARENT_POLL_S = 0.5


class MissingRay(ImportError):
    """The Ray backend was asked for and ``ray`` is not installed."""


@dataclass(frozen=True)
class Outcome(Generic[T, R]):
    """The result of one item: ``value`` (``error`` is None) or ``error`` (a formatted
    traceback, or why its worker died; ``value`` is None).

    :param index: the item's position in the sequence given to :meth:`Executor.imap`.
    """

    index: int
    item: T
    value: R | None
    error: str | None = None


def single_thread() -> None:
    """Worker set-up: one thread for Numba and (if installed) torch, in each worker
    process, so that ``workers`` processes use ``workers`` cores."""
    import numba

    numba.set_num_threads(1)
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)


def _exit_with(parent: int) -> None:
    """Poll until this process's parent is no longer the process ``parent`` (it died and
    this one was handed to another), then end this process at once."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _start_worker(initializer: Callable[[], None] | None) -> None:
    """Set-up of a local worker process: a daemon thread that ends it when the process
    that started it dies (:func:`_exit_with`), then ``initializer``."""
    parent = multiprocessing.parent_process()
    if parent is not None and parent.pid is not None:
        threading.Thread(target=_exit_with, args=(parent.pid,), name="parent-watch", daemon=True).start()
    if initializer is not None:
        initializer()


def _died(retries: int) -> str:
    return f"its worker process died {retries + 1} times running it (not rerun again)"


class Executor(ABC):
    """Runs ``fn`` over items (see the module docstring); a context manager that
    releases its processes or its Ray connection on exit."""

    #: ``"local"`` or ``"ray"``.
    backend: str

    @abstractmethod
    def imap(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Outcome[T, R]]:
        """One :class:`Outcome` per item of ``items``, in the order they finish."""

    @abstractmethod
    def close(self) -> None:
        """Release what the executor started."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class LocalExecutor(Executor):
    """Processes on this machine.

    :param workers: processes (default ``os.cpu_count()``); 1 calls ``fn`` in this
        process, without ``initializer``.
    :param initializer: called once in each worker process before its first item.
    :param retries: reruns of an item whose worker process died.
    """

    backend = "local"

    def __init__(
        self,
        workers: int | None = None,
        *,
        initializer: Callable[[], None] | None = single_thread,
        retries: int = DEFAULT_RETRIES,
    ) -> None:
        self.workers = (os.cpu_count() or 1) if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        self.initializer = initializer
        self.retries = int(retries)

    def close(self) -> None:
        """Nothing to release: every pool ends with its :meth:`imap`."""

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        setup = functools.partial(_start_worker, self.initializer)
        return ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=setup)

    def imap(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Outcome[T, R]]:
        if self.workers == 1:
            for i, item in enumerate(items):
                try:
                    value = fn(item)
                except Exception:
                    yield Outcome(i, item, None, traceback.format_exc())
                else:
                    yield Outcome(i, item, value)
            return
        todo = deque(range(len(items)))
        while todo:
            suspects: list[int] = []
            yield from self._pool_pass(fn, items, todo, suspects)
            yield from self._apart(fn, items, suspects)  # pins a crash on its item

    def _pool_pass(
        self, fn: Callable[[T], R], items: Sequence[T], todo: deque[int], suspects: list[int]
    ) -> Iterator[Outcome[T, R]]:
        """Run ``todo`` (consumed) on one pool, at most ``workers`` in flight, until it is
        done or a worker dies; then the unfinished in-flight items go to ``suspects``."""
        pool = self._pool(min(self.workers, len(todo)))
        running: dict[Future, int] = {}
        try:
            while todo or running:
                broken = False
                while todo and len(running) < self.workers:
                    try:
                        future = pool.submit(fn, items[todo[0]])
                    except BrokenProcessPool:  # a worker died since the last wait
                        broken = True
                        break
                    running[future] = todo.popleft()
                if broken:
                    done = {future for future in running if future.done()}
                else:
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    exc = future.exception()
                    if isinstance(exc, BrokenProcessPool):
                        broken = True
                        continue
                    i = running.pop(future)
                    if exc is None:
                        yield Outcome(i, items[i], future.result())
                    else:
                        yield Outcome(i, items[i], None, "".join(traceback.format_exception(exc)))
                if broken:
                    suspects.extend(sorted(running.values()))
                    return
        finally:  # an interrupt waits for the running items only
            pool.shutdown(wait=True, cancel_futures=True)

    def _apart(
        self, fn: Callable[[T], R], items: Sequence[T], suspects: list[int]
    ) -> Iterator[Outcome[T, R]]:
        """The items that were in flight when a worker died, each in a one-process pool
        of its own (side by side, as they ran), each rerun up to ``retries`` times while
        its process dies (the first death was in the shared pool)."""
        deaths = dict.fromkeys(suspects, 1)
        pools: dict[int, ProcessPoolExecutor] = {}
        running: dict[Future, int] = {}

        def start(i: int) -> None:
            pools[i] = self._pool(1)
            running[pools[i].submit(fn, items[i])] = i

        try:
            for i in suspects:
                start(i)
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    i = running.pop(future)
                    pools.pop(i).shutdown(wait=True)
                    exc = future.exception()
                    if isinstance(exc, BrokenProcessPool):
                        deaths[i] += 1
                        if deaths[i] <= self.retries:
                            start(i)
                        else:
                            yield Outcome(i, items[i], None, _died(self.retries))
                    elif exc is not None:
                        yield Outcome(i, items[i], None, "".join(traceback.format_exception(exc)))
                    else:
                        yield Outcome(i, items[i], future.result())
        finally:
            for pool in pools.values():
                pool.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------- Ray
def _import_ray() -> ModuleType:
    try:
        import ray
    except ImportError as exc:
        raise MissingRay(f"the ray backend needs ray: {INSTALL_HINT} ({exc})") from None
    return ray


#: Initializers already run in this (Ray worker) process.
_INITIALIZED: set[Callable[[], None]] = set()


def _ray_call(job: tuple[Callable[[Any], Any], Callable[[], None] | None], item: Any) -> Any:
    """Body of a Ray task: ``initializer`` once per worker process, then ``fn(item)``."""
    fn, initializer = job
    if initializer is not None and initializer not in _INITIALIZED:
        initializer()
        _INITIALIZED.add(initializer)
    return fn(item)


@functools.cache
def _remote(retries: int) -> Any:
    """:func:`_ray_call` as a Ray remote function (one CPU, ``max_retries`` reruns when
    its worker dies; an exception of ``fn`` is not retried)."""
    ray = _import_ray()
    return ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(_ray_call)


class RayExecutor(Executor):
    """Ray tasks, one per item.

    :param address: a running cluster (``ray start --head`` prints it; ``"auto"``: the one
        on this machine); None: connect to the instance this process already started
        (``ray.init``) or start a local one (stopped again by :meth:`close`).
    :param workers: at most this many tasks in flight (default: as many as the cluster
        runs); a local instance started here gets this many CPUs.
    :param initializer: called once in each Ray worker process before its first item.
    :param retries: reruns of a task whose worker died (Ray's ``max_retries``).
    :raises MissingRay: ``ray`` is not installed.
    """

    backend = "ray"

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        *,
        initializer: Callable[[], None] | None = single_thread,
        retries: int = DEFAULT_RETRIES,
    ) -> None:
        self._ray = _import_ray()
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.address = address
        self.workers = workers
        self.initializer = initializer
        self.retries = int(retries)
        self._started = False

    def _connect(self) -> None:
        ray = self._ray
        if ray.is_initialized():
            return
        if self.address is not None:
            ray.init(address=self.address, logging_level="warning")
        else:
            ray.init(num_cpus=self.workers, include_dashboard=False, logging_level="warning")
        self._started = True

    def close(self) -> None:
        """Disconnect from the cluster (stop the local instance) if this executor
        connected; an instance started by the caller keeps running."""
        if self._started:
            self._ray.shutdown()
            self._started = False

    def imap(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[Outcome[T, R]]:
        if not items:
            return
        ray = self._ray
        self._connect()
        remote = _remote(self.retries)
        job = ray.put((fn, self.initializer))
        window = len(items) if self.workers is None else self.workers
        pending: dict[Any, int] = {}
        queue = iter(range(len(items)))

        def submit() -> None:
            i = next(queue, None)
            if i is not None:
                pending[remote.remote(job, items[i])] = i

        for _ in range(min(window, len(items))):
            submit()
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    i = pending.pop(ref)
                    submit()
                    try:
                        value = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:  # fn raised: its traceback
                        yield Outcome(i, items[i], None, str(exc))
                    except ray.exceptions.RayError as exc:  # the worker or its node died
                        yield Outcome(i, items[i], None, f"{_died(self.retries)}: {type(exc).__name__}")
                    else:
                        yield Outcome(i, items[i], value)
        finally:  # an interrupt: drop what has not finished
            for ref in pending:
                ray.cancel(ref)


def make_executor(
    backend: str = "local",
    *,
    workers: int | None = None,
    address: str | None = None,
    initializer: Callable[[], None] | None = single_thread,
    retries: int = DEFAULT_RETRIES,
) -> Executor:
    """The executor of ``backend`` (``"local"`` or ``"ray"``).

    :param workers: local processes (default all cores; 1: this process), or Ray tasks
        in flight (default: the cluster's CPUs).
    :param address: the Ray cluster (``--address``); only with ``backend="ray"``.
    :raises MissingRay: ``backend="ray"`` without ``ray`` installed.
    :raises ValueError: another backend, ``workers < 1``, or an address for ``"local"``.
    """
    if backend == "local":
        if address is not None:
            raise ValueError("--address needs --backend ray")
        return LocalExecutor(workers, initializer=initializer, retries=retries)
    if backend == "ray":
        return RayExecutor(address, workers, initializer=initializer, retries=retries)
    raise ValueError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
