"""Static collision and distance in plain NumPy, without the separating-axis test: the
reference that pins :func:`cuf_gym.geometry.collides` (its SAT kernel) and, through a
dense time-stepped brute force, :func:`cuf_gym.geometry.swept_collides`
(``tests/test_collision.py``). A polygon overlaps a segment iff an endpoint of the
segment lies inside it or one of its edges crosses the segment (touching counts).
"""

from __future__ import annotations

import numpy as np


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def overlap(polys: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """``polys`` ``(..., M, 2)`` CCW, ``segs`` ``(N, 2, 2)`` -> ``(..., N)`` closed overlap."""
    v = polys[..., :, None, :]  # (..., M, 1, 2)
    e = np.roll(polys, -1, axis=-2)[..., :, None, :] - v
    p, q = segs[:, 0], segs[:, 1]  # (N, 2)
    in_p = np.all(_cross(e[..., 0], e[..., 1], p[:, 0] - v[..., 0], p[:, 1] - v[..., 1]) >= 0, axis=-2)
    in_q = np.all(_cross(e[..., 0], e[..., 1], q[:, 0] - v[..., 0], q[:, 1] - v[..., 1]) >= 0, axis=-2)
    d = q - p
    v2 = v + e
    o1 = _cross(d[:, 0], d[:, 1], v[..., 0] - p[:, 0], v[..., 1] - p[:, 1])
    o2 = _cross(d[:, 0], d[:, 1], v2[..., 0] - p[:, 0], v2[..., 1] - p[:, 1])
    o3 = _cross(e[..., 0], e[..., 1], p[:, 0] - v[..., 0], p[:, 1] - v[..., 1])
    o4 = _cross(e[..., 0], e[..., 1], q[:, 0] - v[..., 0], q[:, 1] - v[..., 1])
    crossing = np.any((o1 * o2 <= 0) & (o3 * o4 <= 0), axis=-2)
    return in_p | in_q | crossing


def _point_seg_dist(px, py, ax, ay, bx, by):
    ex, ey = bx - ax, by - ay
    t = np.clip(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    return np.hypot(ax + t * ex - px, ay + t * ey - py)


def distance(polys: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Euclidean distance ``(...)`` between each polygon and the nearest segment."""
    v = polys[..., :, None, :]
    w = np.roll(polys, -1, axis=-2)[..., :, None, :]
    p, q = segs[:, 0], segs[:, 1]
    d_vert = _point_seg_dist(v[..., 0], v[..., 1], p[:, 0], p[:, 1], q[:, 0], q[:, 1])
    d_p = _point_seg_dist(p[:, 0], p[:, 1], v[..., 0], v[..., 1], w[..., 0], w[..., 1])
    d_q = _point_seg_dist(q[:, 0], q[:, 1], v[..., 0], v[..., 1], w[..., 0], w[..., 1])
    d = np.minimum(np.minimum(d_vert, d_p), d_q).min(axis=-2)  # (..., N)
    d = np.where(overlap(polys, segs), 0.0, d)
    return d.min(axis=-1)
