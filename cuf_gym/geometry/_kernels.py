"""Compiled (Numba) geometry kernels: static and continuous collision, CCU bisection.

Everything here works on plain arrays so that it can be compiled; the typed public API is
in :mod:`cuf_gym.geometry.collision` and :mod:`cuf_gym.lcu.exact`.

Conventions (docs/definitions.md): ``verts`` ``(M, 2)`` robot polygon, body frame, counter-clockwise;
``segs`` ``(N, 2, 2)`` workspace segments ``(P, Q)``, world frame; closed sets, so touching
counts as collision. Continuous collision (docs/definitions.md §Collision): the first
contact of a convex polygon moving on an arc with a segment is a robot vertex touching
the segment or a segment endpoint touching a robot edge; robot vertices move on circles about the
instantaneous centre of rotation (ICR), segment endpoints seen from the robot move on
circles about it too, so every test is an exact circle-arc (or segment, for straight
motion) against segment intersection. No time stepping.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import kernel

TWO_PI = 2.0 * math.pi
# |w T| [rad] below which a motion is treated as straight. The arc then deviates from its
# chord by at most |v T| |w T| / 8, below 1e-10 unit for any motion in this project.
STRAIGHT_SWEEP = 1e-10
# Slack [unit] of the broad phase's gap test, far above the rounding of the gaps.
GAP_SLACK = 1e-9


@kernel(inline=True)
def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@kernel
def seg_seg_intersect(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """Closed segments ``AB`` and ``CD`` share a point."""
    d1 = _cross(dx - cx, dy - cy, ax - cx, ay - cy)
    d2 = _cross(dx - cx, dy - cy, bx - cx, by - cy)
    d3 = _cross(bx - ax, by - ay, cx - ax, cy - ay)
    d4 = _cross(bx - ax, by - ay, dx - ax, dy - ay)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return True
    if d1 == 0.0 and _on_segment(cx, cy, dx, dy, ax, ay):
        return True
    if d2 == 0.0 and _on_segment(cx, cy, dx, dy, bx, by):
        return True
    if d3 == 0.0 and _on_segment(ax, ay, bx, by, cx, cy):
        return True
    if d4 == 0.0 and _on_segment(ax, ay, bx, by, dx, dy):
        return True
    return False


@kernel(inline=True)
def _on_segment(ax, ay, bx, by, px, py) -> bool:
    """Collinear point P lies within the bounding box of AB."""
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@kernel
def arc_seg_intersect(cx, cy, px, py, sweep, ax, ay, bx, by) -> bool:
    """Point ``P`` rotated about ``C`` by every angle in ``[0, sweep]`` (signed, rad) touches
    the closed segment ``AB``."""
    rx = px - cx
    ry = py - cy
    ex = bx - ax
    ey = by - ay
    fx = ax - cx
    fy = ay - cy
    a = ex * ex + ey * ey
    b = 2.0 * (fx * ex + fy * ey)
    c = fx * fx + fy * fy - (rx * rx + ry * ry)
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    full = abs(sweep) >= TWO_PI
    for j in range(2):
        s = (-b - sq) / (2.0 * a) if j == 0 else (-b + sq) / (2.0 * a)
        if s < 0.0 or s > 1.0:
            continue
        if full:
            return True
        ix = fx + s * ex
        iy = fy + s * ey
        ang = math.atan2(rx * iy - ry * ix, rx * ix + ry * iy)
        if sweep > 0.0:
            if ang < 0.0:
                ang += TWO_PI
            if ang <= sweep:
                return True
        else:
            if ang > 0.0:
                ang -= TWO_PI
            if ang >= sweep:
                return True
    return False


@kernel
def place(verts, x, y, th, out) -> None:
    """Write the world-frame polygon at pose ``(x, y, th)`` into ``out`` ``(M, 2)``."""
    c = math.cos(th)
    s = math.sin(th)
    for i in range(verts.shape[0]):
        out[i, 0] = x + c * verts[i, 0] - s * verts[i, 1]
        out[i, 1] = y + s * verts[i, 0] + c * verts[i, 1]


@kernel
def poly_seg_overlap(poly, ax, ay, bx, by) -> bool:
    """Closed convex polygon ``poly`` (world, counter-clockwise) and segment ``AB`` overlap
    (separating axis theorem, seed appendix A)."""
    m = poly.shape[0]
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        nx = poly[j, 1] - poly[i, 1]  # outward normal of a counter-clockwise edge
        ny = -(poly[j, 0] - poly[i, 0])
        lim = nx * poly[i, 0] + ny * poly[i, 1]
        if nx * ax + ny * ay > lim and nx * bx + ny * by > lim:
            return False
    nx = -(by - ay)
    ny = bx - ax
    ref = nx * ax + ny * ay
    lo = math.inf
    hi = -math.inf
    for i in range(m):
        p = nx * poly[i, 0] + ny * poly[i, 1]
        lo = min(lo, p)
        hi = max(hi, p)
    return lo <= ref <= hi


@kernel
def point_seg_dist(px, py, ax, ay, bx, by) -> float:
    """Euclidean distance from ``P`` to the closed segment ``AB``."""
    return math.sqrt(point_seg_dist2(px, py, ax, ay, bx, by))


@kernel(inline=True)
def point_seg_dist2(px, py, ax, ay, bx, by) -> float:
    """Squared distance from ``P`` to the closed segment ``AB``."""
    ex = bx - ax
    ey = by - ay
    t = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
    t = min(1.0, max(0.0, t))
    dx = ax + t * ex - px
    dy = ay + t * ey - py
    return dx * dx + dy * dy


@kernel
def sweep_hits_segment(poly, x, y, th, v, w, T, ax, ay, bx, by) -> bool:
    """The polygon ``poly`` (world, at pose ``(x, y, th)``) moving with ``(v, w)`` for
    ``T`` seconds touches segment ``AB`` at some ``t in (0, T]`` through a boundary event.

    The overlap at ``t = 0`` is not tested here (see :func:`poly_seg_overlap`)."""
    m = poly.shape[0]
    sweep = w * T
    if abs(sweep) < STRAIGHT_SWEEP:
        dx = v * T * math.cos(th)
        dy = v * T * math.sin(th)
        for i in range(m):
            if seg_seg_intersect(poly[i, 0], poly[i, 1], poly[i, 0] + dx, poly[i, 1] + dy, ax, ay, bx, by):
                return True
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            if seg_seg_intersect(ax, ay, ax - dx, ay - dy, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]):
                return True
            if seg_seg_intersect(bx, by, bx - dx, by - dy, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]):
                return True
        return False
    r = v / w
    cx = x - r * math.sin(th)
    cy = y + r * math.cos(th)
    for i in range(m):
        if arc_seg_intersect(cx, cy, poly[i, 0], poly[i, 1], sweep, ax, ay, bx, by):
            return True
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        if arc_seg_intersect(cx, cy, ax, ay, -sweep, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]):
            return True
        if arc_seg_intersect(cx, cy, bx, by, -sweep, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]):
            return True
    return False


@kernel
def poly_seg_gap(poly, ax, ay, bx, by) -> float:
    """Distance between the convex polygon ``poly`` (world) and segment ``AB``, 0 when they
    overlap: for disjoint convex sets it is attained between a vertex of one and an edge of
    the other."""
    if poly_seg_overlap(poly, ax, ay, bx, by):
        return 0.0
    m = poly.shape[0]
    best = math.inf
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        best = min(best, point_seg_dist2(poly[i, 0], poly[i, 1], ax, ay, bx, by))
        best = min(best, point_seg_dist2(ax, ay, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]))
        best = min(best, point_seg_dist2(bx, by, poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]))
    return math.sqrt(best)


@kernel
def point_speed(poly, x, y, th, v, w) -> float:
    """Largest speed [unit/s] of a point of the robot (world polygon ``poly`` at pose
    ``(x, y, th)``) moving with ``(v, w)``: a body point at ``r`` from the axle centre moves
    at ``|v (cos th, sin th) + w (-r_y, r_x)|``, constant along the arc and convex in ``r``,
    so its maximum over the polygon is at a vertex."""
    c = v * math.cos(th)
    s = v * math.sin(th)
    best = 0.0
    for i in range(poly.shape[0]):
        vx = c - w * (poly[i, 1] - y)
        vy = s + w * (poly[i, 0] - x)
        best = max(best, vx * vx + vy * vy)
    return math.sqrt(best)


@kernel
def _radius(verts) -> float:
    """Largest distance of a polygon vertex from the body origin (the axle centre) [unit]."""
    r2 = 0.0
    for i in range(verts.shape[0]):
        r2 = max(r2, verts[i, 0] * verts[i, 0] + verts[i, 1] * verts[i, 1])
    return math.sqrt(r2)


@njit(cache=True)
def _gaps(poly, segs, x, y, lc, reach):
    """Gap of the world polygon ``poly`` (axle centre ``(x, y)``, radius ``lc``) to every
    segment that a body point travelling at most ``reach`` [unit] could touch, ``inf`` for
    the others. A motion whose points travel at most ``d`` can only touch the segments with
    gap ``<= d`` (the broad phase of :func:`_sweep_hit`); a gap of 0 is an overlap."""
    gaps = np.full(segs.shape[0], math.inf)
    for k in range(segs.shape[0]):
        ax, ay, bx, by = segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
        # body points stay within lc of the axle centre, which moves at most reach
        if point_seg_dist(x, y, ax, ay, bx, by) <= lc + reach + GAP_SLACK:
            gaps[k] = poly_seg_gap(poly, ax, ay, bx, by)
    return gaps


@njit(cache=True)
def _prepare(verts, segs, x, y, th, v_max, w_max, T):
    """The robot polygon placed at ``(x, y, th)`` and its :func:`_gaps` for the controls
    with ``|v| <= v_max`` [unit/s] and ``|w| <= w_max`` [rad/s] held for ``T`` [s]: what
    every collision query of one pose starts from."""
    poly = np.empty_like(verts)
    place(verts, x, y, th, poly)
    lc = _radius(verts)
    return poly, _gaps(poly, segs, x, y, lc, (v_max + lc * w_max) * T)


@kernel
def _static_hit(gaps) -> bool:
    for k in range(gaps.shape[0]):
        if gaps[k] == 0.0:
            return True
    return False


@kernel
def _sweep_hit(poly, segs, gaps, x, y, th, v, w, T) -> bool:
    """Boundary-event collision of one control against the segments that it can reach
    (``gaps`` from :func:`_prepare` with a ``reach`` at least this control's)."""
    reach = point_speed(poly, x, y, th, v, w) * T + GAP_SLACK
    for k in range(gaps.shape[0]):
        if gaps[k] <= reach and sweep_hits_segment(
            poly, x, y, th, v, w, T, segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
        ):
            return True
    return False


@njit(cache=True)
def swept_collides_one(verts, segs, x, y, th, v, w, T) -> bool:
    """Collision (closed sets) of the robot moving with ``(v, w)`` for ``T`` from ``q``."""
    poly, gaps = _prepare(verts, segs, x, y, th, abs(v), abs(w), T)
    if _static_hit(gaps):
        return True
    return _sweep_hit(poly, segs, gaps, x, y, th, v, w, T)


@njit(cache=True, parallel=True)
def swept_collides_batch(verts, segs, qs, v, w, T):
    """``swept_collides_one`` for every row: ``qs`` ``(K, 3)``, ``v`` and ``w`` ``(K,)``."""
    out = np.empty(qs.shape[0], dtype=np.bool_)
    for i in prange(qs.shape[0]):
        out[i] = swept_collides_one(verts, segs, qs[i, 0], qs[i, 1], qs[i, 2], v[i], w[i], T)
    return out


@njit(cache=True, parallel=True)
def static_collides_batch(verts, segs, qs):
    """Overlap (closed sets) of the robot at each ``qs[i]`` with any segment."""
    out = np.empty(qs.shape[0], dtype=np.bool_)
    for i in prange(qs.shape[0]):
        poly = np.empty_like(verts)
        place(verts, qs[i, 0], qs[i, 1], qs[i, 2], poly)
        hit = False
        for s in range(segs.shape[0]):
            if poly_seg_overlap(poly, segs[s, 0, 0], segs[s, 0, 1], segs[s, 1, 0], segs[s, 1, 1]):
                hit = True
                break
        out[i] = hit
    return out


def box_params(n_side: int) -> np.ndarray:
    """Perimeter parameters ``p in [0, 4)`` of ``4 n_side`` evenly spaced points on the
    boundary of the unit box (see :func:`box_offset`), corners first, then each side refined
    coarse-to-fine, so that a colliding control tends to be met early."""
    ts = [0.0]
    level = 2
    while len(ts) < n_side:
        ts += [k / level for k in range(1, level, 2)]
        level *= 2
    return np.array([side + t for t in ts[:n_side] for side in range(4)], dtype=np.float64)


@kernel(inline=True)
def box_offset(p):
    """Point ``(a, b)`` on the boundary of ``[-1, 1]^2`` at perimeter parameter ``p``
    (one unit per side, counter-clockwise from the corner ``(-1, -1)``)."""
    p = p % 4.0
    side = int(p)
    s = -1.0 + 2.0 * (p - side)
    if side == 0:
        return s, -1.0
    if side == 1:
        return 1.0, s
    if side == 2:
        return -s, 1.0
    return -1.0, -s


@kernel
def _box_speeds(vr, vl, u, B):
    """Largest ``|v|`` [unit/s] and ``|w|`` [rad/s] of the wheel speeds in the box of size
    ``u`` around ``(vr, vl)``."""
    scale = (abs(vr) + abs(vl)) * (1.0 + u)
    return 0.5 * scale, scale / B


@kernel
def _control_hits(poly, segs, gaps, x, y, th, vr, vl, p, u, T, B) -> bool:
    """The box-boundary control at perimeter parameter ``p`` and size ``u`` collides."""
    a, b = box_offset(p)
    r = vr + a * abs(vr) * u
    lft = vl + b * abs(vl) * u
    return _sweep_hit(poly, segs, gaps, x, y, th, 0.5 * (r + lft), (r - lft) / B, T)


@kernel
def _box_safe(poly, segs, gaps, x, y, th, vr, vl, u, T, B, params, first):
    """All sampled controls on the boundary of the box at ``u`` are collision-free.

    ``first[0]`` holds the sample that collided last and is tried first (it usually
    collides again); it is updated in place."""
    n = params.shape[0]
    for j in range(n):
        idx = (first[0] + j) % n
        if _control_hits(poly, segs, gaps, x, y, th, vr, vl, params[idx], u, T, B):
            first[0] = idx
            return False
    return True


@kernel
def _ray_first_hit(poly, segs, gaps, x, y, th, vr, vl, p, hi, T, B, tol) -> float:
    """Bisection for the smallest ``u <= hi`` at which the control on the ray of ``p``
    collides (``hi`` if it is free there)."""
    if not _control_hits(poly, segs, gaps, x, y, th, vr, vl, p, hi, T, B):
        return hi
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _control_hits(poly, segs, gaps, x, y, th, vr, vl, p, mid, T, B):
            hi = mid
        else:
            lo = mid
    return lo


@njit(cache=True)
def ccu_one(verts, segs, x, y, th, vr, vl, T, B, u_max, tol, params) -> float:
    """Exact CCU (docs/definitions.md §LCU and CCU) at one configuration.

    1. Bisection on ``u`` over the boxes, testing the sampled boundary ``params``.
    2. The first-collision ``u`` along the box-boundary rays has sharp V-shaped minima in
       the perimeter parameter, so the sample that bounded step 1 is refined: three zoom
       levels of eight rays each, each ray's first collision found by bisection. This
       resolves the minimum 64 times finer than the samples at a fraction of the cost.

    Returns a value known safe on the sampled boundary, within ``tol`` of the bound."""
    poly, gaps = _prepare(verts, segs, x, y, th, *_box_speeds(vr, vl, u_max, B), T)  # type: ignore[call-arg]  # Numba dispatcher: mypy miscounts *args
    if _static_hit(gaps):
        return 0.0
    if _sweep_hit(poly, segs, gaps, x, y, th, 0.5 * (vr + vl), (vr - vl) / B, T):
        return 0.0
    first = np.zeros(1, dtype=np.int64)
    if _box_safe(poly, segs, gaps, x, y, th, vr, vl, u_max, T, B, params, first):
        return u_max
    lo = 0.0
    hi = u_max
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _box_safe(poly, segs, gaps, x, y, th, vr, vl, mid, T, B, params, first):
            lo = mid
        else:
            hi = mid
    centre = params[first[0]]
    half = 4.0 / params.shape[0]
    best = lo
    for _level in range(3):
        step = half / 4.0
        best_p = centre
        for k in range(-4, 5):
            if k == 0:
                continue
            p = centre + k * step
            g = _ray_first_hit(poly, segs, gaps, x, y, th, vr, vl, p, hi, T, B, tol)
            if g < best:
                best = g
                best_p = p
        centre = best_p
        half = step
    return best


@njit(cache=True)
def ccu_batch(verts, segs, qs, vr, vl, T, B, u_max, tol, params):
    """``ccu_one`` for each row, on one core: ``qs`` ``(K, 3)``, ``vr``, ``vl`` ``(K,)``."""
    out = np.empty(qs.shape[0])
    for i in range(qs.shape[0]):
        out[i] = ccu_one(verts, segs, qs[i, 0], qs[i, 1], qs[i, 2], vr[i], vl[i], T, B, u_max, tol, params)
    return out


@njit(cache=True, parallel=True)
def ccu_batch_parallel(verts, segs, qs, vr, vl, T, B, u_max, tol, params):
    """``ccu_batch`` on all cores (Numba threads)."""
    out = np.empty(qs.shape[0])
    for i in prange(qs.shape[0]):
        out[i] = ccu_one(verts, segs, qs[i, 0], qs[i, 1], qs[i, 2], vr[i], vl[i], T, B, u_max, tol, params)
    return out


@njit(cache=True)
def clearance_one(verts, segs, x, y, th) -> float:
    """Distance between the robot at ``(x, y, th)`` and the nearest segment (0 on overlap)."""
    poly = np.empty_like(verts)
    place(verts, x, y, th, poly)
    best = math.inf
    for k in range(segs.shape[0]):
        best = min(best, poly_seg_gap(poly, segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]))
        if best == 0.0:
            break
    return best


