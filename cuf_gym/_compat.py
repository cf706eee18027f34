"""Every use of a dependency's private API by ``cuf_gym`` and ``agents``, in one module.

Each entry says what it relies on and the versions it was verified on: *run* (the test
suite passed on that version) or *read* (the names and behaviour it relies on were read
in that version's source). :data:`VERIFIED` holds the ranges; ``tests/test_compat.py``
fails, naming the entries to re-verify, when an installed version falls outside them,
and checks each entry's behaviour on the installed versions.

pymunk is imported only when a pymunk entry is first used (the kernel modules import
this module through :mod:`cuf_gym._jit`; only the simulation needs pymunk).
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable
from typing import Any, NamedTuple

from numba.core import caching

__all__ = [
    "NJIT_WITHOUT_NRT",
    "VERIFIED",
    "Verified",
    "InTreeCacheLocator",
    "numba_cache_locator",
    "openblas_thread_controls",
    "prepend_cache_locator",
]  # and place_body, overlaps (module __getattr__)

class Verified(NamedTuple):
    """The versions ``lowest <= v < below`` of a distribution that ``entries`` (names in
    this module) were verified on (each entry's docstring says how)."""

    lowest: str
    below: str
    entries: tuple[str, ...]


#: Distribution name -> the versions the entries relying on it were verified on.
VERIFIED: dict[str, Verified] = {
    "numba": Verified(
        "0.59",
        "0.69",
        ("InTreeCacheLocator", "NJIT_WITHOUT_NRT", "prepend_cache_locator", "numba_cache_locator"),
    ),
    "pymunk": Verified("7.0", "7.5", ("place_body", "overlaps")),
    "numpy": Verified("2.4", "2.5", ("openblas_thread_controls",)),
    "scipy": Verified("1.17", "1.18", ("openblas_thread_controls",)),
}

# ---------------------------------------------------------------------- numba
#: Numba's locator of the on-disk cache in ``__pycache__`` beside a function's module
#: (``numba.core.caching.InTreeCacheLocator``, named ``_InTreeCacheLocator`` before
#: 0.62). Relies on its ``from_function(py_func, py_file)`` class method and its
#: overridable ``get_source_stamp()``, whose value the cache index stores and compares
#: for equality. Run on numba 0.68.1; read in 0.59.0-0.67.0.
InTreeCacheLocator: type = (
    caching.InTreeCacheLocator
    if hasattr(caching, "InTreeCacheLocator")
    else caching._InTreeCacheLocator  # type: ignore[attr-defined]
)

#: ``numba.njit`` options compiling a function without reference counting: the private
#: ``_nrt`` flag (``numba.core.options``, mapped to the ``nrt`` target option). Such a
#: function must not allocate arrays. Run on numba 0.68.1; read in 0.59.0-0.67.0.
NJIT_WITHOUT_NRT: dict[str, Any] = {"_nrt": False}


def prepend_cache_locator(locator: type[Any]) -> None:
    """Make ``locator`` the first cache locator Numba tries for every function compiled
    with ``cache=True`` after this call (once; a second call does nothing).

    Relies on ``numba.core.caching.CacheImpl._locator_classes``, the list that a
    dispatcher's cache walks in order when ``cache=True`` is set, taking the first
    locator whose ``from_function`` does not return ``None``. The environment variable
    ``NUMBA_CACHE_LOCATOR_CLASSES`` (numba >= 0.62) replaces that list and bypasses this.
    Run on numba 0.68.1; read in 0.59.0-0.67.0."""
    classes = caching.CacheImpl._locator_classes
    if locator not in classes:
        classes.insert(0, locator)


def numba_cache_locator(dispatcher: Any) -> Any:
    """The cache locator a ``cache=True`` dispatcher chose (``dispatcher._cache._impl._locator``).

    Relies on the dispatcher's ``_cache`` (a ``FunctionCache``), its ``_impl`` (a
    ``CacheImpl``) and the ``_locator`` that ``CacheImpl.__init__`` stores. Run on numba
    0.68.1; read in 0.59.0-0.67.0."""
    return dispatcher._cache._impl._locator


# ---------------------------------------------------------------------- pymunk
def _pymunk_entries() -> dict[str, Callable[..., Any]]:
    """Define :func:`place_body` and :func:`overlaps` (they import pymunk, which only the
    simulation needs: importing this module, as every kernel module does through
    :mod:`cuf_gym._jit`, must not)."""
    import pymunk
    from pymunk._chipmunk import ffi, lib

    set_position, set_angle = lib.cpBodySetPosition, lib.cpBodySetAngle
    reindex, shape_query, null = lib.cpSpaceReindexShapesForBody, lib.cpSpaceShapeQuery, ffi.NULL

    def place_body(space: pymunk.Space, body: pymunk.Body, x: float, y: float, theta: float) -> None:
        """``body.position = (x, y)`` [unit], ``body.angle = theta`` [rad] and
        ``space.reindex_shapes_for_body(body)``: the Chipmunk calls those make, without
        pymunk's Python wrappers (they run at every simulation substep).

        Relies on ``pymunk._chipmunk.lib`` (Chipmunk's cffi module) with
        ``cpBodySetPosition``, ``cpBodySetAngle`` and ``cpSpaceReindexShapesForBody``, and
        on the cffi handles ``Body._body`` and ``Space._space``. Run on pymunk 7.4.0; read
        in 7.0.0-7.3.0."""
        b = body._body
        set_position(b, (x, y))
        set_angle(b, theta)
        reindex(space._space, b)

    def overlaps(space: pymunk.Space, shape: pymunk.Shape) -> bool:
        """``bool(space.shape_query(shape))`` without building the list of hits: whether a
        non-sensor shape of ``space`` overlaps ``shape``.

        Relies on Chipmunk's ``cpSpaceShapeQuery`` (what ``shape_query`` calls, with a
        Python callback per hit that builds its contact set) accepting a ``NULL`` callback
        and returning whether any shape overlapped, and on the handles ``Space._space`` and
        ``Shape._shape``. Run on pymunk 7.4.0; read in 7.0.0-7.3.0."""
        return bool(shape_query(space._space, shape._shape, null, null))

    return {"place_body": place_body, "overlaps": overlaps}


def __getattr__(name: str) -> Callable[..., Any]:
    """The pymunk entries, ``place_body`` and ``overlaps`` (:func:`_pymunk_entries`),
    defined on first access."""
    if name not in ("place_body", "overlaps"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    entries = _pymunk_entries()
    globals().update(entries)
    return entries[name]


# ---------------------------------------------------------------------- BLAS
_OPENBLAS_PREFIXES = ("scipy_openblas", "openblas")
_OPENBLAS_SUFFIXES = ("64_", "_64", "")


def openblas_thread_controls() -> list[tuple[Any, Any]]:
    """``(get_num_threads, set_num_threads)`` ctypes functions of every OpenBLAS mapped
    into the process (NumPy's and SciPy's bundled copies, or a system one); empty where
    none is found (or ``/proc/self/maps`` is missing), so callers degrade to doing nothing.

    Relies on the Linux ``/proc/self/maps`` listing the loaded shared libraries and on
    OpenBLAS's exported ``<prefix>_get_num_threads<suffix>`` /
    ``<prefix>_set_num_threads<suffix>`` (prefix ``scipy_openblas`` or ``openblas``,
    suffix ``64_``, ``_64`` or none), what ``threadpoolctl`` also uses. Run on NumPy 2.4.6
    and SciPy 1.17.1 (their wheels' ``scipy_openblas`` builds)."""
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
        for prefix in _OPENBLAS_PREFIXES:
            pair = None
            for suffix in _OPENBLAS_SUFFIXES:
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
