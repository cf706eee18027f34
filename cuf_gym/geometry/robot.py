"""Convex-polygon differential-drive robot (docs/definitions.md §Robot).

Frames: the **body frame** has its origin at the centre of the wheel axle, +x forward,
+y to the left. All lengths are in workspace units ("unit" in the seed), times in
seconds, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..arguments import array, positive
from . import _kernels
from .limits import check_coordinates

__all__ = ["Robot"]

# Robot.default(): an asymmetric convex pentagon in the body frame [unit], counter-clockwise.
# The seed (Fig. 5.3, Table 6.1) gives only wheelbase B = 3 and characteristic length 14.32;
# the nose vertex sits at distance 14.32 so that the robot's l_c equals Table 6.1's.
_DEFAULT_VERTICES = (
    (-5.0, -4.0),
    (10.0, -4.5),
    (14.32, 0.0),
    (8.0, 4.5),
    (-5.0, 3.5),
)


def _convexity_problem(vertices: NDArray[np.float64]) -> str | None:
    """Return why a counter-clockwise polygon is not strictly convex, or None if it is."""
    edges = np.roll(vertices, -1, axis=0) - vertices
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    if np.any(lengths <= 1e-12):
        i = int(np.argmax(lengths <= 1e-12))
        return f"vertices {i} and {(i + 1) % len(vertices)} coincide"
    nxt = np.roll(edges, -1, axis=0)
    cross = edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0]
    scale = lengths * np.roll(lengths, -1)
    bad = cross <= 1e-12 * scale
    if np.any(bad):
        i = (int(np.argmax(bad)) + 1) % len(vertices)
        kind = "reflex" if cross[i - 1] < 0 else "collinear"
        return f"vertex {i} at {tuple(round(float(c), 6) for c in vertices[i])} is {kind}"
    # A star polygon can turn left at every vertex yet wind more than once.
    turning = np.arctan2(cross, np.einsum("ij,ij->i", edges, nxt)).sum()
    if abs(turning - 2 * np.pi) > 1e-6:
        return "edges wind more than once around the polygon (self-intersecting)"
    return None


#: The robot's scalar parameters and their units.
_LIMIT_UNITS = {
    "wheelbase": "unit", "v_max": "unit/s", "w_max": "rad/s", "a_max": "unit/s^2", "alpha_max": "rad/s^2"
}


def _signed_area(vertices: NDArray[np.float64]) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@dataclass(frozen=True, eq=False)
class Robot:
    """A convex polygon differential-drive robot.

    :param vertices: ``(M, 2)`` polygon vertices in the body frame [unit], ``M >= 3``.
        Clockwise input is reordered to counter-clockwise; a non-convex polygon raises
        ``ValueError`` (use :meth:`from_hull` to take the convex hull explicitly).
    :param wheelbase: distance ``B`` between the wheels [unit].
    :param v_max: linear speed limit ``|v| <= v_max`` [unit/s] (Table 6.1: 1).
    :param w_max: angular speed limit ``|w| <= w_max`` [rad/s] (Table 6.1: 1).
    :param a_max: linear acceleration limit [unit/s^2] (Table 6.1: 0.2).
    :param alpha_max: angular acceleration limit [rad/s^2] (Table 6.1: 0.2).
    """

    vertices: NDArray[np.float64]
    wheelbase: float
    v_max: float = 1.0
    w_max: float = 1.0
    a_max: float = 0.2
    alpha_max: float = 0.2
    _key: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        verts = array(self.vertices, "robot vertices", "an (M, 2) array of numbers")
        if verts.ndim != 2 or verts.shape[1] != 2:
            raise ValueError(f"robot vertices must have shape (M, 2), got {verts.shape}")
        if verts.shape[0] < 3:
            raise ValueError(f"a robot polygon needs at least 3 vertices, got {verts.shape[0]}")
        check_coordinates(verts, "robot vertex")
        if _signed_area(verts) < 0:
            verts = verts[::-1].copy()
        problem = _convexity_problem(verts)
        if problem is not None:
            raise ValueError(
                f"robot polygon is not strictly convex: {problem}; "
                "use Robot.from_hull(points, ...) to take the convex hull"
            )
        for name, unit in _LIMIT_UNITS.items():
            object.__setattr__(self, name, positive(getattr(self, name), name, unit))
        verts.setflags(write=False)
        object.__setattr__(self, "vertices", verts)
        key = np.concatenate([verts.ravel(), [self.wheelbase]]).round(12)
        object.__setattr__(self, "_key", key.tobytes().hex())

    @classmethod
    def from_hull(cls, points: ArrayLike, wheelbase: float, **limits: float) -> Robot:
        """Build a robot from the convex hull of ``points`` ``(P, 2)`` in the body frame
        [unit]; ``ValueError`` for fewer than 3 distinct or collinear points."""
        from scipy.spatial import ConvexHull, QhullError

        pts = array(points, "points", "a (P, 2) array of numbers")
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"points must have shape (P, 2), got shape {pts.shape}")
        check_coordinates(pts, "point")
        distinct = np.unique(pts, axis=0)
        if len(distinct) < 3:
            raise ValueError(
                f"Robot.from_hull needs at least 3 distinct points, got {len(distinct)} "
                f"({distinct.tolist()}); pass the corners of a polygon with positive area"
            )
        centred = distinct - distinct.mean(axis=0)
        if np.linalg.matrix_rank(centred, tol=1e-12 * max(1.0, float(np.abs(centred).max()))) < 2:
            raise ValueError(
                f"Robot.from_hull got collinear points ({distinct.tolist()}): their hull has no area; "
                "pass the corners of a polygon with positive area"
            )
        try:
            hull = ConvexHull(pts)  # scipy returns hull vertices counter-clockwise in 2-D
        except QhullError as exc:  # a nearly degenerate set that passed the rank test
            first = str(exc).strip().splitlines()[0]
            raise ValueError(
                f"Robot.from_hull: no convex hull of the points ({first}); "
                "pass the corners of a polygon with positive area"
            ) from exc
        return cls(pts[hull.vertices], wheelbase, **limits)

    @classmethod
    def default(cls) -> Robot:
        """The project's reference robot: an asymmetric pentagon, ``B = 3``, ``l_c = 14.32``."""
        return cls(np.array(_DEFAULT_VERTICES), wheelbase=3.0)

    @property
    def characteristic_length(self) -> float:
        """``l_c``: distance from the axle centre to the farthest vertex [unit]."""
        return float(np.max(np.hypot(self.vertices[:, 0], self.vertices[:, 1])))

    @property
    def geometry_key(self) -> str:
        """A stable hex key of the polygon and wheelbase (for caches)."""
        return self._key

    def footprint(self, q: ArrayLike) -> NDArray[np.float64]:
        """World-frame vertices ``(..., M, 2)`` at configurations ``q`` ``(..., 3)``."""
        q = np.asarray(q, dtype=np.float64)
        c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
        vx, vy = self.vertices[:, 0], self.vertices[:, 1]
        x = q[..., 0, None] + c[..., None] * vx - s[..., None] * vy
        y = q[..., 1, None] + s[..., None] * vx + c[..., None] * vy
        return np.stack([x, y], axis=-1)

    @property
    def offset_directions(self) -> NDArray[np.float64]:
        """``(M, 2)``: vertex ``i`` of the polygon grown by ``m`` is ``vertices[i] + m d_i``
        (the offset lines of the two edges at a vertex meet there)."""
        edges = np.roll(self.vertices, -1, axis=0) - self.vertices
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.hypot(normals[:, 0], normals[:, 1])[:, None]
        n_prev = np.roll(normals, 1, axis=0)  # vertex i joins edges i-1 and i
        return (n_prev + normals) / (1.0 + np.einsum("ij,ij->i", n_prev, normals))[:, None]

    def inflated(self, margin: float) -> Robot:
        """The polygon with every edge pushed outward by ``margin`` [unit] (same wheelbase
        and limits). It contains every point within ``margin`` of this robot, so a check
        with it covers a pose error of ``e_p + l_c e_theta <= margin``."""
        return self.error_hull(margin, 0.0)

    def error_hull(self, position_error: float, heading_error: float) -> Robot:
        """A convex polygon (same wheelbase and limits) that contains this robot at every
        pose within ``position_error`` [unit] and ``heading_error`` [rad] of the nominal
        one, body frame. Tighter than ``inflated(e_p + l_c e_theta)``: each vertex grows
        by its own distance from the axle centre (see
        :func:`cuf_gym.geometry._kernels.error_hull`)."""
        for name, value in (("position_error", position_error), ("heading_error", heading_error)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and non-negative, got {value}")
        grown = np.empty_like(self.vertices)
        e_p, e_th = float(position_error), float(heading_error)
        _kernels.error_hull(self.vertices, self.offset_directions, e_p, e_th, grown)
        return Robot(grown, self.wheelbase, self.v_max, self.w_max, self.a_max, self.alpha_max)

    def to_dict(self) -> dict:
        """JSON-ready description (see :mod:`cuf_gym.scenarios` for the schema)."""
        return {
            "vertices": self.vertices.tolist(),
            "wheelbase": self.wheelbase,
            "v_max": self.v_max,
            "w_max": self.w_max,
            "a_max": self.a_max,
            "alpha_max": self.alpha_max,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Robot:
        """Inverse of :meth:`to_dict`; raises ``ValueError`` on a malformed mapping."""
        if not isinstance(data, dict) or "vertices" not in data or "wheelbase" not in data:
            raise ValueError("a robot needs 'vertices' and 'wheelbase'")
        known = {"vertices", "wheelbase", "v_max", "w_max", "a_max", "alpha_max"}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown robot fields: {sorted(unknown)}")
        return cls(**data)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Robot):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self._key)
