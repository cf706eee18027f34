"""The decorator of the package's allocation-free Numba kernels."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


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
