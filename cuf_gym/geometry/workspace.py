"""Workspaces of directed line segments (docs/definitions.md §Workspace).

A segment ``P -> Q`` has its free side on its **left**, like the edges of a
counter-clockwise polygon that bounds free space. A thin wall that can be touched from
both sides is two segments of opposite direction. Coordinates are world-frame [unit].
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import array
from ..jsonio import read_json, write_json_atomic
from .limits import check_coordinates

__all__ = ["Workspace"]

_KIND = "cuf_gym.workspace"
_VERSION = 1


@dataclass(frozen=True, eq=False)
class Workspace:
    """Line-segment obstacles.

    :param segments: ``(N, 2, 2)`` array, ``segments[k] = (P, Q)`` [unit], every
        coordinate finite and within :data:`~cuf_gym.geometry.limits.MAX_COORDINATE`.
    """

    segments: NDArray[np.float64]

    def __post_init__(self) -> None:
        segs = array(self.segments, "segments", "an (N, 2, 2) array of numbers")
        if segs.size == 0:
            segs = segs.reshape(0, 2, 2)
        if segs.ndim != 3 or segs.shape[1:] != (2, 2):
            raise ValueError(f"segments must have shape (N, 2, 2), got {segs.shape}")
        check_coordinates(segs.reshape(-1, 4), "segment")
        lengths = np.hypot(*(segs[:, 1] - segs[:, 0]).T)
        if np.any(lengths <= 1e-12):
            k = int(np.argmax(lengths <= 1e-12))
            raise ValueError(f"segment {k} has zero length ({segs[k, 0].tolist()})")
        segs.setflags(write=False)
        object.__setattr__(self, "segments", segs)

    def __len__(self) -> int:
        return int(self.segments.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Workspace):
            return NotImplemented
        return self.segments.shape == other.segments.shape and bool(np.all(self.segments == other.segments))

    __hash__ = None  # type: ignore[assignment]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of all segment endpoints [unit]; ``ValueError``
        for a workspace without segments."""
        if len(self) == 0:
            raise ValueError(
                "an empty workspace (no segments) has no bounds; "
                "add segments, e.g. Workspace.boundary(polygon)"
            )
        pts = self.segments.reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def closed_side(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Points ``(P, 2)`` [unit] that lie on the closed (right) side of their nearest
        segment: inside a solid obstacle or outside a boundary, where no robot can be
        although it touches no segment there. A nearest point shared by several segments
        (a corner) is judged by the sum of their left normals; a point nearest to the free
        end of an open wall counts as free (it can be walked around)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(self) == 0:
            return np.zeros(len(pts), dtype=bool)
        a, e = self.segments[:, 0], self.segments[:, 1] - self.segments[:, 0]
        length = np.hypot(e[:, 0], e[:, 1])
        rel = pts[:, None, :] - a[None]
        t = np.clip(np.einsum("pnk,nk->pn", rel, e) / length**2, 0.0, 1.0)
        off = rel - t[..., None] * e[None]  # from the nearest point of each segment
        d = np.hypot(off[..., 0], off[..., 1])
        near = d <= d.min(axis=1, keepdims=True) * (1.0 + 1e-9) + 1e-12
        left = (e[None, :, 0] * off[..., 1] - e[None, :, 1] * off[..., 0]) / length[None]  # signed, + free
        at_end = (t <= 0.0) | (t >= 1.0)
        lone_end = at_end & (near.sum(axis=1, keepdims=True) == 1)
        score = np.where(near & ~lone_end, left, 0.0).sum(axis=1)
        return score < 0.0

    @classmethod
    def boundary(cls, polygon: ArrayLike) -> Workspace:
        """Closed boundary of a free region: ``polygon`` ``(P, 2)`` is made
        counter-clockwise so that its inside is free."""
        pts = np.asarray(polygon, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
            raise ValueError("a boundary polygon needs shape (P, 2) with P >= 3")
        area = 0.5 * np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
        if area < 0:
            pts = pts[::-1]
        return cls(np.stack([pts, np.roll(pts, -1, axis=0)], axis=1))

    @classmethod
    def obstacle(cls, polygon: ArrayLike) -> Workspace:
        """A solid polygonal obstacle: edges run clockwise so that outside is free."""
        inner = cls.boundary(polygon).segments
        return cls(inner[::-1, ::-1])

    @classmethod
    def thin_wall(cls, p: ArrayLike, q: ArrayLike) -> Workspace:
        """A wall from ``p`` to ``q`` that can be touched from both sides."""
        p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
        return cls(np.array([[p, q], [q, p]]))

    @classmethod
    def polyline(cls, points: ArrayLike) -> Workspace:
        """Open chain ``points[0] -> points[1] -> ...``, free side on the left."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError("a polyline needs shape (P, 2) with P >= 2")
        return cls(np.stack([pts[:-1], pts[1:]], axis=1))

    def __add__(self, other: Workspace) -> Workspace:
        return Workspace(np.concatenate([self.segments, other.segments]))

    def transformed(self, x: float, y: float, theta: float) -> Workspace:
        """The workspace rotated by ``theta`` about the origin, then shifted by ``(x, y)``."""
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s], [s, c]])
        return Workspace(self.segments @ rot.T + np.array([x, y]))

    def to_list(self) -> list:
        """JSON-ready ``[[[Px, Py], [Qx, Qy]], ...]``."""
        return self.segments.tolist()

    def save(self, path: str | os.PathLike) -> None:
        """Save as JSON: ``{"format": "cuf_gym.workspace", "version": 1,
        "segments": [[[Px, Py], [Qx, Qy]], ...]}`` (free side left of ``P -> Q``)."""
        write_json_atomic(path, _KIND, _VERSION, {"segments": self.to_list()})

    @classmethod
    def load(cls, path: str | os.PathLike) -> Workspace:
        """Load a file written by :meth:`save`; ``ValueError`` on malformed content."""
        data = read_json(path, _KIND, _VERSION)
        try:
            return cls(np.asarray(data["segments"], dtype=np.float64))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: bad workspace segments ({exc})") from exc
