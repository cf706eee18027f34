"""Conditions 6.1 and 6.2 of the seed: does the workspace have a unique orthogonal
projection on the path? (docs/following.md §Conditions 6.1 and 6.2)

The seed's recovery (Algorithm 6.1) steers the robot up the gradient of the LCU field,
which leads toward the path when the field around the path has a single maximum, on the
path (Condition 6.1). The seed states that this holds when **the workspace has a unique
orthogonal projection on the path** (Condition 6.2, Fig. 6.5): every position of the free
workspace has one nearest point on the path. In Fig. 6.5(b) it does not: positions
between two parts of the path (the intervals AB and CD) project on both, the field has a
local maximum near each, and recovery may steer toward the wrong one. This module checks
Condition 6.2 (Condition 6.1 is not checked directly; the seed derives it from 6.2).

**Samples.** A square grid of positions, every ``spacing`` [unit] (world frame, aligned
to multiples of ``spacing``), over the walls' bounding box (the plane when there are no
walls) within ``reach`` [unit] of the path: those on the free side of the walls
(:meth:`~cuf_gym.geometry.Workspace.closed_side`) and, when a robot is given, where its
axle centre can be, i.e. where the robot polygon touches no wall at one of ``headings``
evenly spaced headings at least. ``reach`` defaults to the robot's characteristic length
plus :data:`DEFAULT_REACH_MARGIN`: beyond it no part of the robot is near the path.

**Projections.** For each sample ``p`` the distance ``d(s) = |p - path(s)|`` is scanned
along the path's samples (every :data:`PATH_STEP` unit of arc length or finer); its
local minima are the orthogonal projections of ``p`` (the path's ends count, as a point
beyond an end projects on it). The projection of ``p`` is **ambiguous** when a local
minimum other than the nearest one lies within ``tolerance`` [unit] of the nearest
distance and more than ``separation`` [unit] of arc length away from it. A second minimum
within ``separation`` is the same part of the path as the follower sees it (its hinted
projection searches that window, :data:`cuf_gym.path.DEFAULT_WINDOW`); one much farther
than the nearest is not a competitor. The default tolerance, 1 unit, is the seed's
lateral sensing error ``Dy`` of §6.1: within it the robot cannot tell the two apart.

The arc lengths of the two competing projections of every ambiguous sample (the nearest
and the nearest competitor), merged where they lie within ``4 spacing`` of each other,
give the **ambiguous intervals** of the path (AB and CD of Fig. 6.5(b)). A position at
the centre of a circular bend is equally far from every point of the bend; its competing
projection is one of them, a short interval inside the bend.

:func:`projection_report` computes a :class:`ProjectionReport` (cached per path,
workspace, robot and options); :func:`warn_if_not_unique` issues a ``UserWarning`` naming
the intervals when the projection is not unique.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from .geometry.collision import collides
from .geometry.robot import Robot
from .geometry.workspace import Workspace
from .path import DEFAULT_WINDOW, ReferencePath

__all__ = [
    "DEFAULT_REACH_MARGIN",
    "DEFAULT_SPACING",
    "DEFAULT_TOLERANCE",
    "PATH_STEP",
    "ProjectionReport",
    "projection_report",
    "warn_if_not_unique",
]

#: Grid spacing of the sampled positions [unit].
DEFAULT_SPACING = 0.5
#: Distance [unit] within which a second projection competes with the nearest (the seed's
#: lateral sensing error ``Dy`` of §6.1).
DEFAULT_TOLERANCE = 1.0
#: Default ``reach`` beyond the robot's characteristic length [unit].
DEFAULT_REACH_MARGIN = 5.0
#: Largest arc-length step [unit] of the path samples scanned for local minima.
PATH_STEP = 0.1

_CACHE_SIZE = 32
_cache: OrderedDict[bytes, ProjectionReport] = OrderedDict()


@dataclass(frozen=True, eq=False)
class ProjectionReport:
    """The check of Condition 6.2 on one path and workspace.

    :param positions: ``(M, 2)`` world positions [unit] whose projection is ambiguous.
    :param arc_lengths: ``(M, 2)`` arc lengths [unit] of their nearest projection and of
        the competing one.
    :param intervals: arc-length intervals ``(s_lo, s_hi)`` [unit] of the path that
        hold the competing projections, in increasing ``s`` (AB, CD of Fig. 6.5(b)).
    :param samples: number of free positions checked.
    :param spacing: grid spacing [unit].
    :param reach: largest distance to the path of a checked position [unit].
    :param tolerance: distance tolerance of a competing projection [unit].
    :param separation: least arc-length distance of a competing projection [unit].
    """

    positions: NDArray[np.float64]
    arc_lengths: NDArray[np.float64]
    intervals: tuple[tuple[float, float], ...]
    samples: int
    spacing: float
    reach: float
    tolerance: float
    separation: float

    @property
    def fraction(self) -> float:
        """Fraction of the checked positions whose projection is ambiguous (0 without samples)."""
        return len(self.positions) / self.samples if self.samples else 0.0

    @property
    def unique(self) -> bool:
        """Condition 6.2 holds on the samples: no checked position has an ambiguous projection."""
        return len(self.positions) == 0

    def describe(self) -> str:
        """One sentence: the verdict, the fraction and the intervals."""
        if self.unique:
            return (
                f"unique orthogonal projection on the path (Condition 6.2): {self.samples} free "
                f"positions within {self.reach:.3g} unit checked"
            )
        spans = ", ".join(f"[{a:.1f}, {b:.1f}]" for a, b in self.intervals)
        return (
            f"no unique orthogonal projection of the workspace on the path (Condition 6.2): "
            f"{self.fraction:.1%} of the {self.samples} free positions within {self.reach:.3g} unit "
            f"of the path have a second projection within {self.tolerance:g} unit of the nearest, "
            f"on the path's arc-length intervals s in {spans} unit"
        )


def projection_report(
    path: ReferencePath,
    workspace: Workspace,
    robot: Robot | None = None,
    *,
    reach: float | None = None,
    spacing: float = DEFAULT_SPACING,
    tolerance: float = DEFAULT_TOLERANCE,
    separation: float = DEFAULT_WINDOW,
    headings: int = 16,
) -> ProjectionReport:
    """Check Condition 6.2 (see the module docstring): sample the free positions within
    ``reach`` [unit] of ``path`` and find those with two projections on it.

    :param path: the reference path (world frame).
    :param workspace: the walls (free side on the left of each segment).
    :param robot: when given, only positions where the robot fits at one of ``headings``
        headings count, and ``reach`` defaults to its characteristic length plus
        :data:`DEFAULT_REACH_MARGIN`.
    :param reach: largest distance [unit] of a sample to the path (required without a robot).
    :param spacing: grid spacing [unit].
    :param tolerance: distance [unit] within which a second projection competes.
    :param separation: arc length [unit] beyond which a second local minimum is another
        projection (default: the follower's projection window, 5 unit).
    :param headings: headings tried per position for the robot.
    :returns: the report; the same (cached, read-only) object for the same arguments.

    >>> import numpy as np
    >>> from cuf_gym import Workspace
    >>> from cuf_gym.path import ReferencePath
    >>> room = Workspace.boundary([(-5, -20), (45, -20), (45, 20), (-5, 20)])
    >>> straight = ReferencePath.from_waypoints([(0, 0), (40, 0)])
    >>> projection_report(straight, room, reach=10.0).unique
    True
    >>> leg = np.linspace(0.0, 30.0, 1500, endpoint=False)
    >>> a = np.linspace(-np.pi / 2, np.pi / 2, 300, endpoint=False)
    >>> there_and_back = ReferencePath.from_samples(np.vstack([  # legs 8 unit apart
    ...     np.c_[leg, np.full_like(leg, -4.0)],
    ...     np.c_[30.0 + 4.0 * np.cos(a), 4.0 * np.sin(a)],
    ...     np.c_[leg[::-1], np.full_like(leg, 4.0)],
    ... ]))

    Positions midway between the legs project on both (``s`` in [0, 31] and [43, 73]);
    the bend's centre is as far from every point of the bend, one of which (36) is named:

    >>> report = projection_report(there_and_back, room, reach=10.0)
    >>> report.unique, [(round(lo), round(hi)) for lo, hi in report.intervals]
    (False, [(0, 31), (36, 36), (43, 73)])
    """
    if not isinstance(path, ReferencePath) or not isinstance(workspace, Workspace):
        raise TypeError("projection_report needs a ReferencePath and a Workspace")
    if robot is not None and not isinstance(robot, Robot):
        raise TypeError(f"robot must be a Robot or None, got {type(robot).__name__}")
    if reach is None:
        if robot is None:
            raise ValueError("give reach [unit] or a robot (reach = its characteristic length + 5)")
        reach = robot.characteristic_length + DEFAULT_REACH_MARGIN
    for name, value in (("reach", reach), ("spacing", spacing), ("separation", separation)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive length [unit], got {value}")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be a non-negative length [unit], got {tolerance}")
    if int(headings) != headings or headings < 1:
        raise ValueError(f"headings must be a positive integer, got {headings}")
    options = (float(reach), float(spacing), float(tolerance), float(separation), int(headings))
    key = _key(path, workspace, robot, options)
    hit = _cache.get(key)
    if hit is not None:
        _cache.move_to_end(key)
        return hit
    report = _compute(path, workspace, robot, *options)
    _cache[key] = report
    if len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return report


def warn_if_not_unique(
    path: ReferencePath,
    workspace: Workspace,
    robot: Robot | None = None,
    *,
    stacklevel: int = 1,
    **options: float,
) -> ProjectionReport:
    """:func:`projection_report` (same arguments), and a ``UserWarning`` naming the
    ambiguous intervals when the projection is not unique: recovery (Algorithm 6.1) is
    then not guaranteed to steer the robot toward the path there. ``stacklevel`` as for
    :func:`warnings.warn` called in the caller's place: 1 names the line that calls this
    function, 2 the line that calls that caller (e.g. a follower's ``reset``).

    :returns: the report.
    """
    report = projection_report(path, workspace, robot, **options)  # type: ignore[arg-type]
    if not report.unique:
        warnings.warn(
            report.describe()
            + ": recovery (Algorithm 6.1) may steer the robot toward the wrong part of the path there "
            "(seed Fig. 6.5(b))",
            UserWarning,
            stacklevel=stacklevel + 1,
        )
    return report


def _key(path: ReferencePath, workspace: Workspace, robot: Robot | None, options: tuple) -> bytes:
    h = hashlib.blake2b(digest_size=20)
    for a in (path.s, path.x, path.y, workspace.segments):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        h.update(b"|")
    if robot is not None:
        h.update(np.ascontiguousarray(robot.vertices, dtype=np.float64).tobytes())
    h.update(repr(options).encode())
    return h.digest()


def _compute(
    path: ReferencePath,
    workspace: Workspace,
    robot: Robot | None,
    reach: float,
    spacing: float,
    tolerance: float,
    separation: float,
    headings: int,
) -> ProjectionReport:
    stride = max(1, int(PATH_STEP / float(np.max(np.diff(path.s)))))
    idx = np.unique(np.append(np.arange(0, len(path.s), stride), len(path.s) - 1))
    ps, px, py = path.s[idx], path.x[idx], path.y[idx]
    lo = np.array([px.min(), py.min()]) - reach
    hi = np.array([px.max(), py.max()]) + reach
    if len(workspace):
        x0, y0, x1, y1 = workspace.bounds
        lo, hi = np.maximum(lo, [x0, y0]), np.minimum(hi, [x1, y1])
    gx = np.arange(math.ceil(lo[0] / spacing), math.floor(hi[0] / spacing) + 1) * spacing
    gy = np.arange(math.ceil(lo[1] / spacing), math.floor(hi[1] / spacing) + 1) * spacing
    pts = np.stack(np.meshgrid(gx, gy, indexing="xy"), axis=-1).reshape(-1, 2)
    d2 = np.empty(len(pts))
    near = np.empty(len(pts), dtype=np.int64)
    _nearest_kernel(pts, px, py, d2, near)
    keep = d2 <= reach * reach
    keep[keep] = ~workspace.closed_side(pts[keep])
    if robot is not None:
        keep[keep] = _fits(robot, workspace, pts[keep], headings)
    pts, d2, near = pts[keep], d2[keep], near[keep]
    other = np.empty(len(pts))
    _competitor_kernel(pts, ps, px, py, np.sqrt(d2), near, float(tolerance), float(separation), other)
    ambiguous = ~np.isnan(other)
    positions = pts[ambiguous]
    arcs = np.stack([ps[near[ambiguous]], other[ambiguous]], axis=1)
    for a in (positions, arcs):
        a.setflags(write=False)
    return ProjectionReport(
        positions=positions,
        arc_lengths=arcs,
        intervals=_intervals(arcs.ravel(), 4.0 * spacing),
        samples=len(pts),
        spacing=spacing,
        reach=reach,
        tolerance=tolerance,
        separation=separation,
    )


def _fits(robot: Robot, workspace: Workspace, xy: NDArray[np.float64], headings: int) -> NDArray[np.bool_]:
    """Positions ``(P, 2)`` where the robot touches no wall at one of ``headings`` headings."""
    free = np.zeros(len(xy), dtype=bool)
    for theta in np.arange(headings) * (2.0 * math.pi / headings):
        todo = np.flatnonzero(~free)
        if not len(todo):
            break
        q = np.column_stack([xy[todo], np.full(len(todo), theta)])
        free[todo] = ~np.asarray(collides(robot, workspace, q))
    return free


def _intervals(s: NDArray[np.float64], gap: float) -> tuple[tuple[float, float], ...]:
    """Arc lengths ``s`` merged into intervals wherever consecutive values are within ``gap``."""
    if not len(s):
        return ()
    s = np.sort(s)
    cuts = np.flatnonzero(np.diff(s) > gap)
    starts = np.concatenate([[0], cuts + 1])
    ends = np.concatenate([cuts, [len(s) - 1]])
    return tuple((float(s[a]), float(s[b])) for a, b in zip(starts, ends, strict=True))


@njit(cache=True, parallel=True)
def _nearest_kernel(pts, x, y, d2, near):  # pragma: no cover - numba
    """Squared distance [unit^2] and index of the nearest path sample ``(x, y)`` of every
    position ``pts`` ``(P, 2)``, into ``d2`` and ``near`` (all cores)."""
    for k in prange(pts.shape[0]):
        best = np.inf
        bi = 0
        for i in range(x.shape[0]):
            dx = x[i] - pts[k, 0]
            dy = y[i] - pts[k, 1]
            e = dx * dx + dy * dy
            if e < best:
                best = e
                bi = i
        d2[k] = best
        near[k] = bi


@njit(cache=True, parallel=True)
def _competitor_kernel(pts, s, x, y, d_min, near, tolerance, separation, other):  # pragma: no cover
    """Arc length of the nearest local minimum of the distance to the path samples that
    competes with the nearest sample ``near`` (within ``tolerance`` of ``d_min``, more
    than ``separation`` away along the path), NaN when none; into ``other`` (all cores).
    Minima are taken on the squared distance, strict on the left (one per plateau); the
    path's ends count."""
    n = s.shape[0]
    for k in prange(pts.shape[0]):
        px = pts[k, 0]
        py = pts[k, 1]
        limit = (d_min[k] + tolerance) ** 2
        s_near = s[near[k]]
        found = np.nan
        found_e = np.inf
        prev = np.inf
        e = (x[0] - px) ** 2 + (y[0] - py) ** 2
        for i in range(n):
            nxt = (x[i + 1] - px) ** 2 + (y[i + 1] - py) ** 2 if i + 1 < n else np.inf
            if e < prev and e <= nxt and e <= limit and e < found_e and abs(s[i] - s_near) > separation:
                found = s[i]
                found_e = e
            prev = e
            e = nxt
        other[k] = found
