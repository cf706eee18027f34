"""Compiled (Numba) kernels of the template build: the exact LCU of one segment
at many grid configurations, computed as a minimum over perturbation directions.

:func:`cuf_gym.geometry._kernels.ccu_one` bisects on the box size ``u``, testing all
``4 n_side`` sampled box-boundary controls at every safe step. The box at ``u`` is safe
(for the sampled boundary) exactly when every sampled ray ``p`` (the control
``V (1 + a_p u), V (1 + b_p u)``) is safe up to ``u``, so the same threshold is the
minimum over rays of each ray's first collision. :func:`lcu_rows` finds it ray by ray:
a ray is tested once at the best value so far and searched only if it collides there,
starting from the ray that bounded the previous grid configuration, whose value also
seeds the first search (neighbouring configurations along a row of headings have nearby
values). The refinement of :func:`~cuf_gym.geometry._kernels.ccu_one` (three zoom levels
of eight rays about the bounding sample) follows, with the same test-then-search rule.
Like ``ccu_one``, the search along a ray assumes its collision is monotone in ``u``; the
values agree with ``ccu_one`` within the tolerance except where that assumption fails,
which ``tests/test_templates_build.py`` and ``benchmarks/perf_templates.py`` measure.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .._jit import kernel
from ..geometry._kernels import (
    GAP_SLACK,
    STRAIGHT_SWEEP,
    TWO_PI,
    box_offset,
    place,
    point_seg_dist,
    point_speed,
    poly_seg_gap,
    seg_seg_intersect,
    sweep_hits_segment,
)


@kernel(inline=True)
def _in_arc(rx, ry, ix, iy, sweep, r1x, r1y) -> bool:
    """The direction ``I`` lies on the arc of directions swept from ``R`` by the signed
    angle ``sweep`` (``0 < |sweep| < 2 pi``), whose end direction is ``R1``: the test of
    ``_kernels.arc_seg_intersect`` with cross products instead of ``atan2``."""
    if sweep < 0.0:  # mirror: sweep the other way
        ry, iy, r1y, sweep = -ry, -iy, -r1y, -sweep
    c0 = rx * iy - ry * ix  # sin of the angle from R to I (times the lengths)
    c1 = ix * r1y - iy * r1x  # sin of the angle from I to R1
    if sweep <= math.pi:
        if c0 == 0.0:
            return rx * ix + ry * iy > 0.0 or sweep == math.pi
        return c0 > 0.0 and c1 >= 0.0
    # sweep > pi: outside the arc means strictly inside the complementary arc R1 -> R
    c2 = r1x * iy - r1y * ix  # from R1 to I
    return not (c2 > 0.0 and c0 < 0.0)


@kernel
def _sweep_hit(poly, edges, xa, xb, near, x, y, th, v, w, T) -> bool:
    """``_kernels.sweep_hits_segment`` for the segment from ``(xa, 0)`` to ``(xb, 0)``
    (``xa < xb``; every template's obstacle lies on the x axis of its frame), with the
    tests of an endpoint skipped where ``near[e]`` is false (see :func:`_hit`). ``edges``
    ``(M, 3)``: each polygon edge's vector and squared length.

    The same events as the general test: each vertex's circle about the instantaneous
    centre of rotation ``C`` meets the axis at ``C_x +- sqrt(rho^2 - C_y^2)``; each
    endpoint's circle meets an edge where the edge's quadratic has a root in ``[0, 1]``;
    the angle of a meeting point is tested with cross products (:func:`_in_arc`)."""
    m = poly.shape[0]
    sweep = w * T
    if abs(sweep) < STRAIGHT_SWEEP:
        dx = v * T * math.cos(th)
        dy = v * T * math.sin(th)
        for i in range(m):
            if seg_seg_intersect(poly[i, 0], poly[i, 1], poly[i, 0] + dx, poly[i, 1] + dy, xa, 0.0, xb, 0.0):
                return True
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            px, py, qx, qy = poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]
            if near[0] and seg_seg_intersect(xa, 0.0, xa - dx, -dy, px, py, qx, qy):
                return True
            if near[1] and seg_seg_intersect(xb, 0.0, xb - dx, -dy, px, py, qx, qy):
                return True
        return False
    r = v / w
    cx = x - r * math.sin(th)
    cy = y + r * math.cos(th)
    cs = math.cos(sweep)
    sn = math.sin(sweep)
    full = abs(sweep) >= TWO_PI
    rho2_max = 0.0
    for i in range(m):  # vertex arcs against the segment
        rx = poly[i, 0] - cx
        ry = poly[i, 1] - cy
        rho2 = rx * rx + ry * ry
        rho2_max = max(rho2_max, rho2)
        h2 = rho2 - cy * cy
        if h2 < 0.0:
            continue
        h = math.sqrt(h2)
        r1x = cs * rx - sn * ry
        r1y = sn * rx + cs * ry
        for k in range(2):
            ix = -h if k == 0 else h
            if xa <= cx + ix <= xb and (full or _in_arc(rx, ry, ix, -cy, sweep, r1x, r1y)):
                return True
    for e in range(2):  # endpoint arcs (seen from the robot: rotating by -sweep) against the edges
        if not near[e]:
            continue
        ex = (xa if e == 0 else xb) - cx
        ey = -cy
        re2 = ex * ex + ey * ey
        if re2 > rho2_max:  # the polygon lies inside the endpoint's circle about C
            continue
        r1x = cs * ex + sn * ey
        r1y = -sn * ex + cs * ey
        for i in range(m):
            fx = poly[i, 0] - cx
            fy = poly[i, 1] - cy
            a = edges[i, 2]
            b = 2.0 * (fx * edges[i, 0] + fy * edges[i, 1])
            c = fx * fx + fy * fy - re2
            disc = b * b - 4.0 * a * c
            if disc < 0.0:
                continue
            sq = math.sqrt(disc)
            for k in range(2):
                t = (-b - sq) / (2.0 * a) if k == 0 else (-b + sq) / (2.0 * a)
                if t < 0.0 or t > 1.0:
                    continue
                if full or _in_arc(ex, ey, fx + t * edges[i, 0], fy + t * edges[i, 1], -sweep, r1x, r1y):
                    return True
    return False


@kernel
def _hit(poly, sx, geo, x, y, th, V, p, u, T, B) -> bool:
    """The sampled control at perimeter parameter ``p`` of the box of size ``u`` around the
    straight nominal ``V`` sweeps into the segment (as ``_kernels._control_hits``).

    ``geo`` = (gap of the polygon to the segment, distances of the axle centre to the
    segment and to its endpoints, ``l_c``). Two rigorous rejections come first: every body
    point moves at most ``point_speed T``, and stays within ``l_c`` of the axle centre,
    which moves at most ``|v| T``; an endpoint farther than ``l_c + |v| T`` from the axle
    centre cannot touch the robot, so its tests are skipped."""
    a, b = box_offset(p)
    r = V + a * abs(V) * u
    lft = V + b * abs(V) * u
    v = 0.5 * (r + lft)
    w = (r - lft) / B
    disk = geo[4] + abs(v) * T + GAP_SLACK
    if geo[1] > disk or geo[0] > point_speed(poly, x, y, th, v, w) * T + GAP_SLACK:
        return False
    near = (geo[2] <= disk, geo[3] <= disk)
    return _sweep_hit(poly, sx[2], sx[0], sx[1], near, x, y, th, v, w, T)


@kernel
def _search(poly, sx, geo, x, y, th, V, p, T, B, hi, guess, tol) -> float:
    """Last safe ``u`` (within ``tol``) of ray ``p``, which collides at ``hi``: galloping
    from ``guess`` (``guess >= hi``: from ``hi``) to a bracket, then bisection (directly
    on ``[0, hi]`` for ``guess <= 0``)."""
    lo = 0.0
    step = 2.0 * tol
    if 0.0 < guess < hi - tol and not _hit(poly, sx, geo, x, y, th, V, p, guess, T, B):
        lo = guess  # gallop up
        while True:
            c = lo + step
            if c >= hi:
                break
            if _hit(poly, sx, geo, x, y, th, V, p, c, T, B):
                hi = c
                break
            lo = c
            step *= 4.0
    elif guess > 0.0:  # gallop down from the guess, or from hi
        if guess < hi - tol:
            hi = guess
        while True:
            c = hi - step
            if c <= 0.0:
                break
            if not _hit(poly, sx, geo, x, y, th, V, p, c, T, B):
                lo = c
                break
            hi = c
            step *= 4.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if _hit(poly, sx, geo, x, y, th, V, p, mid, T, B):
            hi = mid
        else:
            lo = mid
    return lo


@njit(cache=True)
def lcu_cell(verts, seg, x, y, th, V, T, B, u_max, tol, params, guess, first) -> float:
    """Exact LCU of the robot at ``(x, y, th)`` against the one segment ``seg`` ``(2, 2)``,
    nominal speed ``V``: the minimum over the sampled rays, then the refinement of
    ``ccu_one``. ``guess`` seeds the first search; ``first[0]`` is the ray tried first and
    is set to the ray that bounded the result."""
    poly = np.empty_like(verts)
    place(verts, x, y, th, poly)
    gap = poly_seg_gap(poly, seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1])
    lc = 0.0
    for i in range(verts.shape[0]):
        lc = max(lc, math.hypot(verts[i, 0], verts[i, 1]))
    geo = np.array(
        [
            gap,
            point_seg_dist(x, y, seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1]),
            math.hypot(seg[0, 0] - x, seg[0, 1] - y),
            math.hypot(seg[1, 0] - x, seg[1, 1] - y),
            lc,
        ]
    )
    m = verts.shape[0]
    edges = np.empty((m, 3))
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        edges[i, 0] = poly[j, 0] - poly[i, 0]
        edges[i, 1] = poly[j, 1] - poly[i, 1]
        edges[i, 2] = edges[i, 0] * edges[i, 0] + edges[i, 1] * edges[i, 1]
    sx = (seg[0, 0], seg[1, 0], edges)
    if gap == 0.0:
        return 0.0
    if gap <= point_speed(poly, x, y, th, V, 0.0) * T + GAP_SLACK and sweep_hits_segment(
        poly, x, y, th, V, 0.0, T, seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1]
    ):
        return 0.0
    n = params.shape[0]
    best = u_max
    start = first[0]
    found = False
    # safe_at[j]: the u at which ray j was last found safe; every ray must be safe at the
    # final value (the box at the result is safe, as in ccu_one), so rays found safe only
    # at a larger value are tested again until one pass changes nothing
    safe_at = np.full(n, np.inf)
    changed = True
    while changed:
        changed = False
        for j in range(n):
            if safe_at[j] == best:
                continue
            off = (j + 1) // 2
            idx = (start + (off if j % 2 == 1 else -off)) % n  # outward from the start ray
            p = params[idx]
            if _hit(poly, sx, geo, x, y, th, V, p, best, T, B):
                g = guess if not found else best
                best = _search(poly, sx, geo, x, y, th, V, p, T, B, best, g, tol)
                found = True
                changed = True
                first[0] = idx
            safe_at[j] = best
    if not found:
        return u_max
    centre = params[first[0]]
    half = 4.0 / n
    for _level in range(3):
        step = half / 4.0
        best_p = centre
        for k in range(-4, 5):
            if k == 0:
                continue
            p = centre + k * step
            if _hit(poly, sx, geo, x, y, th, V, p, best, T, B):
                best = _search(poly, sx, geo, x, y, th, V, p, T, B, best, best, tol)
                best_p = p
        centre = best_p
        half = step
    return best


@njit(cache=True, parallel=True)
def lcu_rows(verts, seg, qs, todo, V, T, B, u_max, tol, params, row, out):
    """:func:`lcu_cell` at ``qs[i]`` ``(K, 3)`` where ``todo[i]``, written to ``out[i]``
    (the others are left as they are). Configurations come in rows of ``row`` consecutive
    ones (headings of one position), one row per task: each configuration seeds the next
    one's search with its value and bounding ray."""
    n_rows = qs.shape[0] // row
    for r in prange(n_rows):
        first = np.zeros(1, dtype=np.int64)
        guess = -1.0
        for i in range(r * row, (r + 1) * row):
            if not todo[i]:
                continue
            val = lcu_cell(
                verts, seg, qs[i, 0], qs[i, 1], qs[i, 2], V, T, B, u_max, tol, params, guess, first
            )
            out[i] = val
            guess = val if 0.0 < val < u_max else -1.0


@njit(cache=True, parallel=True)
def lcu_workspace(verts, segs, qs, V, T, B, u_max, tol, params, reach, out):
    """:func:`lcu_cell` of a whole workspace: at each ``qs[i]`` (world frame) the minimum
    over the segments of the LCU against each one in its own frame (exact for a union,
    docs/definitions.md §LCU and CCU, property 4), a segment farther than ``reach`` from
    the axle centre counting ``u_max``."""
    for i in prange(qs.shape[0]):
        seg = np.empty((2, 2))
        best = u_max
        for k in range(segs.shape[0]):
            px, py, qx, qy = segs[k, 0, 0], segs[k, 0, 1], segs[k, 1, 0], segs[k, 1, 1]
            if point_seg_dist(qs[i, 0], qs[i, 1], px, py, qx, qy) > reach:
                continue
            length = math.hypot(qx - px, qy - py)
            c, s = (qx - px) / length, (qy - py) / length
            dx, dy = qs[i, 0] - 0.5 * (px + qx), qs[i, 1] - 0.5 * (py + qy)
            seg[0, 0], seg[0, 1], seg[1, 0], seg[1, 1] = -0.5 * length, 0.0, 0.5 * length, 0.0
            first = np.zeros(1, dtype=np.int64)
            val = lcu_cell(
                verts, seg, c * dx + s * dy, -s * dx + c * dy, qs[i, 2] - math.atan2(s, c),
                V, T, B, u_max, tol, params, -1.0, first,
            )  # fmt: skip
            best = min(best, val)
            if best == 0.0:
                break
        out[i] = best