def arc_delta(theta, v, w, t):
    """The closed-form arc (docs/definitions.md §Kinematics): the change ``(dx, dy,
    dtheta)`` of the pose after ``(v, w)`` [unit/s, rad/s] held for ``t`` [s] from
    heading ``theta`` [rad], world frame.

    The chord ``v t sinc(w t / 2)`` along ``theta + w t / 2`` (exact for arcs, stable as
    ``w -> 0``; NumPy's normalized ``sinc``). Plain NumPy on floats or broadcasting arrays
    (:func:`cuf_gym.geometry.integrate_arc`, the LCUF rollout), and compiled for the
    kernels as :func:`arc_step`: the one definition of the arc in the project."""
    half = 0.5 * w * t
    chord = v * t * np.sinc(half / np.pi)
    mid = theta + half
    return chord * np.cos(mid), chord * np.sin(mid), 2.0 * half


_arc_delta = njit(cache=True, inline="always")(arc_delta)


@kernel
def arc_step(x, y, th, v, w, t):
    """Pose after ``(v, w)`` held for ``t`` from ``(x, y, th)`` (:func:`arc_delta`, compiled;
    heading not wrapped)."""
    dx, dy, dth = _arc_delta(th, v, w, t)
    return x + dx, y + dy, th + dth


@kernel
def error_hull(verts, dirs, e_p, e_th, out) -> None:
    """Write into ``out`` the vertices (body frame) of a convex polygon that contains the
    robot ``verts`` at every pose within ``e_p`` [unit] in position and ``e_th`` [rad] in
    heading of the nominal one: a body point at ``r`` from the axle centre moves by at most
    ``e_p + r e_th``. Vertex ``i`` is pushed out along its offset direction ``dirs[i]`` by
    ``e_p + r_i e_th`` with ``r_i`` its own distance from the axle centre, which covers the
    points along the edges (``r`` is convex along an edge, the offset linear) while ``e_th``
    is at most ``tan(alpha / 2)`` for every exterior angle ``alpha``
    (``|dirs[i]| = 1 / cos(alpha_i / 2)``); beyond that every vertex takes the largest
    ``r_i``."""
    m = verts.shape[0]
    cap = math.inf
    for i in range(m):
        cap = min(cap, math.sqrt(max(0.0, dirs[i, 0] * dirs[i, 0] + dirs[i, 1] * dirs[i, 1] - 1.0)))
    lc = _radius(verts)
    for i in range(m):
        r = math.sqrt(verts[i, 0] * verts[i, 0] + verts[i, 1] * verts[i, 1]) if e_th <= cap else lc
        g = e_p + r * e_th
        out[i, 0] = verts[i, 0] + g * dirs[i, 0]
        out[i, 1] = verts[i, 1] + g * dirs[i, 1]


