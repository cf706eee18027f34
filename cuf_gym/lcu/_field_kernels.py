"""Compiled (Numba) evaluation of the estimated LCU field from templates.

Layout of the arrays (built by :class:`cuf_gym.lcu.field.LCUField`):

* ``seg`` ``(N, 8)``: per segment ``mid_x, mid_y, t_x, t_y, length, phi, kind, n_pieces``
  with ``t`` the unit direction ``P -> Q`` and ``phi`` its angle; ``kind`` is ``-1`` for a
  long segment (Line/End rule (5.1)) or the index ``j`` of the Piece template used to
  cover a short one; ``n_pieces`` pieces of length ``L_j`` centred at ``centres[start:]``.
* ``starts`` ``(N,)`` index of the segment's first piece centre in ``centres``.
* ``tpl3`` flat float32 array of all 3-D templates for one direction, ``meta3`` ``(P, 4)``
  rows ``offset, nx, x0`` (and unused) per 3-D template: row 0 Left End, row 1 Right End,
  rows 2.. Pieces; all 3-D templates share ``ny, y0 = -R, dy, n_theta``.
* ``line`` ``(ny_line, n_theta_line)`` float32.
* ``grid`` float64 ``(GRID_SIZE,)`` built by :func:`grid_vector`, read through the named
  indices ``G_*`` below: ``y0`` and ``line_y0`` are the first grid ``y`` of the 3-D and
  Line templates, ``reach`` the distance beyond which a segment cannot matter.
* ``verts`` ``(M, 2)`` the robot polygon (body frame): a pose that overlaps a segment gets
  exactly 0, as the exact LCU does, instead of an interpolated value.
* ``lb`` ``(n_bins,)``: a lower bound of every template value at distance ``>= b lb_step``
  from the template's obstacle (:func:`cuf_gym.lcu.templates.lower_bounds`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry._kernels import poly_seg_overlap

TWO_PI = 2.0 * math.pi

# Indices of the ``grid`` vector (compile-time constants in the kernels).
G_Y0 = 0  #: first grid y of the 3-D templates [unit]
G_DX = 1  #: x spacing of the 3-D templates [unit]
G_DY = 2  #: y spacing of the 3-D templates [unit]
G_N_THETA = 3  #: headings per turn of the 3-D templates
G_LINE_DY = 4  #: y spacing of the Line template [unit]
G_LINE_N_THETA = 5  #: headings per turn of the Line template
G_U_MAX = 6  #: cap of the values
G_CONSERVATIVE = 7  #: > 0: the minimum of the cell's corners instead of interpolation
G_LINE_Y0 = 8  #: first grid y of the Line template [unit]
G_REACH = 9  #: distance beyond which a segment cannot matter [unit]
G_LB_STEP = 10  #: distance bin of the lower bounds [unit]
G_LC = 11  #: the robot's characteristic length [unit]
GRID_SIZE = 12


def grid_vector(
    *,
    y0: float,
    dx: float,
    dy: float,
    n_theta: int,
    line_dy: float,
    line_n_theta: int,
    u_max: float,
    conservative: bool,
    line_y0: float,
    reach: float,
    lb_step: float,
    lc: float,
) -> np.ndarray:
    """The ``grid`` vector of the kernels, each entry at its ``G_*`` index."""
    out = np.empty(GRID_SIZE)
    out[G_Y0], out[G_DX], out[G_DY], out[G_N_THETA] = y0, dx, dy, n_theta
    out[G_LINE_DY], out[G_LINE_N_THETA], out[G_U_MAX] = line_dy, line_n_theta, u_max
    out[G_CONSERVATIVE], out[G_LINE_Y0], out[G_REACH] = float(conservative), line_y0, reach
    out[G_LB_STEP], out[G_LC] = lb_step, lc
    return out


@njit(cache=True, inline="always")
def _theta_index(th, n):
    f = (th + math.pi) / TWO_PI * n
    f = f - n * math.floor(f / n)
    i0 = int(f)
    if i0 >= n:
        i0 = n - 1
    i1 = i0 + 1
    if i1 == n:
        i1 = 0
    return i0, i1, f - i0


@njit(cache=True)
def _interp_line(line, grid, y, th):
    """Line template at ``(y, th)``: value, d/dy."""
    dy = grid[G_LINE_DY]
    nt = int(grid[G_LINE_N_THETA])
    u_max = grid[G_U_MAX]
    ny = line.shape[0]
    fy = (y - grid[G_LINE_Y0]) / dy
    if fy < 0.0 or fy > ny - 1:
        return u_max, 0.0
    j0 = min(int(fy), ny - 2)
    wy = fy - j0
    i0, i1, wt = _theta_index(th, nt)
    a = line[j0, i0] * (1 - wt) + line[j0, i1] * wt
    b = line[j0 + 1, i0] * (1 - wt) + line[j0 + 1, i1] * wt
    if grid[G_CONSERVATIVE] > 0.0:
        v = min(min(line[j0, i0], line[j0, i1]), min(line[j0 + 1, i0], line[j0 + 1, i1]))
    else:
        v = a * (1 - wy) + b * wy
    return v, (b - a) / dy


@njit(cache=True)
def _interp3(tpl3, meta3, t, grid, ny, x, y, th):
    """3-D template ``t`` at ``(x, y, th)`` in its own frame: value, d/dx, d/dy."""
    dx = grid[G_DX]
    dy = grid[G_DY]
    nt = int(grid[G_N_THETA])
    u_max = grid[G_U_MAX]
    off = int(meta3[t, 0])
    nx = int(meta3[t, 1])
    x0 = meta3[t, 2]
    fx = (x - x0) / dx
    fy = (y - grid[G_Y0]) / dy
    if fx < 0.0 or fx > nx - 1 or fy < 0.0 or fy > ny - 1:
        return u_max, 0.0, 0.0
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    wx = fx - i
    wy = fy - j
    k0, k1, wt = _theta_index(th, nt)
    sx = ny * nt
    base = off + i * sx + j * nt
    c000 = tpl3[base + k0]
    c001 = tpl3[base + k1]
    c010 = tpl3[base + nt + k0]
    c011 = tpl3[base + nt + k1]
    c100 = tpl3[base + sx + k0]
    c101 = tpl3[base + sx + k1]
    c110 = tpl3[base + sx + nt + k0]
    c111 = tpl3[base + sx + nt + k1]
    # interpolate in theta first, then bilinear in (x, y)
    a00 = c000 + (c001 - c000) * wt
    a01 = c010 + (c011 - c010) * wt
    a10 = c100 + (c101 - c100) * wt
    a11 = c110 + (c111 - c110) * wt
    ddx = ((a10 - a00) * (1 - wy) + (a11 - a01) * wy) / dx
    ddy = ((a01 - a00) * (1 - wx) + (a11 - a10) * wx) / dy
    if grid[G_CONSERVATIVE] > 0.0:
        v = min(min(min(c000, c001), min(c010, c011)), min(min(c100, c101), min(c110, c111)))
    else:
        v = (a00 * (1 - wy) + a01 * wy) * (1 - wx) + (a10 * (1 - wy) + a11 * wy) * wx
    return v, ddx, ddy


@njit(cache=True)
def near_segments(seg, grid, x, y, idx, xs, ys, ds):
    """Segments within reach of ``(x, y)``: their indices, the position in each segment's
    frame and the distance to it, sorted by distance (insertion sort: a few tens at most)
    into the scratch arrays; returns their number."""
    reach = grid[G_REACH]
    n = 0
    for k in range(seg.shape[0]):
        ex = x - seg[k, 0]
        ey = y - seg[k, 1]
        tx = seg[k, 2]
        ty = seg[k, 3]
        a = ex * tx + ey * ty
        b = -ex * ty + ey * tx
        ax = abs(a) - 0.5 * seg[k, 4]
        d = abs(b) if ax <= 0.0 else math.sqrt(ax * ax + b * b)
        if d > reach:
            continue
        j = n
        while j > 0 and ds[j - 1] > d:
            idx[j] = idx[j - 1]
            xs[j] = xs[j - 1]
            ys[j] = ys[j - 1]
            ds[j] = ds[j - 1]
            j -= 1
        idx[j] = k
        xs[j] = a
        ys[j] = b
        ds[j] = d
        n += 1
    return n


@njit(cache=True)
def _scratch(seg, verts):
    """Scratch arrays of :func:`near_segments` and :func:`min_over_near` for one query."""
    n_seg = seg.shape[0]
    return (np.empty(n_seg, dtype=np.int64), np.empty(n_seg), np.empty(n_seg), np.empty(n_seg),
            np.empty_like(verts))  # fmt: skip


@njit(cache=True)
def _segment_value(seg, starts, centres, tpl3, meta3, line, grid, ny, k, xs, ys, ths):
    """Estimated LCU from segment ``k`` at ``(xs, ys, ths)`` in its frame, and its gradient
    in that frame."""
    u_max = grid[G_U_MAX]
    half = 0.5 * seg[k, 4]
    kind = int(seg[k, 6])
    if kind < 0:  # long segment: max of the Left and Right End sub-templates (5.1)
        window = -meta3[0, 2]  # End templates span [-window, window] >= [-reach, reach]
        xl = xs + half
        if xl < -window:
            vl, gxl, gyl = u_max, 0.0, 0.0
        elif xl > window:
            vl, gyl = _interp_line(line, grid, ys, ths)
            gxl = 0.0
        else:
            vl, gxl, gyl = _interp3(tpl3, meta3, 0, grid, ny, xl, ys, ths)
        xr = xs - half
        if xr > window:
            vr, gxr, gyr = u_max, 0.0, 0.0
        elif xr < -window:
            vr, gyr = _interp_line(line, grid, ys, ths)
            gxr = 0.0
        else:
            vr, gxr, gyr = _interp3(tpl3, meta3, 1, grid, ny, xr, ys, ths)
        if vl >= vr:
            return vl, gxl, gyl
        return vr, gxr, gyr
    # short segment: exact union of overlapping pieces -> minimum over them
    best = u_max
    gx = 0.0
    gy = 0.0
    s0 = starts[k]
    for p in range(int(seg[k, 7])):
        v, px, py = _interp3(tpl3, meta3, 2 + kind, grid, ny, xs - centres[s0 + p], ys, ths)
        if v < best:
            best = v
            gx = px
            gy = py
    return best, gx, gy


@njit(cache=True)
def _overlaps_segment(seg, k, verts, x, y, poly, th):
    """The robot at ``(x, y)`` in segment ``k``'s frame and world heading ``th`` overlaps
    the segment (exact static test; ``poly`` is scratch)."""
    c = math.cos(th - seg[k, 5])
    s = math.sin(th - seg[k, 5])
    for j in range(verts.shape[0]):
        poly[j, 0] = x + c * verts[j, 0] - s * verts[j, 1]
        poly[j, 1] = y + s * verts[j, 0] + c * verts[j, 1]
    half = 0.5 * seg[k, 4]
    return poly_seg_overlap(poly, -half, 0.0, half, 0.0)


@njit(cache=True)
def _overlaps(seg, verts, lc, n, idx, xs, ys, ds, poly, th):
    """The robot at heading ``th`` overlaps one of the near segments (exact static test in
    each segment's frame, only for segments closer than ``l_c``; ``poly`` is scratch)."""
    for i in range(n):
        if ds[i] > lc:
            break
        k = idx[i]
        if _overlaps_segment(seg, k, verts, xs[i], ys[i], poly, th):
            return True
    return False


@njit(cache=True)
def min_over_near(seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, th):
    """Minimum over the near segments (5.3) at heading ``th`` and the world-frame gradient
    of the minimizing one. Segments are visited by increasing distance and the loop stops
    once the lower bound ``lb`` of the template values at that distance cannot beat the
    best value so far."""
    best = grid[G_U_MAX]
    gx = 0.0
    gy = 0.0
    if _overlaps(seg, verts, grid[G_LC], n, idx, xs, ys, ds, poly, th):
        return 0.0, 0.0, 0.0
    step = grid[G_LB_STEP]
    nb = lb.shape[0]
    for i in range(n):
        b = int(ds[i] / step)
        if lb[b if b < nb else nb - 1] >= best:
            break
        k = idx[i]
        v, sx, sy = _segment_value(
            seg, starts, centres, tpl3, meta3, line, grid, ny, k, xs[i], ys[i], th - seg[k, 5]
        )
        if v < best:
            best = v
            gx = sx * seg[k, 2] - sy * seg[k, 3]
            gy = sx * seg[k, 3] + sy * seg[k, 2]
    return best, gx, gy


@njit(cache=True)
def _bounding_circle(verts):
    """Centre (body frame) and radius of a circle that holds the robot polygon, 1e-3 unit
    wider: the centre of its bounding box and the farthest vertex from it."""
    cx = 0.5 * (verts[:, 0].max() + verts[:, 0].min())
    cy = 0.5 * (verts[:, 1].max() + verts[:, 1].min())
    r = 0.0
    for j in range(verts.shape[0]):
        r = max(r, math.hypot(verts[j, 0] - cx, verts[j, 1] - cy))
    return cx, cy, r + 1e-3


@njit(cache=True)
def _overlaps_circle(seg, verts, lc, n, idx, xs, ys, ds, poly, th, ox, oy, r):
    """:func:`_overlaps` (the same answer): a segment farther than ``r`` from the world
    centre ``(ox, oy)`` of the robot's bounding circle (:func:`_bounding_circle`, 1e-3 unit
    wider, far more than round-off) cannot overlap, and skips the exact test."""
    for i in range(n):
        if ds[i] > lc:
            break
        k = idx[i]
        ex = ox - seg[k, 0]
        ey = oy - seg[k, 1]
        a = abs(ex * seg[k, 2] + ey * seg[k, 3]) - 0.5 * seg[k, 4]
        b = -ex * seg[k, 3] + ey * seg[k, 2]
        if (abs(b) if a <= 0.0 else math.sqrt(a * a + b * b)) > r:
            continue
        if _overlaps_segment(seg, k, verts, xs[i], ys[i], poly, th):
            return True
    return False


@njit(cache=True)
def _segment_value_or_cut(seg, starts, centres, tpl3, meta3, line, grid, ny, k, xs, ys, ths, cut):
    """:func:`_segment_value`'s value (no gradient), or, for a short segment, the first
    piece value ``<= cut`` (then the segment's value is ``<= cut`` too)."""
    if seg[k, 6] < 0:
        v, _, _ = _segment_value(seg, starts, centres, tpl3, meta3, line, grid, ny, k, xs, ys, ths)
        return v
    best = grid[G_U_MAX]
    kind = int(seg[k, 6])
    s0 = starts[k]
    for p in range(int(seg[k, 7])):
        v, _, _ = _interp3(tpl3, meta3, 2 + kind, grid, ny, xs - centres[s0 + p], ys, ths)
        if v < best:
            best = v
            if best <= cut:
                return best
    return best


@njit(cache=True)
def _min_or_cut(
    seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, th, cut,
    x, y, circle,
):  # fmt: skip
    """:func:`min_over_near`'s value at heading ``th`` (no gradient), or, as soon as the
    running minimum is ``<= cut``, that running minimum (then the value is ``<= cut`` too):
    a maximum over heading only needs to know that a heading does not beat ``cut``. The
    same operations in the same order as :func:`min_over_near`, so an uncut value is
    bit-identical to it; the overlap test (value 0) comes after the segments, with the
    robot's :func:`_bounding_circle` ``circle`` at position ``(x, y)``."""
    best = grid[G_U_MAX]
    if best <= cut:
        return best
    step = grid[G_LB_STEP]
    nb = lb.shape[0]
    for i in range(n):
        b = int(ds[i] / step)
        if lb[b if b < nb else nb - 1] >= best:
            break
        k = idx[i]
        v = _segment_value_or_cut(
            seg, starts, centres, tpl3, meta3, line, grid, ny, k, xs[i], ys[i], th - seg[k, 5], cut
        )
        if v < best:
            best = v
            if best <= cut:
                return best
    c = math.cos(th)
    s = math.sin(th)
    ox = x + c * circle[0] - s * circle[1]
    oy = y + s * circle[0] + c * circle[1]
    if _overlaps_circle(seg, verts, grid[G_LC], n, idx, xs, ys, ds, poly, th, ox, oy, circle[2]):
        return 0.0
    return best


@njit(cache=True)
def _max_theta_cut(
    seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, n_scan, n_refine,
    x, y,
):  # fmt: skip
    """:func:`_max_theta` at position ``(x, y)`` with the same result, bit for bit, at a
    fraction of the cost: a scanned heading is evaluated only until it cannot beat the best
    so far, and of each golden-section pair the second only until it cannot beat the first
    (the branch taken and every value compared or returned are those of
    :func:`_max_theta`)."""
    circle = _bounding_circle(verts)
    step = TWO_PI / n_scan
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    best = -1.0
    best_t = 0.0
    for s in range(n_scan):
        t = -math.pi + s * step
        v = _min_or_cut(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, t, best,
            x, y, circle,
        )  # fmt: skip
        if v > best:
            best = v
            best_t = t
    a = best_t - step
    b = best_t + step
    for _ in range(n_refine):
        c = b - invphi * (b - a)
        d = a + invphi * (b - a)
        vc = _min_or_cut(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, c,
            -math.inf, x, y, circle,
        )  # fmt: skip
        # cut at vc: a cut vd is <= vc, so vc >= vd holds as it would for the exact vd
        vd = _min_or_cut(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, d, vc,
            x, y, circle,
        )  # fmt: skip
        if vc >= vd:
            b = d
            if vc > best:
                best = vc
                best_t = c
        else:
            a = c
            if vd > best:
                best = vd
                best_t = d
    return best, math.atan2(math.sin(best_t), math.cos(best_t))


@njit(cache=True)
def field_batch(seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, qs, out, grad):
    """Estimated LCU and its world-frame gradient ``(d/dx, d/dy)`` at every row of ``qs``."""
    idx, xs, ys, ds, poly = _scratch(seg, verts)
    for i in range(qs.shape[0]):
        n = near_segments(seg, grid, qs[i, 0], qs[i, 1], idx, xs, ys, ds)
        v, gx, gy = min_over_near(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, qs[i, 2]
        )
        out[i] = v
        grad[i, 0] = gx
        grad[i, 1] = gy


@njit(cache=True)
def _max_theta(
    seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, n_scan, n_refine
):
    """Maximum over heading of :func:`min_over_near`: scan ``n_scan`` headings, then refine
    the best by ``n_refine`` golden-section steps within one scan step on either side."""
    step = TWO_PI / n_scan
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    best = -1.0
    best_t = 0.0
    for s in range(n_scan):
        t = -math.pi + s * step
        v, _, _ = min_over_near(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, t
        )
        if v > best:
            best = v
            best_t = t
    a = best_t - step
    b = best_t + step
    for _ in range(n_refine):
        c = b - invphi * (b - a)
        d = a + invphi * (b - a)
        vc, _, _ = min_over_near(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, c
        )
        vd, _, _ = min_over_near(
            seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, d
        )
        if vc >= vd:
            b = d
            if vc > best:
                best = vc
                best_t = c
        else:
            a = c
            if vd > best:
                best = vd
                best_t = d
    return best, math.atan2(math.sin(best_t), math.cos(best_t))


@njit(cache=True)
def max_theta_batch(
    seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, xy, n_scan, n_refine, out, theta_m
):
    """Maximum over heading at each ``xy[i]`` and the heading that attains it."""
    idx, xs, ys, ds, poly = _scratch(seg, verts)
    for i in range(xy.shape[0]):
        n = near_segments(seg, grid, xy[i, 0], xy[i, 1], idx, xs, ys, ds)
        out[i], theta_m[i] = _max_theta(
            seg,
            starts,
            centres,
            verts,
            tpl3,
            meta3,
            line,
            grid,
            ny,
            lb,
            n,
            idx,
            xs,
            ys,
            ds,
            poly,
            n_scan,
            n_refine,
        )


@njit(cache=True)
def features_point(
    seg,
    starts,
    centres,
    verts,
    line,
    grid,
    ny,
    tpl_f,
    meta_f,
    lb_f,
    tpl_b,
    meta_b,
    lb_b,
    x,
    y,
    th,
    n_scan,
    n_refine,
    out,
):
    """Observation features at one pose into ``out`` ``(6,)``: forward LCU, backward LCU,
    forward gradient ``(d/dx, d/dy)``, forward maximum over heading and its heading."""
    idx, xs, ys, ds, poly = _scratch(seg, verts)
    n = near_segments(seg, grid, x, y, idx, xs, ys, ds)
    out[0], out[2], out[3] = min_over_near(
        seg, starts, centres, verts, tpl_f, meta_f, line[0], grid, ny, lb_f, n, idx, xs, ys, ds, poly, th
    )
    out[1], _, _ = min_over_near(
        seg, starts, centres, verts, tpl_b, meta_b, line[1], grid, ny, lb_b, n, idx, xs, ys, ds, poly, th
    )
    out[4], out[5] = _max_theta_cut(
        seg, starts, centres, verts, tpl_f, meta_f, line[0], grid, ny, lb_f, n, idx, xs, ys, ds, poly, n_scan,
        n_refine, x, y,
    )  # fmt: skip


@njit(cache=True)
def pair_point(
    seg, starts, centres, verts, line, grid, ny, tpl_f, meta_f, lb_f, tpl_b, meta_b, lb_b, x, y, th
):
    """Forward and backward estimated LCU at one pose."""
    idx, xs, ys, ds, poly = _scratch(seg, verts)
    n = near_segments(seg, grid, x, y, idx, xs, ys, ds)
    f, _, _ = min_over_near(
        seg, starts, centres, verts, tpl_f, meta_f, line[0], grid, ny, lb_f, n, idx, xs, ys, ds, poly, th
    )
    b, _, _ = min_over_near(
        seg, starts, centres, verts, tpl_b, meta_b, line[1], grid, ny, lb_b, n, idx, xs, ys, ds, poly, th
    )
    return f, b


@njit(cache=True)
def observe_point(
    seg, starts, centres, verts, line, grid, ny, tpl_f, meta_f, lb_f, tpl_b, meta_b, lb_b,
    x, y, th, xt, yt, tht, n_scan, n_refine, out,
):  # fmt: skip
    """What an env step needs in one call, into ``out`` ``(8,)``: :func:`features_point` at
    the sensed pose ``(x, y, th)`` (``out[:6]``), then :func:`pair_point` at the true pose
    ``(xt, yt, tht)`` (``out[6:]``), with the same values."""
    features_point(
        seg, starts, centres, verts, line, grid, ny, tpl_f, meta_f, lb_f, tpl_b, meta_b, lb_b,
        x, y, th, n_scan, n_refine, out,
    )  # fmt: skip
    out[6], out[7] = pair_point(
        seg, starts, centres, verts, line, grid, ny, tpl_f, meta_f, lb_f, tpl_b, meta_b, lb_b, xt, yt, tht
    )


@njit(cache=True)
def value_point(seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, x, y, th):
    """Estimated LCU at one pose: :func:`field_batch`'s value for one row."""
    idx, xs, ys, ds, poly = _scratch(seg, verts)
    n = near_segments(seg, grid, x, y, idx, xs, ys, ds)
    v, _, _ = min_over_near(
        seg, starts, centres, verts, tpl3, meta3, line, grid, ny, lb, n, idx, xs, ys, ds, poly, th
    )
    return v
