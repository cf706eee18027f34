"""The decorator of the package's allocation-free Numba kernels, and the cache stamp that
keeps compiled kernels in step with the kernels they call.

Numba's on-disk cache (``cache=True``) checks a function's own source file only, but the
compiled code it stores holds every kernel the function calls, often from other modules
(the follower's kernels call the field's, the field's call the geometry's). Editing one
of those would leave the callers' caches stale: silently the old code. So every kernel
of ``cuf_gym`` and ``agents`` is cached by :class:`_PackageCacheLocator`, whose stamp
covers all the modules of both packages that compile with Numba: a change to any of them
recompiles them all.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from numba import njit
from numba.core import caching

F = TypeVar("F", bound=Callable[..., Any])

#: The package directories whose kernels share one cache stamp (``agents`` sits beside
#: ``cuf_gym``, in the repository and when installed).
_ROOTS = tuple(p for p in (Path(__file__).parent, Path(__file__).parent.parent / "agents") if p.is_dir())


def _kernel_sources(roots: tuple[Path, ...]) -> list[Path]:
    """The modules under ``roots`` that compile with Numba (those importing it, directly
    or through this module)."""
    out = []
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            text = path.read_text(encoding="utf-8", errors="replace")
            if "numba" in text or "_jit import" in text:
                out.append(path)
    return out


def source_stamp(roots: tuple[Path, ...]) -> str:
    """Digest of the path, modification time and size of every kernel module under
    ``roots``: it changes when any of them does."""
    h = hashlib.sha256()
    for path in _kernel_sources(roots):
        st = path.stat()
        h.update(f"{path}\0{st.st_mtime_ns}\0{st.st_size}\0".encode())
    return h.hexdigest()


@functools.cache
def _package_stamp() -> str:
    return source_stamp(_ROOTS)


class _PackageCacheLocator(caching.InTreeCacheLocator):
    """Numba's in-tree cache (``__pycache__`` beside the module) for functions of
    ``cuf_gym`` and ``agents``, stamped by :func:`source_stamp` of both packages instead
    of the function's own file."""

    @classmethod
    def from_function(cls, py_func, py_file):  # type: ignore[no-untyped-def]
        path = Path(os.path.abspath(py_file))
        if not any(path.is_relative_to(root) for root in _ROOTS):
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self) -> str:
        return _package_stamp()


if _PackageCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _PackageCacheLocator)


def kernel(func: F | None = None, /, *, inline: bool = False) -> Any:
    """``numba.njit(cache=True)`` without reference counting (``_nrt=False``), for a
    kernel that allocates nothing and calls only such kernels: passing arrays between
    reference-counted functions costs an atomic increment and decrement per array and
    call, which dominated the hot loops. ``inline=True`` inlines the kernel into its
    callers. Use as ``@kernel`` or ``@kernel(inline=True)``."""
    options = {"cache": True, "_nrt": False, "inline": "always" if inline else "never"}

    def wrap(f: F) -> F:
        return njit(**options)(f)  # type: ignore[no-any-return, call-overload]

    return wrap if func is None else wrap(func)