def reachable_commands(v_prev, w_prev, dv, dw, v_max, w_max):
    """``(v_lo, v_hi, w_lo, w_hi)`` [unit/s, rad/s]: the commands reachable in one period
    from ``(v_prev, w_prev)`` with steps ``dv = a_max T``, ``dw = alpha_max T`` and the
    speed limits ``|v| <= v_max``, ``|w| <= w_max``. Plain Python on floats (for
    :func:`cuf_gym.geometry.command_bounds`) and compiled for the command check
    (:mod:`cuf_gym._command_kernels`): one definition of the limits."""
    v_lo, v_hi = max(v_prev - dv, -v_max), min(v_prev + dv, v_max)
    return v_lo, v_hi, max(w_prev - dw, -w_max), min(w_prev + dw, w_max)


_reachable_commands = njit(cache=True, inline="always")(reachable_commands)


@njit(cache=True)
def swept_collides_serial(verts, segs, qs, v, w, T):
    """:func:`swept_collides_batch` on one core (small batches: no thread start-up)."""
    out = np.empty(qs.shape[0], dtype=np.bool_)
    for i in range(qs.shape[0]):
        out[i] = swept_collides_one(verts, segs, qs[i, 0], qs[i, 1], qs[i, 2], v[i], w[i], T)
    return out


@njit(cache=True)
def static_collides_serial(verts, segs, qs):
    """:func:`static_collides_batch` on one core (small batches: no thread start-up)."""
    out = np.empty(qs.shape[0], dtype=np.bool_)
    for i in range(qs.shape[0]):
        _, gaps = _prepare(verts, segs, qs[i, 0], qs[i, 1], qs[i, 2], 0.0, 0.0, 0.0)
        out[i] = _static_hit(gaps)
    return out
