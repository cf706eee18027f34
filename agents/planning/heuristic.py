"""Admissible distance-to-goal heuristics for lattice search.

:class:`GeodesicDistance` is the length of the shortest path of a *point* from ``p`` to
the goal that crosses no segment: the visibility graph of the segment endpoints (Dijkstra
once from the goal), then ``min`` over the endpoints visible from ``p`` of
``|p - e| + d(e)``. When the robot polygon contains its axle centre, the axle centre can
never cross a wall, so this is a lower bound of the distance the axle centre has to
travel (an admissible, consistent heuristic). Visibility uses strict crossings (touching
an endpoint does not block), which can only shorten the distance: still a lower bound.
"""

from __future__ import annotations

import heapq

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["GeodesicDistance"]


def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _visible(a: NDArray[np.float64], b: NDArray[np.float64], segs: NDArray[np.float64]) -> NDArray[np.bool_]:
    """``(A, B)`` visibility: the open segment ``a_i b_j`` properly crosses no wall."""
    ax, ay = a[:, None, None, 0], a[:, None, None, 1]
    bx, by = b[None, :, None, 0], b[None, :, None, 1]
    cx, cy = segs[None, None, :, 0, 0], segs[None, None, :, 0, 1]
    dx, dy = segs[None, None, :, 1, 0], segs[None, None, :, 1, 1]
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    crosses = (o1 * o2 < 0) & (o3 * o4 < 0)
    return ~crosses.any(axis=2)


class GeodesicDistance:
    """Shortest point distance [unit] to ``goal`` ``(2,)`` among ``segments`` ``(N, 2, 2)``."""

    def __init__(self, segments: ArrayLike, goal: ArrayLike) -> None:
        self.segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        ends = self.segments.reshape(-1, 2)
        verts = np.unique(ends.round(9), axis=0) if len(ends) else np.zeros((0, 2))
        nodes = np.vstack([self.goal[None], verts])
        vis = _visible(nodes, nodes, self.segments)
        dist = np.hypot(nodes[:, None, 0] - nodes[None, :, 0], nodes[:, None, 1] - nodes[None, :, 1])
        d = np.full(len(nodes), np.inf)
        d[0] = 0.0
        heap = [(0.0, 0)]
        while heap:
            dk, k = heapq.heappop(heap)
            if dk > d[k]:
                continue
            nd = dk + dist[k]
            better = vis[k] & (nd < d)
            for j in np.flatnonzero(better):
                d[j] = nd[j]
                heapq.heappush(heap, (float(nd[j]), int(j)))
        self.nodes = nodes
        self.node_distance = d

    def __call__(self, p: ArrayLike) -> NDArray[np.float64]:
        """Distances ``(P,)`` from points ``p`` ``(P, 2)`` (inf where the goal is unreachable)."""
        pts = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        vis = _visible(pts, self.nodes, self.segments)
        dist = np.hypot(pts[:, None, 0] - self.nodes[None, :, 0], pts[:, None, 1] - self.nodes[None, :, 1])
        return np.where(vis, dist + self.node_distance[None, :], np.inf).min(axis=1)
