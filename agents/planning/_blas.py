"""One BLAS thread while a planner optimizes.

SciPy's L-BFGS-B calls BLAS on vectors of a few dozen entries; with OpenBLAS's thread pool
on a busy machine each call then waits for idle threads (measured: 3 ms per iteration
instead of 0.06 ms, for 32 variables on 2 loaded cores). :func:`single_blas_thread` sets
every loaded OpenBLAS (NumPy's and SciPy's bundled copies, or a system one; found by
:func:`cuf_gym._compat.openblas_thread_controls`) to one thread and restores the previous
counts on exit, as ``threadpoolctl.threadpool_limits(1)`` does; without an OpenBLAS (or
its symbols) it does nothing. Results do not depend on it.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from cuf_gym._compat import openblas_thread_controls

__all__ = ["single_blas_thread"]

_LOCK = threading.Lock()
_LIBS: list[tuple[Any, Any]] | None = None


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with one OpenBLAS thread (see the module docstring)."""
    global _LIBS
    with _LOCK:
        if _LIBS is None:
            _LIBS = openblas_thread_controls()
        libs = _LIBS
        before = [int(get()) for get, _ in libs]
        for _, put in libs:
            put(1)
    try:
        yield
    finally:
        with _LOCK:
            for (_, put), n in zip(libs, before, strict=True):
                put(max(1, n))
