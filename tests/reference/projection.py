"""Projection on a reference path without the fast scan's skips: the references that pin
:meth:`cuf_gym.path.ReferencePath.project`. :func:`nearest_piece` evaluates every piece of
the arc-length window (the fast scan skips pieces that cannot be nearest, and must find
the same piece and point bit for bit: ``tests/test_step_fast_paths.py``);
:func:`dense_nearest` sub-samples the whole polyline densely (``tests/test_path.py``).
"""

from __future__ import annotations

import numpy as np

from cuf_gym.path import ReferencePath


def nearest_piece(path: ReferencePath, px: float, py: float, lo: float, hi: float) -> tuple[int, float]:
    """The piece and parameter of the nearest point among the pieces overlapping ``[lo,
    hi]``: every piece evaluated (the first of the smallest squared distance)."""
    s, x, y = path.s, path.x, path.y
    i0 = max(int(np.searchsorted(s, lo, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(s, hi, side="left")), len(s) - 1)
    i1 = max(i1, i0 + 1)
    best, bi, bt = np.inf, i0, 0.0
    for i in range(i0, i1):
        dx, dy = x[i + 1] - x[i], y[i + 1] - y[i]
        l2 = dx * dx + dy * dy
        t = min(max(((px - x[i]) * dx + (py - y[i]) * dy) / l2, 0.0), 1.0) if l2 > 0.0 else 0.0
        ex, ey = x[i] + t * dx - px, y[i] + t * dy - py
        if ex * ex + ey * ey < best:
            best, bi, bt = ex * ex + ey * ey, i, t
    return bi, bt


def dense_nearest(path: ReferencePath, p: np.ndarray) -> tuple[float, float]:
    """Nearest point of the sample polyline: (s, distance), by dense sub-sampling."""
    s = np.linspace(0.0, path.length, 200001)
    pts = path.point(s)
    d = np.hypot(*(pts - p).T)
    i = int(np.argmin(d))
    return float(s[i]), float(d[i])
