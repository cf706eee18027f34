"""The decorator of the package's allocation-free Numba kernels, and the cache stamp that
keeps compiled kernels in step with the kernels they call.

Numba's on-disk cache (``cache=True``) checks a function's own source file only, but the
compiled code it stores holds every kernel the function calls, often from other modules
(the follower's kernels call the field's, the field's call the geometry's). Editing one
of those would leave the callers' caches stale: silently the old code. So every kernel of
a *kernel package* is cached by :class:`_PackageCacheLocator`, whose stamp covers all the
modules that compile with Numba in that package and in ``cuf_gym`` (whose kernels every
kernel package builds on): a change to any of them recompiles them all. ``cuf_gym`` is a
kernel package; another one (``agents``) registers itself with
:func:`register_kernel_package` before any of its modules defines a kernel.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from numba import njit

from . import _compat

F = TypeVar("F", bound=Callable[..., Any])

#: The directory of ``cuf_gym``, the kernel package every other one builds on.
PACKAGE_ROOT = Path(__file__).resolve().parent
#: The kernel packages' directories, ``cuf_gym``'s first (:func:`register_kernel_package`).
_ROOTS: list[Path] = [PACKAGE_ROOT]


def register_kernel_package(root: str | Path) -> None:
    """Cache the kernels under the package directory ``root`` with the stamp of its and
    ``cuf_gym``'s kernel modules (see the module docstring). Call it before the package
    defines its first kernel (from its ``__init__``); registering again does nothing.

    :raises ValueError: when ``root`` is not a directory.
    """
    path = Path(root).resolve()
    if not path.is_dir():
        raise ValueError(f"root = {str(root)!r} is not a directory")
    if path not in _ROOTS:
        _ROOTS.append(path)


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


def stamp_roots(root: Path) -> tuple[Path, ...]:
    """The directories whose kernel modules stamp the kernels of the kernel package at
    ``root``: ``cuf_gym``'s, then ``root`` unless it is ``cuf_gym``."""
    return (PACKAGE_ROOT,) if root == PACKAGE_ROOT else (PACKAGE_ROOT, root)


@functools.cache
def _package_stamp(root: Path) -> str:
    return source_stamp(stamp_roots(root))


class _PackageCacheLocator(_compat.InTreeCacheLocator):
    """Numba's in-tree cache (``__pycache__`` beside the module) for the functions of the
    registered kernel packages, stamped by :func:`source_stamp` of :func:`stamp_roots`
    instead of the function's own file."""

    #: The kernel package the function belongs to.
    _stamp_root: Path

    @classmethod
    def from_function(cls, py_func, py_file):  # type: ignore[no-untyped-def]
        path = Path(os.path.abspath(py_file)).resolve()
        root = next((r for r in _ROOTS if path.is_relative_to(r)), None)
        if root is None:
            return None
        locator = super().from_function(py_func, py_file)
        if locator is not None:
            locator._stamp_root = root
        return locator

    def get_source_stamp(self) -> str:
        return _package_stamp(self._stamp_root)


_compat.prepend_cache_locator(_PackageCacheLocator)


def kernel(func: F | None = None, /, *, inline: bool = False) -> Any:
    """``numba.njit(cache=True)`` without reference counting (``_nrt=False``), for a
    kernel that allocates nothing and calls only such kernels: passing arrays between
    reference-counted functions costs an atomic increment and decrement per array and
    call, which dominated the hot loops. ``inline=True`` inlines the kernel into its
    callers. Use as ``@kernel`` or ``@kernel(inline=True)``."""
    options = {"cache": True, **_compat.NJIT_WITHOUT_NRT, "inline": "always" if inline else "never"}

    def wrap(f: F) -> F:
        return njit(**options)(f)  # type: ignore[no-any-return, call-overload]

    return wrap if func is None else wrap(func)
