"""One BLAS thread while a planner optimizes.

SciPy's L-BFGS-B calls BLAS on vectors of a few dozen entries; with OpenBLAS's thread pool
on a busy machine each call then waits for idle threads (measured: 3 ms per iteration
instead of 0.06 ms, for 32 variables on 2 loaded cores). :func:`single_blas_thread` sets
every loaded OpenBLAS (NumPy's and SciPy's bundled copies, or a system one) to one thread
and restores the previous counts on exit, as ``threadpoolctl.threadpool_limits(1)``
does; without an OpenBLAS (or its symbols) it does nothing. Results do not depend on it.
"""

from __future__ import annotations

import ctypes
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["single_blas_thread"]

_LOCK = threading.Lock()
_LIBS: list[tuple[Any, Any]] | None = None
_PREFIXES = ("scipy_openblas", "openblas")
_SUFFIXES = ("64_", "_64", "")


def _openblas_libs() -> list[tuple[Any, Any]]:
    """``(get_num_threads, set_num_threads)`` of every OpenBLAS mapped into the process."""
    paths: list[str] = []
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                path = line.rsplit(" ", 1)[-1].strip()
                name = os.path.basename(path).lower()
                if "openblas" in name and ".so" in name and path not in paths:
                    paths.append(path)
    except OSError:
        return []
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix in _PREFIXES:
            pair = None
            for suffix in _SUFFIXES:
                get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
                put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    pair = (get, put)
                    break
            if pair is not None:
                pair[0].restype = ctypes.c_int
                pair[1].argtypes = [ctypes.c_int]
                out.append(pair)
                break
    return out


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the block with one OpenBLAS thread (see the module docstring)."""
    global _LIBS
    with _LOCK:
        if _LIBS is None:
            _LIBS = _openblas_libs()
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
