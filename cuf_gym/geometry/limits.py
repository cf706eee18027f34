"""The coordinate range that every geometric query accepts.

Poses ``(x, y, theta)`` [unit, unit, rad] and segment endpoints [unit] must be finite and
at most :data:`MAX_COORDINATE` in absolute value. Beyond it the float64 rounding of the
kernels' products (``1e6 * 1e6`` carries ~1e-4 of absolute error) is far above the
tolerances of the collision and bisection tests, so a result there would be meaningless.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_COORDINATE", "check_coordinates", "check_pose"]

#: Largest accepted absolute value of a coordinate [unit] or heading [rad].
MAX_COORDINATE = 1.0e6


def check_coordinates(values: NDArray[np.float64], what: str) -> None:
    """Raise ``ValueError`` naming the first row of ``values`` (``(..., d)``, float) that
    is not finite or exceeds :data:`MAX_COORDINATE`; ``what`` names the rows
    ("configuration", "segment", ...), numbered when there are several."""
    arr = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(arr)
    if finite.all() and not np.any(np.abs(arr) > MAX_COORDINATE):
        return
    rows = arr.reshape(-1, arr.shape[-1]) if arr.ndim else arr.reshape(1, 1)
    bad_finite = ~np.isfinite(rows).all(axis=1)
    bad = bad_finite if bad_finite.any() else np.any(np.abs(rows) > MAX_COORDINATE, axis=1)
    i = int(np.argmax(bad))
    label = f"{what} {i}" if len(rows) > 1 else what
    if bad_finite.any():
        raise ValueError(f"{label} = {rows[i].tolist()} is not finite (NaN or inf); pass finite values")
    raise ValueError(
        f"{label} = {rows[i].tolist()} is beyond MAX_COORDINATE = {MAX_COORDINATE:g} "
        "(unit or rad); shift the origin or rescale the map"
    )


def check_pose(x: float, y: float, theta: float, what: str = "configuration") -> None:
    """:func:`check_coordinates` for one pose given as floats (a cheap test first: this
    guards per-step queries)."""
    if abs(x) <= MAX_COORDINATE and abs(y) <= MAX_COORDINATE and abs(theta) <= MAX_COORDINATE:
        return  # also False for NaN, which then takes the full test below
    check_coordinates(np.array([[x, y, theta]], dtype=np.float64), what)
