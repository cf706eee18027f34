"""Checks of user-given arguments shared by the envs, geometry, paths, fields and agents.

Each check returns the value in its plain Python form (``float``, ``int``, ``bool`` or a
float64 array) or raises an exception whose message names the argument:

- ``TypeError`` when the value is of the wrong kind (a string, ``None``, a dict, a bool
  where a number is meant);
- ``ValueError`` when it is of the right kind but out of range (NaN, inf, negative, a
  fraction such as ``2.7`` where an integer is meant, the wrong shape).

Numbers are :class:`numbers.Real` (``int``, ``float``, numpy integer and float scalars,
0-d numpy arrays of those); ``bool`` and ``numpy.bool_`` are never numbers here.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["array", "flag", "integer", "non_negative", "number", "positive", "vector"]


def _is_bool(value: object) -> bool:
    return isinstance(value, bool | np.bool_)


def _scalar(value: object) -> object:
    """A 0-d numpy array as its scalar; anything else unchanged."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return value[()]
    return value


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def number(
    value: object,
    name: str,
    unit: str = "",
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a finite float in the interval from ``low`` to ``high`` (each end
    included unless ``low_open`` / ``high_open``).

    :param name: the argument's name, for the messages.
    :param unit: its unit (``"s"``, ``"unit"``), for the messages.
    :raises TypeError: not a real number (or a bool).
    :raises ValueError: NaN, infinite or outside the interval.
    """
    value = _scalar(value)
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}{_unit(unit)} must be a number, got {type(value).__name__} {value!r}")
    x = float(value)
    below = x <= low if low_open else x < low
    above = x >= high if high_open else x > high
    if not math.isfinite(x) or below or above:
        interval = _interval(low, high, low_open, high_open)
        raise ValueError(f"{name}{_unit(unit)} must be {interval}, got {value!r}")
    return x


def _interval(low: float, high: float, low_open: bool, high_open: bool) -> str:
    """``a finite number > 0``, ``a finite number in [0, 1)``, ... for the messages."""
    if math.isinf(low) and math.isinf(high):
        return "a finite number"
    if math.isinf(high):
        return f"a finite number {'>' if low_open else '>='} {low:g}"
    if math.isinf(low):
        return f"a finite number {'<' if high_open else '<='} {high:g}"
    return f"a finite number in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def positive(value: object, name: str, unit: str = "", *, high: float = math.inf) -> float:
    """:func:`number` ``> 0`` (and ``<= high``)."""
    return number(value, name, unit, low=0.0, low_open=True, high=high)


def non_negative(value: object, name: str, unit: str = "", *, high: float = math.inf) -> float:
    """:func:`number` ``>= 0`` (and ``<= high``)."""
    return number(value, name, unit, low=0.0, high=high)


def integer(value: object, name: str, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (an end ``None`` is open). A float is
    accepted only when it holds an integer exactly (``3.0``), never truncated (``2.7``).

    :raises TypeError: not a real number (or a bool).
    :raises ValueError: a fraction, NaN, infinite or outside the range.
    """
    value = _scalar(value)
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if isinstance(value, numbers.Integral):
        n = int(value)
    else:
        x = float(value)
        if not (math.isfinite(x) and x.is_integer()):
            raise ValueError(f"{name} must be an integer, got {value!r} (not truncated)")
        n = int(x)
    if (low is not None and n < low) or (high is not None and n > high):
        lo = "" if low is None else f" >= {low}"
        hi = "" if high is None else f" <= {high}"
        raise ValueError(f"{name} must be an integer{lo}{' and' if lo and hi else ''}{hi}, got {value!r}")
    return n


def flag(value: object, name: str) -> bool:
    """``value`` as a ``bool``; ``TypeError`` unless it is one (``bool`` or ``numpy.bool_``)."""
    if not _is_bool(value):
        raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def array(value: object, name: str, what: str = "numbers") -> NDArray[np.float64]:
    """``value`` (nested sequences or an array of numbers, any shape) as a float64 array;
    ``what`` describes it in the messages, e.g. ``"an (N, 2, 2) array of numbers"``.

    :raises TypeError: a string, a dict, ``None``, bools, or entries that are not numbers.
    :raises ValueError: ragged nesting.
    """
    def got() -> str:  # only for a message: the repr of a large array costs milliseconds
        return f"{type(value).__name__} {value!r:.80}"

    if isinstance(value, str | bytes | dict) or value is None:
        raise TypeError(f"{name} must be {what}, got {got()}")
    try:
        arr = np.asarray(value)
    except ValueError:  # ragged nesting
        raise ValueError(f"{name} must be {what}, got ragged {got()}") from None
    if arr.size and arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be {what}, got {got()}")
    return arr.astype(np.float64)


def vector(value: object, name: str, size: int, what: str = "") -> NDArray[np.float64]:
    """``value`` as a float64 array of ``size`` finite numbers (``what`` describes them in
    the messages, e.g. ``"(x, y, theta) [unit, unit, rad]"``).

    :raises TypeError: not a sequence of numbers (:func:`array`), or a single number.
    :raises ValueError: ragged, of another length, or holding NaN or inf.
    """
    label = f"{name} {what}".rstrip()
    if not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{label} must be a sequence of {size} numbers, got {type(value).__name__} {value!r}")
    arr = array(value, label, f"{size} numbers")
    if arr.shape != (size,):
        raise ValueError(f"{label} must be {size} numbers, got shape {arr.shape}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label} must be finite, got {value!r}")
    return arr
