"""Smooth planar reference paths and orthogonal projection onto them (docs/following.md §Errors).

A :class:`ReferencePath` is stored as dense samples taken every ``spacing`` units of
true arc length: ``s`` [unit], world-frame position ``x, y`` [unit], tangent heading
``theta`` [rad, unwrapped along the path] and signed curvature ``kappa`` [1/unit,
positive when the path turns left / counter-clockwise]. Between samples every
quantity is interpolated linearly in ``s`` (the heading through its unwrapped value).

Path frame (docs/following.md §Errors): at the reference point ``R`` (the orthogonal projection of the
robot position on the path), ``+x`` along the path direction (increasing ``s``) and
``+y`` to its left. ``y_e > 0`` means the robot is on the left of the path;
``theta_e = theta - theta_R`` wrapped to ``(-pi, pi]``.

Construction:

- :meth:`ReferencePath.from_waypoints`: an interpolating cubic spline through the
  waypoints, parametrized by chord length (scipy ``make_interp_spline``, not-a-knot
  ends; degree ``min(3, P - 1)``, so two waypoints give a straight line), resampled by
  true arc length. Heading and curvature are evaluated analytically from the spline.
- :meth:`ReferencePath.from_samples`: a dense polyline, taken as is; heading and
  curvature by finite differences.
- :meth:`ReferencePath.from_function`: a parametric curve ``t -> (x, y)`` sampled
  densely, resampled by arc length, then as :meth:`from_samples`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._jit import kernel
from .arguments import array, integer, number, positive
from .geometry.kinematics import wrap, wrap_angle

__all__ = ["DEFAULT_SPACING", "DEFAULT_WINDOW", "MAX_PATH_SAMPLES", "Projection", "ReferencePath"]

#: Default arc-length spacing of the stored samples [unit].
DEFAULT_SPACING = 0.02
#: Default half-width of the arc-length search window of a hinted projection [unit].
#: The robot moves at most ``v_max * T = 0.5`` unit per control period (Table 6.1), so
#: 5 units (10 periods, a quarter of the robot's length) follows any realistic motion
#: between two calls while excluding far branches of the path that pass nearby.
DEFAULT_WINDOW = 5.0
#: Most samples a path's construction may take (the stored ones, or the fine polyline of
#: :meth:`ReferencePath.from_waypoints`, 8 per ``spacing``): 80 MB per float64 array. A
#: longer path or a finer spacing is refused before anything is allocated.
MAX_PATH_SAMPLES = 10_000_000

_FORMAT_WAYPOINTS = "waypoints"
_FORMAT_SAMPLES = "samples"


class Projection(NamedTuple):
    """Orthogonal projection of one position on a path.

    :ivar s: arc length of the reference point ``R`` [unit], in ``[0, length]``.
    :ivar y_e: signed lateral offset of the position from ``R`` [unit], positive on the
        left of the path direction.
    :ivar theta_R: path tangent heading at ``R`` [rad], wrapped to ``(-pi, pi]``.
    :ivar kappa_R: signed path curvature at ``R`` [1/unit] (positive = turning left).
    :ivar point: world-frame position of ``R`` ``(2,)`` [unit].
    """

    s: float
    y_e: float
    theta_R: float
    kappa_R: float
    point: NDArray[np.float64]


@kernel(inline=True)
def _piece_distance(x, y, i, px, py):  # pragma: no cover - numba
    """Squared distance [unit^2] from ``(px, py)`` to polyline piece ``i`` and the piece
    parameter ``t`` in ``[0, 1]`` of its nearest point."""
    x0 = x[i]
    y0 = y[i]
    dx = x[i + 1] - x0
    dy = y[i + 1] - y0
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = ((px - x0) * dx + (py - y0) * dy) / l2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    ex = x0 + t * dx - px
    ey = y0 + t * dy - py
    return ex * ex + ey * ey, t


@kernel(inline=True)
def _nearer(d2, t, i, best, bi, bt):  # pragma: no cover - numba
    """``(best, bi, bt)`` after piece ``i`` at squared distance ``d2`` and parameter ``t``:
    the nearer piece, the first by index on a tie (as a forward scan of every piece)."""
    if d2 < best or (d2 == best and i < bi):
        return d2, i, t
    return best, bi, bt


@kernel
def _project_kernel(samples, px, py, s_lo, s_hi):  # pragma: no cover - numba
    """Nearest point of the polyline pieces overlapping ``[s_lo, s_hi]`` to ``(px, py)``
    (the first piece of the smallest squared distance); ``samples`` ``(6, n)``: the rows
    ``s, x, y, theta, kappa, chord`` of :attr:`ReferencePath._samples`.

    Returns ``(s_R, y_e, theta_R (unwrapped), kappa_R, x_R, y_R)``.

    The pieces are scanned forward, then backward, from the one that starts at the
    nearest of every 16th vertex, skipping those that provably cannot come closer than the
    best so far: a point of piece ``j`` is at most ``chord[j + 1] - chord[i]`` (``j > i``)
    or ``chord[i + 1] - chord[j]`` (``j < i``) [unit] of polyline away from the nearest
    point of piece ``i`` (``chord`` the cumulative piece lengths), so its distance is at
    least piece ``i``'s minus that. The margin ``1e-6 (1 + chord[-1] + |px| + |py|)``
    [unit] covers the round-off: a skipped piece is farther than the best, and the result
    is that of the plain scan of every piece (ties go to the first piece).
    """
    s, x, y, theta, kappa, chord = samples[0], samples[1], samples[2], samples[3], samples[4], samples[5]
    n = s.shape[0]
    i0 = np.searchsorted(s, s_lo, side="right") - 1
    i1 = np.searchsorted(s, s_hi, side="left")
    if i0 < 0:
        i0 = 0
    if i1 > n - 1:
        i1 = n - 1
    if i1 <= i0:
        i1 = i0 + 1
    ic = i0  # start at the nearest of every 16th vertex (any start gives the same result)
    near = np.inf
    for i in range(i0, i1, 16):
        ex = x[i] - px
        ey = y[i] - py
        d2 = ex * ex + ey * ey
        if d2 < near:
            near = d2
            ic = i
    margin = 1e-6 * (1.0 + chord[n - 1] + abs(px) + abs(py))
    best = np.inf
    bi = i0
    bt = 0.0
    i = ic
    while i < i1:
        d2, t = _piece_distance(x, y, i, px, py)
        best, bi, bt = _nearer(d2, t, i, best, bi, bt)
        gap = np.sqrt(d2) - np.sqrt(best) - margin
        nxt = i + 1
        if gap > 0.0:  # pieces j with chord[j + 1] < chord[i] + gap are farther than the best
            nxt = max(nxt, np.searchsorted(chord, chord[i] + gap, side="left") - 1)
        i = nxt
    i = ic - 1
    while i >= i0:
        d2, t = _piece_distance(x, y, i, px, py)
        best, bi, bt = _nearer(d2, t, i, best, bi, bt)
        gap = np.sqrt(d2) - np.sqrt(best) - margin
        nxt = i - 1
        if gap > 0.0:  # pieces j with chord[j] > chord[i + 1] - gap are farther than the best
            nxt = min(nxt, np.searchsorted(chord, chord[i + 1] - gap, side="right") - 1)
        i = nxt
    # Keep the reference point inside the window when the window cuts a piece.
    s_r = s[bi] + bt * (s[bi + 1] - s[bi])
    if s_r < s_lo or s_r > s_hi:
        s_c = min(max(s_r, s_lo), s_hi)
        ds = s[bi + 1] - s[bi]
        bt = (s_c - s[bi]) / ds if ds > 0.0 else 0.0
        s_r = s_c
    xr = x[bi] + bt * (x[bi + 1] - x[bi])
    yr = y[bi] + bt * (y[bi + 1] - y[bi])
    th = theta[bi] + bt * (theta[bi + 1] - theta[bi])
    ka = kappa[bi] + bt * (kappa[bi + 1] - kappa[bi])
    ox = px - xr
    oy = py - yr
    cross = np.cos(th) * oy - np.sin(th) * ox
    dist = np.sqrt(ox * ox + oy * oy)
    y_e = dist if cross >= 0.0 else -dist
    return s_r, y_e, th, ka, xr, yr


@kernel
def _project_two_kernel(samples, xa, ya, lo_a, hi_a, xb, yb, lo_b, hi_b):  # pragma: no cover
    """:func:`_project_kernel` of two positions ``(xa, ya)``, ``(xb, yb)`` in one call:
    ``(s_R, y_e, theta_R, kappa_R)`` of each, flat."""
    sa, ea, ta, ka, _, _ = _project_kernel(samples, xa, ya, lo_a, hi_a)
    sb, eb, tb, kb, _, _ = _project_kernel(samples, xb, yb, lo_b, hi_b)
    return sa, ea, ta, ka, sb, eb, tb, kb


def _finite_difference_heading_curvature(
    s: NDArray[np.float64], xy: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    order: Literal[1, 2] = 2 if len(s) >= 3 else 1  # second order at the ends too
    dx = np.gradient(xy[:, 0], s, edge_order=order)
    dy = np.gradient(xy[:, 1], s, edge_order=order)
    theta = np.unwrap(np.arctan2(dy, dx))
    if len(s) >= 3:
        kappa = np.gradient(theta, s, edge_order=2)
    else:
        kappa = np.zeros_like(s)
    return theta, kappa


def _check_samples(length: float, step: float, what: str) -> None:
    """``ValueError`` (``what`` names the call) when ``length`` [unit] sampled every ``step``
    [unit] would take more than :data:`MAX_PATH_SAMPLES` samples."""
    n = length / step
    if n > MAX_PATH_SAMPLES:
        raise ValueError(
            f"{what} on a path of {length:.4g} unit would need {n:.3g} samples (one every {step:.3g} unit), "
            f"above MAX_PATH_SAMPLES = {MAX_PATH_SAMPLES:.3g}"
        )


def _as_points(points: ArrayLike, what: str, minimum: int = 2) -> NDArray[np.float64]:
    pts = array(points, what, "a (P, 2) array of numbers")
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < minimum:
        raise ValueError(f"{what} must have shape (P, 2) with P >= {minimum}, got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{what} must be finite (found NaN or inf)")
    steps = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(steps <= 1e-12):
        k = int(np.argmax(steps <= 1e-12))
        raise ValueError(f"{what}: points {k} and {k + 1} coincide ({pts[k].tolist()})")
    return pts


class ReferencePath:
    """A planar reference path, densely sampled by arc length (see module docstring).

    Build with :meth:`from_waypoints`, :meth:`from_samples` or :meth:`from_function`
    rather than calling the constructor. Arrays are read-only ``float64`` of shape
    ``(n,)``: :attr:`s` [unit], :attr:`x`, :attr:`y` [unit], :attr:`theta` [rad,
    unwrapped], :attr:`kappa` [1/unit].
    """

    __slots__ = ("_chord", "_length", "_samples", "_source", "kappa", "s", "theta", "x", "y")

    def __init__(
        self,
        s: ArrayLike,
        x: ArrayLike,
        y: ArrayLike,
        theta: ArrayLike,
        kappa: ArrayLike,
        source: dict[str, Any],
    ) -> None:
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (s, x, y, theta, kappa)]
        n = arrays[0].shape
        if len(n) != 1 or n[0] < 2 or any(a.shape != n for a in arrays):
            raise ValueError("path arrays must all have shape (n,) with n >= 2")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise ValueError("path arrays must be finite")
        if np.any(np.diff(arrays[0]) <= 0) or arrays[0][0] != 0.0:
            raise ValueError("arc length s must start at 0 and increase strictly")
        #: Cumulative length [unit] of the polyline pieces (the projection's skip bound).
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(arrays[1]), np.diff(arrays[2])))])
        #: The samples and ``chord`` as the rows of one array (the kernels take it as one
        #: argument); the attributes are views of its rows.
        self._samples = np.vstack([*arrays, chord])
        self._samples.setflags(write=False)
        self.s, self.x, self.y, self.theta, self.kappa, self._chord = self._samples
        self._length = float(arrays[0][-1])
        self._source = source

    # ------------------------------------------------------------------ builders
    @classmethod
    def from_waypoints(cls, points: ArrayLike, spacing: float = DEFAULT_SPACING) -> ReferencePath:
        """Cubic spline through ``points`` ``(P, 2)`` [unit], ``P >= 2``, parametrized by
        chord length and resampled evenly by true arc length, every
        ``length / ceil(length / spacing)`` <= ``spacing`` [unit]."""
        from scipy.interpolate import make_interp_spline

        pts = _as_points(points, "waypoints")
        spacing = positive(spacing, "spacing", "unit")
        chord = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        _check_samples(chord[-1], spacing / 8.0, f"spacing={spacing:g} [unit]")
        spline = make_interp_spline(chord, pts, k=min(3, len(pts) - 1))
        # Arc length by a fine polyline in the spline parameter (error O(h^2), h = spacing/8).
        n_fine = int(np.ceil(chord[-1] / (spacing / 8.0))) + 1
        u_fine = np.linspace(0.0, chord[-1], n_fine)
        p_fine = spline(u_fine)
        s_fine = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p_fine, axis=0).T))])
        length = s_fine[-1]
        n = max(int(np.ceil(length / spacing)), 1) + 1
        s = np.linspace(0.0, length, n)
        u = np.interp(s, s_fine, u_fine)
        xy = spline(u)
        d1 = spline(u, 1)
        d2 = spline(u, 2) if spline.k >= 2 else np.zeros_like(d1)
        theta = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        speed2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
        kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed2**1.5
        source = {"type": _FORMAT_WAYPOINTS, "points": pts.tolist(), "spacing": float(spacing)}
        return cls(s, xy[:, 0], xy[:, 1], theta, kappa, source)

    @classmethod
    def from_samples(cls, xy: ArrayLike) -> ReferencePath:
        """A dense polyline ``xy`` ``(n, 2)`` [unit] taken as the samples; ``s`` is the
        cumulative chord length, heading and curvature come from finite differences
        (``numpy.gradient``), so sample densely (e.g. every 0.02 unit)."""
        pts = _as_points(xy, "path samples")
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        theta, kappa = _finite_difference_heading_curvature(s, pts)
        source = {"type": _FORMAT_SAMPLES, "xy": pts.tolist()}
        return cls(s, pts[:, 0], pts[:, 1], theta, kappa, source)

    @classmethod
    def from_function(
        cls,
        func: Callable[[NDArray[np.float64]], ArrayLike],
        t0: float,
        t1: float,
        spacing: float = DEFAULT_SPACING,
        n_fine: int = 20001,
    ) -> ReferencePath:
        """Parametric curve ``func(t) -> (len(t), 2)`` [unit] for ``t`` in ``[t0, t1]``,
        sampled at ``n_fine`` parameters, resampled every ~``spacing`` unit of arc length
        and then treated as :meth:`from_samples` (so :meth:`to_dict` stores the samples)."""
        if not callable(func):
            raise TypeError(f"func must be callable, got {type(func).__name__}")
        t0, t1 = number(t0, "t0"), number(t1, "t1")
        spacing = positive(spacing, "spacing", "unit")
        t = np.linspace(t0, t1, integer(n_fine, "n_fine", low=2, high=MAX_PATH_SAMPLES))
        fine = np.asarray(func(t), dtype=np.float64)
        if fine.shape != (len(t), 2):
            raise ValueError(f"func(t) must return shape ({len(t)}, 2), got {fine.shape}")
        s_fine = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(fine, axis=0).T))])
        if not np.isfinite(s_fine[-1]):
            raise ValueError("func(t) must return finite points (found NaN or inf)")
        _check_samples(s_fine[-1], spacing, f"spacing={spacing:g} [unit]")
        n = max(int(np.ceil(s_fine[-1] / spacing)), 1) + 1
        t_s = np.interp(np.linspace(0.0, s_fine[-1], n), s_fine, t)
        return cls.from_samples(np.asarray(func(t_s), dtype=np.float64))

    # ------------------------------------------------------------------ queries
    @property
    def length(self) -> float:
        """Total arc length [unit]."""
        return self._length

    @property
    def start(self) -> NDArray[np.float64]:
        """Pose ``(x, y, theta)`` at ``s = 0``."""
        return self.pose(0.0)

    @property
    def end(self) -> NDArray[np.float64]:
        """Pose ``(x, y, theta)`` at ``s = length``."""
        return self.pose(self.length)

    def _interp(self, s: ArrayLike, values: NDArray[np.float64]) -> NDArray[np.float64]:
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.s[-1])
        return np.interp(s, self.s, values)

    def point(self, s: ArrayLike) -> NDArray[np.float64]:
        """World position ``(..., 2)`` [unit] at arc length ``s`` (clipped to ``[0, length]``)."""
        return np.stack([self._interp(s, self.x), self._interp(s, self.y)], axis=-1)

    def heading(self, s: ArrayLike) -> NDArray[np.float64]:
        """Tangent heading [rad] at ``s``, wrapped to ``(-pi, pi]``."""
        return wrap_angle(self._interp(s, self.theta))

    def curvature(self, s: ArrayLike) -> NDArray[np.float64]:
        """Signed curvature [1/unit] at ``s`` (positive = turning left)."""
        return self._interp(s, self.kappa)

    def pose(self, s: ArrayLike) -> NDArray[np.float64]:
        """Pose ``(..., 3)`` = ``(x, y, theta)`` of the path at ``s`` (heading wrapped)."""
        return np.stack([self._interp(s, self.x), self._interp(s, self.y), self.heading(s)], axis=-1)

    def sample_every(self, ds: float) -> NDArray[np.float64]:
        """Poses ``(K, 3)`` at ``s = 0, ds, 2 ds, ...`` and finally ``s = length``
        (the end is always included; a last gap shorter than ``1e-9 ds`` is dropped)."""
        ds = positive(ds, "ds", "unit")
        _check_samples(self.length, ds, f"ds={ds:g} [unit]")
        s = np.arange(0.0, self.length, ds)
        if self.length - s[-1] > 1e-9 * ds:
            s = np.append(s, self.length)
        else:
            s[-1] = self.length
        return self.pose(s)

    def project(self, xy: ArrayLike, s_hint: float | None = None, window: float | None = None) -> Projection:
        """Orthogonal projection of one world position ``xy`` ``(2,)`` [unit].

        Without ``s_hint``: the globally nearest point of the sampled polyline (ties go
        to the smaller ``s``). With ``s_hint`` [unit]: the nearest point with ``s`` in
        ``[s_hint - window, s_hint + window]`` (``window`` defaults to
        :data:`DEFAULT_WINDOW` = 5 unit), so that the reference point does not jump to a
        distant part of the path that passes close by. Pass the previous projection's
        ``s`` as the hint when following the path. Past the path ends the reference
        point is the end point and ``|y_e|`` is the distance to it.
        """
        px, py = float(xy[0]), float(xy[1])  # type: ignore[index, arg-type]
        if s_hint is None:
            lo, hi = -1.0, self.s[-1] + 1.0
        else:
            w = DEFAULT_WINDOW if window is None else float(window)
            if not w > 0:
                raise ValueError(f"window must be positive [unit], got {window}")
            h = min(max(float(s_hint), 0.0), float(self.s[-1]))
            lo, hi = h - w, h + w
        s_r, y_e, th, ka, xr, yr = _project_kernel(self._samples, px, py, lo, hi)
        return Projection(float(s_r), float(y_e), wrap(th), float(ka), np.array([xr, yr]))

    @property
    def samples(self) -> NDArray[np.float64]:
        """The path's samples as the rows ``s, x, y, theta, kappa, chord`` of one read-only
        ``(6, N)`` array [unit, unit, unit, rad, 1/unit, unit]: what the compiled projections
        read (the hand-over to kernels that span several objects)."""
        return self._samples

    def window(self, s_hint: float | None) -> tuple[float, float]:
        """The arc-length window [unit] of :meth:`project` with the default ``window``
        around ``s_hint`` (the whole path when ``None``), for the compiled projections."""
        length = self._length
        if s_hint is None:
            return -1.0, length + 1.0
        h = float(s_hint)
        h = 0.0 if h < 0.0 else (length if h > length else h)  # min(max(h, 0), length)
        return h - DEFAULT_WINDOW, h + DEFAULT_WINDOW

    def _project_two(
        self, xy_a: tuple[float, float], hint_a: float | None, xy_b: tuple[float, float], hint_b: float | None
    ) -> tuple[float, float, float, float, float, float, float, float]:
        """``(s, y_e, theta_R, kappa_R)`` of :meth:`project` (default window) of two
        positions, the same values from one compiled call (for environments), flat: those
        of ``xy_a`` then those of ``xy_b``."""
        lo_a, hi_a = self.window(hint_a)
        lo_b, hi_b = self.window(hint_b)
        sa, ea, ta, ka, sb, eb, tb, kb = _project_two_kernel(
            self._samples, xy_a[0], xy_a[1], lo_a, hi_a, xy_b[0], xy_b[1], lo_b, hi_b
        )  # the kernel returns Python floats
        return sa, ea, wrap(ta), ka, sb, eb, wrap(tb), kb

    def errors(
        self, q: ArrayLike, s_hint: float | None = None, window: float | None = None
    ) -> tuple[float, float, float, float]:
        """Path-following errors of pose ``q = (x, y, theta)``: ``(s, y_e, theta_e, kappa_R)``
        with ``theta_e = theta - theta_R`` wrapped to ``(-pi, pi]`` (6.1)."""
        p = self.project(q, s_hint, window)  # type: ignore[arg-type]
        theta_e = wrap(float(q[2]) - p.theta_R)  # type: ignore[index, arg-type]
        return p.s, p.y_e, theta_e, p.kappa_R

    # ------------------------------------------------------------------ transforms, io
    def reversed(self) -> ReferencePath:
        """The same geometry traversed the other way: ``s' = length - s``, heading
        ``+ pi``, curvature negated."""
        L = self.s[-1]
        s = L - self.s[::-1]
        s[0] = 0.0
        src = dict(self._source)
        key = "points" if src["type"] == _FORMAT_WAYPOINTS else "xy"
        src[key] = src[key][::-1]
        return ReferencePath(s, self.x[::-1], self.y[::-1], self.theta[::-1] + np.pi, -self.kappa[::-1], src)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready source: ``{"type": "waypoints", "points": [[x, y], ...],
        "spacing": ds}`` or ``{"type": "samples", "xy": [[x, y], ...]}``."""
        out = dict(self._source)
        key = "points" if out["type"] == _FORMAT_WAYPOINTS else "xy"
        out[key] = [list(p) for p in out[key]]
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReferencePath:
        """Inverse of :meth:`to_dict`; ``ValueError`` on a malformed mapping."""
        if not isinstance(data, dict) or "type" not in data:
            raise ValueError("a path needs a 'type' ('waypoints' or 'samples')")
        try:
            if data["type"] == _FORMAT_WAYPOINTS:
                return cls.from_waypoints(data["points"], data.get("spacing", DEFAULT_SPACING))
            if data["type"] == _FORMAT_SAMPLES:
                return cls.from_samples(data["xy"])
        except (KeyError, TypeError) as exc:
            raise ValueError(f"bad path data ({exc!r})") from exc
        raise ValueError(f"unknown path type {data['type']!r}; expected 'waypoints' or 'samples'")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ReferencePath):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"ReferencePath({self._source['type']}, length={self.length:.3f}, n={len(self.s)})"
